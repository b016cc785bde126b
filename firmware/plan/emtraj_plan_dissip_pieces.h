/*
 * emtraj_plan_dissip_pieces.h - the dissipative pieces' own helpers (internal to the files of
 * the dissipative planner, not to the rest of firmware/plan): Python's min and max, the running
 * minimum of the piece durations, the constant-jerk segment lists, and the pieces that the
 * members outside the families are built from (emtraj_plan_dissip_ramps.c,
 * emtraj_plan_dissip_hoist.c).
 */
#ifndef EMTRAJ_PLAN_DISSIP_PIECES_H
#define EMTRAJ_PLAN_DISSIP_PIECES_H

#include <math.h>

#include "emtraj_plan_basis.h"
#include "emtraj_plan_dissip.h"

/* brentq's tolerances: scipy's default rtol (4 eps) and maxiter, and the tighter ones of the
 * free fall to vlim (xtol 1e-15 tf, rtol 8.9e-16). */
#define DS_BRENT_RTOL_DEFAULT 8.881784197001252e-16
#define DS_BRENT_MAXITER 100
#define DS_FALL_XTOL 1e-15
#define DS_FALL_RTOL 8.9e-16
/* _ramp_no_coast_guess: the braking piece over this fraction of the time left
 * (dimensionless). */
#define DS_NO_COAST_T_B 0.95

static inline double py_min(double a, double b)
{
    return b < a ? b : a;
}

static inline double py_max(double a, double b)
{
    return b > a ? b : a;
}

/* Python's min over a list built piece by piece. */
typedef struct {
    double m;
    int have;
} dmin_t;

static inline void dm_add(dmin_t *d, double x)
{
    if (!d->have) {
        d->m = x;
        d->have = 1;
    } else if (x < d->m) {
        d->m = x;
    }
}

/* Constant-jerk segment lists (at most 8 pieces: a start, an acceleration, a cruise, a ramp
 * down and a hold). */
#define DS_MAX_SEGS 8
typedef struct {
    ep_seg_t s[DS_MAX_SEGS];
    size_t n;
} seglist_t;

static inline void seg_add(seglist_t *l, int kind, double duration, double jerk, double a_jump)
{
    if (l->n < DS_MAX_SEGS) {
        l->s[l->n].kind = kind;
        l->s[l->n].duration = duration;
        l->s[l->n].jerk = jerk;
        l->s[l->n].a_jump = a_jump;
        l->n++;
    }
}

static inline double seg_sum(const seglist_t *l)
{
    double t = 0.0;
    size_t i;
    for (i = 0; i < l->n; ++i)
        t += l->s[i].duration;
    return t;
}

static inline void seg_dmin(const seglist_t *l, dmin_t *d)
{
    size_t i;
    for (i = 0; i < l->n; ++i)
        dm_add(d, l->s[i].duration);
}

static inline void seg_end(const seglist_t *l, double p, double v, double a, double out[3])
{
    basis_chain_end(l->s, l->n, p, v, a, out);
}

static inline void push_from_start(ep_arcs_t *sink, int kind, double t0, double duration, double k,
                                   double p, double v, double a, double j)
{
    if (sink) {
        const ep_arc_t arc = ep_arc_from_start(kind, t0, duration, k, p, v, a, j);
        ep_arcs_push(sink, &arc);
    }
}

static inline void chain_into(ep_arcs_t *sink, const seglist_t *l, double t0, double p, double v,
                              double a)
{
    ep_arcs_chain(sink, l->s, l->n, t0, p, v, a);
}

/* ds_start, arc_centre, arc_to_switch, suffix_brake and suffix_short of the pieces (their
 * comments in emtraj_plan_dissip_pieces.c), for the members built from them, and
 * _down_to_zero_torque: segs extended, e = (p, v, a) at zero torque. */
int ep_ds_start_segs(const ep_dsolver_t *s, double ts, seglist_t *segs, double avp[3]);
int ep_ds_arc_centre(const ep_dsolver_t *s, double ts, double c, seglist_t *segs, double *t0,
                     double centre[5]);
int ep_ds_arc_to_switch(const ep_dsolver_t *s, ep_arcs_t *arcs, double t, const double centre[5],
                        double s0, int length_kind, double length, double s_max, double tpva[4],
                        double *s_end_out);
int ep_ds_suffix_brake_at(const ep_dsolver_t *s, double t, double p, double v, double a,
                          ep_arcs_t *arcs, double res[3], int *nres, dmin_t *dm);
int ep_ds_suffix_short_at(const ep_dsolver_t *s, double t, double p, double v, double a,
                          const ep_ds_state_t *ref, double T2, double sigma2, ep_arcs_t *arcs,
                          double res[3], int *nres, dmin_t *dm);
int ep_ds_down_to_zero_torque(const ep_dsolver_t *s, seglist_t *segs, double v, double a,
                              double e[3]);

#endif /* EMTRAJ_PLAN_DISSIP_PIECES_H */
