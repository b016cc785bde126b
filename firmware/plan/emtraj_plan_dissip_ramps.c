/*
 * emtraj_plan_dissip_ramps.c - the members whose entry to the coast is a jerk ramp (or, without
 * a jerk limit, a step) instead of an optimal arc (the C twin of
 * host/emtraj/planners/dissipative/ramps.py): "ramp/brake", "ramp-cruise/brake" (at vlim, or at
 * a free cruise speed on stiff axes) and their "step" forms, their builders and searches.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip_search.h"

/* _ramp_coast_brake. */
static int ramp_coast_brake(const ep_dsolver_t *s, seglist_t *segs, double v, double a,
                            double T_b, ep_arcs_t *arcs, double res[3], int *nres, double *dmin)
{
    double e[3], t, sigma, st[4];
    dmin_t dm = {0.0, 0};
    if (ep_ds_down_to_zero_torque(s, segs, v, a, e))
        return EP_INFEASIBLE;
    t = seg_sum(segs);
    sigma = s->tf - T_b - t;
    if (sigma < 0.0)
        return EP_INFEASIBLE; /* no room for the coast */
    if (arcs) {
        chain_into(arcs, segs, 0.0, 0.0, 0.0, 0.0);
        push_from_start(arcs, EMTRAJ_PLAN_ARC_COAST, t, sigma, s->mu, e[0], e[1], e[2],
                        -s->mu * e[2]);
    }
    basis_decay_state(s->mu, e[0], e[1], e[2], sigma, st);
    seg_dmin(segs, &dm);
    if (ep_ds_suffix_brake_at(s, t + sigma, st[0], st[1], st[2], arcs, res, nres, &dm))
        return EP_INFEASIBLE;
    *dmin = dm.m;
    return 0;
}

int ep_ds_build_ramp(const ep_dsolver_t *s, const void *ctx, const double *z, ep_arcs_t *arcs,
                     double res[3], int *nres, double *dmin)
{
    seglist_t segs;
    double avp[3];
    (void)ctx;
    if (ep_ds_start_segs(s, z[0], &segs, avp))
        return EP_INFEASIBLE;
    return ramp_coast_brake(s, &segs, avp[1], avp[0], z[1], arcs, res, nres, dmin);
}

int ep_ds_build_accel_cruise(const ep_dsolver_t *s, const void *ctx, const double *z,
                             ep_arcs_t *arcs, double res[3], int *nres, double *dmin)
{
    const double V = *(const double *)ctx, tc = z[0], T_b = z[1];
    double tj, tp, e[3];
    seglist_t segs;
    segs.n = 0;
    ep_accel_ramps(V, s->alim, s->jlim, &tj, &tp);
    if (tc < 0.0)
        return EP_INFEASIBLE; /* negative cruise */
    if (isinf(s->jlim)) { /* steps of the acceleration (no zero-length ramps: 0 x inf jerk) */
        seg_add(&segs, EMTRAJ_PLAN_ARC_ACCEL, tp, 0.0, s->alim);
        seg_add(&segs, EMTRAJ_PLAN_ARC_CRUISE, tc, 0.0, 0.0);
    } else {
        seg_add(&segs, EMTRAJ_PLAN_ARC_JERK_UP, tj, s->jlim, (double)NAN);
        seg_add(&segs, EMTRAJ_PLAN_ARC_ACCEL, tp, 0.0, (double)NAN);
        seg_add(&segs, EMTRAJ_PLAN_ARC_JERK_DOWN, tj, -s->jlim, (double)NAN);
        seg_add(&segs, EMTRAJ_PLAN_ARC_CRUISE, tc, 0.0, (double)NAN);
    }
    seg_end(&segs, 0.0, 0.0, 0.0, e);
    return ramp_coast_brake(s, &segs, e[1], e[2], T_b, arcs, res, nres, dmin);
}

int ep_ds_ramp_no_coast_guess(const ep_dsolver_t *s, double ts, double guess[2])
{
    seglist_t segs;
    double avp[3], e[3], T_b;
    if (ep_ds_start_segs(s, ts, &segs, avp)
        || ep_ds_down_to_zero_torque(s, &segs, avp[1], avp[0], e))
        return 0;
    T_b = DS_NO_COAST_T_B * (s->tf - seg_sum(&segs));
    if (!(T_b > 0.0))
        return 0;
    guess[0] = ts;
    guess[1] = T_b;
    return 1;
}

/* _ramp_members: "ramp/brake" ("step/brake") from (t*, T_b), or to vlim "ramp-cruise/brake"
 * ("step-cruise/brake") from (tc, T_b). */
void ep_ramp_members(cands_t *C, const ep_dsolver_t *s, const double (*guesses)[2],
                     size_t ng, int to_vlim, ep_arcs_t *sink)
{
    const char *name = isinf(s->jlim) ? (to_vlim ? "step-cruise/brake" : "step/brake")
                                      : (to_vlim ? "ramp-cruise/brake" : "ramp/brake");
    if (to_vlim)
        ep_isolated_member(C, s, ep_ds_build_accel_cruise, &s->vlim, 1, guesses, ng, name, sink);
    else
        ep_isolated_member(C, s, ep_ds_build_ramp, NULL, 0, guesses, ng, name, sink);
}

/* _ramp_cruise_member's guesses at the cruise speed V. */
static size_t ramp_cruise_guesses(const ep_dsolver_t *s, const void *gctx, double V,
                                  double (*out)[3])
{
    const double t_a = ep_accel_phase_time(V, s->alim, s->jlim);
    const double room = py_max(s->tf - 2.0 * t_a, 0.0);
    (void)gctx;
    out[0][0] = 0.95 * room;
    out[0][1] = 0.5 * t_a;
    out[1][0] = 0.85 * room;
    out[1][1] = 0.5 * t_a;
    out[2][0] = 0.7 * room;
    out[2][1] = t_a;
    out[0][2] = out[1][2] = out[2][2] = 0.0;
    return 3;
}

void ep_ramp_cruise_member(cands_t *C, const ep_dsolver_t *s, free_t *m, ep_arcs_t *sink)
{
    const double tf = s->tf, jl = s->jlim;
    double v_lo, v_hi, v_ds, tj, tp, ta, anchors[4];
    size_t na = 0, i;
    static const double F[4] = {1.05, 1.02, 1.1, 1.2};
    if (isinf(jl) || isinf(s->alim) || s->lam * s->t1 <= STIFF_CORNERS)
        return;
    v_lo = s->D / tf;
    v_hi = py_min(s->vlim, 3.0 * s->D / tf);
    ep_double_s_phases(&s->limits, s->D, tf, &v_ds, &tj, &tp, &ta);
    for (i = 0; i < 4; ++i) {
        const double V = F[i] * v_ds;
        if (v_lo < V && V < v_hi)
            anchors[na++] = V;
    }
    ep_free_init(m, s, ep_ds_build_accel_cruise, 2, 1, ramp_cruise_guesses, NULL, sink);
    ep_free_length_member(C, m, anchors, na, v_lo, v_hi, v_hi, "ramp-cruise/brake");
}
