/*
 * test_plan.c - cmocka tests of the C planner's building blocks (firmware/plan): the arc
 * basis against its closed forms, its sinh and cosh against the libm's (bit for bit), the
 * scaled basis, the quadratic roots, the chain and mirror helpers, t_min and the double-S
 * against hand values, every energy against an
 * independent composite Simpson integral computed here (including a negative-power dip
 * narrower than the Python reference's sampling step), the checks catching broken
 * profiles, and the public entry point's refusals (input, feasibility, capacity, range).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "emtraj_plan_internal.h"

/* |a - b| <= tol, with the values on failure */
#define assert_close(a, b, tol) assert_close_((a), (b), (tol), #a, __FILE__, __LINE__)
static void assert_close_(double a, double b, double tol, const char *what, const char *file,
                          int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %.3g\n", what, a, b, tol);
        _fail(file, line);
    }
}

#define assert_rel(a, b, rel) assert_close((a), (b), (rel) * fabs(b))

/* The lab flywheel of the paper (Table 3, kt = 5.18e-2). */
static emtraj_plan_motor_t lab_motor(void)
{
    emtraj_plan_motor_t m;
    m.inertia = 2.08e-6;
    m.viscous_friction = 3.37e-7;
    m.constant_torque = 7.03e-5;
    m.resistance = 53.9;
    m.torque_constant = 5.18e-2;
    m.gravity_torque = 0.0;
    return m;
}

static emtraj_plan_limits_t limits(double v, double a, double j)
{
    emtraj_plan_limits_t l;
    l.velocity = v;
    l.acceleration = a;
    l.jerk = j;
    return l;
}

static double power(const emtraj_plan_motor_t *m, double v, double a)
{
    const double tau = m->inertia * a + m->viscous_friction * v + m->constant_torque;
    return tau * (v + m->resistance / (m->torque_constant * m->torque_constant) * tau);
}

/* Composite Simpson of P (positive_only: max(P, 0)) over an arc, n (even) intervals. */
static double simpson(const ep_arc_t *arc, const emtraj_plan_motor_t *m, int positive_only,
                      int n, double *abs_integral)
{
    const double h = 0.5 * arc->duration, dx = arc->duration / n;
    double sum = 0.0, sum_abs = 0.0;
    int i;
    for (i = 0; i <= n; ++i) {
        double st[4], P;
        const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        ep_arc_state(arc, -h + i * dx, st);
        P = power(m, st[1], st[2]);
        sum_abs += w * fabs(P);
        if (positive_only && P < 0.0)
            P = 0.0;
        sum += w * P;
    }
    if (abs_integral != NULL)
        *abs_integral = sum_abs * dx / 3.0;
    return sum * dx / 3.0;
}

/* ---- the basis ------------------------------------------------------------------------------ */

static void test_basis_closed_forms(void **state)
{
    const double ks[] = {0.3, 1.0, 7.0, 40.0};
    const double ss[] = {-0.9, -0.05, 0.2, 0.5};
    size_t i, q;
    double b[4];
    (void)state;
    for (i = 0; i < sizeof ks / sizeof ks[0]; ++i) {
        for (q = 0; q < sizeof ss / sizeof ss[0]; ++q) {
            const double k = ks[i], s = ss[q], x = k * s;
            ep_basis(k, s, 0.0, b);
            assert_rel(b[0], cosh(x), 1e-15);
            assert_rel(b[1], sinh(x) / k, 1e-15);
            if (fabs(x) > 1.0) { /* the direct forms have no cancellation here */
                assert_rel(b[2], (cosh(x) - 1.0) / (k * k), 1e-14);
                assert_rel(b[3], (sinh(x) - x) / (k * k * k), 1e-14);
            } else { /* Taylor: C2 = s^2 (1/2 + x^2/24 + ...), S3 = s^3 (1/6 + x^2/120 + ...) */
                double c2 = 0.0, s3 = 0.0, term2 = 0.5, term3 = 1.0 / 6.0;
                int n;
                for (n = 1; n < 30; ++n) {
                    c2 += term2;
                    s3 += term3;
                    term2 *= x * x / ((2.0 * n + 1.0) * (2.0 * n + 2.0));
                    term3 *= x * x / ((2.0 * n + 2.0) * (2.0 * n + 3.0));
                }
                assert_rel(b[2], s * s * c2, 2e-16 * 4);
                assert_rel(b[3], s * s * s * s3, 2e-16 * 4);
            }
        }
    }
    /* k = 0: the constant-jerk polynomials */
    ep_basis(0.0, 0.3, 0.0, b);
    assert_close(b[0], 1.0, 0.0);
    assert_close(b[1], 0.3, 0.0);
    assert_rel(b[2], 0.045, 1e-16);
    assert_rel(b[3], 0.0045, 1e-15);
    assert_close(ep_shc(0.0), 1.0, 0.0);
    assert_close(ep_chc(0.0), 0.5, 0.0);
    assert_rel(ep_sh3(0.999), (sinh(0.999) - 0.999) / (0.999 * 0.999 * 0.999), 1e-12);
}

/* ep_sinh and ep_sinh_cosh equal the libm's sinh and cosh bit for bit (they are fdlibm's own
 * operations on expm1 and exp): at the branch edges of fdlibm (2^-55, 2^-28, ln(2)/2, 1, 22),
 * on both sides of each, and on 200,000 arguments log-uniform over 1e-20..30 and uniform over
 * 0..23, both signs; and at 0, -0, inf, -inf and 700. */
static int same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

static void check_sinh_cosh(double x)
{
    double sh, ch;
    ep_sinh_cosh(x, &sh, &ch);
    if (!same_bits(sh, sinh(x)) || !same_bits(ch, cosh(x)) || !same_bits(ep_sinh(x), sinh(x))) {
        print_error("x = %a: sinh %a / %a, cosh %a / %a\n", x, sh, sinh(x), ch, cosh(x));
        fail();
    }
}

static void test_sinh_cosh_equal_libm(void **state)
{
    static const double edges[] = {0x1p-55, 0x1p-28, 0x1.62e43p-2, 1.0, 22.0, 1e-300};
    uint64_t r = 88172645463325252u; /* xorshift64 */
    size_t i;
    (void)state;
    check_sinh_cosh(0.0);
    check_sinh_cosh(-0.0);
    check_sinh_cosh(INFINITY);
    check_sinh_cosh(-INFINITY);
    check_sinh_cosh(700.0);
    for (i = 0; i < sizeof edges / sizeof edges[0]; ++i) {
        const double e = edges[i];
        check_sinh_cosh(e);
        check_sinh_cosh(-e);
        check_sinh_cosh(nextafter(e, 0.0));
        check_sinh_cosh(-nextafter(e, 0.0));
        check_sinh_cosh(nextafter(e, INFINITY));
    }
    for (i = 0; i < 200000; ++i) {
        double u, x;
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        u = (double)(r >> 11) / 9007199254740992.0; /* [0, 1) */
        x = i % 2 ? exp(log(1e-20) + u * (log(30.0) - log(1e-20))) : 23.0 * u;
        check_sinh_cosh(r & 1u ? -x : x);
    }
}

static void test_scaled_basis(void **state)
{
    double plain[4], scaled[4];
    int i;
    (void)state;
    /* E > 0: each term times e^{-E}, where the plain basis is still representable */
    ep_basis(2.0, 3.0, 0.0, plain);
    ep_basis(2.0, 3.0, 10.0, scaled);
    for (i = 0; i < 4; ++i)
        assert_rel(scaled[i], plain[i] * exp(-10.0), 1e-13);
    ep_basis(2.0, -3.0, 0.0, plain);
    ep_basis(2.0, -3.0, 10.0, scaled);
    for (i = 0; i < 4; ++i)
        assert_rel(scaled[i], plain[i] * exp(-10.0), 1e-13);
    /* k h = 700: cosh(700) ~ 5e303 and S3 ~ e^700/k^3 overflow plainly; scaled, the end
     * values are e^0/2 */
    ep_basis(1.0, 700.0, 700.0, scaled);
    assert_rel(scaled[0], 0.5, 1e-15);
    assert_rel(scaled[1], 0.5, 1e-15);
    assert_rel(scaled[2], 0.5, 1e-15);
    assert_rel(scaled[3], 0.5, 1e-13);
    assert_close(ep_centre_scale(1.0, 300.0), 0.0, 0.0);
    assert_close(ep_centre_scale(1.0, 301.0), 301.0, 0.0);
}

static void test_arc_state_and_span(void **state)
{
    /* a stiff optimal arc, k h = 500, held scaled: a = j_m S1 is moderate at the ends */
    const double k = 100.0, h = 5.0, E = ep_centre_scale(k, h);
    const ep_arc_t arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 2.0 * h, k, 1.0, 2.0, 0.0, 3.0, E);
    ep_arc_t pieces[32];
    double st[4], e0[4], s0[4];
    size_t n, i;
    (void)state;
    assert_true(E == 500.0);
    ep_arc_end_state(&arc, st); /* j_c S1(h) e^{-E} = 3 (1 - e^{-2kh})/(2k) */
    assert_rel(st[2], 3.0 / (2.0 * k), 1e-13);
    assert_rel(st[3], 3.0 / 2.0, 1e-13);
    n = ep_arc_span(&arc, EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, -h, 2.0 * h, EP_MAX_ARC_KT, pieces, 32);
    assert_int_equal(n, 25); /* k d = 1000 in pieces of 40 */
    for (i = 0; i < n; ++i) {
        assert_true(pieces[i].scale == 0.0);
        assert_true(pieces[i].k * pieces[i].duration <= EP_MAX_ARC_KT * (1 + 1e-15));
    }
    for (i = 0; i + 1 < n; ++i) { /* the pieces join continuously */
        ep_arc_end_state(&pieces[i], e0);
        ep_arc_start_state(&pieces[i + 1], s0);
        assert_close(e0[1], s0[1], 1e-12 * fabs(s0[1]) + 1e-300);
        assert_close(e0[2], s0[2], 1e-11 * 0.015);
    }
    ep_arc_end_state(&pieces[n - 1], e0);
    assert_rel(e0[2], st[2], 1e-12);
    /* a table too small: the count is still returned, the first cap pieces written */
    assert_int_equal(ep_arc_span(&arc, EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, -h, 2.0 * h,
                                 EP_MAX_ARC_KT, pieces, 3), 25);
    /* the decaying arc: from its start, exactly a0 e^{-k s} */
    ep_decay_state(50.0, 0.0, 1.0, -2.0, 0.4, st);
    assert_rel(st[2], -2.0 * exp(-20.0), 1e-15);
    assert_rel(st[1], 1.0 - 2.0 * (1.0 - exp(-20.0)) / 50.0, 1e-15);
}

static void test_interior_extrema(void **state)
{
    /* k = 0: v peaks where a = a_c + j_c s = 0 */
    const ep_arc_t poly = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 2.0, 0.0, 0.0, 1.0, 0.5, -1.0, 0.0);
    const ep_arc_t hyp = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 2.0, 2.0, 0.0, 1.0, 0.5, -0.5, 0.0);
    double s[2], st[4];
    int n, i;
    (void)state;
    n = ep_interior_extrema(&poly, s);
    assert_int_equal(n, 1);
    assert_close(s[0], 0.5, 1e-15);
    n = ep_interior_extrema(&hyp, s);
    assert_true(n >= 1);
    for (i = 0; i < n; ++i) { /* a = 0 or j = 0 there */
        ep_arc_state(&hyp, s[i], st);
        assert_true(fabs(st[2]) < 1e-14 || fabs(st[3]) < 1e-14);
    }
}

static void test_quadratic_roots(void **state)
{
    double r[2];
    int n;
    (void)state;
    /* stable: no cancellation in the small root */
    n = ep_real_quadratic_roots(1.0, -1e8, 1.0, r);
    assert_int_equal(n, 2);
    assert_rel(r[0], 1e8, 1e-15);
    assert_rel(r[1], 1e-8, 1e-15);
    n = ep_real_quadratic_roots(1.0, 0.0, 1.0, r);
    assert_int_equal(n, 0);
    n = ep_real_quadratic_roots(0.0, 2.0, -1.0, r);
    assert_int_equal(n, 1);
    assert_close(r[0], 0.5, 0.0);
    assert_int_equal(ep_real_quadratic_roots(0.0, 0.0, 1.0, r), 0);
    /* log of the positive roots: w^2 - 3 w + 2 = (w - 1)(w - 2) */
    n = ep_log_positive_quadratic_roots(1.0, -3.0, 2.0, 0.0, r);
    assert_int_equal(n, 2);
    assert_close(fmax(r[0], r[1]), log(2.0), 1e-15);
    assert_close(fmin(r[0], r[1]), 0.0, 1e-15);
    /* w^2 - w + e^{-1000}: the small root e^{-1000} underflows, its log does not */
    n = ep_log_positive_quadratic_roots(1.0, -1.0, 1.0, -1000.0, r);
    assert_int_equal(n, 2);
    assert_close(fmin(r[0], r[1]), -1000.0, 1e-12);
    assert_close(fmax(r[0], r[1]), 0.0, 1e-15);
    /* (w + 1)(w + 2): no positive root */
    assert_int_equal(ep_log_positive_quadratic_roots(1.0, 3.0, 2.0, 0.0, r), 0);
}

/* ---- chains and mirrors --------------------------------------------------------------------- */

static void test_chain_and_mirror(void **state)
{
    /* jerk 1 for 1 s, 0 for 2 s, -1 for 1 s: a rises to 1 and falls to 0, v = 3 at the end */
    const ep_seg_t segs[4] = {
        {EMTRAJ_PLAN_ARC_JERK_UP, 1.0, 1.0, NAN},
        {EMTRAJ_PLAN_ARC_ACCEL, 2.0, 0.0, NAN},
        {EMTRAJ_PLAN_ARC_CRUISE, 0.0, 0.0, NAN}, /* zero length: dropped */
        {EMTRAJ_PLAN_ARC_JERK_DOWN, 1.0, -1.0, NAN},
    };
    const ep_seg_t step[1] = {{EMTRAJ_PLAN_ARC_ACCEL, 2.0, 0.0, 3.0}}; /* a steps to 3 */
    ep_arc_t arcs[4], m;
    double end[3], st[4], sm[4];
    size_t n;
    (void)state;
    ep_chain_end(segs, 4, 0.0, 0.0, 0.0, end);
    /* p: 1/6 + (1/2 * 2 + 1 * 4 / 2 ... ) by hand: 1/6, then v0 = 1/2, a = 1 for 2 s:
     * 1/2*2 + 1/2*4 = 3 -> 3 + 1/6; v = 5/2; then 5/2 + 1/2 - 1/6 = 17/6 -> 6 */
    assert_close(end[0], 6.0, 1e-15);
    assert_close(end[1], 3.0, 1e-15);
    assert_close(end[2], 0.0, 1e-15);
    n = ep_chain_arcs(segs, 4, 0.5, 0.0, 0.0, 0.0, arcs, 4);
    assert_int_equal(n, 3);
    assert_int_equal(arcs[2].kind, EMTRAJ_PLAN_ARC_JERK_DOWN);
    assert_close(arcs[2].t0, 3.5, 0.0);
    ep_arc_end_state(&arcs[2], st);
    assert_close(st[0], 6.0, 1e-15);
    assert_close(st[1], 3.0, 1e-15);
    ep_chain_end(step, 1, 0.0, 1.0, 0.0, end);
    assert_close(end[0], 2.0 + 6.0, 1e-15);
    assert_close(end[1], 7.0, 1e-15);
    /* the mirror t -> tf - t, p -> D - p: v, j even, a odd, accel <-> decel */
    m = ep_mirror_arc(&arcs[1], 10.0, 20.0);
    assert_int_equal(m.kind, EMTRAJ_PLAN_ARC_DECEL);
    assert_close(m.t0, 10.0 - 3.5, 0.0);
    ep_arc_start_state(&arcs[1], st);
    ep_arc_end_state(&m, sm);
    assert_close(sm[0], 20.0 - st[0], 1e-14);
    assert_close(sm[1], st[1], 1e-15);
    assert_close(sm[2], -st[2], 1e-15);
}

/* ---- t_min and the baselines ---------------------------------------------------------------- */

static void test_tmin_hand_values(void **state)
{
    (void)state;
    assert_close(ep_tmin(1.0, INFINITY, INFINITY, INFINITY), 0.0, 0.0);
    assert_close(ep_tmin(0.0, 1.0, 1.0, 1.0), 0.0, 0.0);
    assert_close(ep_tmin(10.0, 2.0, INFINITY, INFINITY), 5.0, 1e-15);
    assert_close(ep_tmin(1.0, INFINITY, 1.0, INFINITY), 2.0, 1e-15);       /* 2 sqrt(D/a) */
    assert_close(ep_tmin(1.0, INFINITY, INFINITY, 1.0), cbrt(32.0), 1e-14); /* (32 D/j)^(1/3) */
    assert_close(ep_tmin(-10.0, 2.0, 1.0, 1.0), 8.0, 1e-15); /* cruise at 2: 10/2 + 2/1 + 1/1 */
    /* no cruise, amax reached: V^2/a + V a/j = D with D = 6, a = j = 1: V = 2, T = 2 Ta = 6 */
    assert_close(ep_tmin(6.0, INFINITY, 1.0, 1.0), 6.0, 1e-14);
    assert_close(emtraj_plan_tmin(10.0, &(emtraj_plan_limits_t){2.0, 1.0, 1.0}), 8.0, 1e-15);
}

static void test_double_s_exact_duration(void **state)
{
    const emtraj_plan_limits_t lim = limits(2.0, 1.0, 1.0);
    ep_arc_t arcs[7];
    double V, tj, tp, ta, st[4];
    size_t n, i;
    char why[160];
    (void)state;
    /* 10/V + V/a + a/j = 10: V^2 - 9 V + 10 = 0 */
    ep_double_s_phases(&lim, 10.0, 10.0, &V, &tj, &tp, &ta);
    assert_close(V, 0.5 * (9.0 - sqrt(41.0)), 1e-14);
    assert_close(tj, 1.0, 0.0);
    assert_close(tp, V - 1.0, 1e-14);
    assert_close(ta, V + 1.0, 1e-14);
    n = ep_double_s_arcs(&lim, 10.0, 10.0, arcs, 7);
    assert_int_equal(n, 7);
    ep_arc_end_state(&arcs[6], st);
    assert_close(st[0], 10.0, 1e-13);
    assert_close(st[1], 0.0, 1e-14);
    assert_close(arcs[6].t0 + arcs[6].duration, 10.0, 1e-14);
    assert_int_equal(ep_violations(arcs, n, &(emtraj_plan_motor_t){1, 0, 0, 1, 1, 0}, &lim, 10.0,
                                   10.0, EMTRAJ_PLAN_CHECK_TOL, 1, 1, why, sizeof why), 0);
    /* at t_min (8 s) the cruise runs at vlim */
    ep_double_s_phases(&lim, 10.0, 8.0, &V, &tj, &tp, &ta);
    assert_close(V, 2.0, 0.0);
    /* without a jerk limit: acceleration steps, three arcs */
    n = ep_double_s_arcs(&(emtraj_plan_limits_t){2.0, 1.0, INFINITY}, 10.0, 10.0, arcs, 7);
    assert_int_equal(n, 3);
    for (i = 0; i < n; ++i)
        assert_close(arcs[i].j, 0.0, 0.0);
    /* the trapezoid: tau_a = 0.25 of 4 s, V = D/(tf - Ta) = 1/3 */
    n = ep_trapezoid_arcs(1.0, 4.0, 0.25, arcs, 7);
    assert_int_equal(n, 3);
    assert_close(arcs[1].v, 1.0 / 3.0, 1e-16);
    assert_close(arcs[0].a, 1.0 / 3.0, 1e-16);
    n = ep_trapezoid_arcs(1.0, 4.0, 0.5, arcs, 7); /* no cruise */
    assert_int_equal(n, 2);
}

/* ---- energies ------------------------------------------------------------------------------- */

/* A varied motor whose viscous friction is large enough that k = F/I arcs are stiff too. */
static emtraj_plan_motor_t test_motor(double C)
{
    emtraj_plan_motor_t m = lab_motor();
    m.constant_torque = C;
    return m;
}

static void check_energy(const ep_arc_t *arc, const emtraj_plan_motor_t *m, double rel)
{
    ep_coef_t c;
    double scale, ref_r, ref_p, e_r, e_p;
    ep_coefficients(m, &c);
    ref_r = simpson(arc, m, 0, 100000, &scale);
    ref_p = simpson(arc, m, 1, 100000, NULL);
    e_r = ep_arc_regen_energy(arc, &c);
    e_p = ep_arc_positive_energy(arc, m);
    assert_close(e_r, ref_r, rel * scale);
    assert_close(e_p, ref_p, rel * scale);
    /* a plan's reported energy, each positive piece in closed form: the same integral as the
     * quadrature to rounding */
    assert_close(ep_arc_positive_energy_closed(arc, m, &c, e_r), e_p, 1e-13 * scale);
    assert_close(ep_arc_positive_energy_closed(arc, m, &c, (double)NAN), e_p, 1e-13 * scale);
}

static void test_energy_polynomial_arcs(void **state)
{
    const emtraj_plan_motor_t m = test_motor(7.03e-5);
    ep_arc_t arc;
    (void)state;
    /* a jerk ramp whose velocity and torque change sign: both factors have roots */
    arc = ep_arc_make(EMTRAJ_PLAN_ARC_JERK_UP, 0.0, 0.4, 0.0, 0.0, -2.0, -30.0, 400.0, 0.0);
    check_energy(&arc, &m, 1e-10);
    arc = ep_arc_make(EMTRAJ_PLAN_ARC_CRUISE, 0.0, 1.0, 0.0, 0.0, 50.0, 0.0, 0.0, 0.0);
    check_energy(&arc, &m, 1e-12);
    arc = ep_arc_make(EMTRAJ_PLAN_ARC_DECEL, 0.0, 0.2, 0.0, 0.0, 20.0, -300.0, 0.0, 0.0);
    check_energy(&arc, &m, 1e-10);
}

static void test_energy_exponential_arcs(void **state)
{
    const emtraj_plan_motor_t m = test_motor(7.03e-5);
    const double ks[] = {1e-3, 0.16, 3.0, 60.0, 400.0};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof ks / sizeof ks[0]; ++i) {
        const double k = ks[i], d = fmin(1.0, 39.0 / k);
        /* an optimal-like arc: accelerating, then braking through negative power */
        const ep_arc_t arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, d, k, 0.0, 40.0, -15.0,
                                    -200.0 * (1.0 + k), 0.0);
        check_energy(&arc, &m, 1e-9);
    }
}

static void test_energy_stiff_and_scaled_arcs(void **state)
{
    const emtraj_plan_motor_t m = test_motor(7.03e-5);
    const double k = 80.0, h = 6.0; /* k h = 480: held scaled */
    const double E = ep_centre_scale(k, h);
    ep_arc_t arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 2.0 * h, k, 0.0, 30.0, 0.0, -400.0, E);
    ep_arc_t pieces[32];
    ep_coef_t c;
    double ref_r = 0.0, ref_p = 0.0, scale = 0.0, sc;
    size_t n, i;
    (void)state;
    ep_coefficients(&m, &c);
    assert_true(E > 0.0);
    n = ep_arc_span(&arc, arc.kind, 0.0, -h, 2.0 * h, 40.0, pieces, 32);
    assert_true(n <= 32);
    for (i = 0; i < n; ++i) {
        ref_r += simpson(&pieces[i], &m, 0, 20000, &sc);
        ref_p += simpson(&pieces[i], &m, 1, 20000, NULL);
        scale += sc;
    }
    assert_close(ep_arc_regen_energy(&arc, &c), ref_r, 1e-9 * scale);
    assert_close(ep_arc_positive_energy(&arc, &m), ref_p, 1e-9 * scale);
    assert_close(ep_arc_positive_energy_closed(&arc, &m, &c, ep_arc_regen_energy(&arc, &c)),
                 ep_arc_positive_energy(&arc, &m), 1e-13 * scale);
    /* a plain arc of k d = 500 > 2 EP_ENERGY_MAX_KH is summed over pieces as well */
    arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 1.0, 500.0, 0.0, 30.0, 1e-3, -2e-3, 0.0);
    check_energy(&arc, &m, 1e-9);
}

/* A negative-power dip far narrower than the reference's sampling step (1/48 of the arc):
 * the voltage factor w dips below zero on about 0.8 % of the arc. */
static void test_energy_narrow_negative_dip(void **state)
{
    const emtraj_plan_motor_t m = test_motor(2e-3); /* a large constant torque: tau > 0 */
    const double kr = m.resistance / (m.torque_constant * m.torque_constant);
    const double k = 4.0, d = 0.1, s_dip = 0.013, halfwidth = 4e-4;
    /* choose the centre state so that w(s) = v + kr tau ~ c ((s - s_dip)^2 - halfwidth^2):
     * set v, a, j from the wanted w0, w1, w2 (tau's share is small at these values) */
    ep_arc_t arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, d, k, 0.0, 0.0, 0.0, 0.0, 0.0);
    double w0, w1, w2, cw = 4000.0, ref_neg, scale, st[4];
    int iter;
    (void)state;
    w2 = 2.0 * cw;
    w1 = -2.0 * cw * s_dip;
    w0 = cw * (s_dip * s_dip - halfwidth * halfwidth);
    /* solve (v, a, j) -> (w0, w1, w2) by fixed point: w = v + kr (I a + F v + C) etc. */
    for (iter = 0; iter < 50; ++iter) {
        const double t0 = m.inertia * arc.a + m.viscous_friction * arc.v + m.constant_torque;
        const double t1 = m.inertia * arc.j + m.viscous_friction * arc.a;
        const double t2 = m.inertia * k * k * arc.a + m.viscous_friction * arc.j;
        arc.v = w0 - kr * t0;
        arc.a = w1 - kr * t1;
        arc.j = w2 - kr * t2;
    }
    ep_arc_state(&arc, s_dip, st);
    assert_true(st[1] + kr * (m.inertia * st[2] + m.viscous_friction * st[1] + m.constant_torque) < 0.0);
    ref_neg = simpson(&arc, &m, 1, 400000, &scale) - simpson(&arc, &m, 0, 400000, NULL);
    assert_true(ref_neg > 1e-7 * scale); /* the dip matters at the test's tolerance */
    check_energy(&arc, &m, 1e-10);
}

/* k h = 3.7e-7: in the z = e^{k s} form the quadratics' coefficients cancel (v_c - j_c/k^2
 * with j_c/k^2 ~ 2e15 v_c) and a root of w is lost; the sigma form keeps it. */
static void test_energy_tiny_rate_arc(void **state)
{
    emtraj_plan_motor_t m;
    ep_arc_t arc;
    (void)state;
    m.inertia = 0.00019155645004827331;
    m.viscous_friction = 1.417421503702842e-05;
    m.constant_torque = 0.009808824435238884;
    m.resistance = 0.561640494033579;
    m.torque_constant = 0.5695682078059873;
    m.gravity_torque = 0.0;
    arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 0.3995372913510707, 1.857291633999426e-06, 0.0,
                 0.25303775671971634, 25.880910402454287, -5936.938071497456, 0.0);
    check_energy(&arc, &m, 1e-10);
}

static void test_energy_zero_power_arcs(void **state)
{
    const emtraj_plan_motor_t m = test_motor(7.03e-5);
    const ep_arc_t coast = ep_arc_make(EMTRAJ_PLAN_ARC_COAST, 0.0, 0.3, 0.16, 0.0, 10.0, -1.0, 0.16, 0.0);
    ep_coef_t c;
    (void)state;
    assert_close(ep_arc_positive_energy(&coast, &m), 0.0, 0.0);
    ep_coefficients(&m, &c);
    assert_close(ep_arc_positive_energy_closed(&coast, &m, &c, (double)NAN), 0.0, 0.0);
}

/* ---- checks --------------------------------------------------------------------------------- */

static size_t double_s_table(ep_arc_t *arcs, const emtraj_plan_limits_t *lim)
{
    return ep_double_s_arcs(lim, 10.0, 10.0, arcs, 7);
}

static void test_checks_catch_broken_profiles(void **state)
{
    const emtraj_plan_limits_t lim = limits(2.0, 1.0, 1.0);
    const emtraj_plan_motor_t m = lab_motor();
    ep_arc_t arcs[7], bad[7];
    char why[160];
    size_t n = double_s_table(arcs, &lim);
    double pv, pa, pj;
    (void)state;
    ep_peaks(arcs, n, &pv, &pa, &pj);
    assert_close(pv, 0.5 * (9.0 - sqrt(41.0)), 1e-14);
    assert_close(pa, 1.0, 1e-15);
    assert_close(pj, 1.0, 0.0);
    assert_int_equal(ep_violations(arcs, n, &m, &lim, 10.0, 10.0, 1e-9, 1, 1, why, sizeof why), 0);
    memcpy(bad, arcs, sizeof arcs);
    bad[3].p += 1e-6;
    assert_int_equal(ep_violations(bad, n, &m, &lim, 10.0, 10.0, 1e-9, 1, 1, why, sizeof why), 1);
    assert_string_equal(why, "discontinuity at t=2.29844 s");
    memcpy(bad, arcs, sizeof arcs);
    bad[0].p += 1e-6;
    ep_violations(bad, n, &m, &lim, 10.0, 10.0, 1e-9, 1, 1, why, sizeof why);
    assert_string_equal(why, "start position off by 1e-06 rad");
    memcpy(bad, arcs, sizeof arcs);
    bad[4].t0 += 1e-6;
    ep_violations(bad, n, &m, &lim, 10.0, 10.0, 1e-9, 1, 1, why, sizeof why);
    assert_string_equal(why, "gap between arcs at t=7.70156 s");
    /* limits: a velocity limit below the peak; the trapezoid's check skips them */
    assert_int_equal(ep_violations(arcs, n, &m, &(emtraj_plan_limits_t){1.2, 1.0, 1.0}, 10.0, 10.0,
                                   1e-9, 1, 1, why, sizeof why), 1);
    assert_string_equal(why, "velocity 1.298437881 exceeds the limit 1.2");
    assert_int_equal(ep_violations(arcs, n, &m, &(emtraj_plan_limits_t){1.2, 1.0, 1.0}, 10.0, 10.0,
                                   1e-9, 0, 1, why, sizeof why), 0);
    /* a coast that has torque */
    memcpy(bad, arcs, sizeof arcs);
    bad[3].kind = EMTRAJ_PLAN_ARC_COAST;
    assert_int_equal(ep_violations(bad, n, &m, &lim, 10.0, 10.0, 1e-9, 1, 1, why, sizeof why), 1);
    assert_non_null(strstr(why, "coast arc at t=2.29844 s has torque"));
    /* no arcs */
    assert_int_equal(ep_violations(arcs, 0, &m, &lim, 10.0, 10.0, 1e-9, 1, 1, why, sizeof why), 1);
    assert_string_equal(why, "no arcs for a non-zero move");
    /* the end before tf */
    assert_int_equal(ep_violations(arcs, n, &m, &lim, 10.0, 10.5, 1e-9, 1, 1, why, sizeof why), 1);
    assert_string_equal(why, "arcs do not tile [0, duration]");
}

/* ---- the public entry point ----------------------------------------------------------------- */

static emtraj_plan_move_t move_of(double start, double end, double tf)
{
    emtraj_plan_move_t mv;
    mv.start = start;
    mv.end = end;
    mv.duration = tf;
    return mv;
}

static emtraj_plan_arc_t table[EMTRAJ_PLAN_MAX_ARCS];

static void test_plan_input_errors(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    emtraj_plan_motor_t m = lab_motor();
    const emtraj_plan_limits_t lim = limits(130.0, 350.0, 8000.0);
    const emtraj_plan_move_t mv = move_of(0.0, 230.0, 2.3);
    emtraj_plan_result_t res;
    (void)state;
    m.inertia = NAN;
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res), EMTRAJ_PLAN_E_INPUT);
    assert_string_equal(res.reason, "[motor] inertia must be finite, not nan");
    m = lab_motor();
    m.resistance = -1.0;
    emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res);
    assert_int_equal(res.status, EMTRAJ_PLAN_E_INPUT);
    assert_string_equal(res.reason, "[motor] resistance must be positive, not -1");
    m = lab_motor();
    emtraj_plan(&m, &(emtraj_plan_limits_t){130.0, NAN, 8000.0}, &mv, EMTRAJ_PROFILE_DOUBLE_S,
                NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res);
    assert_int_equal(res.status, EMTRAJ_PLAN_E_INPUT);
    assert_non_null(strstr(res.reason, "[limits] acceleration"));
    emtraj_plan(&m, &lim, &(emtraj_plan_move_t){0.0, 1.0, 0.0}, EMTRAJ_PROFILE_DOUBLE_S, NULL,
                &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res);
    assert_string_equal(res.reason, "[move] duration must be positive, not 0");
    assert_int_equal(emtraj_plan(&m, &lim, &mv, 9, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res),
                     EMTRAJ_PLAN_E_INPUT);
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_TRAPEZOID,
                                 &(emtraj_plan_options_t){0.7}, &ws, table, EMTRAJ_PLAN_MAX_ARCS,
                                 &res),
                     EMTRAJ_PLAN_E_INPUT);
    assert_string_equal(res.reason, "trapezoid acceleration ratio tau_a must be in (0, 0.5], not 0.7");
    assert_int_equal(emtraj_plan(NULL, &lim, &mv, 0, NULL, &ws, table, 1, &res), EMTRAJ_PLAN_E_INPUT);
    assert_int_equal(emtraj_plan(&m, &lim, &mv, 0, NULL, &ws, table, 1, NULL), EMTRAJ_PLAN_E_INPUT);
    /* no workspace: refused with the reason, whatever the profile */
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_DISSIPATIVE, NULL, NULL, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res),
                     EMTRAJ_PLAN_E_INPUT);
    assert_int_equal(res.status, EMTRAJ_PLAN_E_INPUT);
    assert_non_null(strstr(res.reason, "a NULL workspace"));
}

static void test_plan_refusals(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    emtraj_plan_motor_t m = lab_motor();
    const emtraj_plan_limits_t lim = limits(130.0, 350.0, 8000.0);
    emtraj_plan_result_t res;
    (void)state;
    /* at t_min: infeasible, t_min filled, Python's message */
    emtraj_plan(&m, &lim, &(emtraj_plan_move_t){0.0, 230.0, 1.0}, EMTRAJ_PROFILE_REGENERATIVE,
                NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res);
    assert_int_equal(res.status, EMTRAJ_PLAN_E_INFEASIBLE);
    assert_close(res.tmin, 230.0 / 130.0 + 130.0 / 350.0 + 350.0 / 8000.0, 1e-14);
    assert_string_equal(res.reason, "move duration 1 s is at or below t_min = 2.18441 s for a move "
                                    "of 230 rad under the limits (velocity 130, acceleration 350, "
                                    "jerk 8000)");
    emtraj_plan(&m, &(emtraj_plan_limits_t){INFINITY, INFINITY, INFINITY},
                &(emtraj_plan_move_t){0.0, 1.0, 1.0}, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table,
                EMTRAJ_PLAN_MAX_ARCS, &res);
    assert_int_equal(res.status, EMTRAJ_PLAN_E_INFEASIBLE);
    assert_string_equal(res.reason, "a double-S profile needs an acceleration or a jerk limit");
    /* capacity: the double-S has 7 arcs */
    assert_int_equal(emtraj_plan(&m, &lim, &(emtraj_plan_move_t){0.0, 230.0, 2.3},
                                 EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table, 6, &res),
                     EMTRAJ_PLAN_E_CAPACITY);
    assert_int_equal(res.n_arcs, 0);
    /* lambda tf beyond 2e4 */
    m.viscous_friction = 1.0;
    assert_int_equal(emtraj_plan(&m, &(emtraj_plan_limits_t){INFINITY, INFINITY, INFINITY},
                                 &(emtraj_plan_move_t){0.0, 1.0, 10.0},
                                 EMTRAJ_PROFILE_REGENERATIVE, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res),
                     EMTRAJ_PLAN_E_RANGE);
    assert_non_null(strstr(res.reason, "exceeds 20000: viscous losses dominate"));
    assert_non_null(strstr(res.reason, "check [motor] viscous_friction"));
    m = lab_motor();
    assert_int_equal(emtraj_plan(&m, &lim, &(emtraj_plan_move_t){0.0, 230.0, 2.3},
                                 EMTRAJ_PROFILE_DISSIPATIVE, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS,
                                 &res),
                     EMTRAJ_PLAN_OK);
    assert_string_equal(res.planner, "dissipative");
    assert_true(res.family[0] != '\0' && res.fallback == 0);
}

static void test_plan_hold(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    emtraj_plan_motor_t m = lab_motor();
    emtraj_plan_result_t res;
    (void)state;
    m.gravity_torque = 5e-5;
    assert_int_equal(emtraj_plan(&m, &(emtraj_plan_limits_t){1.0, 1.0, 1.0},
                                 &(emtraj_plan_move_t){2.0, 2.0, 3.0}, EMTRAJ_PROFILE_REGENERATIVE,
                                 NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res),
                     EMTRAJ_PLAN_OK);
    assert_int_equal(res.n_arcs, 1);
    assert_int_equal(table[0].kind, EMTRAJ_PLAN_ARC_HOLD);
    assert_close(table[0].p, 2.0, 0.0);
    /* only gravity loads the motor at rest: Ra G^2/kt^2 tf, both ways */
    assert_rel(res.energy_regen, 53.9 * 5e-5 * 5e-5 / (5.18e-2 * 5.18e-2) * 3.0, 1e-14);
    assert_rel(res.energy_no_regen, res.energy_regen, 1e-14);
    assert_string_equal(res.case_name, "hold");
    assert_string_equal(res.planner, "regenerative");
}

/* The baselines through the entry point: world arcs, strings, energies against Simpson. */
static void test_plan_baselines(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    emtraj_plan_motor_t m = lab_motor();
    const emtraj_plan_limits_t lim = limits(130.0, 350.0, 8000.0);
    const emtraj_plan_move_t fwd = move_of(1.0, 231.0, 2.3), back = move_of(231.0, 1.0, 2.3);
    emtraj_plan_result_t res, rb;
    double ref = 0.0, ref_p = 0.0;
    uint32_t i;
    (void)state;
    assert_int_equal(emtraj_plan(&m, &lim, &fwd, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res), EMTRAJ_PLAN_OK);
    assert_int_equal(res.n_arcs, 7);
    assert_string_equal(res.planner, "double-s");
    assert_string_equal(res.family, "double-s");
    assert_non_null(strstr(res.case_name, "double-S, V = "));
    assert_close(table[6].t0 + table[6].duration, 2.3, 1e-15);
    for (i = 0; i < res.n_arcs; ++i) {
        const ep_arc_t a = ep_arc_make(table[i].kind, table[i].t0, table[i].duration, table[i].k,
                                  table[i].p, table[i].v, table[i].a, table[i].j, 0.0);
        assert_close(table[i].tmid, table[i].t0 + 0.5 * table[i].duration, 0.0);
        ref += simpson(&a, &m, 0, 20000, NULL);
        ref_p += simpson(&a, &m, 1, 20000, NULL);
    }
    assert_rel(res.energy_regen, ref, 1e-10);
    assert_rel(res.energy_no_regen, ref_p, 1e-10);
    /* the same move backwards: the same energies (no gravity) */
    emtraj_plan(&m, &lim, &back, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &rb);
    assert_int_equal(rb.status, EMTRAJ_PLAN_OK);
    assert_rel(rb.energy_regen, res.energy_regen, 1e-14);
    {
        const ep_arc_t a0 = ep_arc_make(table[0].kind, table[0].t0, table[0].duration, table[0].k,
                                   table[0].p, table[0].v, table[0].a, table[0].j, 0.0);
        double st[4];
        ep_arc_start_state(&a0, st);
        assert_close(st[0], 231.0, 1e-13);
    }
    assert_true(table[2].v < 0.0);
    /* the trapezoid ignores the limits, but not t_min */
    assert_int_equal(emtraj_plan(&m, &lim, &fwd, EMTRAJ_PROFILE_TRAPEZOID, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res), EMTRAJ_PLAN_OK);
    assert_string_equal(res.case_name, "trapezoid, tau_a = 0.2");
    assert_int_equal(res.n_arcs, 3);
    assert_close(table[1].v, 230.0 / (2.3 * 0.8), 1e-12);
    /* with gravity: up costs more than down */
    m.gravity_torque = 5e-5;
    m.constant_torque = 7.03e-5 + 5e-5;
    emtraj_plan(&m, &lim, &fwd, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res);
    emtraj_plan(&m, &lim, &back, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &rb);
    assert_true(res.energy_regen > rb.energy_regen);
}

static void test_plan_regenerative_lab(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    const emtraj_plan_motor_t m = lab_motor();
    const emtraj_plan_limits_t lim = limits(130.0, 350.0, 8000.0);
    const emtraj_plan_move_t mv = move_of(0.0, 230.0, 2.3);
    emtraj_plan_result_t res, ds;
    double er, enr;
    (void)state;
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &ds), EMTRAJ_PLAN_OK);
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_REGENERATIVE, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res), EMTRAJ_PLAN_OK);
    assert_string_equal(res.planner, "regenerative");
    assert_true(res.n_arcs >= 3);
    assert_true(res.energy_regen <= ds.energy_regen);
    assert_true(res.energy_no_regen >= res.energy_regen);
    assert_close(res.lambda, sqrt((3.37e-7 + 3.37e-7 * 3.37e-7 * 53.9 / (5.18e-2 * 5.18e-2))
                                  / (2.08e-6 * 2.08e-6 * 53.9 / (5.18e-2 * 5.18e-2))), 1e-12);
    emtraj_plan_energies(&m, &mv, table, res.n_arcs, &er, &enr);
    assert_close(er, res.energy_regen, 0.0);
    assert_close(enr, res.energy_no_regen, 0.0);
    assert_int_equal(emtraj_plan_abi_version(), EMTRAJ_PLAN_ABI_VERSION);
}

/* lambda tf = 8200: the optimal arc leaves the planner in pieces of k d <= 40, which tile the
 * move; a table too small for them is a capacity error. */
static void test_plan_stiff_split(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    emtraj_plan_motor_t m;
    const emtraj_plan_limits_t lim = limits(100.0 * 3.141592653589793, 1e4, 1.5e6);
    const emtraj_plan_move_t mv = move_of(0.0, -31.4, 150.0);
    emtraj_plan_result_t res, ds;
    uint32_t i;
    (void)state;
    m.inertia = 7.2e-5; /* the paper's numerical axis */
    m.viscous_friction = 1e-3;
    m.constant_torque = 0.0;
    m.resistance = 5.0;
    m.torque_constant = 0.27;
    m.gravity_torque = 0.0;
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_DOUBLE_S, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &ds), EMTRAJ_PLAN_OK);
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_REGENERATIVE, NULL, &ws, table,
                                 EMTRAJ_PLAN_MAX_ARCS, &res), EMTRAJ_PLAN_OK);
    assert_true(res.lambda * 150.0 > 8000.0);
    assert_true(res.n_arcs > 200);
    for (i = 0; i < res.n_arcs; ++i) {
        assert_true(table[i].k * table[i].duration <= EP_MAX_ARC_KT * (1.0 + 1e-12));
        if (i > 0)
            assert_close(table[i].t0, table[i - 1].t0 + table[i - 1].duration, 1e-12 * 150.0);
    }
    assert_true(res.energy_regen <= ds.energy_regen);
    assert_int_equal(emtraj_plan(&m, &lim, &mv, EMTRAJ_PROFILE_REGENERATIVE, NULL, &ws, table, 50,
                                 &res), EMTRAJ_PLAN_E_CAPACITY);
    assert_string_equal(res.reason, "the profile's arcs do not fit in the caller's table of 50");
}

/* Absurd, extreme and non-finite inputs in every field: a status and a reason, never a
 * crash (and, under the sanitizers, no undefined behaviour). */
static void test_plan_never_crashes(void **state)
{
    emtraj_plan_workspace_t ws; /* the planner's scratch */
    const double vals[] = {NAN,  -INFINITY, -1.0, 0.0,  1e-300, 1e-99, 1e-12,
                           0.5,  3.0,       1e12, 1e99, 1e300,  INFINITY};
    const size_t nv = sizeof vals / sizeof vals[0];
    const emtraj_plan_motor_t base = lab_motor();
    const emtraj_plan_limits_t lim0 = limits(130.0, 350.0, 8000.0);
    const emtraj_plan_move_t mv0 = move_of(0.0, 230.0, 2.3);
    size_t field, i;
    int profile, n_ok = 0;
    (void)state;
    for (field = 0; field < 12; ++field) {
        for (i = 0; i < nv; ++i) {
            for (profile = 0; profile < 4; ++profile) {
                emtraj_plan_motor_t m = base;
                emtraj_plan_limits_t lim = lim0;
                emtraj_plan_move_t mv = mv0;
                emtraj_plan_result_t res;
                double *f[12] = {&m.inertia, &m.viscous_friction, &m.constant_torque,
                                 &m.resistance, &m.torque_constant, &m.gravity_torque,
                                 &lim.velocity, &lim.acceleration, &lim.jerk,
                                 &mv.start, &mv.end, &mv.duration};
                int st;
                *f[field] = vals[i];
                st = emtraj_plan(&m, &lim, &mv, profile, NULL, &ws, table, EMTRAJ_PLAN_MAX_ARCS, &res);
                assert_int_equal(st, res.status);
                assert_true(st >= EMTRAJ_PLAN_OK && st <= EMTRAJ_PLAN_E_UNSUPPORTED);
                if (st != EMTRAJ_PLAN_OK) {
                    assert_true(res.reason[0] != '\0');
                    assert_int_equal(res.n_arcs, 0);
                } else {
                    ++n_ok;
                    assert_true(res.n_arcs >= 1 && isfinite(res.energy_regen)
                                && isfinite(res.energy_no_regen));
                }
            }
        }
    }
    assert_true(n_ok > 100);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_basis_closed_forms),
        cmocka_unit_test(test_sinh_cosh_equal_libm),
        cmocka_unit_test(test_scaled_basis),
        cmocka_unit_test(test_arc_state_and_span),
        cmocka_unit_test(test_interior_extrema),
        cmocka_unit_test(test_quadratic_roots),
        cmocka_unit_test(test_chain_and_mirror),
        cmocka_unit_test(test_tmin_hand_values),
        cmocka_unit_test(test_double_s_exact_duration),
        cmocka_unit_test(test_energy_polynomial_arcs),
        cmocka_unit_test(test_energy_exponential_arcs),
        cmocka_unit_test(test_energy_stiff_and_scaled_arcs),
        cmocka_unit_test(test_energy_narrow_negative_dip),
        cmocka_unit_test(test_energy_tiny_rate_arc),
        cmocka_unit_test(test_energy_zero_power_arcs),
        cmocka_unit_test(test_checks_catch_broken_profiles),
        cmocka_unit_test(test_plan_input_errors),
        cmocka_unit_test(test_plan_refusals),
        cmocka_unit_test(test_plan_hold),
        cmocka_unit_test(test_plan_baselines),
        cmocka_unit_test(test_plan_regenerative_lab),
        cmocka_unit_test(test_plan_stiff_split),
        cmocka_unit_test(test_plan_never_crashes),
    };
    return cmocka_run_group_tests_name("plan", tests, NULL, NULL);
}
