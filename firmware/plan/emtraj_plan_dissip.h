/*
 * emtraj_plan_dissip.h - the dissipative planner's building blocks (internal to firmware/plan).
 *
 * The C twin of host/emtraj/planners/dissipative's geometry and numerics:
 *
 *   emtraj_plan_hybr.c           the root finder and minimiser of the members (Powell's hybrid
 *                                method for the member unknowns, Powell's bounded direction-set
 *                                search; Brent's are in emtraj_plan_num.c);
 *   emtraj_plan_dissip_pieces.c  the geometry: DissipSolver's start, switch time, prefixes,
 *                                suffixes, energy and checks (the builders of the members outside
 *                                the families are in emtraj_plan_dissip_ramps.c and _hoist.c):
 *                                given the unknowns and the free lengths, a member's arcs and its
 *                                end-condition residuals;
 *   emtraj_plan_dissip.c         the entry, ep_plan_dissipative; the search behind it is split
 *                                as the Python package is (emtraj_plan_dissip_search.h).
 *
 * Conventions.  Everything is in the move frame.  A Python `_Infeasible` (or a numeric error:
 * math domain, overflow, division by zero) is a nonzero return (EP_INFEASIBLE) and, where the
 * caller collects reasons, a short text; a NaN or infinite intermediate counts as infeasible
 * wherever Python would have raised.  Arc lists are ep_arcs_t sinks; a NULL sink means "no
 * arcs wanted" (Python's arcs=None).  Python's durations lists, whose minimum is checked
 * against -1e-12 tf, are kept as a running minimum (dmin).
 */
#ifndef EMTRAJ_PLAN_DISSIP_H
#define EMTRAJ_PLAN_DISSIP_H

#include <stddef.h>

#include "emtraj_plan_internal.h"

#define EP_INFEASIBLE 1

/* ---- arc sinks ------------------------------------------------------------------------------ */

/* A fixed-capacity arc list; overflow set (and the arc dropped) when full. */
typedef struct {
    ep_arc_t *a;
    size_t n, cap;
    int overflow;
} ep_arcs_t;

/* Append (no-op for a NULL sink). */
void ep_arcs_push(ep_arcs_t *sink, const ep_arc_t *arc);
/* chain_arcs into a sink (zero-length segments dropped), from (t0, p, v, a). */
void ep_arcs_chain(ep_arcs_t *sink, const ep_seg_t *segs, size_t n, double t0, double p, double v,
                   double a);
/* Arc.span of a probe arc into a sink (pieces of k d <= 2 EP_ENERGY_MAX_KH). */
void ep_arcs_span(ep_arcs_t *sink, const ep_arc_t *probe, int kind, double t0, double s0,
                  double duration);

/* ---- the regenerative solution the dissipative planner starts from ------------------------- */

/* regen.py's solution dict, as `_families` and `start_guess` read it. */
typedef struct {
    char structure[4]; /* "A", "A+v", "B", "B+v" */
    double ts;         /* s */
    double h;          /* s */
    double jm;         /* rad/s^3 (times e^{scale}) */
    double scale;      /* E */
    double cruise;     /* s */
    double a_entry;    /* rad/s^2, NAN when the solution has none */
    double pieces[4];  /* s: ta, tp, tb, td of a braked entry (B, B+v) */
} ep_regen_sol_t;

/* RegenSolver.start_state / start_segments (emtraj_plan_regen.c): the constrained start of
 * length ts under (jlim, alim): its end state (a, v, p), and its segments (returns 1 or 2). */
void ep_regen_start_state(double jlim, double alim, double ts, double avp[3]);
size_t ep_regen_start_segments(double jlim, double alim, double ts, ep_seg_t segs[2]);
/* ep_plan_regenerative, and (sol, or NULL) the solution it planned. */
int ep_plan_regenerative_sol(const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                             double D, double tf, ep_out_t *out, ep_regen_sol_t *sol,
                             char *reason, size_t cap);

/* ---- the solver (DissipSolver) ------------------------------------------------------------- */

typedef struct {
    emtraj_plan_motor_t motor;  /* move frame */
    emtraj_plan_limits_t limits;
    ep_coef_t coef;
    double D, tf;               /* rad, s */
    double lam;                 /* 1/s, sqrt(Q/R) */
    double I, F, C;             /* kg m^2, N m s/rad, N m (C of the move frame) */
    double mu;                  /* 1/s, F/I: the coast's rate */
    double mu2;                 /* 1/s, (F + kt^2/Ra)/I: the shorted motor's rate */
    double vlim, alim, jlim;    /* rad/s, rad/s^2, rad/s^3 (INFINITY: none) */
    double t1;                  /* s, alim/jlim (0 without a jerk limit) */
    double a_ref;               /* rad/s^2, start acceleration scale without both limits */
} ep_dsolver_t;

void ep_dsolver_init(ep_dsolver_t *s, const emtraj_plan_motor_t *m_frame,
                     const emtraj_plan_limits_t *lim, double D, double tf);
/* DissipSolver.start_guess (sets s->a_ref as Python does). */
double ep_ds_start_guess(ep_dsolver_t *s, const ep_regen_sol_t *regen);
/* DissipSolver.start: segments (at most 2) and the end state (a, v, p) for ts.  Without a
 * jerk limit and ts < 0 (or no acceleration limit) a is ref e^{10 ts/tf}, +inf where Python's
 * math.exp overflows and raises (the pieces below then return EP_INFEASIBLE). */
void ep_ds_start(const ep_dsolver_t *s, double ts, ep_seg_t segs[2], size_t *nseg, double avp[3]);
double ep_ds_torque(const ep_dsolver_t *s, double v, double a);
double ep_ds_a_short(const ep_dsolver_t *s, double v);
/* DissipSolver.brakes_past_rest: nonzero when the braking piece over T_b (s) would stop a start
 * at vlim with a = 0 before tf, so that no cruise member ends in it (speed change dv(a, T_b)
 * nondecreasing in a; the member starts it at v <= vlim, a <= 0). */
int ep_ds_brakes_past_rest(const ep_dsolver_t *s, double T_b);
/* DissipSolver.braked_c (a guess). */
double ep_ds_braked_c(const ep_dsolver_t *s, double a_star, double tb);

/* A member's state after its prefix: where it is, what it has cost in time, and the costate
 * (v_ref, j_ref) of its arc (has_ref = 0: none; ref_v NAN with has_ref: the jerk j_ref itself,
 * Python's (None, j2)). */
typedef struct {
    double t, p, v, a; /* s, rad, rad/s, rad/s^2 */
    double ref_v, ref_j;
    int has_ref;
    double dmin;       /* s, the shortest piece so far */
} ep_ds_state_t;

/* The free length of a prefix (Python's `length`): a coast of sigma, or the coast ends at t_b. */
#define EP_LENGTH_SIGMA 0
#define EP_LENGTH_BRAKE 1

#define EP_PREFIX_ARC 0
#define EP_PREFIX_BRAKED 1
#define EP_PREFIX_CRUISE 2
#define EP_SUFFIX_BRAKE 0
#define EP_SUFFIX_SHORT 1
#define EP_SUFFIX_ARC2 2

/* prefix_arc / prefix_braked / prefix_cruise: x = (t*, c) or (t*, tc). */
int ep_ds_prefix(const ep_dsolver_t *s, int prefix, const double x[2], int length_kind,
                 double length, ep_arcs_t *arcs, ep_ds_state_t *out);
/* suffix_brake / suffix_short / suffix_arc2 from the prefix state: y the suffix's unknowns
 * (T2 for short and arc2), sigma2 the zero-voltage ride.  Writes the residuals (v, p[, t]) at
 * tf to res, their count to *nres, and lowers out->dmin. */
int ep_ds_suffix(const ep_dsolver_t *s, int suffix, ep_ds_state_t *st, const double *y,
                 double sigma2, ep_arcs_t *arcs, double res[3], int *nres);

/* DissipSolver.energy (the integral of max(P, 0) of a member, by pieces) and peak_ok (0 also
 * where an arc's end state overflows: Python's peaks raise there, and the member is out). */
double ep_ds_energy(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n);
int ep_ds_peak_ok(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n);
/* _peak_velocity, _braking_cost, _coast_start. */
double ep_ds_peak_velocity(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n);
double ep_ds_braking_cost(const ep_dsolver_t *s, const ep_arc_t *arcs, size_t n);
double ep_ds_coast_start(const ep_arc_t *arcs, size_t n);

/* ---- the builders of the members outside the families (_ramps.c, _hoist.c) ------------------- */

/* build(z, arcs) of a member with unknowns z: residuals (v, p[, t]) at tf and the shortest
 * piece; nonzero when infeasible.  ctx is the builder's own parameters. */
typedef int (*ep_ds_build_fn)(const ep_dsolver_t *s, const void *ctx, const double *z,
                              ep_arcs_t *arcs, double res[3], int *nres, double *dmin);

/* _ramp_members' build_start (z = (t*, T_b)); ctx unused (NULL). */
int ep_ds_build_ramp(const ep_dsolver_t *s, const void *ctx, const double *z, ep_arcs_t *arcs,
                     double res[3], int *nres, double *dmin);
/* _accel_cruise_build (z = (tc, T_b)); ctx: const double *V, the cruise speed (rad/s). */
int ep_ds_build_accel_cruise(const ep_dsolver_t *s, const void *ctx, const double *z,
                             ep_arcs_t *arcs, double res[3], int *nres, double *dmin);
/* _rise_members' build (z = (sigma, T_b)); ctx NULL. */
int ep_ds_build_rise(const ep_dsolver_t *s, const void *ctx, const double *z, ep_arcs_t *arcs,
                     double res[3], int *nres, double *dmin);
/* _driven_rise_members' build (z = (t*, T_b)); ctx NULL. */
int ep_ds_build_driven_rise(const ep_dsolver_t *s, const void *ctx, const double *z,
                            ep_arcs_t *arcs, double res[3], int *nres, double *dmin);
/* _driven_arc_rise_member's build (z = (t*, T_b)); ctx: const double *c (s). */
int ep_ds_build_driven_arc_rise(const ep_dsolver_t *s, const void *ctx, const double *z,
                                ep_arcs_t *arcs, double res[3], int *nres, double *dmin);

/* _rise_short_member's build; ctx: const ep_ds_rise_short_t *. */
#define EP_RISE_SHORT_CRUISE 0
#define EP_RISE_SHORT_NO_CRUISE 1
#define EP_RISE_SHORT_AT_VLIM 2
typedef struct {
    int mode;       /* EP_RISE_SHORT_* */
    double T2;      /* s, the free length */
    double ride;    /* s, the ride of mode "cruise": min(SHORT_RIDE / mu2, 0.2 tf) */
    double sigma_v; /* s, the coast that ends the rise at vlim (mode "at vlim") */
} ep_ds_rise_short_t;
int ep_ds_build_rise_short(const ep_dsolver_t *s, const void *ctx, const double *z,
                           ep_arcs_t *arcs, double res[3], int *nres, double *dmin);
/* The sigma_v of mode "at vlim" (brentq on _rise's end speed); nonzero when none. */
int ep_ds_rise_sigma_at_vlim(const ep_dsolver_t *s, double *sigma_v);
/* _ramp_no_coast_guess: writes (t*, T_b) and returns 1, or 0 when it does not apply. */
int ep_ds_ramp_no_coast_guess(const ep_dsolver_t *s, double ts, double guess[2]);
/* _cruise_start. */
double ep_ds_cruise_start(const ep_dsolver_t *s, double ts0);

/* ---- numerics for the members (emtraj_plan_hybr.c) ------------------------------------------- */

/* n residuals of n unknowns (n <= 3), written to fx.  Where a member is not defined there,
 * the caller's wrapper writes 1e3 for each, as Python's F returns. */
typedef void (*ep_fnn)(const double *x, double *fx, void *ctx);

/* Powell's hybrid method on n <= 3 equations (MINPACK hybrd's algorithm, as scipy.optimize.root
 * method "hybr" runs it: dogleg steps in a trust region, a forward-difference Jacobian, rank-1
 * Broyden updates, the step test xtol), from x (overwritten by the last iterate).  ftol (or
 * NULL): stop as soon as an evaluated point has |f_i| <= ftol[i] for every i, and return it
 * (search.hybr's early exit).  maxfev: hybrd's budget (checked after each step, so a
 * Jacobian may pass it by up to n).  Returns 0 on convergence (xtol or ftol), 1 when maxfev
 * is reached, 2 when the iteration makes no progress, 3 when f(x0) is not finite, -1 on bad
 * arguments (n outside 1..3, maxfev < 1, xtol < 0 or NaN); x is the best point (the one
 * that met ftol), fx (or NULL) gets its residuals.  Convergence says nothing about the
 * residuals' size: the caller checks them (search.hybr's 1e-10). */
int ep_hybr(ep_fnn f, void *ctx, int n, double *x, double xtol, int maxfev, const double *ftol,
            double *fx);

/* The forward-difference step of ep_hybr's Jacobian at a coordinate xj: its column j is
 * (f(x + h e_j) - f(x)) / h with h = ep_hybr_fd_step(x_j) (MINPACK's fdjac1, epsfcn = 0). */
double ep_hybr_fd_step(double xj);

/* f of n <= 3 variables, for the direction-set search. */
typedef double (*ep_fnv)(const double *x, void *ctx);

/* Powell's direction-set method with bounds (scipy.optimize.minimize method "Powell" with
 * bounds: bounded Brent line searches along each direction, conjugate direction updates),
 * xtol (each line search's xatol), ftol (relative), at most maxfev evaluations (maxfev < 1:
 * scipy's default, 1000 n); lo and hi finite (NAN returned otherwise, and for n outside
 * 1..3).  x in: the start, out: scipy's result x (the last line search's point: as in scipy
 * it need not be the lowest point evaluated).  Returns f at x. */
double ep_powell(ep_fnv f, void *ctx, int n, double *x, const double *lo, const double *hi,
                 double xtol, double ftol, int maxfev);

/* ---- the planner (emtraj_plan_dissip.c) ----------------------------------------------------- */

/* The search's scratch, bytes: the member being built, the continuation table of solved
 * members, the anchors, a line descent's memo, the candidates and the member with one free
 * length (emtraj_plan_dissip.c's scratch_t, which is checked at compile time to fit). */
#define EP_DISSIP_WORKSPACE_BYTES 52568
typedef union {
    unsigned char bytes[EP_DISSIP_WORKSPACE_BYTES];
    double align_;
} ep_dissip_workspace_t;

/* The dissipative planner (plan_dissipative) for a move-frame motor, D > 0, given the
 * regenerative plan of the same move (its solution, and its energy without regeneration, the
 * baseline to beat), with the scratch ws (uninitialised; nothing is kept in it between calls).
 * Writes the winning member's arcs (move frame, unsplit) to out, its family to out->family,
 * its case to out->case_name; returns EMTRAJ_PLAN_OK, or EMTRAJ_PLAN_E_NO_MEMBER with the
 * reasons (each once) in `reason` (the caller falls back). */
int ep_plan_dissipative(const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                        double D, double tf, const ep_regen_sol_t *regen, double e_baseline,
                        ep_dissip_workspace_t *ws, ep_out_t *out, char *reason, size_t cap);

#endif /* EMTRAJ_PLAN_DISSIP_H */
