/*
 * emtraj_plan_dissip_hoist.c - the members of a move in which gravity does the work (C' < 0 in
 * the move frame: a hoist lowering its load; the C twin of
 * host/emtraj/planners/dissipative/hoist.py): "rise/brake", "driven-rise/brake",
 * "driven-arc-rise/brake" and "rise/short" (with a cruise, with none, at vlim), their builders
 * and the search of "rise/short".
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip_search.h"

/* _fall_and_level: the coast for sigma from (t, p, v, a), then -jlim (a step) to a = 0;
 * tpv = (t, p, v) at the end, the pieces' durations into dm. */
static void fall_and_level(const ep_dsolver_t *s, double t, double p, double v, double a,
                           double sigma, ep_arcs_t *arcs, double tpv[3], dmin_t *dm)
{
    const double jl = s->jlim;
    double st[4], e[3];
    seglist_t down;
    if (arcs && sigma > 0.0)
        push_from_start(arcs, EMTRAJ_PLAN_ARC_COAST, t, sigma, s->mu, p, v, a, -s->mu * a);
    basis_decay_state(s->mu, p, v, a, sigma, st);
    t += sigma;
    down.n = 0;
    if (isfinite(jl))
        seg_add(&down, EMTRAJ_PLAN_ARC_JERK_DOWN, st[2] / jl, -jl, (double)NAN);
    else
        seg_add(&down, EMTRAJ_PLAN_ARC_CRUISE, 0.0, 0.0, 0.0);
    chain_into(arcs, &down, t, st[0], st[1], st[2]);
    seg_end(&down, st[0], st[1], st[2], e);
    tpv[0] = t + seg_sum(&down);
    tpv[1] = e[0];
    tpv[2] = e[1];
    seg_dmin(&down, dm);
}

/* _rise: the hoist lowering's start; tpv = (t, p, v) before the cruise. */
static int rise(const ep_dsolver_t *s, double sigma, ep_arcs_t *arcs, double tpv[3], dmin_t *dm)
{
    const double jl = s->jlim, a_c = -s->C / s->I; /* the coast's acceleration at rest */
    seglist_t up;
    double e[3];
    if (sigma < 0.0)
        return EP_INFEASIBLE; /* negative coast */
    up.n = 0;
    if (a_c >= s->alim) {
        if (isfinite(jl)) {
            seg_add(&up, EMTRAJ_PLAN_ARC_JERK_UP, s->t1, jl, (double)NAN);
            seg_add(&up, EMTRAJ_PLAN_ARC_ACCEL, sigma, 0.0, (double)NAN);
        } else {
            seg_add(&up, EMTRAJ_PLAN_ARC_ACCEL, sigma, 0.0, s->alim);
        }
        seg_end(&up, 0.0, 0.0, 0.0, e);
        chain_into(arcs, &up, 0.0, 0.0, 0.0, 0.0);
        seg_dmin(&up, dm);
        fall_and_level(s, seg_sum(&up), e[0], e[1], e[2], 0.0, arcs, tpv, dm);
        return 0;
    }
    if (isfinite(jl)) {
        double roots[2], r = 0.0;
        int n, i, have = 0;
        n = ep_real_quadratic_roots(0.5 * s->F * jl, s->I * jl, s->C, roots);
        for (i = 0; i < n; ++i)
            if (roots[i] > 0.0 && (!have || roots[i] < r)) {
                r = roots[i];
                have = 1;
            }
        if (!have)
            return EP_INFEASIBLE; /* the rise never reaches zero torque */
        seg_add(&up, EMTRAJ_PLAN_ARC_JERK_UP, r, jl, (double)NAN);
    } else {
        seg_add(&up, EMTRAJ_PLAN_ARC_ACCEL, 0.0, 0.0, a_c);
    }
    seg_end(&up, 0.0, 0.0, 0.0, e);
    chain_into(arcs, &up, 0.0, 0.0, 0.0, 0.0);
    seg_dmin(&up, dm);
    fall_and_level(s, seg_sum(&up), e[0], e[1], e[2], sigma, arcs, tpv, dm);
    return 0;
}

/* _cruise_then_brake. */
static int cruise_then_brake(const ep_dsolver_t *s, double t, double p, double v, double T_b,
                             ep_arcs_t *arcs, double res[3], int *nres, dmin_t *dm)
{
    const double tc = s->tf - T_b - t;
    seglist_t cruise;
    double e[3];
    if (tc < 0.0)
        return EP_INFEASIBLE; /* no room for the cruise */
    cruise.n = 0;
    seg_add(&cruise, EMTRAJ_PLAN_ARC_CRUISE, tc, 0.0, 0.0);
    chain_into(arcs, &cruise, t, p, v, 0.0);
    seg_end(&cruise, p, v, 0.0, e);
    dm_add(dm, tc);
    return ep_ds_suffix_brake_at(s, s->tf - T_b, e[0], e[1], e[2], arcs, res, nres, dm);
}

int ep_ds_build_rise(const ep_dsolver_t *s, const void *ctx, const double *z, ep_arcs_t *arcs,
                     double res[3], int *nres, double *dmin)
{
    double tpv[3];
    dmin_t dm = {0.0, 0};
    (void)ctx;
    if (z[1] < 0.0)
        return EP_INFEASIBLE; /* negative braking */
    if (rise(s, z[0], arcs, tpv, &dm))
        return EP_INFEASIBLE;
    if (cruise_then_brake(s, tpv[0], tpv[1], tpv[2], z[1], arcs, res, nres, &dm))
        return EP_INFEASIBLE;
    *dmin = dm.m;
    return 0;
}

/* _fall_to_vlim_then_brake's speed at the end of the ramp down after a coast of sigma,
 * minus vlim. */
typedef struct {
    const ep_dsolver_t *s;
    double p, v, a;
} fall_ctx_t;

static double short_of_vlim(double sigma, void *ctx)
{
    const fall_ctx_t *c = (const fall_ctx_t *)ctx;
    const ep_dsolver_t *s = c->s;
    double st[4];
    basis_decay_state(s->mu, c->p, c->v, c->a, sigma, st);
    return st[1] + (isfinite(s->jlim) ? 0.5 * st[2] * st[2] / s->jlim : 0.0) - s->vlim;
}

static int fall_to_vlim_then_brake(const ep_dsolver_t *s, double t, double p, double v,
                                   double a, double T_b, ep_arcs_t *arcs, double res[3],
                                   int *nres, dmin_t *dm)
{
    fall_ctx_t c;
    double room, sigma = 0.0, tpv[3];
    dmin_t dd = {0.0, 0};
    if (a <= 0.0)
        return EP_INFEASIBLE; /* the free fall does not gain speed */
    c.s = s;
    c.p = p;
    c.v = v;
    c.a = a;
    room = s->tf - T_b - t;
    if (room <= 0.0 || short_of_vlim(0.0, &c) > 0.0 || short_of_vlim(room, &c) < 0.0)
        return EP_INFEASIBLE; /* the free fall does not reach vlim in time */
    if (ep_brent_root(short_of_vlim, &c, 0.0, room, DS_FALL_XTOL * s->tf, DS_FALL_RTOL,
                      DS_BRENT_MAXITER, &sigma))
        return EP_INFEASIBLE;
    fall_and_level(s, t, p, v, a, sigma, arcs, tpv, &dd);
    /* Python's list: the ramp down, sigma, then the cruise and braking */
    dm_add(dm, dd.m);
    dm_add(dm, sigma);
    return cruise_then_brake(s, tpv[0], tpv[1], tpv[2], T_b, arcs, res, nres, dm);
}

int ep_ds_build_driven_rise(const ep_dsolver_t *s, const void *ctx, const double *z,
                            ep_arcs_t *arcs, double res[3], int *nres, double *dmin)
{
    seglist_t segs;
    double avp[3], e[3];
    dmin_t dm = {0.0, 0};
    (void)ctx;
    if (z[1] < 0.0)
        return EP_INFEASIBLE; /* negative braking */
    if (ep_ds_start_segs(s, z[0], &segs, avp)
        || ep_ds_down_to_zero_torque(s, &segs, avp[1], avp[0], e))
        return EP_INFEASIBLE;
    chain_into(arcs, &segs, 0.0, 0.0, 0.0, 0.0);
    seg_dmin(&segs, &dm);
    if (fall_to_vlim_then_brake(s, seg_sum(&segs), e[0], e[1], e[2], z[1], arcs, res, nres, &dm))
        return EP_INFEASIBLE;
    *dmin = dm.m;
    return 0;
}

int ep_ds_build_driven_arc_rise(const ep_dsolver_t *s, const void *ctx, const double *z,
                                ep_arcs_t *arcs, double res[3], int *nres, double *dmin)
{
    const double c = *(const double *)ctx;
    seglist_t segs;
    double t0 = 0.0, centre[5], tpva[4], s_end = 0.0;
    dmin_t dm = {0.0, 0};
    if (z[1] < 0.0)
        return EP_INFEASIBLE; /* negative braking */
    if (ep_ds_arc_centre(s, z[0], c, &segs, &t0, centre))
        return EP_INFEASIBLE;
    chain_into(arcs, &segs, 0.0, 0.0, 0.0, 0.0);
    if (ep_ds_arc_to_switch(s, arcs, t0, centre, -c, EP_LENGTH_SIGMA, 0.0, s->tf - t0, tpva,
                            &s_end))
        return EP_INFEASIBLE;
    seg_dmin(&segs, &dm);
    dm_add(&dm, s_end);
    if (fall_to_vlim_then_brake(s, tpva[0], tpva[1], tpva[2], tpva[3], z[1], arcs, res, nres,
                                &dm))
        return EP_INFEASIBLE;
    *dmin = dm.m;
    return 0;
}

int ep_ds_build_rise_short(const ep_dsolver_t *s, const void *ctx, const double *z,
                           ep_arcs_t *arcs, double res[3], int *nres, double *dmin)
{
    const ep_ds_rise_short_t *m = (const ep_ds_rise_short_t *)ctx;
    double sigma, tc, sigma2, j2, tpv[3], e[3];
    seglist_t segs;
    ep_ds_state_t ref;
    dmin_t dm = {0.0, 0};
    if (m->mode == EP_RISE_SHORT_CRUISE) {
        sigma = z[0];
        tc = z[1];
        j2 = z[2];
        sigma2 = m->ride;
    } else if (m->mode == EP_RISE_SHORT_NO_CRUISE) {
        sigma = z[0];
        sigma2 = z[1];
        j2 = z[2];
        tc = 0.0;
    } else {
        tc = z[0];
        sigma2 = z[1];
        j2 = z[2];
        sigma = m->sigma_v;
    }
    if (tc < 0.0 || sigma2 < 0.0)
        return EP_INFEASIBLE; /* negative cruise or ride */
    if (rise(s, sigma, arcs, tpv, &dm))
        return EP_INFEASIBLE;
    segs.n = 0;
    seg_add(&segs, EMTRAJ_PLAN_ARC_CRUISE, tc, 0.0, 0.0);
    chain_into(arcs, &segs, tpv[0], tpv[1], tpv[2], 0.0);
    seg_end(&segs, tpv[1], tpv[2], 0.0, e);
    dm_add(&dm, tc);
    dm_add(&dm, sigma2);
    memset(&ref, 0, sizeof ref);
    ref.ref_v = (double)NAN; /* (None, j2): the jerk itself */
    ref.ref_j = j2;
    ref.has_ref = 1;
    if (ep_ds_suffix_short_at(s, tpv[0] + tc, e[0], e[1], e[2], &ref, m->T2, sigma2, arcs, res,
                              nres, &dm))
        return EP_INFEASIBLE;
    *dmin = dm.m;
    return 0;
}

/* _rise_short_member "at vlim": the end speed of _rise minus vlim (NAN where _rise raises,
 * which stops the root search as Python's exception does). */
typedef struct {
    const ep_dsolver_t *s;
} rise_ctx_t;

static double rise_over_vlim(double sigma, void *ctx)
{
    const ep_dsolver_t *s = ((const rise_ctx_t *)ctx)->s;
    double tpv[3];
    dmin_t dm = {0.0, 0};
    if (rise(s, sigma, NULL, tpv, &dm))
        return (double)NAN;
    return tpv[2] - s->vlim;
}

int ep_ds_rise_sigma_at_vlim(const ep_dsolver_t *s, double *sigma_v)
{
    rise_ctx_t c;
    double lo, hi;
    if (isinf(s->vlim))
        return 1;
    c.s = s;
    lo = rise_over_vlim(0.0, &c);
    if (isnan(lo) || lo >= 0.0)
        return 1;
    hi = rise_over_vlim(s->tf, &c);
    if (isnan(hi) || hi <= 0.0)
        return 1;
    return ep_brent_root(rise_over_vlim, &c, 0.0, s->tf, DS_FALL_XTOL * s->tf, DS_FALL_RTOL,
                         DS_BRENT_MAXITER, sigma_v)
               ? 1
               : 0;
}

/* _rise_short_member's guesses at T2: (a0, a1, -2 v0/T2^2) for each row. */
static size_t rise_short_guesses(const ep_dsolver_t *s, const void *gctx, double T2,
                                 double (*out)[3])
{
    const rise_guesses_t *g = (const rise_guesses_t *)gctx;
    size_t i;
    (void)s;
    for (i = 0; i < g->n; ++i) {
        out[i][0] = g->g[i][0];
        out[i][1] = g->g[i][1];
        out[i][2] = -2.0 * g->v0 / (T2 * T2);
    }
    return g->n;
}

/* _rise_short_member in one mode. */
void ep_rise_short_member(cands_t *C, const ep_dsolver_t *s, free_t *m,
                          const rise_guesses_t *g, int mode, ep_arcs_t *sink)
{
    const double tf = s->tf;
    double tries[7], t_stop;
    size_t nt = 0, i;
    static const double F[3] = {1.02, 1.1, 1.3};
    const char *name = mode == EP_RISE_SHORT_CRUISE ? "rise/short"
                       : mode == EP_RISE_SHORT_NO_CRUISE ? "rise/short (no cruise)"
                                                         : "rise/short (at vlim)";
    ep_free_init(m, s, ep_ds_build_rise_short, 3, 2, rise_short_guesses, g, sink);
    m->scale_j2 = 1;
    m->rs.mode = mode;
    m->rs.ride = py_min(SHORT_RIDE / s->mu2, 0.2 * tf);
    m->rs.sigma_v = 0.0;
    if (mode == EP_RISE_SHORT_AT_VLIM && ep_ds_rise_sigma_at_vlim(s, &m->rs.sigma_v))
        return;
    t_stop = -s->C / (s->I * s->mu2) / s->alim + s->t1;
    tries[nt++] = 0.01 * tf;
    tries[nt++] = 0.003 * tf;
    tries[nt++] = 0.03 * tf;
    tries[nt++] = 0.1 * tf;
    for (i = 0; i < 3; ++i)
        if (0.0 < F[i] * t_stop && F[i] * t_stop < 0.5 * tf)
            tries[nt++] = F[i] * t_stop;
    ep_free_length_member(C, m, tries, nt, 0.0, 0.5 * tf, tf, name);
}
