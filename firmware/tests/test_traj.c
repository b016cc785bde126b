/*
 * test_traj.c - cmocka tests of the trajectory evaluator's edge cases (firmware/core/emtraj_traj.c):
 * t < 0, t at arc boundaries, t = tf, t > tf, NaN and infinite t, bad arguments, and
 * the lookup-table interpolation.  Built by `make -C firmware test` (double and float)
 * and `make -C firmware test-asan` (-fsanitize=address,undefined), run from pytest.
 *
 * Hand-made tables test the selection logic (their arcs are deliberately
 * discontinuous, so that evaluating the wrong arc shows); the generated
 * trajectory of GEN (gen/ by default) is checked for continuity and its ends.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "emtraj_trajectory.h"

#ifdef EMTRAJ_FLOAT
#define REL 2e-6 /* float: a few ulp of the magnitudes involved */
#define INF_R HUGE_VALF
#define NEXT_UP(x) nextafterf((x), HUGE_VALF)
#define NEXT_DOWN(x) nextafterf((x), -HUGE_VALF)
#else
#define REL 1e-12
#define INF_R HUGE_VAL
#define NEXT_UP(x) nextafter((x), HUGE_VAL)
#define NEXT_DOWN(x) nextafter((x), -HUGE_VAL)
#endif

#define assert_close(a, b, tol) assert_close_((double)(a), (double)(b), (double)(tol), #a, __FILE__, __LINE__)
static void assert_close_(double a, double b, double tol, const char *what, const char *file, int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %.3g\n", what, a, b, tol);
        _fail(file, line);
    }
}

static void assert_ref_equal(const emtraj_ref_t *r, const emtraj_ref_t *e)
{
    assert_true(r->pos == e->pos);
    assert_true(r->vel == e->vel);
    assert_true(r->acc == e->acc);
    assert_true(r->jerk == e->jerk);
}

static int ref_finite(const emtraj_ref_t *r)
{
    return isfinite(r->pos) && isfinite(r->vel) && isfinite(r->acc) && isfinite(r->jerk);
}

/* --- a hand-made coeffs table: three polynomial arcs (k = 0) with jumps between them ------ */
#define T_A EMTRAJ_R(0.5)
#define T_B EMTRAJ_R(1.25)
#define T_F EMTRAJ_R(2.0)
static const emtraj_arc_t poly_arcs[3] = {
    /* t0, tmid, duration, k, p, v, a, j, kind */
    {EMTRAJ_R(0.0), EMTRAJ_R(0.25), EMTRAJ_R(0.5), EMTRAJ_R(0.0), EMTRAJ_R(1.0), EMTRAJ_R(2.0),
     EMTRAJ_R(3.0), EMTRAJ_R(4.0), EMTRAJ_ARC_JERK_UP},
    {EMTRAJ_R(0.5), EMTRAJ_R(0.875), EMTRAJ_R(0.75), EMTRAJ_R(0.0), EMTRAJ_R(10.0), EMTRAJ_R(-1.0),
     EMTRAJ_R(0.5), EMTRAJ_R(-2.0), EMTRAJ_ARC_ACCEL},
    {EMTRAJ_R(1.25), EMTRAJ_R(1.625), EMTRAJ_R(0.75), EMTRAJ_R(0.0), EMTRAJ_R(20.0), EMTRAJ_R(3.0),
     EMTRAJ_R(-6.0), EMTRAJ_R(8.0), EMTRAJ_ARC_DECEL},
};

static emtraj_traj_t poly_traj(void)
{
    emtraj_traj_t tr = {0};
    tr.schema = EMTRAJ_SCHEMA_VERSION;
    tr.mode = EMTRAJ_MODE_COEFFS;
    tr.duration = T_F;
    tr.start.pos = EMTRAJ_R(-5.0);
    tr.end.pos = EMTRAJ_R(25.0);
    tr.ff_vel = EMTRAJ_R(0.5);
    tr.ff_acc = EMTRAJ_R(0.25);
    tr.ff_const = EMTRAJ_R(0.125);
    tr.ff_hold = EMTRAJ_R(0.0625);
    tr.n_arcs = 3;
    tr.arcs = poly_arcs;
    return tr;
}

/* the constant-jerk polynomial of an arc with k = 0, at time t */
static emtraj_ref_t poly_state(const emtraj_arc_t *arc, double t)
{
    const double s = t - (double)arc->tmid;
    const double p = (double)arc->p, v = (double)arc->v, a = (double)arc->a, j = (double)arc->j;
    emtraj_ref_t r;
    r.pos = (emtraj_real)(p + v * s + a * s * s / 2.0 + j * s * s * s / 6.0);
    r.vel = (emtraj_real)(v + a * s + j * s * s / 2.0);
    r.acc = (emtraj_real)(a + j * s);
    r.jerk = (emtraj_real)j;
    return r;
}

static void assert_state_close(const emtraj_ref_t *r, const emtraj_ref_t *e)
{
    assert_close(r->pos, e->pos, REL * (1.0 + fabs((double)e->pos)));
    assert_close(r->vel, e->vel, REL * (1.0 + fabs((double)e->vel)));
    assert_close(r->acc, e->acc, REL * (1.0 + fabs((double)e->acc)));
    assert_close(r->jerk, e->jerk, REL * (1.0 + fabs((double)e->jerk)));
}

static void test_before_start(void **state)
{
    const emtraj_traj_t tr = poly_traj();
    const emtraj_real ts[] = {EMTRAJ_R(-1.0), EMTRAJ_R(-1e-30), NEXT_DOWN(EMTRAJ_R(0.0)), -INF_R};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof ts / sizeof ts[0]; i++) {
        emtraj_ref_t r;
        emtraj_real volt = -1;
        assert_int_equal(emtraj_traj_eval_ff(&tr, ts[i], &r, &volt), EMTRAJ_EVAL_BEFORE);
        assert_ref_equal(&r, &tr.start);
        assert_true(volt == tr.ff_hold);
    }
}

static void test_at_zero_and_boundaries(void **state)
{
    const emtraj_traj_t tr = poly_traj();
    const emtraj_real ts[] = {EMTRAJ_R(0.0), T_A, T_B};
    size_t i;
    (void)state;
    for (i = 0; i < 3; i++) {
        emtraj_ref_t r, e, before;
        emtraj_real volt;
        /* at t0[i] the arc that starts there is used */
        assert_int_equal(emtraj_traj_eval_ff(&tr, ts[i], &r, &volt), EMTRAJ_EVAL_MOVING);
        e = poly_state(&poly_arcs[i], (double)ts[i]);
        assert_state_close(&r, &e);
        assert_close(volt, tr.ff_const + tr.ff_vel * r.vel + tr.ff_acc * r.acc, 4 * REL * (1.0 + fabs((double)volt)));
        if (i > 0) {
            /* just before it, the previous arc */
            const emtraj_real tb = NEXT_DOWN(ts[i]);
            assert_int_equal(emtraj_traj_eval(&tr, tb, &before), EMTRAJ_EVAL_MOVING);
            e = poly_state(&poly_arcs[i - 1], (double)tb);
            assert_state_close(&before, &e);
            assert_true(fabs((double)(before.pos - r.pos)) > 1.0); /* the table jumps: wrong arc would show */
        }
    }
}

static void test_interior(void **state)
{
    const emtraj_traj_t tr = poly_traj();
    int n;
    (void)state;
    for (n = 1; n < 200; n++) {
        const emtraj_real t = (emtraj_real)n * EMTRAJ_R(0.01);
        const int i = t < T_A ? 0 : (t < T_B ? 1 : 2);
        emtraj_ref_t r, e;
        assert_int_equal(emtraj_traj_eval(&tr, t, &r), EMTRAJ_EVAL_MOVING);
        e = poly_state(&poly_arcs[i], (double)t);
        assert_state_close(&r, &e);
    }
}

static void test_at_and_after_end(void **state)
{
    const emtraj_traj_t tr = poly_traj();
    const emtraj_real after[] = {NEXT_UP(T_F), EMTRAJ_R(3.0), EMTRAJ_R(1e30), INF_R};
    emtraj_ref_t r, e;
    size_t i;
    (void)state;
    assert_int_equal(emtraj_traj_eval(&tr, T_F, &r), EMTRAJ_EVAL_MOVING); /* tf itself: the last arc */
    e = poly_state(&poly_arcs[2], (double)T_F);
    assert_state_close(&r, &e);
    for (i = 0; i < sizeof after / sizeof after[0]; i++) {
        emtraj_real volt = -1;
        assert_int_equal(emtraj_traj_eval_ff(&tr, after[i], &r, &volt), EMTRAJ_EVAL_DONE);
        assert_ref_equal(&r, &tr.end);
        assert_true(volt == tr.ff_hold);
    }
}

static void test_nan_holds_start(void **state)
{
    const emtraj_traj_t tr = poly_traj();
    emtraj_ref_t r;
    emtraj_real volt = -1;
    (void)state;
    assert_int_equal(emtraj_traj_eval_ff(&tr, (emtraj_real)NAN, &r, &volt), EMTRAJ_EVAL_BAD_TIME);
    assert_ref_equal(&r, &tr.start);
    assert_true(volt == tr.ff_hold);
    assert_true(ref_finite(&r));
    assert_int_equal(emtraj_traj_eval(&tr, -(emtraj_real)NAN, &r), EMTRAJ_EVAL_BAD_TIME);
    assert_ref_equal(&r, &tr.start);
}

static void test_bad_arguments(void **state)
{
    emtraj_traj_t tr = poly_traj();
    emtraj_ref_t r = {1, 2, 3, 4};
    emtraj_real volt = -1;
    (void)state;
    assert_int_equal(emtraj_traj_eval_ff(NULL, EMTRAJ_R(0.5), &r, &volt), EMTRAJ_EVAL_BAD_TRAJ);
    assert_true(r.pos == 0 && r.vel == 0 && r.acc == 0 && r.jerk == 0 && volt == 0);
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), NULL), EMTRAJ_EVAL_BAD_TRAJ);
    assert_int_equal(emtraj_traj_eval_ff(&tr, EMTRAJ_R(0.5), &r, NULL), EMTRAJ_EVAL_MOVING);
    tr.schema = EMTRAJ_SCHEMA_VERSION + 1;
    assert_int_equal(emtraj_traj_valid(&tr), 0);
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), &r), EMTRAJ_EVAL_BAD_TRAJ);
    tr = poly_traj();
    tr.mode = 77;
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), &r), EMTRAJ_EVAL_BAD_TRAJ);
    tr = poly_traj();
    tr.arcs = NULL;
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), &r), EMTRAJ_EVAL_BAD_TRAJ);
    /* an empty coeffs table is valid: it holds the start */
    tr.n_arcs = 0;
    assert_int_equal(emtraj_traj_valid(&tr), 1);
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), &r), EMTRAJ_EVAL_MOVING);
    assert_ref_equal(&r, &tr.start);
}

/* an exponential arc (k != 0) against its closed form, on both sides of the sh3 series radius */
static void test_exponential_arc(void **state)
{
    static const emtraj_arc_t arc[1] = {{EMTRAJ_R(0.0), EMTRAJ_R(0.5), EMTRAJ_R(1.0), EMTRAJ_R(6.0),
                                         EMTRAJ_R(2.0), EMTRAJ_R(1.5), EMTRAJ_R(-0.5), EMTRAJ_R(3.0),
                                         EMTRAJ_ARC_OPTIMAL}};
    emtraj_traj_t tr = poly_traj();
    int n;
    (void)state;
    tr.n_arcs = 1;
    tr.arcs = arc;
    tr.duration = EMTRAJ_R(1.0);
    for (n = 0; n <= 100; n++) {
        const double t = n / 100.0, s = t - 0.5, k = 6.0, x = k * s;
        const double p = 2.0, v = 1.5, a = -0.5, j = 3.0;
        const double pos = p + v * s + a * (cosh(x) - 1.0) / (k * k) + j * (sinh(x) - x) / (k * k * k);
        const double vel = v + a * sinh(x) / k + j * (cosh(x) - 1.0) / (k * k);
        const double acc = a * cosh(x) + j * sinh(x) / k;
        const double jerk = j * cosh(x) + a * k * sinh(x);
        emtraj_ref_t r;
        assert_int_equal(emtraj_traj_eval(&tr, (emtraj_real)t, &r), EMTRAJ_EVAL_MOVING);
        /* the closed form cancels near s = 0: compare with a tolerance on the magnitudes */
        assert_close(r.pos, pos, 1e3 * REL * 10.0);
        assert_close(r.vel, vel, 1e3 * REL * 10.0);
        assert_close(r.acc, acc, 1e3 * REL * 10.0);
        assert_close(r.jerk, jerk, 1e3 * REL * 30.0);
    }
}

/* --- a hand-made LUT: p = t^3 (Hermite on pos and vel reproduces it exactly) -------------- */
static emtraj_traj_t cubic_lut(emtraj_lut_sample_t *smp, emtraj_real tf, emtraj_real period)
{
    emtraj_traj_t tr = {0};
    uint32_t i, n = 0;
    while ((emtraj_real)n * period < tf * (EMTRAJ_R(1.0) - EMTRAJ_R(1e-6))) {
        n++;
    }
    /* samples at 0, period, ..., (n-1) period, tf */
    for (i = 0; i <= n; i++) {
        const emtraj_real t = (i == n) ? tf : (emtraj_real)i * period;
        smp[i].pos = t * t * t;
        smp[i].vel = EMTRAJ_R(3.0) * t * t;
        smp[i].acc = EMTRAJ_R(6.0) * t;
        smp[i].volt = EMTRAJ_R(2.0) * t + EMTRAJ_R(1.0);
    }
    tr.schema = EMTRAJ_SCHEMA_VERSION;
    tr.mode = EMTRAJ_MODE_LUT;
    tr.duration = tf;
    tr.end.pos = tf * tf * tf;
    tr.ff_hold = EMTRAJ_R(0.25);
    tr.n_samples = n + 1;
    tr.period = period;
    tr.inv_period = EMTRAJ_R(1.0) / period;
    tr.last_width = tf - (emtraj_real)(n - 1) * period;
    tr.samples = smp;
    return tr;
}

static void check_cubic_lut(const emtraj_traj_t *tr)
{
    int n;
    emtraj_ref_t r;
    emtraj_real volt;
    for (n = 0; n <= 400; n++) {
        const emtraj_real t = tr->duration * (emtraj_real)n / EMTRAJ_R(400.0);
        assert_int_equal(emtraj_traj_eval_ff(tr, t, &r, &volt), EMTRAJ_EVAL_MOVING);
        assert_close(r.pos, t * t * t, 20 * REL);
        assert_close(r.vel, EMTRAJ_R(3.0) * t * t, 20 * REL);
        assert_close(r.acc, EMTRAJ_R(6.0) * t, 20 * REL);
        assert_close(volt, EMTRAJ_R(2.0) * t + EMTRAJ_R(1.0), 20 * REL);
    }
    /* jerk is the slope of the linear acceleration: 6 */
    assert_int_equal(emtraj_traj_eval(tr, tr->duration * EMTRAJ_R(0.3), &r), EMTRAJ_EVAL_MOVING);
    assert_close(r.jerk, 6.0, 1e3 * REL);
    /* every node reproduces its sample */
    for (n = 0; n + 1 < (int)tr->n_samples; n++) {
        const emtraj_real t = (emtraj_real)n * tr->period;
        (void)emtraj_traj_eval(tr, t, &r);
        assert_close(r.pos, tr->samples[n].pos, 4 * REL);
        assert_close(r.vel, tr->samples[n].vel, 4 * REL);
    }
    assert_int_equal(emtraj_traj_eval_ff(tr, NEXT_UP(tr->duration), &r, &volt), EMTRAJ_EVAL_DONE);
    assert_ref_equal(&r, &tr->end);
    assert_true(volt == tr->ff_hold);
    assert_int_equal(emtraj_traj_eval_ff(tr, EMTRAJ_R(-0.5), &r, &volt), EMTRAJ_EVAL_BEFORE);
    assert_ref_equal(&r, &tr->start);
    assert_int_equal(emtraj_traj_eval_ff(tr, (emtraj_real)NAN, &r, &volt), EMTRAJ_EVAL_BAD_TIME);
    assert_ref_equal(&r, &tr->start);
    assert_true(volt == tr->ff_hold);
}

static void test_lut_exact_period(void **state)
{
    emtraj_lut_sample_t smp[8];
    const emtraj_traj_t tr = cubic_lut(smp, EMTRAJ_R(1.0), EMTRAJ_R(0.25));
    (void)state;
    assert_int_equal(tr.n_samples, 5);
    assert_close(tr.last_width, 0.25, 1e-7);
    check_cubic_lut(&tr);
}

static void test_lut_short_last_interval(void **state)
{
    emtraj_lut_sample_t smp[8];
    const emtraj_traj_t tr = cubic_lut(smp, EMTRAJ_R(0.8), EMTRAJ_R(0.25));
    (void)state;
    assert_int_equal(tr.n_samples, 5); /* 0, .25, .5, .75, .8 */
    assert_close(tr.last_width, 0.05, 1e-6);
    check_cubic_lut(&tr);
}

static void test_lut_bad(void **state)
{
    emtraj_lut_sample_t smp[8];
    emtraj_traj_t tr = cubic_lut(smp, EMTRAJ_R(1.0), EMTRAJ_R(0.25));
    emtraj_ref_t r;
    (void)state;
    tr.n_samples = 1;
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), &r), EMTRAJ_EVAL_BAD_TRAJ);
    tr.n_samples = 5;
    tr.samples = NULL;
    assert_int_equal(emtraj_traj_eval(&tr, EMTRAJ_R(0.5), &r), EMTRAJ_EVAL_BAD_TRAJ);
}

/* --- the generated trajectory (GEN) ----------------------------------------------------- */
static void test_generated(void **state)
{
    const emtraj_traj_t *tr = &emtraj_trajectory;
    emtraj_ref_t r, l;
    emtraj_real volt;
    const double d = fabs((double)(EMTRAJ_TRAJ_END - EMTRAJ_TRAJ_START)) + 1.0;
    (void)state;
    assert_int_equal(emtraj_traj_valid(tr), 1);
    assert_int_equal(tr->schema, EMTRAJ_SCHEMA_VERSION);
    assert_int_equal(tr->mode, EMTRAJ_TRAJ_MODE);
    assert_true(tr->duration == EMTRAJ_TRAJ_DURATION);
    assert_int_equal(emtraj_traj_eval_ff(tr, EMTRAJ_R(-1.0), &r, &volt), EMTRAJ_EVAL_BEFORE);
    assert_true(r.pos == EMTRAJ_TRAJ_START && r.vel == 0 && r.acc == 0 && r.jerk == 0);
    assert_true(volt == EMTRAJ_TRAJ_FF_HOLD);
    assert_int_equal(emtraj_traj_eval(tr, NEXT_UP(tr->duration), &r), EMTRAJ_EVAL_DONE);
    assert_true(r.pos == EMTRAJ_TRAJ_END && r.vel == 0 && r.acc == 0 && r.jerk == 0);
    /* the move starts at the start and ends at the end, at rest */
    assert_int_equal(emtraj_traj_eval(tr, EMTRAJ_R(0.0), &r), EMTRAJ_EVAL_MOVING);
    assert_close(r.pos, EMTRAJ_TRAJ_START, 10 * REL * d);
    assert_close(r.vel, 0.0, 10 * REL * (double)EMTRAJ_TRAJ_PEAK_VELOCITY + 1e-12);
    assert_int_equal(emtraj_traj_eval(tr, tr->duration, &r), EMTRAJ_EVAL_MOVING);
    assert_close(r.pos, EMTRAJ_TRAJ_END, 10 * REL * d);
    assert_close(r.vel, 0.0, 100 * REL * (double)EMTRAJ_TRAJ_PEAK_VELOCITY + 1e-12);
    if (tr->mode == EMTRAJ_MODE_COEFFS) {
        uint32_t i;
        for (i = 1; i < tr->n_arcs; i++) {
            const emtraj_real tb = tr->arcs[i].t0;
            /* arcs are sorted and tile [0, tf] */
            assert_true(tr->arcs[i - 1].t0 < tb);
            assert_close(tr->arcs[i - 1].t0 + tr->arcs[i - 1].duration, tb, 10 * REL * (double)tr->duration);
            assert_int_equal(emtraj_traj_eval(tr, tb, &r), EMTRAJ_EVAL_MOVING);
            assert_int_equal(emtraj_traj_eval(tr, NEXT_DOWN(tb), &l), EMTRAJ_EVAL_MOVING);
            /* position and velocity are continuous across every boundary */
            assert_close(r.pos, l.pos, 10 * REL * d);
            assert_close(r.vel, l.vel, 100 * REL * (double)EMTRAJ_TRAJ_PEAK_VELOCITY + 1e-9);
            assert_true(ref_finite(&r));
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_before_start),
        cmocka_unit_test(test_at_zero_and_boundaries),
        cmocka_unit_test(test_interior),
        cmocka_unit_test(test_at_and_after_end),
        cmocka_unit_test(test_nan_holds_start),
        cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_exponential_arc),
        cmocka_unit_test(test_lut_exact_period),
        cmocka_unit_test(test_lut_short_last_interval),
        cmocka_unit_test(test_lut_bad),
        cmocka_unit_test(test_generated),
    };
    printf("emtraj_real is %s\n", sizeof(emtraj_real) == sizeof(float) ? "float" : "double");
    return cmocka_run_group_tests(tests, NULL, NULL);
}
