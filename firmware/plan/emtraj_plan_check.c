/*
 * emtraj_plan_check.c - the check of a profile before it is returned (the C twin of
 * Trajectory.peaks and Trajectory.violations in host/emtraj/trajectory.py: the same tests,
 * in the same order, with the same tolerances and the same messages; the first violation
 * is reported).
 *
 * Peaks are exact: |v|, |a| and |j| peak at the arcs' ends or where a = 0 (v and j are
 * stationary) or j = 0 (a is stationary), in closed form (ep_interior_extrema).  Checked,
 * relative to the move and the profile's own peaks (tol = EMTRAJ_PLAN_CHECK_TOL):
 * the boundary positions (to tol D), zero end velocities (to tol max(peak v, D/tf)), zero
 * end accelerations when the jerk is limited, continuity of position and velocity (and of
 * acceleration when the jerk is limited) at every join, joins without gaps (1e-12 tf), the
 * tiling of [0, tf], zero torque on coasts and zero voltage on shorts (to tol of the largest
 * at any arc end), and the limits (to tol relative).  Every test is written so that a NaN
 * fails it (the Python reference's `>` lets a NaN pass).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_internal.h"
#include "emtraj_plan_basis.h"

#define TILE_TOL 1e-12 /* joins and the end time, relative to tf */

/* The arcs under check: move-frame ep_arc_t or world emtraj_plan_arc_t. */
typedef struct {
    const ep_arc_t *frame;
    const emtraj_plan_arc_t *world;
} arc_src_t;

static ep_arc_t arc_at(const arc_src_t *src, size_t i)
{
    ep_arc_t a;
    const emtraj_plan_arc_t *w;
    if (src->frame != NULL)
        return src->frame[i];
    w = &src->world[i];
    a.kind = w->kind;
    a.t0 = w->t0;
    a.duration = w->duration;
    a.k = w->k;
    a.p = w->p;
    a.v = w->v;
    a.a = w->a;
    a.j = w->j;
    a.scale = 0.0;
    return a;
}

/* Arc.state at s, ep_arc_state's bits: a polynomial arc (k = 0, unscaled) from its basis at
 * x = k s = 0 written out (cosh = 1, S1 = s, C2 = s^2/2, S3 = s^3 sh3(0), the values the
 * general basis forms there), through the same final sums. */
static void state_at(const ep_arc_t *arc, double s, double out[4])
{
    if (arc->k == 0.0 && arc->scale == 0.0) {
        const double ch = 1.0, S1 = s, C2 = s * s * 0.5, S3 = s * s * s * SH3_SERIES[0];
        out[0] = arc->p + arc->v * s + arc->a * C2 + arc->j * S3;
        out[1] = arc->v + arc->a * S1 + arc->j * C2;
        out[2] = arc->a * ch + arc->j * S1;
        out[3] = arc->j * ch + arc->a * arc->k * arc->k * S1;
        return;
    }
    ep_arc_state(arc, s, out);
}

static void start_state(const ep_arc_t *arc, double out[4])
{
    state_at(arc, -0.5 * arc->duration, out);
}

static void end_state(const ep_arc_t *arc, double out[4])
{
    state_at(arc, 0.5 * arc->duration, out);
}

/* The states at both ends of an arc, start_state's and end_state's bits, from one basis: the
 * basis at s = -h is the one at +h with S1 and S3 negated, exactly (x = k s changes sign, the
 * sinh of -x is that of x negated and the cosh the same, and S1 = s sinh x/x, C2 = s^2 chc(x)
 * and S3 = s^3 sh3(x) are formed from them by products and quotients alone; ep_basis forms
 * ep_arc_state's values of a plain arc).  A scaled arc takes its two states. */
static void end_states(const ep_arc_t *arc, double first[4], double last[4])
{
    const double h = 0.5 * arc->duration, s = -0.5 * arc->duration;
    double b[4], ch, S1, C2, S3;
    if (arc->scale != 0.0) {
        start_state(arc, first);
        end_state(arc, last);
        return;
    }
    if (arc->k == 0.0) { /* state_at's polynomial basis */
        ch = 1.0;
        S1 = h;
        C2 = h * h * 0.5;
        S3 = h * h * h * SH3_SERIES[0];
    } else {
        ep_basis(arc->k, h, 0.0, b);
        ch = b[0];
        S1 = b[1];
        C2 = b[2];
        S3 = b[3];
    }
    last[0] = arc->p + arc->v * h + arc->a * C2 + arc->j * S3;
    last[1] = arc->v + arc->a * S1 + arc->j * C2;
    last[2] = arc->a * ch + arc->j * S1;
    last[3] = arc->j * ch + arc->a * arc->k * arc->k * S1;
    S1 = -S1;
    S3 = -S3;
    first[0] = arc->p + arc->v * s + arc->a * C2 + arc->j * S3;
    first[1] = arc->v + arc->a * S1 + arc->j * C2;
    first[2] = arc->a * ch + arc->j * S1;
    first[3] = arc->j * ch + arc->a * arc->k * arc->k * S1;
}

static void peak_update(const double st[4], double *pv, double *pa, double *pj)
{
    if (fabs(st[1]) > *pv)
        *pv = fabs(st[1]);
    if (fabs(st[2]) > *pa)
        *pa = fabs(st[2]);
    if (fabs(st[3]) > *pj)
        *pj = fabs(st[3]);
}

/* The largest deviations at the joins of consecutive arcs (peaks_of): of the time (the gap),
 * and of p, v and a from one arc's end to the next one's start; bad: one of them is NaN; and
 * the profile's first and last states (of the first arc's start, the last arc's end). */
typedef struct {
    double gap, dp, dv, da;
    int bad;
    double first[4], last[4];
} joins_t;

static void join_update(double x, double *m, int *bad)
{
    if (!(x <= *m)) {
        if (isnan(x))
            *bad = 1;
        else
            *m = x;
    }
}

/* The peaks of |v|, |a| and |j|, and (joins not NULL) the deviations at the joins, from one
 * evaluation of each arc's end states (the check needs both). */
static void peaks_of(const arc_src_t *src, size_t n, double *pv, double *pa, double *pj,
                     joins_t *joins)
{
    size_t i;
    double prev_end[4] = {0.0, 0.0, 0.0, 0.0}, prev_t = 0.0;
    *pv = *pa = *pj = 0.0;
    if (joins != NULL) {
        joins->gap = joins->dp = joins->dv = joins->da = 0.0;
        joins->bad = 0;
    }
    for (i = 0; i < n; ++i) {
        const ep_arc_t arc = arc_at(src, i);
        double st[4], end[4], s[2];
        int ne, e;
        end_states(&arc, st, end);
        peak_update(st, pv, pa, pj);
        if (joins != NULL && i == 0)
            memcpy(joins->first, st, sizeof st);
        if (joins != NULL && i > 0) {
            join_update(fabs(prev_t - arc.t0), &joins->gap, &joins->bad);
            join_update(fabs(prev_end[0] - st[0]), &joins->dp, &joins->bad);
            join_update(fabs(prev_end[1] - st[1]), &joins->dv, &joins->bad);
            join_update(fabs(prev_end[2] - st[2]), &joins->da, &joins->bad);
        }
        memcpy(prev_end, end, sizeof end);
        peak_update(prev_end, pv, pa, pj);
        prev_t = arc.t0 + arc.duration;
        ne = ep_interior_extrema(&arc, s);
        for (e = 0; e < ne; ++e) {
            basis_arc_state(&arc, s[e], st, 0); /* the peaks read v, a, j: no position */
            peak_update(st, pv, pa, pj);
        }
    }
    if (joins != NULL)
        memcpy(joins->last, prev_end, sizeof prev_end);
}

void ep_peaks(const ep_arc_t *arcs, size_t n, double *pv, double *pa, double *pj)
{
    arc_src_t src;
    src.frame = arcs;
    src.world = NULL;
    peaks_of(&src, n, pv, pa, pj, NULL);
}

/* The torque (N m) and voltage (V) of a world state in the move frame (Motor.torque and
 * Motor.voltage of the frame motor at direction * (v, a)). */
static void torque_voltage(const emtraj_plan_motor_t *m, double dir, const double st[4],
                           double *tq, double *va)
{
    const double vel = dir * st[1], acc = dir * st[2];
    *tq = m->inertia * acc + m->viscous_friction * vel + m->constant_torque;
    *va = m->resistance * (*tq / m->torque_constant) + m->torque_constant * vel;
}

#define FAIL(...)                                  \
    do {                                           \
        if (reason != NULL && cap > 0)             \
            snprintf(reason, cap, __VA_ARGS__);    \
        return 1;                                  \
    } while (0)

static int violations_of(const arc_src_t *src, size_t n, const emtraj_plan_motor_t *m_frame,
                         const emtraj_plan_limits_t *lim, double start, double end, double dir,
                         double tf, double tol, int check_limits, int jerk_limited,
                         char *reason, size_t cap)
{
    const double d = fabs(end - start);
    const double scale_p = d > 1e-300 ? d : 1e-300;
    double pv, pa, pj, vscale, ascale, t_prev = 0.0;
    const double *first, *last;
    ep_arc_t arc0, arcn;
    joins_t joins;
    size_t i;
    int any_zero_power = 0;
    if (n == 0) {
        if (d == 0.0)
            return 0;
        FAIL("no arcs for a non-zero move");
    }
    peaks_of(src, n, &pv, &pa, &pj, &joins);
    vscale = pv > d / tf ? pv : d / tf;
    ascale = pa > 1e-300 ? pa : 1e-300;
    arc0 = arc_at(src, 0);
    arcn = arc_at(src, n - 1);
    first = joins.first; /* the states peaks_of formed */
    last = joins.last;
    if (!(fabs(first[0] - start) <= tol * scale_p))
        FAIL("start position off by %.3g rad", first[0] - start);
    if (!(fabs(last[0] - end) <= tol * scale_p))
        FAIL("end position off by %.3g rad", last[0] - end);
    if (!(fabs(first[1]) <= tol * vscale && fabs(last[1]) <= tol * vscale))
        FAIL("end velocities %.3g, %.3g rad/s are not zero", first[1], last[1]);
    if (jerk_limited && !(fabs(first[2]) <= tol * ascale && fabs(last[2]) <= tol * ascale))
        FAIL("end accelerations %.3g, %.3g rad/s^2 are not zero", first[2], last[2]);
    /* the joins: every test passes when the largest deviation does; else each join in turn,
     * for the first that fails */
    if (!(!joins.bad && joins.gap <= TILE_TOL * tf && joins.dp <= tol * scale_p
          && joins.dv <= tol * vscale && (!jerk_limited || joins.da <= tol * ascale)))
        for (i = 0; i + 1 < n; ++i) {
            const ep_arc_t prev = arc_at(src, i), nxt = arc_at(src, i + 1);
            double e[4], s0[4];
            if (!(fabs((prev.t0 + prev.duration) - nxt.t0) <= TILE_TOL * tf))
                FAIL("gap between arcs at t=%.6g s", prev.t0 + prev.duration);
            end_state(&prev, e);
            start_state(&nxt, s0);
            if (!(fabs(e[0] - s0[0]) <= tol * scale_p && fabs(e[1] - s0[1]) <= tol * vscale))
                FAIL("discontinuity at t=%.6g s", nxt.t0);
            if (jerk_limited && !(fabs(e[2] - s0[2]) <= tol * ascale))
                FAIL("acceleration jump at t=%.6g s", nxt.t0);
        }
    if (n > 1)
        t_prev = arcn.t0;
    if (!(fabs((arcn.t0 + arcn.duration) - tf) <= TILE_TOL * tf) || arc0.t0 != 0.0 || t_prev < 0)
        FAIL("arcs do not tile [0, duration]");
    for (i = 0; i < n; ++i) {
        const ep_arc_t a = arc_at(src, i);
        if (a.duration < 0)
            FAIL("negative arc duration");
        if (a.kind == EMTRAJ_PLAN_ARC_COAST || a.kind == EMTRAJ_PLAN_ARC_SHORT)
            any_zero_power = 1;
    }
    if (any_zero_power) {
        double tq_scale = 0.0, va_scale = 0.0;
        for (i = 0; i < n; ++i) { /* the largest |torque| and |voltage| at any arc end */
            const ep_arc_t a = arc_at(src, i);
            double st[4], tq, va;
            int end_i;
            for (end_i = 0; end_i < 2; ++end_i) {
                state_at(&a, end_i == 0 ? -0.5 * a.duration : 0.5 * a.duration, st);
                torque_voltage(m_frame, dir, st, &tq, &va);
                if (fabs(tq) > tq_scale)
                    tq_scale = fabs(tq);
                if (fabs(va) > va_scale)
                    va_scale = fabs(va);
            }
        }
        tq_scale = tq_scale > 1e-300 ? tq_scale : 1e-300;
        va_scale = va_scale > 1e-300 ? va_scale : 1e-300;
        for (i = 0; i < n; ++i) {
            const ep_arc_t a = arc_at(src, i);
            double st[4], tq, va;
            int end_i;
            if (a.kind != EMTRAJ_PLAN_ARC_COAST && a.kind != EMTRAJ_PLAN_ARC_SHORT)
                continue;
            for (end_i = 0; end_i < 2; ++end_i) {
                state_at(&a, end_i == 0 ? -0.5 * a.duration : 0.5 * a.duration, st);
                torque_voltage(m_frame, dir, st, &tq, &va);
                if (a.kind == EMTRAJ_PLAN_ARC_COAST && fabs(tq) > tol * tq_scale)
                    FAIL("coast arc at t=%.6g s has torque %.3g N m, not zero", a.t0, tq);
                if (a.kind == EMTRAJ_PLAN_ARC_SHORT && fabs(va) > tol * va_scale)
                    FAIL("short arc at t=%.6g s has voltage %.3g V, not zero", a.t0, va);
            }
        }
    }
    if (!check_limits)
        return 0;
    if (isfinite(lim->velocity) && !(pv <= lim->velocity * (1.0 + tol)))
        FAIL("velocity %.10g exceeds the limit %.10g", pv, lim->velocity);
    if (isfinite(lim->acceleration) && !(pa <= lim->acceleration * (1.0 + tol)))
        FAIL("acceleration %.10g exceeds the limit %.10g", pa, lim->acceleration);
    if (isfinite(lim->jerk) && !(pj <= lim->jerk * (1.0 + tol)))
        FAIL("jerk %.10g exceeds the limit %.10g", pj, lim->jerk);
    return 0;
}

int ep_violations(const ep_arc_t *arcs, size_t n, const emtraj_plan_motor_t *m_frame,
                  const emtraj_plan_limits_t *lim, double D, double tf, double tol,
                  int check_limits, int jerk_limited, char *reason, size_t cap)
{
    arc_src_t src;
    src.frame = arcs;
    src.world = NULL;
    return violations_of(&src, n, m_frame, lim, 0.0, D, 1.0, tf, tol, check_limits,
                         jerk_limited, reason, cap);
}

int ep_violations_world(const emtraj_plan_arc_t *arcs, size_t n,
                        const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                        const emtraj_plan_move_t *move, double tol, int check_limits,
                        int jerk_limited, char *reason, size_t cap)
{
    arc_src_t src;
    src.frame = NULL;
    src.world = arcs;
    return violations_of(&src, n, m_frame, lim, move->start, move->end,
                         move->end >= move->start ? 1.0 : -1.0, move->duration, tol,
                         check_limits, jerk_limited, reason, cap);
}
