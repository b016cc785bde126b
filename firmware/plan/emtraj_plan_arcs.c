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

#include "emtraj_plan_basis.h"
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

double ep_sinh(double x)
{
    return basis_sinh(x);
}

void ep_sinh_cosh(double x, double *sh, double *ch)
{
    basis_sinh_cosh(x, sh, ch);
}

double ep_shc(double x)
{
    return basis_shc(x);
}

double ep_chc(double x)
{
    return basis_chc(x);
}

double ep_sh3(double x)
{
    return basis_sh3(x);
}

double ep_centre_scale(double k, double h)
{
    const double x = k * h;
    return x > EP_SCALE_FROM_KH ? x : 0.0;
}

void ep_basis(double k, double s, double E, double out[4])
{
    basis_form(k, s, E, out);
}

void ep_arc_state(const ep_arc_t *arc, double s, double out[4])
{
    basis_arc_state(arc, s, out, 1);
}

void ep_arc_motion(const ep_arc_t *arc, double s, double out[4])
{
    basis_arc_state(arc, s, out, 0);
}

void ep_arc_start_state(const ep_arc_t *arc, double out[4])
{
    ep_arc_state(arc, -0.5 * arc->duration, out);
}

void ep_arc_end_state(const ep_arc_t *arc, double out[4])
{
    ep_arc_state(arc, 0.5 * arc->duration, out);
}

void ep_decay_state(double k, double p, double v, double a, double s, double out[4])
{
    basis_decay_state(k, p, v, a, s, out);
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
    /* log_eps is often exactly zero (no energy shift): exp(+-0) is exactly 1, so skip it. */
    const double c0e = log_eps == 0.0 ? c0 : c0 * exp(log_eps);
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
    basis_chain_end(segs, n, p, v, a, out);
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

void ep_copy_text(char *dst, size_t cap, const char *src)
{
    size_t n;
    if (cap == 0)
        return;
    n = strlen(src); /* the libc's word-wise strlen and memcpy: a case name is copied whole */
    if (n > cap - 1)
        n = cap - 1;
    memmove(dst, src, n); /* (a caller may copy a text within itself) */
    dst[n] = '\0';
}
