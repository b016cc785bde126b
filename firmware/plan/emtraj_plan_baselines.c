/*
 * emtraj_plan_baselines.c - t_min and the two baselines (the C twin of host/emtraj/tmin.py
 * and baselines.py).
 *
 * t_min (Biagiotti and Melchiorri 2008, section 3.4).  With jerk, acceleration and velocity
 * limits the fastest rest-to-rest move is the 7-segment double-S.  By its peak velocity V,
 * the acceleration phase lasts
 *     Ta(V) = V/amax + amax/jmax   when V jmax >= amax^2 (amax is reached),
 *             2 sqrt(V/jmax)       otherwise,
 * and covers V Ta(V)/2 (it is point-symmetric about its midpoint), so a move of length D
 * with peak V lasts T(V) = D/V + Ta(V).  T decreases with V: the minimum time takes the
 * largest feasible V, vmax or the V at which the cruise vanishes (V Ta(V) = D).  Infinite
 * limits are the limits of these formulas (amax = inf: Ta = 2 sqrt(V/jmax); jmax = inf:
 * Ta = V/amax).
 *
 * The double-S of exactly tf keeps amax and jmax and lowers V until T(V) = tf: T is strictly
 * decreasing, so Brent's root of T(V) - tf on [D/tf, V_hi] is unique; it is solved to
 * |dV| <= 1e-15 V_hi + 8.9e-16 V (machine precision on V).  The trapezoid of acceleration
 * ratio tau_a has acceleration steps and ignores every limit: it is a reference, not a
 * feasible profile.
 */
#include <math.h>

#include "emtraj_plan_internal.h"

/* Brent's tolerances on the double-S's cruise velocity (baselines.double_s_phases). */
#define DOUBLE_S_XTOL_REL 1e-15 /* xtol = this times V_hi, rad/s */
#define DOUBLE_S_RTOL 8.9e-16   /* relative (4 machine epsilons) */
#define DOUBLE_S_MAXITER 100    /* scipy.optimize.brentq's default */

double ep_accel_phase_time(double V, double amax, double jmax)
{
    if (V <= 0.0)
        return 0.0;
    if (isinf(jmax))
        return isinf(amax) ? 0.0 : V / amax;
    if (isinf(amax) || V * jmax < amax * amax)
        return 2.0 * sqrt(V / jmax);
    return V / amax + amax / jmax;
}

double ep_peak_velocity_no_cruise(double D, double amax, double jmax)
{
    if (isinf(jmax) && isinf(amax))
        return INFINITY;
    if (isinf(jmax))
        return sqrt(D * amax);
    if (!isinf(amax)) {
        const double t1 = amax / jmax;
        /* amax reached: V^2/amax + V t1 - D = 0 */
        const double V = 0.5 * amax * (-t1 + sqrt(t1 * t1 + 4.0 * D / amax));
        if (V * jmax >= amax * amax)
            return V;
    }
    /* V 2 sqrt(V/jmax) = D */
    return pow(0.5 * D * sqrt(jmax), 2.0 / 3.0);
}

double ep_double_s_duration(double D, double V, double amax, double jmax)
{
    return D / V + ep_accel_phase_time(V, amax, jmax);
}

double ep_tmin(double D, double vmax, double amax, double jmax)
{
    const double peak = ep_peak_velocity_no_cruise(fabs(D), amax, jmax);
    const double V = peak < vmax ? peak : vmax;
    D = fabs(D);
    if (D == 0.0)
        return 0.0;
    if (isinf(V))
        return 0.0;
    return ep_double_s_duration(D, V, amax, jmax);
}

void ep_accel_ramps(double V, double amax, double jmax, double *tj, double *tp)
{
    if (isinf(jmax)) {
        *tj = 0.0;
        *tp = V / amax;
    } else if (isinf(amax) || V * jmax < amax * amax) {
        *tj = sqrt(V / jmax);
        *tp = 0.0;
    } else {
        *tj = amax / jmax;
        *tp = V / amax - amax / jmax;
    }
}

typedef struct {
    double D, tf, amax, jmax;
} duration_ctx_t;

static double duration_residual(double V, void *ctx)
{
    const duration_ctx_t *c = (const duration_ctx_t *)ctx;
    return ep_double_s_duration(c->D, V, c->amax, c->jmax) - c->tf;
}

void ep_double_s_phases(const emtraj_plan_limits_t *lim, double D, double tf,
                        double *V, double *tj, double *tp, double *ta)
{
    const double amax = lim->acceleration, jmax = lim->jerk;
    const double peak = ep_peak_velocity_no_cruise(D, amax, jmax);
    const double v_hi = peak < lim->velocity ? peak : lim->velocity;
    duration_ctx_t ctx;
    double v;
    ctx.D = D;
    ctx.tf = tf;
    ctx.amax = amax;
    ctx.jmax = jmax;
    if (duration_residual(v_hi, &ctx) >= 0.0) {
        v = v_hi;
    } else if (ep_brent_root(duration_residual, &ctx, D / tf, v_hi, DOUBLE_S_XTOL_REL * v_hi,
                             DOUBLE_S_RTOL, DOUBLE_S_MAXITER, &v) != 0) {
        *V = *tj = *tp = *ta = NAN;
        return;
    }
    *V = v;
    ep_accel_ramps(v, amax, jmax, tj, tp);
    *ta = ep_accel_phase_time(v, amax, jmax);
}

/* A constant-jerk segment (a_jump NAN: no acceleration step). */
static ep_seg_t seg(int kind, double duration, double jerk, double a_jump)
{
    ep_seg_t out;
    out.kind = kind;
    out.duration = duration;
    out.jerk = jerk;
    out.a_jump = a_jump;
    return out;
}

size_t ep_double_s_arcs(const emtraj_plan_limits_t *lim, double D, double tf, ep_arc_t *out,
                        size_t cap)
{
    const double amax = lim->acceleration, jmax = lim->jerk;
    double V, tj, tp, ta, tv;
    ep_seg_t segs[7];
    size_t n;
    if (isinf(amax) && isinf(jmax))
        return 0;
    ep_double_s_phases(lim, D, tf, &V, &tj, &tp, &ta);
    if (isnan(V))
        return 0;
    tv = tf - 2.0 * ta;
    if (!(tv > 0.0))
        tv = 0.0;
    if (isinf(jmax)) { /* acceleration steps */
        segs[0] = seg(EMTRAJ_PLAN_ARC_ACCEL, tp, 0.0, amax);
        segs[1] = seg(EMTRAJ_PLAN_ARC_CRUISE, tv, 0.0, 0.0);
        segs[2] = seg(EMTRAJ_PLAN_ARC_DECEL, tp, 0.0, -amax);
        n = 3;
    } else {
        segs[0] = seg(EMTRAJ_PLAN_ARC_JERK_UP, tj, jmax, NAN);
        segs[1] = seg(EMTRAJ_PLAN_ARC_ACCEL, tp, 0.0, NAN);
        segs[2] = seg(EMTRAJ_PLAN_ARC_JERK_DOWN, tj, -jmax, NAN);
        segs[3] = seg(EMTRAJ_PLAN_ARC_CRUISE, tv, 0.0, NAN);
        segs[4] = seg(EMTRAJ_PLAN_ARC_JERK_DOWN, tj, -jmax, NAN);
        segs[5] = seg(EMTRAJ_PLAN_ARC_DECEL, tp, 0.0, NAN);
        segs[6] = seg(EMTRAJ_PLAN_ARC_JERK_UP, tj, jmax, NAN);
        n = 7;
    }
    return ep_chain_arcs(segs, n, 0.0, 0.0, 0.0, 0.0, out, cap);
}

size_t ep_trapezoid_arcs(double D, double tf, double tau_a, ep_arc_t *out, size_t cap)
{
    const double Ta = tau_a * tf;
    const double V = D / (tf - Ta);
    const double A = V / Ta;
    ep_seg_t segs[3];
    segs[0] = seg(EMTRAJ_PLAN_ARC_ACCEL, Ta, 0.0, A);
    segs[1] = seg(EMTRAJ_PLAN_ARC_CRUISE, tf - 2.0 * Ta, 0.0, 0.0);
    segs[2] = seg(EMTRAJ_PLAN_ARC_DECEL, Ta, 0.0, -A);
    return ep_chain_arcs(segs, 3, 0.0, 0.0, 0.0, 0.0, out, cap);
}
