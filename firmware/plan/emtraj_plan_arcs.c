/*
 * emtraj_plan_arcs.c - the axis model, the arc family and the constant-jerk chain helpers
 * (the C twin of host/emtraj/model.py, arcs.py and the chain/mirror helpers of profile.py:
 * same formulas, same operation order, so that the two agree to the last bit or two).
 *
 * Model (paper section 2.1).  Torque tau = I a + F v + C (Eq. 3); with La neglected and
 * kv = kt the power is P = v_a i_a = (Ra/kt^2) tau^2 + tau v, expanded in Eq. 4 as
 * P = R a^2 + Q v^2 + alpha v a + beta v + gamma a + delta with the coefficients of Eq. 5.
 * A negative move is planned in the frame where it is positive: I and F keep their sign,
 * the Coulomb part of C opposes the motion (keeps its sign), gravity G keeps its world sign
 * (flips), so C' = (C - G) - G = C - 2 G.
 *
 * Arcs.  Every arc satisfies a'' = k^2 a (k = 0: constant-jerk polynomials; k = lambda =
 * sqrt(Q/R): the optimal arc of Eq. 17-19; k = F/I: the zero-torque coast of Eq. 41-42).
 * It is stored by its midpoint state (p_c, v_c, a_c, j_c); with s = t - t_mid, x = k s:
 *
 *     a(s) = a_c cosh x + j_c S1          S1 = sinh(x)/k        = s shc(x)
 *     v(s) = v_c + a_c S1 + j_c C2        C2 = (cosh x - 1)/k^2 = s^2 chc(x)
 *     p(s) = p_c + v_c s + a_c C2 + j_c S3  S3 = (sinh x - x)/k^3 = s^3 sh3(x)
 *     j(s) = j_c cosh x + a_c k^2 S1
 *
 * shc, chc = shc(x/2)^2/2 and sh3 (its Taylor series to x^16 for |x| < 1, first omitted
 * term 1/21! ~ 2e-20) have no cancellation.  A stiff arc (k h > EP_SCALE_FROM_KH) holds its
 * centre a_c, j_c times e^{E} (ep_arc_t.scale = E) and the basis is formed as e^{+-|x| - E},
 * so neither cosh(k h) overflows nor the centre acceleration (~ e^{-k h} of its end value)
 * underflows; such an arc is only ever cut into plain pieces (ep_arc_span).
 */
#include <math.h>
#include <string.h>

#include "emtraj_plan_internal.h"

/* ---- model ---------------------------------------------------------------------------------- */

void ep_coefficients(const emtraj_plan_motor_t *m, ep_coef_t *out)
{
    const double I = m->inertia, F = m->viscous_friction, C = m->constant_torque;
    const double kr = m->resistance / (m->torque_constant * m->torque_constant); /* ohm/(N m/A)^2 */
    out->R = I * I * kr;
    out->Q = F + F * F * kr;
    out->alpha = I + 2.0 * F * I * kr;
    out->beta = C + 2.0 * C * F * kr;
    out->gamma = 2.0 * C * I * kr;
    out->delta = C * C * kr;
}

emtraj_plan_motor_t ep_in_move_frame(const emtraj_plan_motor_t *m, int direction)
{
    emtraj_plan_motor_t f = *m;
    if (direction < 0) {
        f.constant_torque = m->constant_torque - 2.0 * m->gravity_torque;
        f.gravity_torque = -m->gravity_torque;
    }
    return f;
}

/* ---- the basis ------------------------------------------------------------------------------ */

/* Taylor coefficients of sh3(x) = sum x^(2n)/(2n+3)!, n = 0..8 (printed to 17 digits from
 * arcs.SH3_SERIES = 1/factorial(2n+3)). */
static const double SH3_SERIES[9] = {
    0.16666666666666666,    0.008333333333333333,   0.0001984126984126984,
    2.7557319223985893e-06, 2.505210838544172e-08,  1.6059043836821613e-10,
    7.647163731819816e-13,  2.8114572543455206e-15, 8.22063524662433e-18,
};
#define SH3_SERIES_RADIUS 1.0 /* the series is used for |x| < 1 (dimensionless) */

/* sinh and cosh as fdlibm computes them below |x| = 22 (the e_sinh.c and e_cosh.c of glibc and
 * newlib: the same operations on the same expm1 and exp, hence the same bits as the libm's own
 * sinh and cosh; firmware/tests checks this bit for bit), so that an arc's sinh x and cosh x
 * share one expm1(|x|) where both use it (|x| < ln(2)/2), without the libm wrappers' checks.
 * Elsewhere (|x| >= 22, inf, NaN) the libm's own. */
#define SC_LIBM_FROM 22.0           /* fdlibm: sinh = cosh = e^|x|/2 from here */
#define SC_COSH_BY_EXPM1 0x1.62e43p-2 /* fdlibm: cosh by expm1 below this (about ln(2)/2) */
#define SC_SINH_TINY 0x1p-28        /* fdlibm: sinh x = x below this */
#define SC_COSH_TINY 0x1p-55        /* fdlibm: cosh x = 1 below this */

/* fdlibm's sinh x from t = expm1(|x|), |x| in [2^-28, 22). */
static double sinh_from_expm1(double x, double t)
{
    const double h = x < 0.0 ? -0.5 : 0.5;
    if (fabs(x) < 1.0)
        return h * (2.0 * t - t * t / (t + 1.0));
    return h * (t + t / (t + 1.0));
}

double ep_sinh(double x)
{
    const double ax = fabs(x);
    if (!(ax < SC_LIBM_FROM))
        return sinh(x);
    if (ax < SC_SINH_TINY)
        return x;
    return sinh_from_expm1(x, expm1(ax));
}

void ep_sinh_cosh(double x, double *sh, double *ch)
{
    const double ax = fabs(x);
    if (!(ax < SC_LIBM_FROM)) {
        *sh = sinh(x);
        *ch = cosh(x);
    } else if (ax < SC_COSH_TINY) {
        *sh = x;
        *ch = 1.0;
    } else if (ax < SC_COSH_BY_EXPM1) {
        const double t = expm1(ax), w = 1.0 + t;
        *ch = 1.0 + (t * t) / (w + w);
        *sh = ax < SC_SINH_TINY ? x : sinh_from_expm1(x, t);
    } else {
        const double e = exp(ax);
        *ch = 0.5 * e + 0.5 / e;
        *sh = sinh_from_expm1(x, expm1(ax));
    }
}

double ep_shc(double x)
{
    return x != 0.0 ? ep_sinh(x) / x : 1.0;
}

double ep_chc(double x)
{
    const double h = ep_shc(0.5 * x);
    return 0.5 * h * h;
}

/* sh3 of x; sinh_x = sinh(x) is read only for |x| >= SH3_SERIES_RADIUS, so that a caller that
 * has it already does not compute it twice (the same value: the result is unchanged). */
static double sh3_given_sinh(double x, double sinh_x)
{
    if (-SH3_SERIES_RADIUS < x && x < SH3_SERIES_RADIUS) {
        const double x2 = x * x;
        double acc = SH3_SERIES[8];
        int i;
        for (i = 7; i >= 0; --i)
            acc = acc * x2 + SH3_SERIES[i];
        return acc;
    }
    return (sinh_x - x) / (x * x * x);
}

double ep_sh3(double x)
{
    return sh3_given_sinh(x, -SH3_SERIES_RADIUS < x && x < SH3_SERIES_RADIUS ? 0.0 : ep_sinh(x));
}

double ep_centre_scale(double k, double h)
{
    const double x = k * h;
    return x > EP_SCALE_FROM_KH ? x : 0.0;
}

void ep_basis(double k, double s, double E, double out[4])
{
    const double x = k * s;
    double ep, em, ch, sh, e;
    if (E == 0.0) { /* ep_shc, ep_chc and ep_sh3 with sinh x formed once */
        double sx, cx;
        ep_sinh_cosh(x, &sx, &cx);
        out[0] = cx;
        out[1] = s * (x != 0.0 ? sx / x : 1.0);
        out[2] = s * s * ep_chc(x);
        out[3] = s * s * s * sh3_given_sinh(x, sx);
        return;
    }
    /* E > 0 only for k h > EP_SCALE_FROM_KH (so k > 0): the e^{-E} terms that cosh x - 1 and
     * sinh x - x subtract are negligible wherever the result is not. */
    ep = exp(fabs(x) - E);
    em = exp(-fabs(x) - E);
    ch = 0.5 * (ep + em);
    sh = copysign(0.5 * (ep - em), x);
    e = exp(-E);
    out[0] = ch;
    out[1] = sh / k;
    out[2] = (ch - e) / (k * k);
    out[3] = (sh - x * e) / (k * k * k);
}

/* Arc.state at s; with_position 0 leaves out[0] alone and skips S3, the only term of the
 * basis that v, a and j do not read (the same bits in out[1..3] either way). */
static void arc_state(const ep_arc_t *arc, double s, double out[4], int with_position)
{
    double ch, S1, C2, S3 = 0.0;
    if (arc->scale == 0.0) { /* the plain basis inline, as Arc.state */
        const double x = arc->k * s, xh = 0.5 * x;
        double sx; /* sinh x, formed once for S1 and S3, with cosh x */
        ep_sinh_cosh(x, &sx, &ch);
        if (xh != 0.0) {
            const double h = ep_sinh(xh) / xh;
            S1 = s * (sx / x);
            C2 = s * s * (0.5 * h * h);
        } else {
            sx = 0.0;
            S1 = s;
            C2 = s * s * 0.5;
        }
        if (with_position)
            S3 = s * s * s * sh3_given_sinh(x, sx);
    } else {
        double b[4];
        ep_basis(arc->k, s, arc->scale, b);
        ch = b[0];
        S1 = b[1];
        C2 = b[2];
        S3 = b[3];
    }
    if (with_position)
        out[0] = arc->p + arc->v * s + arc->a * C2 + arc->j * S3;
    out[1] = arc->v + arc->a * S1 + arc->j * C2;
    out[2] = arc->a * ch + arc->j * S1;
    out[3] = arc->j * ch + arc->a * arc->k * arc->k * S1;
}

void ep_arc_state(const ep_arc_t *arc, double s, double out[4])
{
    arc_state(arc, s, out, 1);
}

void ep_arc_motion(const ep_arc_t *arc, double s, double out[4])
{
    arc_state(arc, s, out, 0);
}

void ep_arc_start_state(const ep_arc_t *arc, double out[4])
{
    ep_arc_state(arc, -0.5 * arc->duration, out);
}

void ep_arc_end_state(const ep_arc_t *arc, double out[4])
{
    ep_arc_state(arc, 0.5 * arc->duration, out);
}

/* a = a0 e^{-x}, v = v0 + a0 s E1, p = p0 + v0 s + a0 s^2 E2 with E1 = (1 - e^{-x})/x and
 * E2 = (x - 1 + e^{-x})/x^2 by expm1 (series below x = 1e-4): from the start in the centred
 * basis, a0 cosh x and -a0 sinh x would cancel down to a0 e^{-x}. */
void ep_decay_state(double k, double p, double v, double a, double s, double out[4])
{
    const double x = k * s;
    double e1, e2, ae;
    if (x < 1e-4) {
        e1 = 1.0 - x / 2.0 + x * x / 6.0;
        e2 = 0.5 - x / 6.0 + x * x / 24.0;
    } else {
        const double em = -expm1(-x); /* 1 - e^{-x} */
        e1 = em / x;
        e2 = (x - em) / (x * x);
    }
    ae = a * exp(-x);
    out[0] = p + v * s + a * s * s * e2;
    out[1] = v + a * s * e1;
    out[2] = ae;
    out[3] = -k * ae;
}

ep_arc_t ep_arc_make(int kind, double t0, double duration, double k, double p, double v,
                     double a, double j, double scale)
{
    ep_arc_t arc;
    arc.kind = kind;
    arc.t0 = t0;
    arc.duration = duration;
    arc.k = k;
    arc.p = p;
    arc.v = v;
    arc.a = a;
    arc.j = j;
    arc.scale = scale;
    return arc;
}

ep_arc_t ep_arc_from_start(int kind, double t0, double duration, double k,
                           double p0, double v0, double a0, double j0)
{
    const double h = 0.5 * duration;
    double st[4];
    if (k > 0.0 && j0 == -k * a0) {
        ep_decay_state(k, p0, v0, a0, h, st);
    } else {
        const ep_arc_t start = ep_arc_make(kind, t0, duration, k, p0, v0, a0, j0, 0.0);
        ep_arc_state(&start, h, st);
    }
    return ep_arc_make(kind, t0, duration, k, st[0], st[1], st[2], st[3], 0.0);
}

/* v and j are stationary where a = 0 (v' = a, j' = k^2 a): tanh(x) = -k a_c/j_c; a is
 * stationary where j = 0: tanh(x) = -j_c/(k a_c).  k = 0: v is stationary at -a_c/j_c. */
int ep_interior_extrema(const ep_arc_t *arc, double s_out[2])
{
    const double h = 0.5 * arc->duration;
    double cand[2];
    int nc = 0, n = 0, i;
    if (arc->k == 0.0) {
        if (arc->j != 0.0)
            cand[nc++] = -arc->a / arc->j;
    } else {
        if (arc->j != 0.0) {
            const double r = -arc->k * arc->a / arc->j;
            if (fabs(r) < 1.0)
                cand[nc++] = atanh(r) / arc->k;
        }
        if (arc->a != 0.0) {
            const double r = -arc->j / (arc->k * arc->a);
            if (fabs(r) < 1.0)
                cand[nc++] = atanh(r) / arc->k;
        }
    }
    for (i = 0; i < nc; ++i)
        if (-h < cand[i] && cand[i] < h)
            s_out[n++] = cand[i];
    return n;
}

/* max_kx <= 0: 2 EP_ENERGY_MAX_KH (Arc.span's default). */
static double span_max_kx(double max_kx)
{
    return max_kx > 0.0 ? max_kx : 2.0 * EP_ENERGY_MAX_KH;
}

/* The number of pieces Arc.span cuts [s0, s0 + duration] into, clamped far above any arc
 * table so that the conversion to size_t is defined. */
size_t ep_span_count(double k, double duration, double max_kx)
{
    const double n = ceil(k * duration / span_max_kx(max_kx));
    if (!(n >= 1.0))
        return 1;
    if (n > 1e9)
        return (size_t)1000000000u;
    return (size_t)n;
}

ep_arc_t ep_span_piece(const ep_arc_t *arc, int kind, double t0, double s0, double duration,
                       size_t n, size_t i)
{
    const double d = duration / (double)n;
    double st[4];
    ep_arc_state(arc, s0 + ((double)i + 0.5) * d, st);
    return ep_arc_make(kind, t0 + (double)i * d, d, arc->k, st[0], st[1], st[2], st[3], 0.0);
}

size_t ep_arc_span(const ep_arc_t *arc, int kind, double t0, double s0, double duration,
                   double max_kx, ep_arc_t *out, size_t cap)
{
    const size_t n = ep_span_count(arc->k, duration, max_kx);
    size_t i;
    for (i = 0; i < n && i < cap; ++i)
        out[i] = ep_span_piece(arc, kind, t0, s0, duration, n, i);
    return n;
}

int ep_real_quadratic_roots(double c2, double c1, double c0, double roots[2])
{
    double disc, q;
    int n = 0;
    if (c2 == 0.0) {
        if (c1 != 0.0) {
            roots[0] = -c0 / c1;
            return 1;
        }
        return 0;
    }
    disc = c1 * c1 - 4.0 * c2 * c0;
    if (disc < 0.0)
        return 0;
    q = -0.5 * (c1 + copysign(sqrt(disc), c1));
    roots[n++] = q / c2;
    if (q != 0.0)
        roots[n++] = c0 / q;
    return n;
}

int ep_log_positive_quadratic_roots(double c2, double c1, double c0, double log_eps,
                                    double out[2])
{
    const double c0e = c0 * exp(log_eps);
    double disc, q;
    int n = 0;
    if (c2 == 0.0) {
        if (c1 != 0.0 && -c0 / c1 > 0.0) {
            out[0] = log(-c0 / c1) + log_eps;
            return 1;
        }
        return 0;
    }
    disc = c1 * c1 - 4.0 * c2 * c0e;
    if (disc < 0.0)
        return 0;
    q = -0.5 * (c1 + copysign(sqrt(disc), c1));
    if (q / c2 > 0.0)
        out[n++] = log(q / c2);
    if (q != 0.0 && c0 / q > 0.0)
        out[n++] = log(c0 / q) + log_eps;
    return n;
}

/* ---- profile helpers ------------------------------------------------------------------------ */

void ep_chain_end(const ep_seg_t *segs, size_t n, double p, double v, double a, double out[3])
{
    size_t i;
    for (i = 0; i < n; ++i) {
        const double d = segs[i].duration, j = segs[i].jerk;
        if (!isnan(segs[i].a_jump))
            a = segs[i].a_jump;
        p += d * (v + d * (0.5 * a + d * j / 6.0));
        v += d * (a + 0.5 * d * j);
        a += d * j;
    }
    out[0] = p;
    out[1] = v;
    out[2] = a;
}

size_t ep_chain_arcs(const ep_seg_t *segs, size_t n, double t0, double p, double v, double a,
                     ep_arc_t *out, size_t cap)
{
    size_t i, m = 0;
    double t = t0;
    for (i = 0; i < n; ++i) {
        const double d = segs[i].duration, j = segs[i].jerk;
        if (!isnan(segs[i].a_jump))
            a = segs[i].a_jump;
        if (d > 0.0 && m < cap)
            out[m++] = ep_arc_from_start(segs[i].kind, t, d, 0.0, p, v, a, j);
        p += d * (v + d * (0.5 * a + d * j / 6.0));
        v += d * (a + 0.5 * d * j);
        a += d * j;
        t += d;
    }
    return m;
}

/* t -> tf - t, p -> D - p: v and j are even, a is odd; accel and decel swap names.  The
 * scale is kept (profile.mirror_arc only ever mirrors plain arcs, where the two agree). */
ep_arc_t ep_mirror_arc(const ep_arc_t *arc, double tf, double D)
{
    int kind = arc->kind;
    if (kind == EMTRAJ_PLAN_ARC_ACCEL)
        kind = EMTRAJ_PLAN_ARC_DECEL;
    else if (kind == EMTRAJ_PLAN_ARC_DECEL)
        kind = EMTRAJ_PLAN_ARC_ACCEL;
    return ep_arc_make(kind, tf - (arc->t0 + arc->duration), arc->duration, arc->k, D - arc->p,
                    arc->v, -arc->a, arc->j, arc->scale);
}
