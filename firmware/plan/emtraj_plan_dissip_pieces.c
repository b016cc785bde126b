/*
 * emtraj_plan_dissip_pieces.c - the dissipative planner's geometry: the C twin of
 * host/emtraj/planners/dissipative/pieces.py's DissipSolver (start, switch time, prefixes,
 * suffixes, energy and checks) and down_to_zero_torque.  Given the unknowns and the free
 * lengths, each function writes a member's arcs (into an ep_arcs_t sink, or none) and its
 * end-condition residuals; the builders of the members outside the families are
 * emtraj_plan_dissip_ramps.c's and emtraj_plan_dissip_hoist.c's, the root solves and the search
 * over the free lengths the other files of emtraj_plan_dissip_search.h's list.
 *
 * The formulas, their order of operations and the constants are the Python reference's, so
 * that both land on the same members to rounding.  Where Python raises (its _Infeasible, or a
 * math domain error, an overflow in exp, cosh or sinh, a division by zero) the C function
 * returns EP_INFEASIBLE: those places are tested explicitly (a NaN passes through silently in
 * both).  Python's min(a, b) and max(a, b) keep a unless b is strictly smaller (larger):
 * py_min / py_max, not fmin / fmax, so that a NaN travels the same way.
 *
 * The structures (paper section 4; the derivations are in the Python package's module texts and
 * docs/method.md):
 *   switch time t_m (Eqs. 37-40): on the optimal arc a = P z + M/z, z = e^{lambda s}, the
 *     torque times z is the quadratic alpha1 z^2 + alpha2 z + alpha3; its first root after
 *     the arc's start, polished by Newton steps on the arc state, ends the arc (zero torque:
 *     the coast starts);
 *   the coast (Eq. 42): zero torque, a' = -(F/I) a;
 *   the braking piece (in place of Eq. 45): -jlim, -alim if reached, +jlim to a = 0 at tf;
 *   the continuity conditions (Eqs. 46-47): v = 0 and p = D at tf are the residuals.
 */
#include <math.h>
#include <string.h>

#include "emtraj_plan_dissip_pieces.h"

/* ---- constants (planners/dissipative/pieces.py) -------------------------------------------- */

/* Below lambda s_max = DS_TAYLOR_KS (dimensionless) the torque along the arc is taken as its
 * quadratic Taylor form about the arc start (switch_time), and the second arc's -alim hit as
 * the quadratic in s (second_arc_to_stop): there the exponential form loses its digits. */
#define DS_TAYLOR_KS 1e-3
/* A switch within s_max (1 + DS_SWITCH_SLACK) still counts (dimensionless). */
#define DS_SWITCH_SLACK 1e-9
/* Newton polish of the switch time: at most DS_SWITCH_NEWTON steps, stopping when a step is
 * below DS_NEWTON_REL of s (dimensionless); the second arc's -alim hit: DS_ALIM_NEWTON steps. */
#define DS_SWITCH_NEWTON 4
#define DS_ALIM_NEWTON 3
#define DS_NEWTON_REL 1e-15
/* braked_c: the entry acceleration is kept above DS_BRAKED_A_MIN a* and the tanh argument
 * below 1 - DS_BRAKED_R_GAP (dimensionless), so that the guess is always defined. */
#define DS_BRAKED_A_MIN 1e-3
#define DS_BRAKED_R_GAP 1e-9
/* The start without a jerk limit for ts < 0: a ref e^{DS_START_RATE ts/tf} (dimensionless). */
#define DS_START_RATE 10.0
/* start_guess without a jerk limit below alim: ts = DS_START_GUESS tf log(a_entry/alim) (the
 * inverse of the start above); the entry acceleration is floored at DS_TINY_A (rad/s^2). */
#define DS_START_GUESS 0.1
#define DS_TINY_A 1e-300
/* suffix_short: the short arc is followed head-on only while its entry stays above
 * a_follow (1 + DS_FOLLOW_SLACK) (dimensionless). */
#define DS_FOLLOW_SLACK 1e-12
/* driving: torque and speed tolerances relative to the arc's own (dimensionless), and a floor
 * (N m) so that a zero torque scale does not reject. */
#define DS_DRIVING_REL 1e-9
#define DS_DRIVING_FLOOR 1e-300
/* peak_ok: velocity and acceleration to 1e-12, jerk to 1e-9 relative (dimensionless). */
#define DS_PEAK_VA_SLACK 1e-12
#define DS_PEAK_J_SLACK 1e-9
/* _cruise_start: the arc levels off at vlim only from a* > lambda (vlim - v*); the guess
 * starts it at DS_CRUISE_ENTRY times that (dimensionless), searched from ts0 in steps of
 * DS_CRUISE_STEP tf that double, the root to DS_CRUISE_XTOL tf (s). */
#define DS_CRUISE_ENTRY 1.25
#define DS_CRUISE_STEP 1e-3
#define DS_CRUISE_XTOL 1e-9

/* Status of switch_time / jerk_limited_exit when there is no point (Python's None). */
#define DS_NONE 2

/* Arc.state where Python's math.cosh / math.sinh (plain) or math.exp (scaled) would raise
 * OverflowError: EP_INFEASIBLE.  Neither overflows below an argument of STATE_OVERFLOW_FROM,
 * so the libm call (a third of a state's cost) is made only above it. */
#define STATE_OVERFLOW_FROM 709.0 /* dimensionless: exp and cosh overflow past 709.78, 710.48 */
static int overflows_at(const ep_arc_t *arc, double s)
{
    const double x = arc->k * s;
    return arc->scale == 0.0 ? fabs(x) > STATE_OVERFLOW_FROM && isinf(cosh(x))
                             : fabs(x) - arc->scale > STATE_OVERFLOW_FROM
                                   && isinf(exp(fabs(x) - arc->scale));
}

static int state_at(const ep_arc_t *arc, double s, double out[4])
{
    if (overflows_at(arc, s))
        return EP_INFEASIBLE;
    basis_arc_state(arc, s, out, 1);
    return 0;
}

/* state_at's (v, a, j) alone (out[0] not written, as ep_arc_motion), where the position is not
 * read: the switch's torque and its Newton steps. */
static int motion_at(const ep_arc_t *arc, double s, double out[4])
{
    if (overflows_at(arc, s))
        return EP_INFEASIBLE;
    basis_arc_state(arc, s, out, 0);
    return 0;
}

/* motion_at at s0 = -c of an arc whose basis at +c, b (basis_form(k, c, scale)), the caller
 * has formed already: the basis is odd in s for S1 and even for cosh and C2, to the bit
 * (sinh and the quotients flip sign exactly), so the state is basis_arc_state's at -c without
 * its libm calls. */
static int motion_at_minus(const ep_arc_t *arc, double s0, const double b[4], double out[4])
{
    const double ch = b[0], S1 = -b[1], C2 = b[2];
    if (overflows_at(arc, s0))
        return EP_INFEASIBLE;
    out[1] = arc->v + arc->a * S1 + arc->j * C2;
    out[2] = arc->a * ch + arc->j * S1;
    out[3] = arc->j * ch + arc->a * arc->k * arc->k * S1;
    return 0;
}

/* e^{-E} of an arc's scale E: 1 without one (exp(-0) is 1 exactly; the call is saved). */
static double unscale(double E)
{
    return E == 0.0 ? 1.0 : exp(-E);
}

/* _state_after: the state s after a start state on an arc of rate k. */
static int state_after(double k, double p, double v, double a, double j, double s, double out[4])
{
    const ep_arc_t arc = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 0.0, k, p, v, a, j, 0.0);
    return state_at(&arc, s, out);
}

/* ArcFns at k = lambda. */
static double fn_basis(const ep_dsolver_t *s, double x, double E, int which)
{
    double b[4];
    basis_form(s->lam, x, E, b);
    return b[which];
}

/* ---- arc sinks ------------------------------------------------------------------------------ */

void ep_arcs_push(ep_arcs_t *sink, const ep_arc_t *arc)
{
    if (!sink)
        return;
    if (sink->n < sink->cap)
        sink->a[sink->n++] = *arc;
    else
        sink->overflow = 1;
}

void ep_arcs_chain(ep_arcs_t *sink, const ep_seg_t *segs, size_t n, double t0, double p, double v,
                   double a)
{
    size_t i, need = 0, got;
    if (!sink)
        return;
    for (i = 0; i < n; ++i)
        if (segs[i].duration > 0.0)
            need++;
    got = ep_chain_arcs(segs, n, t0, p, v, a, sink->a + sink->n, sink->cap - sink->n);
    sink->n += got;
    if (got < need)
        sink->overflow = 1;
}

void ep_arcs_span(ep_arcs_t *sink, const ep_arc_t *probe, int kind, double t0, double s0,
                  double duration)
{
    size_t room, need;
    if (!sink)
        return;
    room = sink->cap - sink->n;
    need = ep_arc_span(probe, kind, t0, s0, duration, 0.0, sink->a + sink->n, room);
    if (need > room) {
        sink->n = sink->cap;
        sink->overflow = 1;
    } else {
        sink->n += need;
    }
}

/* ---- the solver ------------------------------------------------------------------------------ */

void ep_dsolver_init(ep_dsolver_t *s, const emtraj_plan_motor_t *m_frame,
                     const emtraj_plan_limits_t *lim, double D, double tf)
{
    memset(s, 0, sizeof *s);
    s->motor = *m_frame;
    s->limits = *lim;
    ep_coefficients(m_frame, &s->coef);
    s->D = D;
    s->tf = tf;
    s->lam = sqrt(s->coef.Q / s->coef.R);
    s->I = m_frame->inertia;
    s->F = m_frame->viscous_friction;
    s->C = m_frame->constant_torque;
    s->mu = s->F / s->I;
    s->mu2 = (s->F + m_frame->torque_constant * m_frame->torque_constant / m_frame->resistance)
             / s->I;
    s->vlim = lim->velocity;
    s->alim = lim->acceleration;
    s->jlim = lim->jerk;
    s->t1 = isfinite(s->jlim) ? s->alim / s->jlim : 0.0;
    s->a_ref = (double)INFINITY;
}

double ep_ds_torque(const ep_dsolver_t *s, double v, double a)
{
    return s->I * a + s->F * v + s->C;
}

double ep_ds_a_short(const ep_dsolver_t *s, double v)
{
    return -(s->mu2 * v + s->C / s->I);
}

/* The margin (times vlim) by which a start at vlim must brake past rest before a braking time
 * is ruled out: far above the solve's tolerance. */
#define BRAKE_SKIP_TOL 1e-6

int ep_ds_brakes_past_rest(const ep_dsolver_t *s, double T_b)
{
    const double jl = s->jlim, al = s->alim, vl = s->vlim;
    double dv;
    if (!isfinite(vl) || (isinf(jl) && isinf(al)))
        return 0;
    if (isinf(jl))
        dv = -al * T_b;
    else if (0.5 * jl * T_b > al)
        dv = -al * (T_b - s->t1);
    else
        dv = -0.25 * jl * T_b * T_b;
    return vl + dv < -BRAKE_SKIP_TOL * vl;
}

double ep_ds_start_guess(ep_dsolver_t *s, const ep_regen_sol_t *regen)
{
    double a_entry = regen->a_entry; /* NAN: None */
    if (isnan(a_entry) && regen->h > 0.0 && regen->jm != 0.0)
        /* the regenerative arc's start (about its centre: a(-h) = -j_m S1(h)) */
        a_entry = fabs(regen->jm * fn_basis(s, regen->h, regen->scale, 1));
    if (isinf(s->jlim) && isinf(s->alim)) {
        s->a_ref = (!isnan(a_entry) && a_entry != 0.0) ? fabs(a_entry) : s->D / (s->tf * s->tf);
        return 0.0;
    }
    if (isinf(s->jlim) && !isnan(a_entry) && isfinite(s->alim) && a_entry < s->alim)
        return DS_START_GUESS * s->tf * log(py_max(a_entry, DS_TINY_A) / s->alim);
    return regen->ts;
}

/* DissipSolver.start; EP_INFEASIBLE where math.exp overflows. */
static int ds_start(const ep_dsolver_t *s, double ts, seglist_t *segs, double avp[3])
{
    segs->n = 0;
    if (isinf(s->jlim) && (ts < 0.0 || isinf(s->alim))) {
        const double ref = isfinite(s->alim) ? s->alim : s->a_ref;
        const double e = exp(DS_START_RATE * ts / s->tf);
        avp[0] = ref * e;
        avp[1] = 0.0;
        avp[2] = 0.0;
        return isinf(e) ? EP_INFEASIBLE : 0;
    }
    segs->n = ep_regen_start_segments(s->jlim, s->alim, ts, segs->s);
    ep_regen_start_state(s->jlim, s->alim, ts, avp);
    return 0;
}

void ep_ds_start(const ep_dsolver_t *s, double ts, ep_seg_t segs[2], size_t *nseg, double avp[3])
{
    seglist_t l;
    size_t i;
    (void)ds_start(s, ts, &l, avp);
    for (i = 0; i < l.n && i < 2; ++i)
        segs[i] = l.s[i];
    *nseg = l.n;
}

/* ---- switch time (Eqs. 37-40) ------------------------------------------------------------- */

/* The first s in (0, s_max] after local time s0 of the probe arc where the torque is zero,
 * and the arc's jerk there (from the last Newton step): 0; DS_NONE when there is none;
 * EP_INFEASIBLE when the torque is not positive at the start. */
static int switch_time(const ep_dsolver_t *s, const ep_arc_t *arc, double s0, const double *b_c,
                       double s_max, double *s_out, double *j_out)
{
    const double ac = arc->a, jc = arc->j, E = arc->scale;
    const double I = s->I, F = s->F, C = s->C, lam = s->lam;
    double st[4], roots[2], best = 0.0, sw, j = 0.0;
    int n, i, have = 0, it;
    if (b_c ? motion_at_minus(arc, s0, b_c, st) : motion_at(arc, s0, st))
        return EP_INFEASIBLE;
    if (ep_ds_torque(s, st[1], st[2]) <= 0.0)
        return EP_INFEASIBLE; /* no positive torque at the arc start (e.g. C' < 0) */
    if (lam * s_max < DS_TAYLOR_KS) {
        const double v0 = st[1], a0 = st[2], j0 = st[3];
        const double c2 = 0.5 * (I * lam * lam * a0 + F * j0), c1 = I * j0 + F * a0;
        n = ep_real_quadratic_roots(c2, c1, ep_ds_torque(s, v0, a0), roots);
        for (i = 0; i < n; ++i)
            if (!(roots[i] > 0.0))
                roots[i] = (double)NAN; /* dropped below */
    } else {
        const double P = 0.5 * (ac + jc / lam), M = 0.5 * (ac - jc / lam);
        const double vv = arc->v - jc * unscale(E) / (lam * lam);
        const double al1 = P * (I + F / lam), al2 = F * vv + C, al3 = M * (I - F / lam);
        n = ep_log_positive_quadratic_roots(al1, al2, al3, -2.0 * E, roots);
        for (i = 0; i < n; ++i)
            roots[i] = (roots[i] + E) / lam - s0;
    }
    for (i = 0; i < n; ++i) {
        const double c = roots[i];
        if (0.0 < c && c <= s_max * (1 + DS_SWITCH_SLACK) && (!have || c < best)) {
            best = c;
            have = 1;
        }
    }
    if (!have)
        return DS_NONE;
    sw = best;
    for (it = 0; it < DS_SWITCH_NEWTON; ++it) { /* Newton polish on the stable evaluation */
        double d, step;
        if (motion_at(arc, s0 + sw, st))
            return EP_INFEASIBLE;
        j = st[3];
        d = I * st[3] + F * st[2];
        if (d == 0.0)
            break;
        step = ep_ds_torque(s, st[1], st[2]) / d;
        sw -= step;
        if (fabs(step) <= DS_NEWTON_REL * fabs(sw))
            break;
    }
    *s_out = sw;
    *j_out = j;
    return 0;
}

/* DissipSolver.jerk_limited_exit: (s_e, r) and 0, DS_NONE, or EP_INFEASIBLE (a division by
 * lambda = 0, or an overflow in the arc state). */
static int jerk_limited_exit(const ep_dsolver_t *s, const ep_arc_t *probe, double s0, double tm,
                             double *s_e_out, double *r_out)
{
    const double jc = probe->j, E = probe->scale;
    double L, s_e, st[4], roots[2], r = 0.0;
    int n, i, have = 0;
    if (jc >= 0.0)
        return DS_NONE;
    L = log(s->jlim / -jc) + E;
    if (L <= 0.0)
        return DS_NONE;
    if (s->lam == 0.0)
        return EP_INFEASIBLE; /* ZeroDivisionError */
    s_e = (L + log1p(sqrt(-expm1(-2.0 * L)))) / s->lam - s0;
    if (!(0.0 < s_e && s_e < tm))
        return DS_NONE;
    if (motion_at(probe, s0 + s_e, st))
        return EP_INFEASIBLE;
    n = ep_real_quadratic_roots(-0.5 * s->F * s->jlim, s->F * st[2] - s->I * s->jlim,
                                ep_ds_torque(s, st[1], st[2]), roots);
    for (i = 0; i < n; ++i)
        if (roots[i] > 0.0 && (!have || roots[i] < r)) {
            r = roots[i];
            have = 1;
        }
    if (!have)
        return DS_NONE;
    *s_e_out = s_e;
    *r_out = r;
    return 0;
}

/* DissipSolver.arc_to_switch: tpva = (t, p, v, a) at the end, *s_end the arc's length. */
static int arc_to_switch(const ep_dsolver_t *s, ep_arcs_t *arcs, double t, const double centre[5],
                         double s0, const double *b_c, int length_kind, double length,
                         double s_max, double tpva[4], double *s_end_out)
{
    const ep_arc_t probe = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 0.0, s->lam, centre[0],
                                       centre[1], centre[2], centre[3], centre[4]);
    double tm = 0.0, j_m = 0.0, s_exit, ramp = 0.0, sigma, s_end, st[4], p, v, a;
    int rc = switch_time(s, &probe, s0, b_c, s_max, &tm, &j_m);
    if (rc)
        return EP_INFEASIBLE; /* raised, or "torque never reaches zero" */
    s_exit = tm;
    if (j_m < -s->jlim) {
        double se = 0.0, r = 0.0;
        rc = jerk_limited_exit(s, &probe, s0, tm, &se, &r);
        if (rc == EP_INFEASIBLE)
            return EP_INFEASIBLE;
        if (rc == 0) {
            s_exit = se;
            ramp = r;
        }
    }
    /* the coast starts at s_exit + ramp; a negative sigma leaves before that */
    sigma = length_kind == EP_LENGTH_SIGMA ? length : length - (t + s_exit + ramp);
    s_end = s_exit + py_min(sigma + ramp, 0.0);
    ramp = py_min(py_max(ramp + sigma, 0.0), ramp);
    if (s_end < 0.0)
        return EP_INFEASIBLE; /* arc shorter than zero */
    if (arcs && s_end > 0.0)
        ep_arcs_span(arcs, &probe, EMTRAJ_PLAN_ARC_OPTIMAL, t, s0, s_end);
    t += s_end;
    if (state_at(&probe, s0 + s_end, st))
        return EP_INFEASIBLE;
    p = st[0];
    v = st[1];
    a = st[2];
    if (ramp > 0.0) {
        seglist_t segs;
        double e[3];
        segs.n = 0;
        seg_add(&segs, EMTRAJ_PLAN_ARC_JERK_DOWN, ramp, -s->jlim, (double)NAN);
        chain_into(arcs, &segs, t, p, v, a);
        seg_end(&segs, p, v, a, e);
        p = e[0];
        v = e[1];
        a = e[2];
        t += ramp;
    }
    if (sigma > 0.0) {
        push_from_start(arcs, EMTRAJ_PLAN_ARC_COAST, t, sigma, s->mu, p, v, a, -s->mu * a);
        basis_decay_state(s->mu, p, v, a, sigma, st);
        p = st[0];
        v = st[1];
        a = st[2];
        t += sigma;
    }
    tpva[0] = t;
    tpva[1] = p;
    tpva[2] = v;
    tpva[3] = a;
    *s_end_out = s_end;
    return 0;
}

/* ---- prefixes ------------------------------------------------------------------------------ */

/* centre_after: (p_c, v_c, 0, j_c, E); b the basis at (lambda, c, E) (ep_basis: the callers
 * have it already, so it is formed once per arc). */
static void centre_after(double p, double v, double jc, double c, double E, const double b[4],
                         double centre[5])
{
    const double vc = v - jc * b[2];
    centre[0] = p + vc * c + jc * b[3];
    centre[1] = vc;
    centre[2] = 0.0;
    centre[3] = jc;
    centre[4] = E;
}

/* arc_centre: the start's segments, their length t0, the arc's centre and b, the basis at
 * (lambda, c, E) (the arc's start, at -c, is read from it). */
static int arc_centre(const ep_dsolver_t *s, double ts, double c, seglist_t *segs, double *t0,
                      double centre[5], double b[4])
{
    double avp[3], E;
    if (ds_start(s, ts, segs, avp))
        return EP_INFEASIBLE;
    if (c <= 0.0 || avp[0] <= 0.0)
        return EP_INFEASIBLE; /* the arc does not bring the acceleration down to zero */
    E = ep_centre_scale(s->lam, c);
    basis_form(s->lam, c, E, b);
    if (b[1] == 0.0)
        return EP_INFEASIBLE; /* ZeroDivisionError */
    centre_after(avp[2], avp[1], -avp[0] / b[1], c, E, b, centre);
    *t0 = seg_sum(segs);
    return 0;
}

static void set_costate(ep_ds_state_t *out, const double centre[5])
{
    out->ref_v = centre[1];
    out->ref_j = centre[3] * unscale(centre[4]);
    out->has_ref = 1;
}

static void set_tpva(ep_ds_state_t *out, const double tpva[4])
{
    out->t = tpva[0];
    out->p = tpva[1];
    out->v = tpva[2];
    out->a = tpva[3];
}

static int prefix_arc(const ep_dsolver_t *s, const double x[2], int length_kind, double length,
                      ep_arcs_t *arcs, ep_ds_state_t *out)
{
    seglist_t segs;
    double t0 = 0.0, centre[5], b[4], tpva[4], s_end = 0.0;
    dmin_t dm = {0.0, 0};
    if (arc_centre(s, x[0], x[1], &segs, &t0, centre, b))
        return EP_INFEASIBLE;
    chain_into(arcs, &segs, 0.0, 0.0, 0.0, 0.0);
    if (arc_to_switch(s, arcs, t0, centre, -x[1], b, length_kind, length, s->tf - t0, tpva,
                      &s_end))
        return EP_INFEASIBLE;
    set_tpva(out, tpva);
    set_costate(out, centre);
    seg_dmin(&segs, &dm);
    dm_add(&dm, s_end);
    out->dmin = dm.m;
    return 0;
}

/* DissipSolver.braked_entry: (a(-c), j_c, E), and b the basis at (lambda, c, E). */
static void braked_entry(const ep_dsolver_t *s, double c, double *a_e, double *jc, double *E,
                         double b[4])
{
    const double lc = s->lam * c;
    *E = ep_centre_scale(s->lam, c);
    *a_e = lc > 0.0 ? s->jlim * tanh(lc) / s->lam : s->jlim * c;
    basis_form(s->lam, c, *E, b);
    *jc = -s->jlim / b[0];
}

double ep_ds_braked_c(const ep_dsolver_t *s, double a_star, double tb)
{
    const double a_e = py_max(a_star - s->jlim * tb, DS_BRAKED_A_MIN * a_star);
    const double r = s->lam * a_e / s->jlim;
    return r > 0.0 ? atanh(py_min(r, 1.0 - DS_BRAKED_R_GAP)) / s->lam : a_e / s->jlim;
}

static int prefix_braked(const ep_dsolver_t *s, const double x[2], int length_kind, double length,
                         ep_arcs_t *arcs, ep_ds_state_t *out)
{
    const double ts = x[0], c = x[1];
    seglist_t segs;
    double avp[3], a_e, jc, E, b[4], tb, e[3], t0, centre[5], tpva[4], s_end = 0.0;
    dmin_t dm = {0.0, 0};
    if (c <= 0.0)
        return EP_INFEASIBLE; /* the arc does not bring the acceleration down to zero */
    if (ds_start(s, ts, &segs, avp))
        return EP_INFEASIBLE;
    braked_entry(s, c, &a_e, &jc, &E, b);
    tb = (avp[0] - a_e) / s->jlim;
    if (tb < 0.0)
        return EP_INFEASIBLE; /* negative braking ramp */
    seg_add(&segs, EMTRAJ_PLAN_ARC_JERK_DOWN, tb, -s->jlim, (double)NAN);
    seg_end(&segs, 0.0, 0.0, 0.0, e);
    t0 = seg_sum(&segs);
    chain_into(arcs, &segs, 0.0, 0.0, 0.0, 0.0);
    centre_after(e[0], e[1], jc, c, E, b, centre);
    if (arc_to_switch(s, arcs, t0, centre, -c, b, length_kind, length, s->tf - t0, tpva, &s_end))
        return EP_INFEASIBLE;
    set_tpva(out, tpva);
    set_costate(out, centre);
    seg_dmin(&segs, &dm);
    dm_add(&dm, s_end);
    out->dmin = dm.m;
    return 0;
}

static int prefix_cruise(const ep_dsolver_t *s, const double x[2], int length_kind, double length,
                         ep_arcs_t *arcs, ep_ds_state_t *out)
{
    const double ts = x[0], tc = x[1], tf = s->tf, vl = s->vlim, lam = s->lam;
    seglist_t segs;
    double avp[3], a, v, p, t0, h, E, b[4], jm, pe, t, centre[5], tpva[4];
    dmin_t dm = {0.0, 0};
    if (ds_start(s, ts, &segs, avp))
        return EP_INFEASIBLE;
    a = avp[0];
    v = avp[1];
    p = avp[2];
    t0 = seg_sum(&segs);
    if (v >= vl || a <= 0.0)
        return EP_INFEASIBLE; /* start reaches vlim */
    if (lam * (vl - v) >= a)
        return EP_INFEASIBLE; /* tanh(lambda h/2) = lambda (vl - v)/a has no root */
    if (lam > 0) {
        const double r = lam * (vl - v) / a;
        if (!(r < 1.0))
            return EP_INFEASIBLE; /* math domain error of atanh(1) */
        h = 2.0 * atanh(r) / lam;
    } else {
        h = 2.0 * (vl - v) / a;
    }
    E = ep_centre_scale(lam, h);
    basis_form(lam, h, E, b);
    if (b[1] == 0.0)
        return EP_INFEASIBLE; /* ZeroDivisionError */
    jm = -a / b[1];
    /* the arc about its end (a = 0 at vlim), as in arc_centre: stable however stiff */
    pe = p + vl * h + jm * b[3];
    if (arcs) {
        const ep_arc_t probe = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, 0.0, 0.0, lam, pe, vl, 0.0, jm, E);
        chain_into(arcs, &segs, 0.0, 0.0, 0.0, 0.0);
        ep_arcs_span(arcs, &probe, EMTRAJ_PLAN_ARC_OPTIMAL, t0, -h, h);
    }
    if (tc < 0.0)
        return EP_INFEASIBLE; /* negative cruise */
    t = t0 + h;
    if (arcs && tc > 0.0) {
        ep_arc_t cruise = ep_arc_make(EMTRAJ_PLAN_ARC_CRUISE, 0.0, 0.0, 0.0, pe + 0.5 * vl * tc, vl,
                                      0.0, 0.0, 0.0);
        cruise.t0 = t;
        cruise.duration = tc;
        ep_arcs_push(arcs, &cruise);
    }
    t += tc;
    centre[0] = pe + vl * tc; /* the second arc's, where it leaves vlim */
    centre[1] = vl;
    centre[2] = 0.0;
    centre[3] = jm;
    centre[4] = E;
    seg_dmin(&segs, &dm);
    dm_add(&dm, h);
    dm_add(&dm, tc);
    if (isinf(s->jlim) || ep_ds_torque(s, vl, 0.0) == 0.0) {
        /* without a jerk limit the acceleration steps from the cruise onto the coast (zero
         * torque) at once; with F = C = 0 the cruise is a coast itself */
        const double sigma = length_kind == EP_LENGTH_SIGMA ? length : length - t;
        const double p2 = centre[0], a2 = -(s->F * vl + s->C) / s->I;
        double st[4];
        if (sigma < 0.0)
            return EP_INFEASIBLE; /* the coast would start before the cruise ends */
        if (sigma > 0.0)
            push_from_start(arcs, EMTRAJ_PLAN_ARC_COAST, t, sigma, s->mu, p2, vl, a2, -s->mu * a2);
        basis_decay_state(s->mu, p2, vl, a2, sigma, st);
        out->t = t + sigma;
        out->p = st[0];
        out->v = st[1];
        out->a = st[2];
        set_costate(out, centre);
        dm_add(&dm, sigma);
        out->dmin = dm.m;
        return 0;
    }
    {
        double s_end = 0.0;
        if (arc_to_switch(s, arcs, t, centre, 0.0, NULL, length_kind, length, tf - t, tpva,
                          &s_end))
            return EP_INFEASIBLE;
        dm_add(&dm, s_end);
    }
    set_tpva(out, tpva);
    set_costate(out, centre);
    out->dmin = dm.m;
    return 0;
}

EP_FLATTEN int ep_ds_prefix(const ep_dsolver_t *s, int prefix, const double x[2], int length_kind,
                 double length, ep_arcs_t *arcs, ep_ds_state_t *out)
{
    switch (prefix) {
    case EP_PREFIX_ARC:
        return prefix_arc(s, x, length_kind, length, arcs, out);
    case EP_PREFIX_BRAKED:
        return prefix_braked(s, x, length_kind, length, arcs, out);
    case EP_PREFIX_CRUISE:
        return prefix_cruise(s, x, length_kind, length, arcs, out);
    default:
        return EP_INFEASIBLE;
    }
}

/* ---- suffixes ------------------------------------------------------------------------------ */

/* DissipSolver.braking_segments: from the coast's end acceleration a_so over T_b. */
static void braking_segments(const ep_dsolver_t *s, double a_so, double T_b, seglist_t *out)
{
    const double jl = s->jlim, al = s->alim;
    double tb1, tb2, tb3;
    out->n = 0;
    if (isinf(jl)) {
        seg_add(out, EMTRAJ_PLAN_ARC_DECEL, T_b, 0.0, -al);
        return;
    }
    tb1 = 0.5 * (T_b + a_so / jl);
    tb3 = T_b - tb1;
    tb2 = 0.0;
    if (a_so - jl * tb1 < -al) {
        tb1 = (al + a_so) / jl;
        tb3 = s->t1;
        tb2 = T_b - tb1 - tb3;
    }
    seg_add(out, EMTRAJ_PLAN_ARC_JERK_DOWN, tb1, -jl, (double)NAN);
    seg_add(out, EMTRAJ_PLAN_ARC_DECEL, tb2, 0.0, (double)NAN);
    seg_add(out, EMTRAJ_PLAN_ARC_JERK_UP, tb3, jl, (double)NAN);
}

/* suffix_brake from (t, p, v, a): res = (v, p - D) at tf; durations into dm. */
static int suffix_brake(const ep_dsolver_t *s, double t, double p, double v, double a,
                        ep_arcs_t *arcs, double res[3], int *nres, dmin_t *dm)
{
    const double T_b = s->tf - t;
    seglist_t b;
    double e[3];
    if (T_b < 0.0)
        return EP_INFEASIBLE; /* no time left to brake */
    braking_segments(s, a, T_b, &b);
    seg_end(&b, p, v, a, e);
    chain_into(arcs, &b, t, p, v, a);
    res[0] = e[1];
    res[1] = e[0] - s->D;
    *nres = 2;
    seg_dmin(&b, dm);
    return 0;
}

/* DissipSolver.tangent_entry. */
static int tangent_entry(const ep_dsolver_t *s, double v, double a, double a_t, seglist_t *out)
{
    const double jl = s->jlim, al = s->alim;
    double v_t, c, roots[2], lo, u = 0.0, w, dv, tp;
    int n, i, have = 0;
    out->n = 0;
    if (!(isfinite(v) && isfinite(a)))
        return EP_INFEASIBLE; /* no tangent entry to the short-circuit bound */
    v_t = (-a_t - s->C / s->I) / s->mu2;
    if (v_t <= 0.0 || v_t >= v)
        return EP_INFEASIBLE; /* the short-circuit bound cannot be met within jlim */
    c = (a_t - a) / jl;
    lo = py_max(0.0, -c);
    n = ep_real_quadratic_roots(-jl, 2.0 * a, a * c + 0.5 * jl * c * c - (v_t - v), roots);
    for (i = 0; i < n; ++i)
        if (roots[i] >= lo && (!have || roots[i] < u)) {
            u = roots[i];
            have = 1;
        }
    if (have && a - jl * u >= -al) {
        seg_add(out, EMTRAJ_PLAN_ARC_JERK_DOWN, u, -jl, (double)NAN);
        seg_add(out, EMTRAJ_PLAN_ARC_JERK_UP, u + c, jl, (double)NAN);
        return 0;
    }
    if (isinf(al))
        return EP_INFEASIBLE;
    u = (al + a) / jl; /* with the -alim plateau tp */
    w = (a_t + al) / jl;
    dv = a * u - 0.5 * jl * u * u - al * w + 0.5 * jl * w * w;
    tp = (dv - (v_t - v)) / al;
    if (u < 0.0 || w < 0.0 || tp < 0.0)
        return EP_INFEASIBLE;
    seg_add(out, EMTRAJ_PLAN_ARC_JERK_DOWN, u, -jl, (double)NAN);
    seg_add(out, EMTRAJ_PLAN_ARC_DECEL, tp, 0.0, (double)NAN);
    seg_add(out, EMTRAJ_PLAN_ARC_JERK_UP, w, jl, (double)NAN);
    return 0;
}

/* DissipSolver.second_arc_to_stop: res = (v, p - D, t - tf) at the end. */
static int second_arc_to_stop(const ep_dsolver_t *s, double t, double p, double v, double a,
                              const ep_ds_state_t *ref, double T2, ep_arcs_t *arcs,
                              double res[3], int *nres, dmin_t *dm)
{
    const double jl = s->jlim, al = s->alim, lam = s->lam;
    double j2, s_arc = T2, st[4], t_e, e[3];
    seglist_t end;
    if (T2 < 0.0)
        return EP_INFEASIBLE; /* negative second arc */
    /* ref_v NAN: the jerk itself, when no earlier arc fixes the costate ("rise/short") */
    j2 = isnan(ref->ref_v) ? ref->ref_j : lam * lam * (v - ref->ref_v) + ref->ref_j;
    if (isfinite(al)) { /* a = P z + M/z = -alim, z = exp(lambda s); linear for lambda = 0 */
        double hits[2], best = 0.0;
        int n, i, have = 0;
        if (lam * T2 < DS_TAYLOR_KS) {
            n = ep_real_quadratic_roots(0.5 * lam * lam * a, j2, a + al, hits);
        } else {
            const double P = 0.5 * (a + j2 / lam), M = 0.5 * (a - j2 / lam);
            double z[2];
            int nz = ep_real_quadratic_roots(P, al, M, z);
            n = 0;
            for (i = 0; i < nz; ++i)
                if (z[i] > 0.0)
                    hits[n++] = log(z[i]) / lam;
        }
        for (i = 0; i < n; ++i)
            if (0.0 < hits[i] && hits[i] < T2 && (!have || hits[i] < best)) {
                best = hits[i];
                have = 1;
            }
        if (have) {
            int it;
            s_arc = best;
            for (it = 0; it < DS_ALIM_NEWTON; ++it) { /* Newton polish on the exact arc */
                double step;
                if (state_after(lam, p, v, a, j2, s_arc, st))
                    return EP_INFEASIBLE;
                if (st[3] == 0.0)
                    break;
                step = (st[2] + al) / st[3];
                s_arc -= step;
                if (fabs(step) <= DS_NEWTON_REL * s_arc)
                    break;
            }
            s_arc = py_min(s_arc, T2);
        }
    }
    if (state_after(lam, p, v, a, j2, s_arc, st))
        return EP_INFEASIBLE;
    if (s_arc > 0.0)
        push_from_start(arcs, EMTRAJ_PLAN_ARC_OPTIMAL, t, s_arc, lam, p, v, a, j2);
    p = st[0];
    v = st[1];
    a = st[2];
    t += s_arc;
    if (s_arc < T2) {
        seglist_t plateau;
        plateau.n = 0;
        seg_add(&plateau, EMTRAJ_PLAN_ARC_DECEL, T2 - s_arc, 0.0, -al);
        chain_into(arcs, &plateau, t, p, v, a);
        seg_end(&plateau, p, v, a, e);
        p = e[0];
        v = e[1];
        a = e[2];
        t += T2 - s_arc;
    }
    t_e = isfinite(jl) ? -a / jl : 0.0; /* without a jerk limit a steps to 0 at tf */
    if (t_e < 0.0)
        return EP_INFEASIBLE; /* the second arc ends decelerating upwards */
    end.n = 0;
    if (t_e > 0.0)
        seg_add(&end, EMTRAJ_PLAN_ARC_JERK_UP, t_e, jl, (double)NAN);
    chain_into(arcs, &end, t, p, v, a);
    seg_end(&end, p, v, a, e);
    res[0] = e[1];
    res[1] = e[0] - s->D;
    res[2] = t + t_e - s->tf;
    *nres = 3;
    dm_add(dm, t_e);
    return 0;
}

static int suffix_short(const ep_dsolver_t *s, double t, double p, double v, double a,
                        const ep_ds_state_t *ref, double T2, double sigma2, ep_arcs_t *arcs,
                        double res[3], int *nres, dmin_t *dm)
{
    const double jl = s->jlim, al = s->alim;
    const double v_sw = (al - s->C / s->I) / s->mu2; /* below it the short brakes less than alim */
    seglist_t brake;
    double e[3];
    brake.n = 0;
    if (a < ep_ds_a_short(s, v))
        return EP_INFEASIBLE; /* already below the short-circuit deceleration */
    if (isinf(jl)) { /* the acceleration steps: to -alim while the short brakes harder */
        if (v > v_sw)
            seg_add(&brake, EMTRAJ_PLAN_ARC_DECEL, (v - v_sw) / al, 0.0, -al);
    } else { /* -jlim until the acceleration meets -alim or the short-circuit bound */
        double hits[2], t_short = (double)INFINITY, t_alim, a_follow;
        int n, i, have = 0;
        n = ep_real_quadratic_roots(-0.5 * s->mu2 * jl, s->mu2 * a - jl, a - ep_ds_a_short(s, v),
                                    hits);
        for (i = 0; i < n; ++i)
            if (hits[i] >= 0.0 && (!have || hits[i] < t_short)) {
                t_short = hits[i];
                have = 1;
            }
        t_alim = (al + a) / jl;
        if (t_alim < t_short) {
            const double v_plateau = v + a * t_alim - 0.5 * jl * (t_alim * t_alim);
            seg_add(&brake, EMTRAJ_PLAN_ARC_JERK_DOWN, t_alim, -jl, (double)NAN);
            seg_add(&brake, EMTRAJ_PLAN_ARC_DECEL, py_max(v_plateau - v_sw, 0.0) / al, 0.0,
                    (double)NAN);
        } else {
            seg_add(&brake, EMTRAJ_PLAN_ARC_JERK_DOWN, t_short, -jl, (double)NAN);
        }
        a_follow = -jl / s->mu2; /* the short arc's jerk -mu2 a stays within jlim above it */
        seg_end(&brake, p, v, a, e);
        if (ep_ds_a_short(s, e[1]) < a_follow * (1 + DS_FOLLOW_SLACK)) {
            if (tangent_entry(s, v, a, a_follow, &brake))
                return EP_INFEASIBLE;
        }
    }
    chain_into(arcs, &brake, t, p, v, a);
    seg_end(&brake, p, v, a, e);
    p = e[0];
    v = e[1];
    t += seg_sum(&brake);
    a = ep_ds_a_short(s, v);
    if (sigma2 > 0.0) {
        double st[4];
        push_from_start(arcs, EMTRAJ_PLAN_ARC_SHORT, t, sigma2, s->mu2, p, v, a, -s->mu2 * a);
        basis_decay_state(s->mu2, p, v, a, sigma2, st);
        p = st[0];
        v = st[1];
        a = st[2];
        t += sigma2;
    }
    seg_dmin(&brake, dm);
    return second_arc_to_stop(s, t, p, v, a, ref, T2, arcs, res, nres, dm);
}

EP_FLATTEN int ep_ds_suffix(const ep_dsolver_t *s, int suffix, ep_ds_state_t *st, const double *y,
                 double sigma2, ep_arcs_t *arcs, double res[3], int *nres)
{
    dmin_t dm;
    int rc;
    dm.m = st->dmin;
    dm.have = 1;
    switch (suffix) {
    case EP_SUFFIX_BRAKE:
        rc = suffix_brake(s, st->t, st->p, st->v, st->a, arcs, res, nres, &dm);
        break;
    case EP_SUFFIX_SHORT:
        rc = suffix_short(s, st->t, st->p, st->v, st->a, st, y[0], sigma2, arcs, res, nres, &dm);
        break;
    case EP_SUFFIX_ARC2:
        rc = second_arc_to_stop(s, st->t, st->p, st->v, st->a, st, y[0], arcs, res, nres, &dm);
        break;
    default:
        rc = EP_INFEASIBLE;
    }
    st->dmin = dm.m;
    return rc;
}

/* ---- energy and checks ------------------------------------------------------------------ */

/* DissipSolver.driving: torque and speed >= 0 all over an optimal arc. */
static int driving(const ep_dsolver_t *s, const ep_arc_t *arc)
{
    const double I = s->I, F = s->F, k = arc->k, h = 0.5 * arc->duration;
    double pts[5], den, tol, st[4];
    int n = 2, i;
    pts[0] = -h;
    pts[1] = h;
    n += ep_interior_extrema(arc, pts + 2);
    den = I * arc->a * k * k + F * arc->j;
    if (den != 0.0) {
        const double r = -k * (I * arc->j + F * arc->a) / den;
        if (fabs(r) < 1.0 && fabs(atanh(r)) < k * h)
            pts[n++] = atanh(r) / k;
    }
    tol = DS_DRIVING_REL * (I * fabs(arc->a) + F * fabs(arc->v) + fabs(s->C)) + DS_DRIVING_FLOOR;
    for (i = 0; i < n; ++i) {
        basis_arc_state(arc, pts[i], st, 1);
        if (ep_ds_torque(s, st[1], st[2]) < -tol || st[1] < -DS_DRIVING_REL * fabs(arc->v))
            return 0;
    }
    return 1;
}

double ep_ds_energy(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n)
{
    double total = 0.0, rest = 0.0;
    int braking = 0, any_rest = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        const ep_arc_t *arc = &arcs[i];
        const int kind = arc->kind;
        if (kind == EMTRAJ_PLAN_ARC_COAST || kind == EMTRAJ_PLAN_ARC_JERK_DOWN
            || kind == EMTRAJ_PLAN_ARC_DECEL || kind == EMTRAJ_PLAN_ARC_SHORT)
            braking = 1;
        if (arc->duration <= 0.0 || kind == EMTRAJ_PLAN_ARC_COAST || kind == EMTRAJ_PLAN_ARC_SHORT)
            continue;
        if (arc->k == 0.0) {
            total += ep_arc_positive_energy(arc, &s->motor); /* poly_positive_energy */
        } else if (!braking && driving(s, arc)) {
            total += ep_arc_regen_energy(arc, &s->coef);
        } else {
            rest += ep_arc_positive_energy(arc, &s->motor); /* Trajectory.energy(False) */
            any_rest = 1;
        }
    }
    if (any_rest)
        total += rest;
    return total;
}

int ep_ds_peak_ok(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n)
{
    double pv, pa, pj;
    size_t i;
    for (i = 0; i < n; ++i) /* an end state that overflows: Python raises, the member is out */
        if (overflows_at(&arcs[i], 0.5 * arcs[i].duration)
            || overflows_at(&arcs[i], -0.5 * arcs[i].duration))
            return 0;
    ep_peaks(arcs, n, &pv, &pa, &pj);
    return pv <= s->vlim * (1 + DS_PEAK_VA_SLACK) && pj <= s->jlim * (1 + DS_PEAK_J_SLACK)
           && pa <= s->alim * (1 + DS_PEAK_VA_SLACK);
}

double ep_ds_peak_velocity(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n)
{
    double pv, pa, pj;
    (void)s;
    ep_peaks(arcs, n, &pv, &pa, &pj);
    return pv;
}

double ep_ds_braking_cost(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n)
{
    double total = 0.0;
    size_t i = n;
    while (i > 0) { /* the jerk pieces after the last arc or coast, last first */
        const ep_arc_t *arc = &arcs[--i];
        if (arc->kind != EMTRAJ_PLAN_ARC_JERK_DOWN && arc->kind != EMTRAJ_PLAN_ARC_DECEL
            && arc->kind != EMTRAJ_PLAN_ARC_JERK_UP)
            break;
        total += ep_arc_positive_energy(arc, &s->motor); /* k = 0: poly_positive_energy */
    }
    return total;
}

double ep_ds_coast_start(const ep_arc_t *arcs, size_t n)
{
    double t = 0.0;
    size_t i;
    for (i = 0; i < n; ++i) {
        const int kind = arcs[i].kind;
        if (kind == EMTRAJ_PLAN_ARC_COAST || kind == EMTRAJ_PLAN_ARC_JERK_DOWN
            || kind == EMTRAJ_PLAN_ARC_DECEL || kind == EMTRAJ_PLAN_ARC_SHORT)
            return arcs[i].t0;
        t = arcs[i].t0 + arcs[i].duration;
    }
    return t;
}

/* ---- members outside the families ---------------------------------------------------------- */

/* _down_to_zero_torque: segs extended; e = (p, v, a) at zero torque. */
int ep_ds_down_to_zero_torque(const ep_dsolver_t *s, seglist_t *segs, double v, double a,
                              double e[3])
{
    const double jl = s->jlim, al = s->alim;
    double a_hold, f[3];
    seglist_t all;
    if (ep_ds_torque(s, v, a) <= 0.0)
        return EP_INFEASIBLE; /* the ramp never reaches zero torque */
    all = *segs;
    if (isinf(jl)) { /* the step onto the coast */
        seg_end(segs, 0.0, 0.0, 0.0, f);
        if (-(s->F * f[1] + s->C) / s->I >= -al) {
            e[0] = f[0];
            e[1] = f[1];
            e[2] = -(s->F * f[1] + s->C) / s->I;
            return 0;
        }
        a_hold = -al; /* the step to -alim, held below */
    } else {
        double roots[2], r = 0.0;
        int n, i, have = 0;
        n = ep_real_quadratic_roots(-0.5 * s->F * jl, s->F * a - s->I * jl, ep_ds_torque(s, v, a),
                                    roots);
        for (i = 0; i < n; ++i)
            if (roots[i] >= 0.0 && (!have || roots[i] < r)) {
                r = roots[i];
                have = 1;
            }
        if (!have)
            return EP_INFEASIBLE;
        if (a - jl * r >= -al) {
            seg_add(segs, EMTRAJ_PLAN_ARC_JERK_DOWN, r, -jl, (double)NAN);
            seg_end(segs, 0.0, 0.0, 0.0, e);
            return 0;
        }
        seg_add(&all, EMTRAJ_PLAN_ARC_JERK_DOWN, (a + al) / jl, -jl, (double)NAN);
        a_hold = (double)NAN;
    }
    /* the coast would brake harder than alim: hold -alim until the torque is zero at
     * v_c = (I alim - C)/F, where the coast starts */
    seg_end(&all, 0.0, 0.0, 0.0, f);
    if (s->F <= 0.0 || ep_ds_torque(s, f[1], -al) <= 0.0)
        return EP_INFEASIBLE; /* the ramp never reaches zero torque within alim */
    seg_add(&all, EMTRAJ_PLAN_ARC_DECEL, (f[1] - (s->I * al - s->C) / s->F) / al, 0.0, a_hold);
    *segs = all;
    seg_end(segs, 0.0, 0.0, 0.0, e);
    return 0;
}

/* _cruise_start's margin a* - entry lambda (vlim - v*). */
typedef struct {
    const ep_dsolver_t *s;
    double entry;
} margin_ctx_t;

static double cruise_margin(double ts, void *ctx)
{
    const margin_ctx_t *c = (const margin_ctx_t *)ctx;
    seglist_t segs;
    double avp[3];
    if (ds_start(c->s, ts, &segs, avp))
        return (double)NAN;
    return avp[0] - c->entry * c->s->lam * (c->s->vlim - avp[1]);
}

double ep_ds_cruise_start(const ep_dsolver_t *s, double ts0)
{
    margin_ctx_t c;
    double lo, step, root = ts0;
    c.s = s;
    c.entry = 1.0;
    if (cruise_margin(ts0, &c) >= 0.0)
        return ts0; /* it levels off */
    c.entry = DS_CRUISE_ENTRY;
    lo = ts0;
    step = DS_CRUISE_STEP * s->tf;
    while (cruise_margin(lo + step, &c) < 0.0) {
        lo = lo + step;
        step = 2.0 * step;
        if (lo > s->tf)
            return ts0;
    }
    if (ep_brent_root(cruise_margin, &c, lo, lo + step, DS_CRUISE_XTOL * s->tf,
                      DS_BRENT_RTOL_DEFAULT, DS_BRENT_MAXITER, &root))
        return ts0; /* Python's brentq would raise here (never seen) */
    return root;
}

/* ---- the pieces the members outside the families are built from (ramps, hoist) -------------- */

int ep_ds_start_segs(const ep_dsolver_t *s, double ts, seglist_t *segs, double avp[3])
{
    return ds_start(s, ts, segs, avp);
}

int ep_ds_arc_centre(const ep_dsolver_t *s, double ts, double c, seglist_t *segs, double *t0,
                     double centre[5])
{
    double b[4];
    return arc_centre(s, ts, c, segs, t0, centre, b);
}

int ep_ds_arc_to_switch(const ep_dsolver_t *s, ep_arcs_t *arcs, double t, const double centre[5],
                        double s0, int length_kind, double length, double s_max, double tpva[4],
                        double *s_end_out)
{
    return arc_to_switch(s, arcs, t, centre, s0, NULL, length_kind, length, s_max, tpva,
                         s_end_out);
}

int ep_ds_suffix_brake_at(const ep_dsolver_t *s, double t, double p, double v, double a,
                          ep_arcs_t *arcs, double res[3], int *nres, dmin_t *dm)
{
    return suffix_brake(s, t, p, v, a, arcs, res, nres, dm);
}

int ep_ds_suffix_short_at(const ep_dsolver_t *s, double t, double p, double v, double a,
                          const ep_ds_state_t *ref, double T2, double sigma2, ep_arcs_t *arcs,
                          double res[3], int *nres, dmin_t *dm)
{
    return suffix_short(s, t, p, v, a, ref, T2, sigma2, arcs, res, nres, dm);
}
