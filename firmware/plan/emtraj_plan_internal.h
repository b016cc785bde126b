/*
 * emtraj_plan_internal.h - the planner's building blocks, shared by its source files only.
 *
 * Each block is the C twin of a Python function of the host package (named in its comment);
 * the two are held to parity by tests.  Everything is double precision and in the move frame
 * (positive displacement D from 0) unless a comment says "world".
 */
#ifndef EMTRAJ_PLAN_INTERNAL_H
#define EMTRAJ_PLAN_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "emtraj_plan.h"

/* GCC and Clang: a function marked EP_FLATTEN has every call it makes to a function whose
 * body the compiler sees inlined into it (the same operations in the same order: the same
 * bits, only fewer calls and, for a constant size, unrolled loops); elsewhere nothing. */
#if defined(__GNUC__)
#define EP_FLATTEN __attribute__((flatten))
#else
#define EP_FLATTEN
#endif

/* ---- model (emtraj.model) --------------------------------------------------------------- */

/* The coefficients of Eq. 5: P = R a^2 + Q v^2 + alpha v a + beta v + gamma a + delta. */
typedef struct {
    double R, Q, alpha, beta, gamma, delta;
} ep_coef_t;

void ep_coefficients(const emtraj_plan_motor_t *m, ep_coef_t *out);
/* The motor in the frame where the move is positive (Motor.in_move_frame): C' = C - 2G. */
emtraj_plan_motor_t ep_in_move_frame(const emtraj_plan_motor_t *m, int direction);

/* ---- arcs (emtraj.arcs) -------------------------------------------------------------------- */

/* An arc while planning: as emtraj_plan_arc_t, plus the scale E of a stiff arc's centre state
 * (a and j held times e^{E}; Arc.scale).  Every arc that leaves the planner has scale 0. */
typedef struct {
    int kind;        /* EMTRAJ_PLAN_ARC_* */
    double t0;       /* s */
    double duration; /* s */
    double k;        /* 1/s */
    double p, v, a, j; /* midpoint state: rad, rad/s, rad/s^2, rad/s^3 */
    double scale;    /* E, 0 for plain arcs */
} ep_arc_t;

/* sinh x, and sinh x with cosh x: the libm's values to the bit (fdlibm's operations on expm1 and
 * exp), the pair sharing one expm1 where fdlibm uses it for both. */
double ep_sinh(double x);
void ep_sinh_cosh(double x, double *sh, double *ch);
double ep_shc(double x); /* sinh(x)/x */
double ep_chc(double x); /* (cosh x - 1)/x^2 */
double ep_sh3(double x); /* (sinh x - x)/x^3 */

#define EP_SCALE_FROM_KH 300.0 /* arcs.SCALE_FROM_KH */
#define EP_ENERGY_MAX_KH 300.0 /* arcs.ENERGY_MAX_KH */
#define EP_MAX_ARC_KT 40.0     /* profile.MAX_ARC_KT: output arcs have k duration <= this */

double ep_centre_scale(double k, double h); /* arcs.centre_scale */
/* (cosh x, S1, C2, S3) at x = k s, each times e^{-E} (arcs.basis). */
void ep_basis(double k, double s, double E, double out[4]);
/* (p, v, a, j) at local time s from the midpoint (Arc.state). */
void ep_arc_state(const ep_arc_t *arc, double s, double out[4]);
/* Its (v, a, j) alone, in out[1..3] (out[0] is not written): the same bits. */
void ep_arc_motion(const ep_arc_t *arc, double s, double out[4]);
void ep_arc_start_state(const ep_arc_t *arc, double out[4]);
void ep_arc_end_state(const ep_arc_t *arc, double out[4]);
/* The state s after the start of a decaying arc a' = -k a, exactly (arcs.decay_state). */
void ep_decay_state(double k, double p, double v, double a, double s, double out[4]);
/* An arc from its fields (Arc(...)): midpoint state (p, v, a, j) held times e^{scale}. */
ep_arc_t ep_arc_make(int kind, double t0, double duration, double k, double p, double v,
                     double a, double j, double scale);
/* An arc from its start state (arcs.arc_from_start). */
ep_arc_t ep_arc_from_start(int kind, double t0, double duration, double k,
                           double p0, double v0, double a0, double j0);
/* Local times s in the open arc where |v|, |a| or |j| may peak (Arc.interior_extrema);
 * returns how many (at most 2) were written to s_out. */
int ep_interior_extrema(const ep_arc_t *arc, double s_out[2]);
/* Arc.span: this arc over local times [s0, s0 + duration], placed at t0, as plain arcs of
 * k d <= max_kx each (max_kx <= 0: 2 EP_ENERGY_MAX_KH).  Writes at most cap arcs to out and
 * returns how many it needs (> cap: out holds the first cap). */
size_t ep_arc_span(const ep_arc_t *arc, int kind, double t0, double s0, double duration,
                   double max_kx, ep_arc_t *out, size_t cap);
/* The pieces of ep_arc_span one at a time: how many (at least 1), and piece i of n. */
size_t ep_span_count(double k, double duration, double max_kx);
ep_arc_t ep_span_piece(const ep_arc_t *arc, int kind, double t0, double s0, double duration,
                       size_t n, size_t i);
/* Real roots of c2 x^2 + c1 x + c0, stable form (arcs.real_quadratic_roots); returns count. */
int ep_real_quadratic_roots(double c2, double c1, double c0, double roots[2]);
/* arcs.log_positive_quadratic_roots; returns count. */
int ep_log_positive_quadratic_roots(double c2, double c1, double c0, double log_eps,
                                    double out[2]);

/* ---- profile helpers (emtraj.profile) ---------------------------------------------------- */

/* A constant-jerk segment: (kind, duration, jerk, a_jump); a_jump NAN = no step. */
typedef struct {
    int kind;
    double duration, jerk, a_jump;
} ep_seg_t;

/* End state (p, v, a) of constant-jerk segments from (p, v, a) (profile.chain_end). */
void ep_chain_end(const ep_seg_t *segs, size_t n, double p, double v, double a, double out[3]);
/* Arcs of the segments, zero-length ones dropped (profile.chain_arcs); returns arcs written
 * (at most cap). */
size_t ep_chain_arcs(const ep_seg_t *segs, size_t n, double t0, double p, double v, double a,
                     ep_arc_t *out, size_t cap);
/* Time reversal t -> tf - t, p -> D - p (profile.mirror_arc). */
ep_arc_t ep_mirror_arc(const ep_arc_t *arc, double tf, double D);

/* ---- t_min and the double-S (emtraj.tmin, emtraj.baselines) ------------------------------ */

double ep_accel_phase_time(double V, double amax, double jmax);
double ep_peak_velocity_no_cruise(double D, double amax, double jmax);
double ep_double_s_duration(double D, double V, double amax, double jmax);
double ep_tmin(double D, double vmax, double amax, double jmax);
/* baselines.accel_ramps: (tj, tp). */
void ep_accel_ramps(double V, double amax, double jmax, double *tj, double *tp);
/* baselines.double_s_phases: V, tj, tp, ta of the double-S of length D taking exactly tf. */
void ep_double_s_phases(const emtraj_plan_limits_t *lim, double D, double tf,
                        double *V, double *tj, double *tp, double *ta);
/* The move-frame arcs of the double-S / trapezoid; return the count (0 on failure). */
size_t ep_double_s_arcs(const emtraj_plan_limits_t *lim, double D, double tf, ep_arc_t *out,
                        size_t cap);
size_t ep_trapezoid_arcs(double D, double tf, double tau_a, ep_arc_t *out, size_t cap);

/* ---- energies (emtraj.trajectory) --------------------------------------------------------- */

/* Closed-form integral of P over one move-frame arc, J (Arc.regen_energy; stiff or scaled
 * arcs are summed over pieces). */
double ep_arc_regen_energy(const ep_arc_t *arc, const ep_coef_t *c);
/* The same, and in *mirrored that of the arc's mirror image (ep_mirror_arc), to the bit. */
double ep_arc_regen_energy_pair(const ep_arc_t *arc, const ep_coef_t *c, double *mirrored);
/* Exact integral of max(P, 0) over one move-frame arc, J: polynomial arcs in closed form
 * (trajectory.poly_positive_energy); k > 0 arcs by Gauss-Legendre between the sign changes
 * of P, found as the roots of its two factors tau and v + (Ra/kt^2) tau, each a quadratic
 * in e^{k s} (closed form: no sign change can be missed); coast and short arcs are 0. */
double ep_arc_positive_energy(const ep_arc_t *arc, const emtraj_plan_motor_t *m_frame);
/* The same integral with every positive piece in closed form (c: the coefficients of m_frame;
 * regen: the arc's ep_arc_regen_energy, the answer where P > 0 throughout), equal to the
 * above to rounding: a plan's reported energy (emtraj_plan_energies). */
double ep_arc_positive_energy_closed(const ep_arc_t *arc, const emtraj_plan_motor_t *m_frame,
                                     const ep_coef_t *c, double regen);
/* Sums over move-frame arcs. */
double ep_energy_regen(const ep_arc_t *arcs, size_t n, const emtraj_plan_motor_t *m_frame);
double ep_energy_no_regen(const ep_arc_t *arcs, size_t n, const emtraj_plan_motor_t *m_frame);

/* ---- checks (Trajectory.peaks, Trajectory.violations) ------------------------------------- */

/* Exact peaks of |v|, |a|, |j| of the arcs. */
void ep_peaks(const ep_arc_t *arcs, size_t n, double *pv, double *pa, double *pj);
/* Boundary conditions, continuity, tiling, zero torque on coasts and zero voltage on shorts,
 * and (check_limits) the limits, to tol relative, of move-frame arcs of the move (D, tf).
 * Returns 0 when all hold, else writes the first violation to reason (cap chars) and
 * returns 1.  jerk_limited: end accelerations and acceleration continuity are checked. */
int ep_violations(const ep_arc_t *arcs, size_t n, const emtraj_plan_motor_t *m_frame,
                  const emtraj_plan_limits_t *lim, double D, double tf, double tol,
                  int check_limits, int jerk_limited, char *reason, size_t cap);
/* The same checks of world arcs of `move` (the output table; power in the move frame of the
 * frame motor m_frame). */
int ep_violations_world(const emtraj_plan_arc_t *arcs, size_t n,
                        const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                        const emtraj_plan_move_t *move, double tol, int check_limits,
                        int jerk_limited, char *reason, size_t cap);

/* ---- numerics (emtraj_plan_num.c) ----------------------------------------------------------- */

typedef double (*ep_fn1)(double x, void *ctx);

/* Brent's root of f on [lo, hi] (a sign change is required), to |dx| <= xtol + rtol |x|,
 * at most maxiter iterations (scipy.optimize.brentq's contract).  Returns 0 and *root, or
 * -1 when f(lo) and f(hi) have the same sign or a value of f is NaN (scipy raises then),
 * -2 when maxiter is reached (the last iterate in *root). */
int ep_brent_root(ep_fn1 f, void *ctx, double lo, double hi, double xtol, double rtol,
                  int maxiter, double *root);

/* Brent's bounded minimiser of f on [lo, hi] to xatol (scipy's minimize_scalar "bounded":
 * golden section and parabolic steps, Brent 1973; the same iterates).  Returns the minimiser,
 * *fmin its value (fmin may be NULL). */
double ep_brent_min(ep_fn1 f, void *ctx, double lo, double hi, double xatol, int maxiter,
                    double *fmin);

/* ---- texts --------------------------------------------------------------------------------- */

/* dst = src, truncated to cap bytes with the NUL (snprintf(dst, cap, "%s", src) without the
 * formatter: the case and family names every plan copies). */
void ep_copy_text(char *dst, size_t cap, const char *src);

/* ---- planners ------------------------------------------------------------------------------- */

/* Planner output before splitting and the move-frame -> world conversion. */
typedef struct {
    ep_arc_t *arcs; /* caller's scratch */
    size_t cap;
    size_t n;
    char family[48];
    char case_name[EMTRAJ_PLAN_TEXT];
    int fallback;
} ep_out_t;

/* The regenerative planner (regen.plan_regenerative) for a move-frame motor, D > 0.
 * Returns EMTRAJ_PLAN_OK or a status, with a reason in `reason`. */
int ep_plan_regenerative(const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                         double D, double tf, ep_out_t *out, char *reason, size_t cap);

#endif /* EMTRAJ_PLAN_INTERNAL_H */
