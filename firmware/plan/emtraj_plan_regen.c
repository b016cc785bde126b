/*
 * emtraj_plan_regen.c - the regenerative planner (paper section 3): the minimum of the
 * integral of P under the limits, in the move frame (displacement D > 0 from 0).  The C twin
 * of host/emtraj/regen.py (RegenSolver); the same unknowns, residuals, brackets, tolerances
 * and operation order, so that both land on the same member to rounding.
 *
 * With regeneration the cost is symmetric under time reversal, so the optimum is
 * antisymmetric in acceleration about tf/2: the second half is the mirror image of the
 * first, and the central optimal arc (Eq. 17-19) has zero acceleration at its centre.
 * About that centre, s = 0, with k = lambda = sqrt(Q/R):
 *
 *     a(s) = j_m S1(s),  v(s) = v_m + j_m C2(s),  p(s) = D/2 + v_m s + j_m S3(s)
 *
 * (S1, C2, S3 of emtraj_plan_arcs.c; for lambda h > EP_SCALE_FROM_KH the basis and j_m are
 * held scaled by e^{E}, E = lambda h, so that stiff arcs neither overflow nor underflow).
 * Every structure reduces to one unknown and a scalar root (ep_brent_root):
 *
 * A    The paper's structure (Fig. 2a): a constrained start of length t* (a jerk ramp, then
 *      alim once t* >= t1 = alim/jlim: Eqs. 25/26), then the optimal arc on [t*, tf - t*].
 *      With h = tf/2 - t*:  a(-h) = a*  gives  j_m = -a* / S1(h);  v(-h) = v*  gives
 *      v_m = v* - j_m C2(h); the residual is the position at the centre minus D/2 (Eqs.
 *      23/27).  Without a jerk limit the start is an acceleration step to alim; with no
 *      acceleration limit either, Eq. 21 itself: t* = 0 and the acceleration steps at both
 *      ends, j_m = (D/2) / (S3(h) - h C2(h)), h = tf/2 (the "free start", also tried first
 *      without a jerk limit, and kept when its entry acceleration is within alim).
 * A+v  The velocity limit (Fig. 2b, section 3.3): the optimal arc is split at its centre by
 *      a cruise at vlim.  Unknown h, the half-arc length: velocity continuity
 *      v* + a* tanh(lambda h/2)/lambda = vlim gives t* in closed form; the residual is the
 *      displacement (Eq. 32 with the cruise of Eq. 35).  Without a jerk limit (and within
 *      alim) the half arcs start with an acceleration step from rest: j_m = -vlim/C2(h).
 * B    The braked entry (not in the paper).  The optimal arc's jerk lambda^2 (v - v_K) is
 *      largest at the arc's ends, so close to t_min structure A needs more than jlim there;
 *      the start then brakes the acceleration at -jlim before the arc: [+j ta, (alim tp),
 *      -j tb, (+j td)] -> arc.  The family is written by r, minus the arc's end jerk over
 *      jlim: j_m cosh(lambda h) = -r jlim, so the arc is entered at acceleration c jlim,
 *      c = r tanh(lambda h)/lambda, and the ramps follow in closed form from c and the time
 *      left; the residual in h is the position (B+v: the displacement with a cruise).
 *      r = 1 makes the jerk continuous (-jlim) at the junction; r = 0 is the double-S of
 *      duration tf; r < 0 takes a below 0 on the -jlim ramp, so the velocity overshoots
 *      (its peak v_b + a_b^2/(2 jlim), where the ramp crosses a = 0, must stay within vlim)
 *      and the arc dips between its ends (near t_min often the optimum); past r = -1 a +jlim
 *      piece td before the arc continues the family, the arc keeping the jerk continuous.
 *      The member is chosen by the family's optimality condition (docs/method.md, "The
 *      braked entry's optimum"): the energy moves with the entry's switch times only, as the
 *      switching function G (the integral of g = 2 R a + 2 Q (D/2 - p) - mu (T - t) from the
 *      switch to the junction; g vanishes on the arc) at each.  Along r the stationary point
 *      is the root of G at the start of the -jlim ramp (entry_switching), plus both ends of
 *      the interval of r within the limits (where a member stops fitting, by bisection:
 *      12 halvings, 32 where that end is cheaper than the anchor); along td (when the best
 *      r is -1) the root of the energy's slope (td_slope) and the end.  With a cruise (B+v)
 *      the r = 1 member and the root of the energy's slope in r (cruise_slope), or where
 *      that root has no bracket a bounded minimisation of the closed-form energy
 *      (ep_brent_min) over r in [0, 1].  A member outside the limits costs E + 10 |E| + 1, E the
 *      energy of the member the search starts from (r = 0 or 1; with a cruise r = 1).  The
 *      roots' xtol is 1e-10 in r and 1e-10 tf in td, the minimiser's xatol 1e-10: the energy
 *      is flat to second order at the minimum, so this fixes it to about 1e-15 relative (and
 *      leaves the member itself free within that flat valley: where the minimum is flat,
 *      two engines whose roots differ in the last bit return members of the same energy
 *      whose arcs differ).
 *
 * The driver tries A, then A+v if the peak velocity exceeds vlim, then B (and B+v) if the
 * arc's jerk exceeds jlim.  Tolerances: every root to xtol 1e-30 tf, rtol 8.9e-16 (machine
 * precision on the unknown; a braked-entry member's roots in h to xtol RS_MEMBER_XTOL and
 * RS_RAMPS_XTOL), at most 200 iterations; a member's jerk, velocity and
 * acceleration hold to 1e-12 relative; a negative phase duration above -1e-12 tf is
 * rounding, clamped to 0.
 * The caller (emtraj_plan.c) checks feasibility, splits the arcs, converts them to the world
 * frame, guards the braked entry against the double-S and checks the result.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "emtraj_plan_internal.h"
#include "emtraj_plan_dissip.h"

/* Root tolerances (regen._brentq): xtol = RS_XTOL tf (s), rtol (dimensionless). */
#define RS_XTOL 1e-30
/* The xtol of a braked-entry member's roots in h (regen.MEMBER_XTOL): RS_MEMBER_XTOL tf (s).
 * Where a member's arc vanishes (h ~ 1e-11 tf, the family's end in td) its residual is
 * rounding noise over a bracket ~1e-14 tf wide, which the relative tolerance alone would halve
 * ~40 times down to ~1e-26 tf; elsewhere (h >~ 1e-2 tf) the relative tolerance is the tighter. */
#define RS_MEMBER_XTOL 1e-17
/* The xtol of the ramps' end in h (regen.RAMPS_XTOL), over tf: it bounds the arc the residual's
 * root searches (h beyond it, a ramp is negative), and the members' roots lie well inside it
 * or within RS_NEG_TOL of it; its warm start (the previous member's end, on a line of slope
 * -1/2 in h) lands within rounding of it, so the first bracket is the root. */
#define RS_RAMPS_XTOL 1e-13
#define RS_RTOL 8.9e-16
#define RS_MAXITER 200
/* Relative slack of the jerk and velocity limits on a member (dimensionless). */
#define RS_LIMIT_SLACK 1e-12
/* A phase or cruise shorter than -RS_NEG_TOL tf (s) means the structure does not fit. */
#define RS_NEG_TOL 1e-12
/* The bounded minimiser of the braked entry with a cruise: xatol RS_R_XATOL in r
 * (dimensionless), at most RS_MIN_MAXITER evaluations (scipy's default). */
#define RS_R_XATOL 1e-10
#define RS_MIN_MAXITER 500
/* Halvings that locate an end of the braked-entry family (fitting_end): 2^-32 ~ 2e-10 of the
 * bracket (in r, of at most 2; in td, of at most tf/4). */
#define RS_BISECTIONS 32
/* Of which the first RS_COARSE_BISECTIONS (2^-12 ~ 2.4e-4 of the bracket) are always made, the
 * rest only where the end may be the optimum (fitting_end). */
#define RS_COARSE_BISECTIONS 12
/* Tolerance of the root in r of the braked entry's switching function (regen.R_XTOL,
 * dimensionless): the energy is flat to second order there, so 1e-10 fixes it to ~1e-15
 * relative. */
#define RS_R_XTOL 1e-10
/* The probes that bracket the root of the cruise family's slope from r = 1/2
 * (stationary_cruise, regen.CRUISE_PROBES; dimensionless): r = x_k towards 0, x_k = 0.5 0.75^k
 * for k = 1 .. 10 (the family stops solving well above r = 0), and 1 - x_k towards 1,
 * x_k = 0.5 0.25^k for k = 1 .. 6 (the optimum is often close to r = 1). */
#define RS_CRUISE_PROBES_DOWN 10
#define RS_CRUISE_RATIO_DOWN 0.75
#define RS_CRUISE_PROBES_UP 6
#define RS_CRUISE_RATIO_UP 0.25
/* A best r within this of -1 (dimensionless) goes on along td. */
#define RS_R_ON_TD 1e-6
/* The first half of a solution, before splitting: at most 4 chain segments and ceil(lambda h
 * / 600) probe pieces, 4 + 17 with lambda tf <= EMTRAJ_PLAN_MAX_LAMBDA_TF = 2e4 (the energy
 * of a member holds only this half; the output table is the caller's). */
#define RS_HALF_ARCS 24

enum { RS_A, RS_AV, RS_B, RS_BV };
static const char *const RS_NAMES[] = {"A", "A+v", "B", "B+v"};

/* The solver's constants (RegenSolver.__init__). */
typedef struct {
    const emtraj_plan_motor_t *motor; /* move frame */
    ep_coef_t coef;                   /* its coefficients of Eq. 5 */
    double lam;                       /* 1/s, lambda = sqrt(Q/R) */
    double vlim, alim, jlim;          /* rad/s, rad/s^2, rad/s^3 (INFINITY: none) */
    double D, tf;                     /* rad, s */
    double t1;                        /* s, alim/jlim (0 without a jerk limit) */
    double t1_sq;                     /* s^2, t1^2 (as pow forms it) */
    struct rs_entry_memo *memo;       /* the braked entry's members solved so far (mutable) */
    struct rs_hint *hints;            /* the warm starts of member solves, [2 cruise + root]
                                       * (root 0: the ramps' end, 1: the residual; mutable) */
} rs_t;

/* One member of a structure (the Python solution dict). */
typedef struct {
    int structure;  /* RS_* */
    double ts;      /* s, length of the start before the optimal arc */
    double h;       /* s, half length of the optimal arc (or the half arc, +v) */
    double jm;      /* rad/s^3, centre jerk (times e^{scale}) */
    double scale;   /* E of the centre state */
    double vm;      /* rad/s, centre velocity */
    double cruise;  /* s, cruise duration (+v) */
    double a_entry; /* rad/s^2, entry acceleration of the free start */
    double res;     /* residual of a braked-entry member (rad) */
    double pieces[4]; /* s, ta, tp, tb, td of a braked entry */
    double v_peak;  /* rad/s, the highest velocity of the half (vm but for a braked entry) */
    double a_low;   /* rad/s^2, the lowest acceleration of a braked entry (0 otherwise) */
    ep_seg_t seg[4];
    size_t nseg;
} rs_sol_t;

/* Why a structure does not apply (regen._NoRoot), as text. */
typedef struct {
    char text[EMTRAJ_PLAN_TEXT];
} rs_err_t;

static void rs_fail(rs_err_t *err, const char *text)
{
    if (err) {
        strncpy(err->text, text, sizeof err->text - 1);
        err->text[sizeof err->text - 1] = '\0';
    }
}

/* ---- ArcFns of profile.py at k = lambda ------------------------------------------------- */

static double fn_scale(const rs_t *rs, double h)
{
    return ep_centre_scale(rs->lam, h);
}

/* The basis (cosh, S1, C2, S3) at s, each times e^{-E}: formed once per point, as every
 * residual below needs three or four of its terms at the same h (one ep_basis costs three libm
 * calls). */
typedef struct {
    double ch, S1, C2, S3;
} rs_basis_t;

static rs_basis_t fn_basis(const rs_t *rs, double s, double E)
{
    double b[4];
    rs_basis_t r;
    ep_basis(rs->lam, s, E, b);
    r.ch = b[0];
    r.S1 = b[1];
    r.C2 = b[2];
    r.S3 = b[3];
    return r;
}

/* C2(h)/S1(h) = tanh(k h/2)/k. */
static double fn_T2(const rs_t *rs, double h)
{
    const double x = rs->lam * h;
    return x != 0.0 ? tanh(0.5 * x) / rs->lam : 0.5 * h;
}

/* Python's max(x, 0.0): x unless 0.0 > x (so NaN and -0.0 pass through). */
static double py_max0(double x)
{
    return 0.0 > x ? 0.0 : x;
}

/* ---- roots with regen._brentq's tolerances -------------------------------------------------- */

typedef double (*rs_fn)(const rs_t *rs, double x, void *arg);

/* The first two evaluations of a root's function at distinct points (regen._Traced): the
 * chord through them (over a warm start's Newton step, or the cold root's bracket) is the slope
 * the next member's solve starts with (the last evaluations, within rounding of the root, would
 * give a slope of rounding noise). */
typedef struct {
    int n;        /* evaluations held (0 .. 2) */
    double x[2];  /* the points, oldest first */
    double y[2];  /* the values */
} rs_trace_t;

static void trace_put(rs_trace_t *t, double x, double y)
{
    if (t->n == 2 || (t->n == 1 && t->x[0] == x))
        return;
    t->x[t->n] = x;
    t->y[t->n] = y;
    ++t->n;
}

/* The chord's slope through the first two evaluations; 0 with it in *slope, or -1. */
static int trace_slope(const rs_trace_t *t, double *slope)
{
    double s;
    if (t->n < 2)
        return -1;
    s = (t->y[1] - t->y[0]) / (t->x[1] - t->x[0]);
    if (!isfinite(s) || s == 0.0)
        return -1;
    *slope = s;
    return 0;
}

typedef struct {
    const rs_t *rs;
    rs_fn f;
    void *arg;
    int saw_nan;
    double nan_x;
    rs_trace_t *trace; /* NULL, or where the evaluations are traced */
} rs_root_ctx_t;

static double rs_root_eval(double x, void *ctx)
{
    rs_root_ctx_t *c = (rs_root_ctx_t *)ctx;
    const double y = c->f(c->rs, x, c->arg);
    if (isnan(y) && !c->saw_nan) {
        c->saw_nan = 1;
        c->nan_x = x;
    }
    if (c->trace)
        trace_put(c->trace, x, y);
    return y;
}

/* x as Python's repr() prints a float: the shortest digits that read back as x, positional
 * for decimal exponents -4 .. 15 (with ".0" when integral), else d.ddde+XX. */
static void py_repr(double x, char *out, size_t cap)
{
    char buf[40];
    int p, e;
    if (!isfinite(x)) {
        ep_copy_text(out, cap, isnan(x) ? "nan" : x > 0.0 ? "inf" : "-inf");
        return;
    }
    for (p = 1; p < 17; ++p) {
        snprintf(buf, sizeof buf, "%.*e", p - 1, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    snprintf(buf, sizeof buf, "%.*e", p - 1, x);
    e = atoi(strchr(buf, 'e') + 1);
    if (e >= -4 && e < 16) {
        snprintf(buf, sizeof buf, "%.*f", p - 1 - e > 0 ? p - 1 - e : 0, x);
        if (!strchr(buf, '.'))
            strcat(buf, ".0");
    }
    ep_copy_text(out, cap, buf);
}

/* The root of f on [lo, hi] to xtol (s) + RS_RTOL relative, its evaluations traced in trace
 * (may be NULL); 0, or -1 with the reason (scipy's wording) in err. */
static int rs_root_traced(const rs_t *rs, rs_fn f, void *arg, double lo, double hi, double *x,
                          rs_err_t *err, rs_trace_t *trace, double xtol)
{
    rs_root_ctx_t c;
    int st;
    c.rs = rs;
    c.f = f;
    c.arg = arg;
    c.saw_nan = 0;
    c.nan_x = 0.0;
    c.trace = trace;
    st = ep_brent_root(rs_root_eval, &c, lo, hi, xtol, RS_RTOL, RS_MAXITER, x);
    if (st == 0)
        return 0;
    if (err) {
        if (c.saw_nan) {
            char at[40];
            py_repr(c.nan_x, at, sizeof at);
            snprintf(err->text, sizeof err->text,
                     "The function value at x=%s is NaN; solver cannot continue.", at);
        }
        else if (st == -2)
            snprintf(err->text, sizeof err->text, "Failed to converge after %d iterations.",
                     RS_MAXITER);
        else
            rs_fail(err, "f(a) and f(b) must have different signs");
    }
    return -1;
}

/* The root of f on [lo, hi]; 0, or -1 with the reason (scipy's wording) in err. */
static int rs_root(const rs_t *rs, rs_fn f, void *arg, double lo, double hi, double *x,
                   rs_err_t *err)
{
    return rs_root_traced(rs, f, arg, lo, hi, x, err, NULL, RS_XTOL * rs->tf);
}

/* Secant steps from the previous member's root before a member's solve gives up its warm
 * start and takes the cold root over the whole bracket (regen.WARM_STEPS). */
#define RS_WARM_STEPS 4

/* The warm start of a family's member solves (regen.RegenSolver.hints): the root of the member
 * solved last along the search, the slope of its function there, and where the members lie
 * along the search (s = r - td/tf: the family in td continues the one in r past r = -1). */
typedef struct rs_hint {
    int ok;       /* held */
    double x;     /* s, the root */
    double slope; /* the function's slope there (rad/s, or s/s for the ramps) */
    double s;     /* the member's place along the search (dimensionless) */
    int has_prev; /* the member solved before it is held too: */
    double s0;    /* its place along the search (dimensionless) */
    double x0;    /* s, its root */
} rs_hint_t;

/* x + dx, but at least the roots' relative tolerance away from x (a warm start on the root
 * then brackets it; regen.warm_root's step). */
static double warm_step(double x, double dx)
{
    const double floor_dx = 2.0 * RS_RTOL * fabs(x);
    if (isnan(dx))
        return dx;
    return x + (fabs(dx) >= floor_dx ? dx : copysign(floor_dx, dx));
}

/* The root of f on [lo, hi] to xtol (s) + RS_RTOL relative (rs_root_traced), started warm from
 * x_start with the slope slope_start when have_start (regen.warm_root): a Newton step with that
 * slope, then up to RS_WARM_STEPS secant steps within (lo, hi), each at least the roots'
 * relative tolerance long (warm_step); the first two points of opposite signs bracket the root
 * for rs_root_traced.  Where none is found
 * (or there is no start) the cold root on [lo, hi] is taken.  Where a root is found, *slope
 * is the chord's slope of this solve (rs_trace_t) and *have_slope says whether it has one. */
static int warm_root(const rs_t *rs, rs_fn f, void *arg, double lo, double hi, double xtol,
                     double *x, rs_err_t *err, int have_start, double x_start,
                     double slope_start, double *slope, int *have_slope)
{
    rs_trace_t trace;
    double x_prev, f_prev, xk, fx;
    int k, st = 1; /* 1: not settled yet */
    trace.n = 0;
    if (have_start && lo < x_start && x_start < hi) {
        x_prev = x_start;
        f_prev = f(rs, x_prev, arg);
        trace_put(&trace, x_prev, f_prev);
        if (f_prev == 0.0) {
            *x = x_prev;
            st = 0;
        }
        xk = warm_step(x_prev, -f_prev / slope_start);
        for (k = 0; st == 1 && k < RS_WARM_STEPS; ++k) {
            if (!(lo < xk && xk < hi))
                break;
            fx = f(rs, xk, arg);
            trace_put(&trace, xk, fx);
            if (fx == 0.0) {
                *x = xk;
                st = 0;
                break;
            }
            if (!(isfinite(fx) && isfinite(f_prev)) || fx == f_prev)
                break;
            if ((fx < 0.0) != (f_prev < 0.0)) {
                st = rs_root_traced(rs, f, arg, xk < x_prev ? xk : x_prev,
                                    xk < x_prev ? x_prev : xk, x, err, &trace, xtol);
                break;
            }
            {
                const double x_next = warm_step(xk, -fx * (xk - x_prev) / (fx - f_prev));
                x_prev = xk;
                f_prev = fx;
                xk = x_next;
            }
        }
    }
    if (st == 1)
        st = rs_root_traced(rs, f, arg, lo, hi, x, err, &trace, xtol);
    if (st == 0)
        *have_slope = trace_slope(&trace, slope) == 0;
    return st;
}

/* A member solve's root (regen.RegenSolver._warm_root): warm_root started from *hint, at the
 * root extrapolated linearly along the search from the two members solved last (where the
 * member, at s, is within twice their distance of the last), else at the last one's root.
 * Where a root is found, *hint then holds it with the chord's slope of this solve (the
 * hint's slope where that has none). */
static int member_root(const rs_t *rs, rs_fn f, void *arg, double lo, double hi, double xtol,
                       double *x, rs_err_t *err, rs_hint_t *hint, double s)
{
    double x_start = 0.0, slope_start = 0.0, slope = 0.0;
    int st, have_slope = 0;
    if (hint->ok) { /* (the other fields are set only with ok) */
        x_start = hint->x;
        slope_start = hint->slope;
        if (hint->has_prev && hint->s != hint->s0 &&
            fabs(s - hint->s) <= 2.0 * fabs(hint->s - hint->s0))
            x_start = hint->x + (hint->x - hint->x0) * ((s - hint->s) / (hint->s - hint->s0));
    }
    st = warm_root(rs, f, arg, lo, hi, xtol, x, err, hint->ok, x_start, slope_start, &slope,
                   &have_slope);
    if (st == 0 && (have_slope || hint->ok)) {
        hint->has_prev = hint->ok;
        if (hint->ok) {
            hint->s0 = hint->s;
            hint->x0 = hint->x;
        }
        if (have_slope)
            hint->slope = slope;
        hint->x = *x;
        hint->s = s;
        hint->ok = 1;
    }
    return st;
}

/* ---- structure A ---------------------------------------------------------------------------- */

/* (a*, v*, p*) at the end of the constrained start of length ts (Eqs. 25-26, 28, 30). */
static void start_state(const rs_t *rs, double ts, double *a, double *v, double *p)
{
    const double t1 = rs->t1, jl = rs->jlim, al = rs->alim;
    double dt, v1, p1;
    if (isinf(jl)) { /* acceleration step to alim at t = 0 */
        *a = al;
        *v = al * ts;
        *p = 0.5 * al * ts * ts;
        return;
    }
    if (ts <= t1 || isinf(al)) {
        *a = jl * ts;
        *v = 0.5 * jl * ts * ts;
        *p = jl * pow(ts, 3.0) / 6.0;
        return;
    }
    /* after the ramp (t1, jlim t1^2/2, jlim t1^3/6), constant alim for dt */
    dt = ts - t1;
    v1 = 0.5 * al * t1;
    p1 = al * t1 * t1 / 6.0;
    *a = al;
    *v = v1 + al * dt;
    *p = p1 + v1 * dt + 0.5 * al * dt * dt;
}

static void set_seg(ep_seg_t *s, int kind, double duration, double jerk, double a_jump)
{
    s->kind = kind;
    s->duration = duration;
    s->jerk = jerk;
    s->a_jump = a_jump;
}

static void start_segments(const rs_t *rs, double ts, rs_sol_t *sol)
{
    const double t1 = rs->t1, jl = rs->jlim, al = rs->alim;
    if (isinf(jl)) {
        set_seg(&sol->seg[0], EMTRAJ_PLAN_ARC_ACCEL, ts, 0.0, al);
        sol->nseg = 1;
    } else if (ts <= t1 || isinf(al)) {
        set_seg(&sol->seg[0], EMTRAJ_PLAN_ARC_JERK_UP, ts, jl, (double)NAN);
        sol->nseg = 1;
    } else {
        set_seg(&sol->seg[0], EMTRAJ_PLAN_ARC_JERK_UP, t1, jl, (double)NAN);
        set_seg(&sol->seg[1], EMTRAJ_PLAN_ARC_ACCEL, ts - t1, 0.0, (double)NAN);
        sol->nseg = 2;
    }
}

/* RegenSolver.start_state / start_segments for the dissipative planner (emtraj_plan_dissip.h):
 * the same start, given only the limits it depends on. */
static rs_t start_solver(double jlim, double alim)
{
    rs_t rs;
    memset(&rs, 0, sizeof rs);
    rs.jlim = jlim;
    rs.alim = alim;
    rs.t1 = isfinite(jlim) ? alim / jlim : 0.0;
    return rs;
}

void ep_regen_start_state(double jlim, double alim, double ts, double avp[3])
{
    const rs_t rs = start_solver(jlim, alim);
    start_state(&rs, ts, &avp[0], &avp[1], &avp[2]);
}

size_t ep_regen_start_segments(double jlim, double alim, double ts, ep_seg_t segs[2])
{
    const rs_t rs = start_solver(jlim, alim);
    rs_sol_t sol;
    start_segments(&rs, ts, &sol);
    segs[0] = sol.seg[0];
    if (sol.nseg > 1)
        segs[1] = sol.seg[1];
    return sol.nseg;
}

static double residual_A(const rs_t *rs, double ts, void *arg)
{
    const double h = 0.5 * rs->tf - ts;
    double a, v, p, jm, vm;
    rs_basis_t b;
    (void)arg;
    start_state(rs, ts, &a, &v, &p);
    if (h <= 0.0)
        return p - 0.5 * rs->D;
    b = fn_basis(rs, h, fn_scale(rs, h));
    jm = -a / b.S1;
    vm = v - jm * b.C2;
    return p + vm * h + jm * b.S3 - 0.5 * rs->D;
}

/* Eq. 21: no jerk (and no acceleration) limit active; a steps at the ends. */
static void free_start(const rs_t *rs, rs_sol_t *sol)
{
    const double h = 0.5 * rs->tf, E = fn_scale(rs, h);
    const rs_basis_t b = fn_basis(rs, h, E);
    const double jm = 0.5 * rs->D / (b.S3 - h * b.C2);
    memset(sol, 0, sizeof *sol);
    sol->structure = RS_A;
    sol->ts = 0.0;
    sol->h = h;
    sol->jm = jm;
    sol->scale = E;
    sol->vm = -jm * b.C2;
    sol->nseg = 0;
    sol->cruise = 0.0;
    sol->a_entry = -jm * b.S1;
}

static int solve_A(const rs_t *rs, rs_sol_t *sol, rs_err_t *err)
{
    const double tf = rs->tf;
    double ts, h, a, v, p, E, jm;
    rs_basis_t b;
    if (isinf(rs->jlim) && isinf(rs->alim)) {
        free_start(rs, sol);
        return 0;
    }
    if (isinf(rs->jlim)) {
        free_start(rs, sol);
        if (fabs(sol->a_entry) <= rs->alim)
            return 0;
    }
    if (rs_root(rs, residual_A, NULL, 0.0, 0.5 * tf, &ts, err))
        return -1;
    h = 0.5 * tf - ts;
    start_state(rs, ts, &a, &v, &p);
    E = fn_scale(rs, h);
    b = fn_basis(rs, h, E);
    jm = -a / b.S1;
    memset(sol, 0, sizeof *sol);
    sol->structure = RS_A;
    sol->ts = ts;
    sol->h = h;
    sol->jm = jm;
    sol->scale = E;
    sol->vm = v - jm * b.C2;
    start_segments(rs, ts, sol);
    sol->cruise = 0.0;
    return 0;
}

/* ---- structure A with a cruise at vlim ---------------------------------------------------- */

/* t* with v* + a* T2(h) = vlim (velocity continuity into the half arc). */
static double ts_for_cruise(const rs_t *rs, double h)
{
    const double T2 = fn_T2(rs, h), vl = rs->vlim, jl = rs->jlim, al = rs->alim, t1 = rs->t1;
    double ts;
    if (isinf(jl))
        return vl / al - T2;
    ts = -T2 + sqrt(T2 * T2 + 2.0 * vl / jl);
    if (ts <= t1 || isinf(al))
        return ts;
    return vl / al + 0.5 * t1 - T2;
}

static double residual_Av(const rs_t *rs, double h, void *arg)
{
    const double ts = ts_for_cruise(rs, h);
    double a, v, p, jm, tc;
    rs_basis_t b;
    (void)arg;
    start_state(rs, ts, &a, &v, &p);
    b = fn_basis(rs, h, fn_scale(rs, h));
    jm = h > 0.0 ? -a / b.S1 : 0.0;
    tc = rs->tf - 2.0 * ts - 2.0 * h;
    return 2.0 * (p + rs->vlim * h + jm * b.S3) + rs->vlim * tc - rs->D;
}

static double residual_free_v(const rs_t *rs, double h, void *arg)
{
    const rs_basis_t b = fn_basis(rs, h, fn_scale(rs, h));
    const double jm = -rs->vlim / b.C2;
    (void)arg;
    return 2.0 * (rs->vlim * h + jm * b.S3) + rs->vlim * (rs->tf - 2.0 * h) - rs->D;
}

/* Without a jerk limit: is the free-start cruise within alim? */
static int free_cruise_ok(const rs_t *rs)
{
    double h, jm;
    rs_basis_t b;
    if (rs_root(rs, residual_free_v, NULL, 1e-9 * rs->tf, 0.5 * rs->tf, &h, NULL))
        return 0;
    b = fn_basis(rs, h, fn_scale(rs, h));
    jm = -rs->vlim / b.C2;
    return fabs(jm * b.S1) <= rs->alim;
}

static int solve_Av(const rs_t *rs, rs_sol_t *sol, rs_err_t *err)
{
    const double tf = rs->tf;
    double h, ts, a, v, p, E, jm, tc;
    if (isinf(rs->alim) || (isinf(rs->jlim) && free_cruise_ok(rs))) {
        if (isinf(rs->jlim)) {
            if (rs_root(rs, residual_free_v, NULL, 1e-9 * tf, 0.5 * tf, &h, err))
                return -1;
            E = fn_scale(rs, h);
            memset(sol, 0, sizeof *sol);
            sol->structure = RS_AV;
            sol->ts = 0.0;
            sol->h = h;
            sol->jm = -rs->vlim / fn_basis(rs, h, E).C2;
            sol->scale = E;
            sol->vm = rs->vlim;
            sol->nseg = 0;
            sol->cruise = tf - 2.0 * h;
            return 0;
        }
    }
    if (rs_root(rs, residual_Av, NULL, 0.0, 0.5 * tf, &h, err))
        return -1;
    ts = ts_for_cruise(rs, h);
    start_state(rs, ts, &a, &v, &p);
    E = fn_scale(rs, h);
    jm = -a / fn_basis(rs, h, E).S1;
    tc = tf - 2.0 * ts - 2.0 * h;
    if (ts < 0.0 || tc < -RS_NEG_TOL * tf) {
        rs_fail(err, "cruise structure does not fit");
        return -1;
    }
    memset(sol, 0, sizeof *sol);
    sol->structure = RS_AV;
    sol->ts = ts;
    sol->h = h;
    sol->jm = jm;
    sol->scale = E;
    sol->vm = rs->vlim;
    start_segments(rs, ts, sol);
    sol->cruise = py_max0(tc);
    return 0;
}

/* ---- structure B: braked entry ------------------------------------------------------------- */

/* [+j ta, alim tp, -j tb, +j td] of total T1 ending at acceleration c jlim. */
static void piece_B(const rs_t *rs, double c, double T1, double td, double pieces[4])
{
    double ta = 0.5 * (T1 + c) - td, tb = 0.5 * (T1 - c), tp = 0.0;
    if (rs->jlim * ta > rs->alim) {
        ta = rs->t1;
        tb = rs->t1 + td - c;
        tp = T1 - ta - tb - td;
    }
    pieces[0] = ta;
    pieces[1] = tp;
    pieces[2] = tb;
    pieces[3] = td;
}

/* [+j ta, alim tp, -j tb] ending at acceleration c jlim and velocity v.  Without the
 * plateau, tb = ta - c and v = jlim (ta^2 - c^2/2). */
static void piece_B_to_velocity(const rs_t *rs, double c, double v, double pieces[4])
{
    const double jl = rs->jlim, al = rs->alim;
    double ta = sqrt(py_max0(v / jl + 0.5 * c * c)), tb = ta - c, tp = 0.0;
    if (jl * ta > al) {
        ta = rs->t1;
        tb = rs->t1 - c;
        tp = (v - 0.5 * al * rs->t1 - 0.5 * jl * (rs->t1_sq - c * c)) / al;
    }
    pieces[0] = ta;
    pieces[1] = tp;
    pieces[2] = tb;
    pieces[3] = 0.0;
}

static void segments_B(const rs_t *rs, const double pieces[4], rs_sol_t *sol)
{
    set_seg(&sol->seg[0], EMTRAJ_PLAN_ARC_JERK_UP, pieces[0], rs->jlim, (double)NAN);
    set_seg(&sol->seg[1], EMTRAJ_PLAN_ARC_ACCEL, pieces[1], 0.0, (double)NAN);
    set_seg(&sol->seg[2], EMTRAJ_PLAN_ARC_JERK_DOWN, pieces[2], -rs->jlim, (double)NAN);
    set_seg(&sol->seg[3], EMTRAJ_PLAN_ARC_JERK_UP, pieces[3], rs->jlim, (double)NAN);
    sol->nseg = 4;
}

/* The state (p, v, a) from rest after the first three segments of a braked entry (entry: the
 * end of its -jlim piece) and after all four (end), the chain walked once. */
static void chain_B(const ep_seg_t seg[4], double entry[3], double end[3])
{
    ep_chain_end(seg, 3, 0.0, 0.0, 0.0, entry);
    ep_chain_end(seg + 3, 1, entry[0], entry[1], entry[2], end);
}

/* Python's sum() of the four pieces (from 0, left to right). */
static double pieces_sum(const double pieces[4])
{
    return 0.0 + pieces[0] + pieces[1] + pieces[2] + pieces[3];
}

/* A member of the braked-entry family: half arc h, end-jerk ratio r (j_m cosh(lambda h) =
 * -r jlim, so the arc is entered at acceleration c jlim, c = r tanh(lambda h)/lambda), and
 * a final +jlim piece td before the arc (r = 1, td = 0: the jerk-continuous junction of
 * structure B; r = 0: the double-S; r < 0: the -jlim ramp takes a below 0, the velocity
 * overshoots and the arc dips).  Its residual in sol->res. */
/* A member's entry up to its pieces (the first half of member_B, all the ramps need): the
 * basis at h, the entry ratio c and the centre jerk jm. */
typedef struct {
    double E;     /* the basis's scale */
    rs_basis_t b; /* the basis at h */
    double c;     /* s, the entry acceleration over jlim */
    double jm;    /* rad/s^3, the centre jerk (times e^{E}) */
} rs_entry_t;

static rs_entry_t member_entry(const rs_t *rs, double h, double r, int cruise, double td,
                               double pieces[4])
{
    rs_entry_t en;
    en.E = fn_scale(rs, h);
    en.b = fn_basis(rs, h, en.E);
    /* the entry ratio of the jerk-continuous junction (r = 1) is tanh(lambda h)/lambda */
    en.c = r * (en.b.S1 / en.b.ch);
    en.jm = h > 0.0 ? -en.c * rs->jlim / en.b.S1 : 0.0;
    if (cruise)
        piece_B_to_velocity(rs, en.c, rs->vlim + en.jm * en.b.C2, pieces);
    else
        piece_B(rs, en.c, 0.5 * rs->tf - h, td, pieces);
    return en;
}

/* The shorter of a member's ta and tb (both must fit). */
static double shorter_ramp(const double pieces[4])
{
    return pieces[2] < pieces[0] ? pieces[2] : pieces[0];
}

static void member_B(const rs_t *rs, double h, double r, int cruise, double td, rs_sol_t *sol)
{
    const rs_entry_t en = member_entry(rs, h, r, cruise, td, sol->pieces);
    const double c = en.c, jm = en.jm;
    const rs_basis_t b = en.b;
    double end[3], entry[3], v_b, a_b;
    sol->a_entry = 0.0; /* every other field is set below (a braked entry builds ~2,000) */
    segments_B(rs, sol->pieces, sol);
    chain_B(sol->seg, entry, end);
    if (cruise) {
        const double tc = rs->tf - 2.0 * (pieces_sum(sol->pieces) + h);
        sol->res = 2.0 * (end[0] + rs->vlim * h + jm * b.S3) + rs->vlim * tc - rs->D;
        sol->vm = rs->vlim;
        sol->cruise = tc;
    } else {
        sol->vm = end[1] - jm * b.C2;
        sol->cruise = 0.0;
        sol->res = end[0] + sol->vm * h + jm * b.S3 - 0.5 * rs->D;
    }
    /* the entry's peak velocity: where its -jlim piece crosses a = 0 when it ends at
     * a_b < 0, v_b + a_b^2/(2 jlim) (c < 0, or td > 0); else the arc's centre */
    v_b = entry[1];
    a_b = entry[2];
    if (a_b < 0.0)
        sol->v_peak = v_b + 0.5 * a_b * a_b / rs->jlim;
    else /* Python's max(v, vm) */
        sol->v_peak = sol->vm > end[1] ? sol->vm : end[1];
    sol->a_low = (c - td < c ? c - td : c) * rs->jlim;
    sol->structure = cruise ? RS_BV : RS_B;
    sol->ts = pieces_sum(sol->pieces);
    sol->h = h;
    sol->jm = jm;
    sol->scale = en.E;
}

/* Members of one solve_member remembered by h: each root search starts from both ends of
 * its bracket, which the search or the check before it has evaluated already. */
#define RS_MEMO 4

typedef struct {
    double r, td;
    int cruise;
    double memo_h[RS_MEMO];     /* s, the half arcs evaluated */
    double memo_res[RS_MEMO];   /* rad, their residuals (NAN: only the ramps were formed) */
    double memo_ramps[RS_MEMO]; /* s, their shorter ramps */
    int memo_n, memo_next;      /* entries held, the next to replace */
    rs_sol_t last;              /* the member built last, at h = last_h (s) */
    double last_h;
} rs_member_arg_t;

/* The memo's entry at h, or -1. */
static int memo_find(const rs_member_arg_t *m, double h)
{
    int i;
    for (i = 0; i < m->memo_n; ++i)
        if (m->memo_h[i] == h)
            return i;
    return -1;
}

/* Remember (h, res, ramps) in entry i (-1: a new one, replacing the oldest). */
static void memo_put(rs_member_arg_t *m, int i, double h, double res, double ramps)
{
    if (i < 0) {
        i = m->memo_next;
        m->memo_next = (i + 1) % RS_MEMO;
        if (m->memo_n < RS_MEMO)
            ++m->memo_n;
    }
    m->memo_h[i] = h;
    m->memo_res[i] = res;
    m->memo_ramps[i] = ramps;
}

static double member_ramps(const rs_t *rs, double h, void *arg)
{
    rs_member_arg_t *m = (rs_member_arg_t *)arg;
    const int i = memo_find(m, h);
    double pieces[4], ramps;
    if (i >= 0)
        return m->memo_ramps[i];
    (void)member_entry(rs, h, m->r, m->cruise, m->td, pieces);
    ramps = shorter_ramp(pieces);
    memo_put(m, -1, h, (double)NAN, ramps);
    return ramps;
}

static double member_res(const rs_t *rs, double h, void *arg)
{
    rs_member_arg_t *m = (rs_member_arg_t *)arg;
    const int i = memo_find(m, h);
    if (i >= 0 && !isnan(m->memo_res[i]))
        return m->memo_res[i];
    member_B(rs, h, m->r, m->cruise, m->td, &m->last);
    m->last_h = h;
    memo_put(m, i, h, m->last.res, shorter_ramp(m->last.pieces));
    return m->last.res;
}

/* Python's min() of n values: the first unless a later one is smaller. */
static double py_min(const double *x, int n)
{
    double m = x[0];
    int i;
    for (i = 1; i < n; ++i)
        if (x[i] < m)
            m = x[i];
    return m;
}

/* The root in h of the braked-entry family for end-jerk ratio r and final piece td; both roots
 * (the ramps' end, then the residual) start warm (warm_root) from the member solved before in
 * the same family (rs->hints). */
static int solve_member(const rs_t *rs, double r, int cruise, double td, rs_sol_t *sol,
                        rs_err_t *err)
{
    const double tf = rs->tf, lo = 1e-12 * tf;
    rs_member_arg_t arg;
    double hmax = 0.5 * tf, h;
    int i;
    arg.r = r;
    arg.td = td;
    arg.cruise = cruise;
    arg.memo_n = arg.memo_next = 0;
    arg.last_h = (double)NAN;
    /* shorten the arc until both ramps fit; both roots start warm from the member solved
     * before in the same family (warm_root) */
    if (member_ramps(rs, hmax, &arg) < 0.0 &&
        member_root(rs, member_ramps, &arg, lo, hmax, RS_RAMPS_XTOL * tf, &hmax, err,
                    &rs->hints[2 * cruise], r - td / tf))
        return -1;
    if (member_root(rs, member_res, &arg, lo, hmax, RS_MEMBER_XTOL * tf, &h, err,
                    &rs->hints[2 * cruise + 1], r - td / tf))
        return -1;
    if (arg.last_h == h)
        *sol = arg.last;
    else
        member_B(rs, h, r, cruise, td, sol);
    if (py_min(sol->pieces, 4) < -RS_NEG_TOL * tf || sol->cruise < -RS_NEG_TOL * tf) {
        rs_fail(err, "braked entry does not fit");
        return -1;
    }
    sol->cruise = py_max0(sol->cruise);
    for (i = 0; i < 4; ++i)
        sol->seg[i].duration = py_max0(sol->pieces[i]);
    return 0;
}

static int arc_jerk_ok(const rs_t *rs, const rs_sol_t *sol)
{
    if (isinf(rs->jlim))
        return 1;
    return fabs(sol->jm) * fn_basis(rs, sol->h, sol->scale).ch <= rs->jlim * (1.0 + RS_LIMIT_SLACK);
}

/* Within the limits: the arc's end jerk, the velocity (at the arc's centre, or the entry's
 * peak where it overshoots) and the lowest acceleration (c jlim at the arc's ends, or
 * (c - td) jlim before the last +jlim piece).  Plain members (A, A+v) have v_peak = vm and
 * a_low = 0. */
static int member_ok(const rs_t *rs, const rs_sol_t *sol)
{
    return arc_jerk_ok(rs, sol) && sol->vm <= rs->vlim * (1.0 + RS_LIMIT_SLACK) &&
           sol->v_peak <= rs->vlim * (1.0 + RS_LIMIT_SLACK) &&
           -sol->a_low <= rs->alim * (1.0 + RS_LIMIT_SLACK);
}

/* How far a member without a cruise is within the velocity and acceleration limits member_ok
 * checks, the lesser of (limit - value)/limit over them (< 0 outside; INFINITY without either
 * limit; regen.RegenSolver.member_margin): where a family's members stop fitting, the root
 * that fitting_end interpolates.  (The arc's end jerk is |r| jlim, within the limit by
 * construction on the searches' |r| <= 1.) */
static double member_margin(const rs_t *rs, const rs_sol_t *sol)
{
    const double slack = 1.0 + RS_LIMIT_SLACK;
    const double v = sol->v_peak > sol->vm ? sol->v_peak : sol->vm; /* Python's max(vm, v_peak) */
    double m = INFINITY, lim;
    lim = rs->vlim * slack;
    if (!isinf(lim)) {
        const double t = (lim - v) / lim;
        m = t < m ? t : m;
    }
    lim = rs->alim * slack;
    if (!isinf(lim)) {
        const double t = (lim + sol->a_low) / lim;
        m = t < m ? t : m;
    }
    return m;
}

/* ---- arcs and energy ------------------------------------------------------------------------ */

/* Move-frame arcs of a solution (first half, centre, mirrored second half; RegenSolver.arcs).
 * Returns the count, or 0 when they do not fit in cap. */
static size_t build_arcs(const rs_t *rs, const rs_sol_t *sol, ep_arc_t *out, size_t cap)
{
    const double tf = rs->tf, D = rs->D, lam = rs->lam;
    const double ts = sol->ts, h = sol->h, jm = sol->jm, vm = sol->vm, E = sol->scale;
    size_t n_half, n, i, need;
    int plus_v = sol->structure == RS_AV || sol->structure == RS_BV;
    if (cap < sol->nseg)
        return 0;
    n_half = ep_chain_arcs(sol->seg, sol->nseg, 0.0, 0.0, 0.0, 0.0, out, cap);
    n = n_half;
    if (sol->cruise <= 0.0 && !plus_v) {
        /* the centre arc, whole, then the mirrored start */
        if (h > 0.0) {
            const ep_arc_t centre = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, ts, 2.0 * h, lam, 0.5 * D,
                                           vm, 0.0, jm, E);
            need = ep_arc_span(&centre, EMTRAJ_PLAN_ARC_OPTIMAL, ts, -h, 2.0 * h, 0.0, out + n,
                               cap - n);
            if (need > cap - n)
                return 0;
            n += need;
        }
    } else {
        /* the half arc ends at the cruise: anchor state (pc, vlim, 0, jm) at its end */
        const double pc = 0.5 * D - 0.5 * sol->cruise * vm;
        if (h > 0.0) {
            const ep_arc_t probe = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, ts, h, lam, pc, vm, 0.0, jm, E);
            need = ep_arc_span(&probe, EMTRAJ_PLAN_ARC_OPTIMAL, ts, -h, h, 0.0, out + n, cap - n);
            if (need > cap - n)
                return 0;
            n += need;
        }
        n_half = n;
        if (sol->cruise > 0.0) {
            if (n >= cap)
                return 0;
            out[n++] = ep_arc_make(EMTRAJ_PLAN_ARC_CRUISE, ts + h, sol->cruise, 0.0, 0.5 * D, vm, 0.0,
                              0.0, 0.0);
        }
    }
    if (n + n_half > cap)
        return 0;
    for (i = 0; i < n_half; ++i)
        out[n + i] = ep_mirror_arc(&out[n_half - 1 - i], tf, D);
    return n + n_half;
}

/* Regenerative energy of a move-frame solution, J (RegenSolver.energy): the closed-form
 * integral of P over the arcs of build_arcs, summed in their order, but with only the half
 * held (the centre pieces are integrated as they are made, and each mirrored arc's energy is
 * formed with its original's, from the same integrals: so the stack holds RS_HALF_ARCS
 * arcs, not the whole table).  NAN when the half does not fit. */
static double sol_energy(const rs_t *rs, const rs_sol_t *sol)
{
    const double D = rs->D, lam = rs->lam;
    const double ts = sol->ts, h = sol->h, jm = sol->jm, vm = sol->vm, E = sol->scale;
    const int plus_v = sol->structure == RS_AV || sol->structure == RS_BV;
    const int whole_centre = sol->cruise <= 0.0 && !plus_v;
    ep_arc_t half[RS_HALF_ARCS];
    double e_mirror[RS_HALF_ARCS]; /* J, the energies of the mirrored half, formed with the half */
    size_t n_half, n, i;
    double total = 0.0;
    if (sol->nseg > RS_HALF_ARCS)
        return (double)NAN;
    n_half = ep_chain_arcs(sol->seg, sol->nseg, 0.0, 0.0, 0.0, 0.0, half, RS_HALF_ARCS);
    if (!whole_centre && h > 0.0) {
        const ep_arc_t probe = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, ts, h, lam,
                                      0.5 * D - 0.5 * sol->cruise * vm, vm, 0.0, jm, E);
        n = ep_span_count(lam, h, 0.0);
        if (n > RS_HALF_ARCS - n_half)
            return (double)NAN;
        for (i = 0; i < n; ++i)
            half[n_half++] = ep_span_piece(&probe, EMTRAJ_PLAN_ARC_OPTIMAL, ts, -h, h, n, i);
    }
    for (i = 0; i < n_half; ++i)
        total += ep_arc_regen_energy_pair(&half[i], &rs->coef, &e_mirror[i]);
    if (whole_centre && h > 0.0) {
        const ep_arc_t centre = ep_arc_make(EMTRAJ_PLAN_ARC_OPTIMAL, ts, 2.0 * h, lam, 0.5 * D, vm, 0.0,
                                       jm, E);
        n = ep_span_count(lam, 2.0 * h, 0.0);
        for (i = 0; i < n; ++i) {
            const ep_arc_t piece = ep_span_piece(&centre, EMTRAJ_PLAN_ARC_OPTIMAL, ts, -h, 2.0 * h,
                                                 n, i);
            total += ep_arc_regen_energy(&piece, &rs->coef);
        }
    } else if (!whole_centre && sol->cruise > 0.0) {
        const ep_arc_t cruise = ep_arc_make(EMTRAJ_PLAN_ARC_CRUISE, ts + h, sol->cruise, 0.0, 0.5 * D,
                                       vm, 0.0, 0.0, 0.0);
        total += ep_arc_regen_energy(&cruise, &rs->coef);
    }
    for (i = n_half; i-- > 0;)
        total += e_mirror[i];
    return total;
}

/* ---- the braked-entry minimisations --------------------------------------------------------- */

/* The last point from `inside` (fits) towards `outside` (does not) that fits, by
 * RS_BISECTIONS halvings of the bracket (regen.fitting_end).  The halvings stop after
 * RS_COARSE_BISECTIONS unless cost(the end so far, ctx) < e_anchor: in r, the energy against
 * the anchor's (only an end cheaper than the member the search started from may be the
 * family's optimum; where it is not, the energy rises towards that end); in td, the energy's
 * slope against 0 (the energy still falls there).
 *
 * probe(x) tells whether the member x fits, with its margin to the limits (member_margin;
 * NAN where it does not solve) and its residual at the shortest arc (member_reach: the
 * member stops solving where that changes sign).  The halvings are those of a plain
 * bisection, but a midpoint is tested only where the place of the family's end is not known
 * yet: the end is held in a bracket [p_in, p_out] (p_in fits, p_out does not), which each
 * probe narrows at the root of the fit function (fit_value) interpolated between the
 * bracket's ends (regula falsi, the Illinois way: the end kept twice has its value halved),
 * or at the midpoint where that is not known at p_out.  A midpoint on p_in's side fits and one
 * on p_out's side does not, so where the members that fit form an interval the end is the
 * bisection's to the bit, after a few probes instead of one per halving. */
typedef int (*rs_probe_fn)(const rs_t *rs, double x, double *margin, double *reach);

/* The fit function of fitting_end at x (regen.fitting_end's fit_value): the lesser of the
 * margin and the reach over reach_in (the reach at the search's inside end), NAN where
 * neither is known or where its sign disagrees with whether x fits; returns whether x fits. */
static int fit_value(const rs_t *rs, rs_probe_fn probe, double x, double reach_in, double *value)
{
    double margin, reach, v = (double)NAN;
    const int fits = probe(rs, x, &margin, &reach);
    if (reach_in != 0.0 && isfinite(reach / reach_in))
        v = reach / reach_in;
    if (!isnan(margin))
        v = isnan(v) ? margin : (v < margin ? v : margin); /* Python's min(margin, v) */
    if (!isnan(v) && (v >= 0.0) != (fits != 0))
        v = (double)NAN;
    *value = v;
    return fits;
}

static double fitting_end(const rs_t *rs, rs_probe_fn probe, double inside, double outside,
                          ep_fn1 cost, void *ctx, double e_anchor)
{
    const double d = outside > inside ? 1.0 : -1.0; /* the direction from inside to outside */
    double margin, reach_in, p_in, m_in, p_out, m_out;
    int i, kept = 0; /* the bracket's end the last probe kept: +1 p_in, -1 p_out (Illinois) */
    (void)probe(rs, inside, &margin, &reach_in);
    p_in = inside;
    (void)fit_value(rs, probe, inside, reach_in, &m_in);
    p_out = outside;
    (void)fit_value(rs, probe, outside, reach_in, &m_out);
    for (i = 0; i < RS_BISECTIONS; ++i) {
        if (i == RS_COARSE_BISECTIONS && !(cost(inside, ctx) < e_anchor))
            break;
        const double mid = 0.5 * (inside + outside);
        while (d * (mid - p_in) > 0.0 && d * (p_out - mid) > 0.0) { /* the end not known there */
            double x = mid, m;
            if (!isnan(m_in) && !isnan(m_out) && m_in > m_out) {
                x = p_in + (p_out - p_in) * (m_in / (m_in - m_out));
                if (!(d * (x - p_in) > 0.0 && d * (p_out - x) > 0.0))
                    x = mid;
            }
            if (fit_value(rs, probe, x, reach_in, &m)) {
                p_in = x;
                m_in = m;
                if (kept == -1 && !isnan(m_out))
                    m_out *= 0.5;
                kept = -1;
            } else {
                p_out = x;
                m_out = m;
                if (kept == 1 && !isnan(m_in))
                    m_in *= 0.5;
                kept = 1;
            }
        }
        if (d * (mid - p_in) <= 0.0)
            inside = mid;
        else
            outside = mid;
    }
    return inside;
}

/* The members without a cruise solved by one plan, remembered by (r, td) as the Python's
 * braked_entry remembers them (`solved`, `energies`): the search asks for the ends of the
 * family several times (whether they fit, their energies, their switching functions).  An
 * entry keeps the root h, not the member: member_at rebuilds it (one member_B, the same
 * numbers solve_member returned), so that the memo costs the stack little. */
#define RS_ENTRY_MEMO 4

typedef struct {
    double r, td;  /* the member's end-jerk ratio and final +jlim piece (s) */
    int solved;    /* solve_member found it */
    int fits;      /* and it is within the limits (member_ok) */
    double h;      /* s, its half arc (the root) */
    double energy; /* J, its energy once asked for (NAN before) */
    double margin; /* its member_margin (NAN: it does not solve) */
    double reach;  /* rad, its member_reach once asked for (NAN before) */
} rs_memo_entry_t;

struct rs_entry_memo {
    rs_memo_entry_t entry[RS_ENTRY_MEMO];
    int n, next; /* entries held, the next to replace */
};

/* The member (r, td) without a cruise at its root h, as solve_member returned it. */
static void member_at(const rs_t *rs, const rs_memo_entry_t *e, rs_sol_t *sol)
{
    int i;
    member_B(rs, e->h, e->r, 0, e->td, sol);
    sol->cruise = py_max0(sol->cruise);
    for (i = 0; i < 4; ++i)
        sol->seg[i].duration = py_max0(sol->pieces[i]);
}

/* The memo's entry of the member (r, td), solved now if it is not held (replacing the oldest). */
static rs_memo_entry_t *memo_member(const rs_t *rs, double r, double td)
{
    struct rs_entry_memo *m = rs->memo;
    rs_memo_entry_t *e;
    rs_sol_t sol;
    int i;
    for (i = 0; i < m->n; ++i)
        if (m->entry[i].r == r && m->entry[i].td == td)
            return &m->entry[i];
    e = &m->entry[m->next];
    m->next = (m->next + 1) % RS_ENTRY_MEMO;
    if (m->n < RS_ENTRY_MEMO)
        ++m->n;
    e->r = r;
    e->td = td;
    e->solved = solve_member(rs, r, 0, td, &sol, NULL) == 0;
    e->fits = e->solved && member_ok(rs, &sol);
    e->h = sol.h;
    e->energy = (double)NAN;
    e->margin = e->solved ? member_margin(rs, &sol) : (double)NAN;
    e->reach = (double)NAN;
    return e;
}

/* The member without a cruise within the limits (regen.braked_entry's member()); 0 when it
 * fits. */
static int entry_member(const rs_t *rs, double r, double td, rs_sol_t *sol)
{
    const rs_memo_entry_t *e = memo_member(rs, r, td);
    if (!e->fits)
        return -1;
    member_at(rs, e, sol);
    return 0;
}

static int fits_r(const rs_t *rs, double r)
{
    return memo_member(rs, r, 0.0)->fits;
}

static int fits_td(const rs_t *rs, double td)
{
    return memo_member(rs, -1.0, td)->fits;
}

/* The residual of the member (r, td) without a cruise at the shortest arc its solve tries
 * (h = 1e-12 tf, rad; regen.RegenSolver.reach): the root in h stops existing where this changes
 * sign (the arc shrinks to nothing), so fitting_end interpolates its root too. */
static double member_reach(const rs_t *rs, double r, double td)
{
    rs_sol_t sol;
    member_B(rs, 1e-12 * rs->tf, r, 0, td, &sol);
    return sol.res;
}

/* fitting_end's probe of the member (r, td): whether it fits, its margin and its reach. */
static int probe_member(const rs_t *rs, double r, double td, double *margin, double *reach)
{
    rs_memo_entry_t *e = memo_member(rs, r, td);
    if (isnan(e->reach))
        e->reach = member_reach(rs, r, td);
    *margin = e->margin;
    *reach = e->reach;
    return e->fits;
}

static int probe_r(const rs_t *rs, double r, double *margin, double *reach)
{
    return probe_member(rs, r, 0.0, margin, reach);
}

static int probe_td(const rs_t *rs, double td, double *margin, double *reach)
{
    return probe_member(rs, -1.0, td, margin, reach);
}

typedef struct {
    const rs_t *rs;
    double r;       /* the fixed r of a minimisation over td */
    double penalty; /* J, the cost of a member that does not fit: above every member */
} rs_cost_ctx_t;

/* Energy of the member (r, td), J; the penalty when it does not fit. */
static double entry_cost(const rs_cost_ctx_t *cc, double r, double td)
{
    rs_memo_entry_t *e = memo_member(cc->rs, r, td);
    if (!e->fits)
        return cc->penalty;
    if (isnan(e->energy)) {
        rs_sol_t sol;
        member_at(cc->rs, e, &sol);
        e->energy = sol_energy(cc->rs, &sol);
    }
    return e->energy;
}

/* The integral of g = 2 R a + 2 Q (D/2 - p) - mu (T - t) (entry_switching) over one
 * constant-jerk piece (duration d, jerk j) entered in the state st = (p, v, a, t), in closed form
 * (RegenSolver.g_piece); st is advanced to the piece's end. */
static double g_piece(const rs_t *rs, double mu, double d, double j, double st[4])
{
    const double R = rs->coef.R, Q = rs->coef.Q, T = 0.5 * rs->tf, half_D = 0.5 * rs->D;
    const double p = st[0], v = st[1], a = st[2], t = st[3];
    const double int_p = d * (p + d * (0.5 * v + d * (a / 6.0 + d * j / 24.0)));
    const double dv = d * (a + 0.5 * d * j);
    st[0] = p + d * (v + d * (0.5 * a + d * j / 6.0));
    st[1] = v + dv;
    st[2] = a + d * j;
    st[3] = t + d;
    return 2.0 * R * dv + 2.0 * Q * (half_D * d - int_p) - mu * (d * (T - t - 0.5 * d));
}

/* The switching function G at the start of a member's -jlim piece (no cruise;
 * RegenSolver.entry_switching): the family's optimality condition in r (docs/method.md, "The
 * braked entry's optimum").  G(t) is the integral from t to the junction ts of
 * g = 2 R a + 2 Q (D/2 - p) - mu (T - t), T = tf/2, mu = 2 Q v(ts) + 2 R r jlim (the multiplier
 * that makes g vanish on the arc, whose jerk at ts is -r jlim), each constant-jerk piece in
 * closed form. */
static double entry_switching(const rs_t *rs, const rs_sol_t *sol, double r)
{
    const double R = rs->coef.R, Q = rs->coef.Q;
    double end[3], st[4], mu, total = 0.0;
    size_t i;
    ep_chain_end(sol->seg, 4, 0.0, 0.0, 0.0, end);
    mu = 2.0 * Q * end[1] + 2.0 * R * r * rs->jlim;
    ep_chain_end(sol->seg, 2, 0.0, 0.0, 0.0, st);
    st[3] = sol->pieces[0] + sol->pieces[1];
    for (i = 2; i < 4; ++i)
        total += g_piece(rs, mu, sol->seg[i].duration, sol->seg[i].jerk, st);
    return total;
}

/* The derivative of the energy along the family in td at r = -1, over 2 jlim
 * (RegenSolver.td_slope): t1' G(t1) + t2' G(t2) - 2 t3' G(t3) over the entry's switch times
 * t1 = ta, t2 = ta + tp, t3 = t2 + tb, each t_k' = dt_k/dtd + dt_k/dh h' with the half arc
 * following the position condition, h' = -res_td/res_h (the pieces' derivatives from
 * piece_B's closed forms, the residual's from the entry's states: lengthening piece k by e
 * moves the entry's end by e (a_k + u_k rho, v_k + a_k rho + u_k rho^2/2) in (v, p), rho the
 * time after piece k). */
static double td_slope(const rs_t *rs, const rs_sol_t *sol)
{
    static const double PLATEAU[4][3] = {{0.0, 0.0, 0.0}, {1.0, 1.0, -2.0}, {-1.0, 0.0, 1.0},
                                         {0.0, 0.0, 1.0}};
    static const double RAMPS[4][3] = {{0.5, 0.5, -1.0}, {0.0, 0.0, 0.0}, {-0.5, 0.5, 0.0},
                                       {0.0, 0.0, 1.0}};
    const double R = rs->coef.R, Q = rs->coef.Q;
    const double jl = rs->jlim, r = -1.0, h = sol->h, E = sol->scale;
    const rs_basis_t b = fn_basis(rs, h, E);
    const double tau = b.S1 / b.ch;
    const double sech2 = E == 0.0 ? 1.0 / (b.ch * b.ch) : 0.0;
    const double W = (b.S3 - h * b.C2) / b.ch;
    const double dW = -tau * (h + rs->lam * rs->lam * W);
    const double(*dpieces)[3] = sol->pieces[1] != 0.0 ? PLATEAU : RAMPS;
    const double dc_dh = r * sech2;
    const double ts = pieces_sum(sol->pieces);
    double d_h[4], d_td[4], integrals[4], end[3], st[4] = {0.0, 0.0, 0.0, 0.0};
    double mu, res_h, res_td = 0.0, dh, G1, G2, G3, t1, t2, t3;
    int k;
    ep_chain_end(sol->seg, 4, 0.0, 0.0, 0.0, end);
    mu = 2.0 * Q * end[1] + 2.0 * R * r * jl;
    res_h = end[1] - r * jl * dW;
    for (k = 0; k < 4; ++k) {
        const double j = sol->seg[k].jerk;
        double rho, dres;
        d_h[k] = dpieces[k][0] * dc_dh - dpieces[k][1];
        d_td[k] = dpieces[k][2];
        integrals[k] = g_piece(rs, mu, sol->seg[k].duration, j, st);
        rho = ts - st[3];
        dres = st[1] + st[2] * rho + 0.5 * j * rho * rho + h * (st[2] + j * rho);
        res_h += dres * d_h[k];
        res_td += dres * d_td[k];
    }
    dh = -res_td / res_h;
    G1 = integrals[1] + integrals[2] + integrals[3];
    G2 = integrals[2] + integrals[3];
    G3 = integrals[3];
    t1 = d_td[0] + d_h[0] * dh;
    t2 = t1 + d_td[1] + d_h[1] * dh;
    t3 = t2 + d_td[2] + d_h[2] * dh;
    return 0.5 * (t1 * G1 + t2 * G2) - t3 * G3;
}

/* td_slope of the member (-1, td) (NAN when it does not solve). */
static double slope_in_td(double td, void *ctx)
{
    const rs_t *rs = (const rs_t *)ctx;
    const rs_memo_entry_t *e = memo_member(rs, -1.0, td);
    rs_sol_t sol;
    if (!e->solved)
        return (double)NAN;
    member_at(rs, e, &sol);
    return td_slope(rs, &sol);
}

/* The td in (0, td_hi) where the family's energy at r = -1 is stationary
 * (RegenSolver.stationary_td): the root of td_slope (xtol RS_R_XTOL tf); 0 with it in *td, or
 * -1 (no sign change, or a member that does not solve). */
static int stationary_td(const rs_t *rs, double td_hi, double *td)
{
    const double s_lo = slope_in_td(0.0, (void *)rs);
    const double s_hi = isnan(s_lo) ? (double)NAN : slope_in_td(td_hi, (void *)rs);
    if (!((s_lo < 0.0 && 0.0 < s_hi) || (s_hi < 0.0 && 0.0 < s_lo)))
        return -1;
    return ep_brent_root(slope_in_td, (void *)rs, 0.0, td_hi, RS_R_XTOL * rs->tf, RS_RTOL,
                         RS_MAXITER, td) == 0 ? 0 : -1;
}

/* The switching function of the member r (NAN when it does not solve: the root gives up). */
static double switching_in_r(double r, void *ctx)
{
    const rs_t *rs = (const rs_t *)ctx;
    const rs_memo_entry_t *e = memo_member(rs, r, 0.0);
    rs_sol_t sol;
    if (!e->solved)
        return (double)NAN;
    member_at(rs, e, &sol);
    return entry_switching(rs, &sol, r);
}

/* The r in (r_lo, r_hi) where the family's energy is stationary (RegenSolver.stationary_r):
 * the root of the switching function (ep_brent_root, xtol RS_R_XTOL); 0 with it in *r, or -1
 * when the function keeps its sign over the interval (the minimum is at an end) or a member on
 * the way does not solve. */
static int stationary_r(const rs_t *rs, double r_lo, double r_hi, double *r)
{
    const double s_lo = switching_in_r(r_lo, (void *)rs);
    const double s_hi = isnan(s_lo) ? (double)NAN : switching_in_r(r_hi, (void *)rs);
    if (!((s_lo < 0.0 && 0.0 < s_hi) || (s_hi < 0.0 && 0.0 < s_lo)))
        return -1;
    return ep_brent_root(switching_in_r, (void *)rs, r_lo, r_hi, RS_R_XTOL, RS_RTOL, RS_MAXITER,
                         r) == 0 ? 0 : -1;
}

static double cost_in_r(double r, void *ctx)
{
    return entry_cost((const rs_cost_ctx_t *)ctx, r, 0.0);
}

/* E + 10 |E| + 1, J: above every member of a family whose member of energy E fits (E < 0
 * with gravity's help). */
static double penalty_above(double e)
{
    return e + 10.0 * fabs(e) + 1.0;
}

/* A candidate (energy, r, td), ordered as Python orders tuples. */
typedef struct {
    double e, r, td;
} rs_cand_t;

static int cand_less(const rs_cand_t *x, const rs_cand_t *y)
{
    if (x->e != y->e)
        return x->e < y->e;
    if (x->r != y->r)
        return x->r < y->r;
    return x->td < y->td;
}

static rs_cand_t cand_min(const rs_cand_t *c, int n)
{
    rs_cand_t m = c[0];
    int i;
    for (i = 1; i < n; ++i)
        if (cand_less(&c[i], &m))
            m = c[i];
    return m;
}

/* The best braked entry without a cruise (regen.braked_entry); 0 with its energy in *e.
 * The family runs in r over [-1, 1]; the members within the limits form an interval about
 * r = 0 (the anchor: r = 0, else r = 1) whose ends, where one does not fit, are found by
 * bisection; a member that does not fit costs penalty_above(the anchor's energy).  The
 * candidates are a bounded minimisation of the energy over that interval (xatol 1e-10) and
 * its two ends; where the best is r = -1 the family goes on in td (a +jlim piece before the
 * arc, at most tf/4), with the same bisection for its end and a minimisation over
 * [0, td_end] (xatol 1e-10 tf). */
static int braked_entry(const rs_t *rs, double *e_out, rs_sol_t *sol)
{
    rs_cand_t cands[5], best;
    rs_cost_ctx_t cc;
    double anchor, e_anchor, r_lo, r_hi;
    int n = 0;
    if (fits_r(rs, 0.0))
        anchor = 0.0;
    else if (fits_r(rs, 1.0))
        anchor = 1.0;
    else
        return -1;
    cc.rs = rs;
    cc.r = -1.0;
    cc.penalty = 0.0;
    e_anchor = entry_cost(&cc, anchor, 0.0); /* it fits */
    cc.penalty = penalty_above(e_anchor);
    r_lo = fits_r(rs, -1.0) ? -1.0 : fitting_end(rs, probe_r, anchor, -1.0, cost_in_r, &cc, e_anchor);
    r_hi = fits_r(rs, 1.0) ? 1.0 : fitting_end(rs, probe_r, anchor, 1.0, cost_in_r, &cc, e_anchor);
    cands[n].e = entry_cost(&cc, r_lo, 0.0);
    cands[n].r = r_lo;
    cands[n++].td = 0.0;
    cands[n].e = entry_cost(&cc, r_hi, 0.0);
    cands[n].r = r_hi;
    cands[n++].td = 0.0;
    if (r_hi > r_lo) {
        double r;
        if (stationary_r(rs, r_lo, r_hi, &r) == 0) {
            cands[n].e = entry_cost(&cc, r, 0.0);
            cands[n].r = r;
            cands[n++].td = 0.0;
        }
    }
    best = cand_min(cands, n);
    if (r_lo == -1.0 && best.r < -1.0 + RS_R_ON_TD) {
        /* on along td */
        double td_hi = 0.25 * rs->tf, td;
        if (!fits_td(rs, td_hi)) /* refined only while the energy still falls there */
            td_hi = fitting_end(rs, probe_td, 0.0, td_hi, slope_in_td, (void *)rs, 0.0);
        if (stationary_td(rs, td_hi, &td) == 0) {
            cands[n].e = entry_cost(&cc, -1.0, td);
            cands[n].r = -1.0;
            cands[n++].td = td;
        }
        cands[n].e = entry_cost(&cc, -1.0, td_hi);
        cands[n].r = -1.0;
        cands[n++].td = td_hi;
        best = cand_min(cands, n);
    }
    if (!(best.e < cc.penalty) || entry_member(rs, best.r, best.td, sol))
        return -1;
    *e_out = best.e;
    return 0;
}

/* The derivative of the energy along the family with a cruise (B+v) in r, over 2
 * (RegenSolver.cruise_slope): with mu = 2 Q vlim, g vanishes on the cruise and is
 * 2 R j_m (t - t_c) on the half arc (t_c its end), so the energy moves with the entry's switch
 * times (G at ta and ta + tp, jlim each) and with the half arc itself,
 * 2 R j_m (j_m' (h C2 - S3) - j_m t_c' (C2 - h S1)); dE/dr = L_r + L_h h', h' = -res_r/res_h
 * (the pieces' derivatives from piece_B_to_velocity). */
static double cruise_slope(const rs_t *rs, const rs_sol_t *sol, double r)
{
    const double R = rs->coef.R, Q = rs->coef.Q;
    const double jl = rs->jlim, h = sol->h, E = sol->scale, lam2 = rs->lam * rs->lam;
    const rs_basis_t b = fn_basis(rs, h, E);
    const double tau = b.S1 / b.ch;
    const double sech2 = E == 0.0 ? 1.0 / (b.ch * b.ch) : 0.0;
    const double c_h = r * sech2, c_r = tau;
    const double v_h = -r * jl * b.S1 * sech2, v_r = -jl * b.C2 / b.ch;
    const double ta = sol->pieces[0], tp = sol->pieces[1], c = r * tau; /* the entry ratio */
    const double ts = pieces_sum(sol->pieces), mu = 2.0 * Q * rs->vlim, jm = sol->jm;
    double dp[3][2], d_h[3], d_r[3], integrals[3], st[4] = {0.0, 0.0, 0.0, 0.0};
    double res_h = 2.0 * jm * (b.C2 - lam2 * tau * b.S3), res_r = -2.0 * jl * b.S3 / b.ch;
    double G1, G2, decay, arc_r, arc_h, L_r, L_h;
    int k;
    if (tp != 0.0 || rs->jlim * ta > rs->alim) { /* after an alim plateau: d/d(c, v) */
        dp[0][0] = 0.0;
        dp[0][1] = 0.0;
        dp[1][0] = jl * c / rs->alim;
        dp[1][1] = 1.0 / rs->alim;
        dp[2][0] = -1.0;
        dp[2][1] = 0.0;
    } else {
        dp[0][0] = c / (2.0 * ta);
        dp[0][1] = 1.0 / (2.0 * jl * ta);
        dp[1][0] = 0.0;
        dp[1][1] = 0.0;
        dp[2][0] = dp[0][0] - 1.0;
        dp[2][1] = dp[0][1];
    }
    for (k = 0; k < 3; ++k) {
        const double j = sol->seg[k].jerk;
        double rho, dres;
        d_h[k] = dp[k][0] * c_h + dp[k][1] * v_h;
        d_r[k] = dp[k][0] * c_r + dp[k][1] * v_r;
        integrals[k] = g_piece(rs, mu, sol->seg[k].duration, j, st);
        rho = ts - st[3];
        dres = 2.0 * (st[1] + st[2] * rho + 0.5 * j * rho * rho) - 2.0 * rs->vlim;
        res_h += dres * d_h[k];
        res_r += dres * d_r[k];
    }
    G1 = integrals[1] + integrals[2];
    G2 = integrals[2];
    decay = E > 0.0 ? exp(-E) : 1.0;
    arc_r = 2.0 * R * decay * jm *
            ((-jl / b.ch) * (h * b.C2 - b.S3) - jm * (d_r[0] + d_r[1] + d_r[2]) * (b.C2 - h * b.S1));
    arc_h = 2.0 * R * decay * jm *
            ((-jm * lam2 * tau) * (h * b.C2 - b.S3) -
             jm * (d_h[0] + d_h[1] + d_h[2] + 1.0) * (b.C2 - h * b.S1));
    L_r = jl * (d_r[0] * G1 + (d_r[0] + d_r[1]) * G2) + arc_r;
    L_h = jl * (d_h[0] * G1 + (d_h[0] + d_h[1]) * G2) + arc_h;
    return L_r - L_h * res_r / res_h;
}

/* cruise_slope of the member r with a cruise (NAN when it does not solve). */
static double slope_in_cruise(double r, void *ctx)
{
    const rs_t *rs = (const rs_t *)ctx;
    rs_sol_t sol;
    if (solve_member(rs, r, 1, 0.0, &sol, NULL))
        return (double)NAN;
    return cruise_slope(rs, &sol, r);
}

/* The r in (0, 1) where the energy of the family with a cruise is stationary
 * (RegenSolver.stationary_cruise): the root of cruise_slope (xtol RS_R_XTOL), bracketed from
 * r = 1/2 by RS_CRUISE_PROBES towards the side the energy falls to; 0 with it in *r, or -1 (no
 * bracket, or a member that does not solve: a NAN slope compares false everywhere).  The slope
 * vanishes at r = 1 itself, so the bracket stops short of it. */
static int stationary_cruise(const rs_t *rs, double *r)
{
    double lo = 0.5, hi = 0.5, x = 0.5, s, ratio;
    const double s_mid = slope_in_cruise(0.5, (void *)rs);
    int k, probes, found = 0;
    if (isnan(s_mid))
        return -1;
    if (s_mid == 0.0) {
        *r = 0.5;
        return 0;
    }
    probes = s_mid < 0.0 ? RS_CRUISE_PROBES_UP : RS_CRUISE_PROBES_DOWN; /* towards r = 1 */
    ratio = s_mid < 0.0 ? RS_CRUISE_RATIO_UP : RS_CRUISE_RATIO_DOWN;
    for (k = 0; k < probes && !found; ++k) {
        x *= ratio;
        if (s_mid < 0.0) { /* the energy falls towards r = 1 */
            s = slope_in_cruise(1.0 - x, (void *)rs);
            if (isnan(s))
                return -1;
            if (s > 0.0) {
                hi = 1.0 - x;
                found = 1;
            }
        } else {
            s = slope_in_cruise(x, (void *)rs);
            if (isnan(s))
                return -1;
            if (s < 0.0) {
                lo = x;
                found = 1;
            } else {
                hi = x;
            }
        }
    }
    if (!found)
        return -1;
    return ep_brent_root(slope_in_cruise, (void *)rs, lo, hi, RS_R_XTOL, RS_RTOL, RS_MAXITER, r) == 0
               ? 0 : -1;
}

static double cost_cruise(double r, void *ctx)
{
    const rs_cost_ctx_t *cc = (const rs_cost_ctx_t *)ctx;
    rs_sol_t sol;
    if (solve_member(cc->rs, r, 1, 0.0, &sol, NULL))
        return cc->penalty;
    return member_ok(cc->rs, &sol) ? sol_energy(cc->rs, &sol) : cc->penalty;
}

/* The best braked entry with a cruise at vlim (regen.braked_entry_cruise): the
 * jerk-continuous junction (r = 1), which must fit, and the root of the energy's slope
 * (stationary_cruise), or where that has no bracket a bounded minimisation over r in [0, 1],
 * where a member that does not fit costs E_B + 10 |E_B| + 1, above every member. */
static int braked_entry_cruise(const rs_t *rs, double *e_out, rs_sol_t *sol)
{
    rs_cost_ctx_t cc;
    rs_sol_t sol_r;
    double e_B, r, f_min;
    if (solve_member(rs, 1.0, 1, 0.0, sol, NULL) || !member_ok(rs, sol))
        return -1;
    e_B = sol_energy(rs, sol);
    cc.rs = rs;
    cc.r = 0.0;
    cc.penalty = penalty_above(e_B);
    *e_out = e_B;
    if (stationary_cruise(rs, &r) == 0 && solve_member(rs, r, 1, 0.0, &sol_r, NULL) == 0 &&
        member_ok(rs, &sol_r)) { /* the root of the slope, when it fits */
        const double e_r = sol_energy(rs, &sol_r);
        if (e_r < e_B) { /* min() keeps the first of equals: the r = 1 member */
            *sol = sol_r;
            *e_out = e_r;
        }
        return 0;
    }
    /* no bracket of the slope's root: the bounded minimisation of the energy */
    r = ep_brent_min(cost_cruise, &cc, 0.0, 1.0, RS_R_XATOL, RS_MIN_MAXITER, &f_min);
    if (f_min < cc.penalty && solve_member(rs, r, 1, 0.0, &sol_r, NULL) == 0) {
        const double e_r = sol_energy(rs, &sol_r);
        if (e_r < e_B) { /* min() keeps the first of equals: the r = 1 member */
            *sol = sol_r;
            *e_out = e_r;
        }
    }
    return 0;
}

/* The cheaper of the two (the first of equals: without a cruise). */
static int solve_B(const rs_t *rs, rs_sol_t *best, rs_err_t *err)
{
    rs_sol_t sol_v;
    double e = 0.0, e_v = 0.0; /* set when have, have_v */
    const int have = braked_entry(rs, &e, best) == 0;
    const int have_v = braked_entry_cruise(rs, &e_v, &sol_v) == 0;
    if (!have && !have_v) {
        rs_fail(err, "no braked-entry structure fits");
        return -1;
    }
    if (!have || (have_v && e_v < e))
        *best = sol_v;
    return 0;
}

/* ---- driver -------------------------------------------------------------------------------- */

static int rs_solve(const rs_t *rs, rs_sol_t *sol, rs_err_t *err)
{
    int have;
    if (solve_A(rs, sol, err))
        return -1;
    have = 1;
    if (sol->vm > rs->vlim)
        have = solve_Av(rs, sol, NULL) == 0;
    if (!have || !arc_jerk_ok(rs, sol))
        return solve_B(rs, sol, err);
    return 0;
}

/* regen._case_name: the limits active in the start, then the cruise. */
static void case_name(const rs_sol_t *sol, char *out, size_t cap)
{
    int jerk = 0, accel = 0, n = 0;
    size_t i;
    char name[EMTRAJ_PLAN_TEXT];
    name[0] = '\0';
    for (i = 0; i < sol->nseg; ++i) {
        if (!(sol->seg[i].duration > 0.0))
            continue;
        jerk |= sol->seg[i].kind == EMTRAJ_PLAN_ARC_JERK_UP;
        accel |= sol->seg[i].kind == EMTRAJ_PLAN_ARC_ACCEL;
    }
    if (jerk) {
        strcat(name, "jerk");
        ++n;
    }
    if (accel) {
        strcat(name, n ? "+acceleration" : "acceleration");
        ++n;
    }
    if (sol->structure == RS_AV || sol->structure == RS_BV) {
        strcat(name, n ? "+velocity" : "velocity");
        ++n;
    }
    if (!n)
        strcat(name, "unconstrained");
    if (sol->structure == RS_B || sol->structure == RS_BV)
        strcat(name, " (jerk-saturated entry)");
    ep_copy_text(out, cap, name);
}

int ep_plan_regenerative(const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                         double D, double tf, ep_out_t *out, char *reason, size_t cap)
{
    return ep_plan_regenerative_sol(m_frame, lim, D, tf, out, NULL, reason, cap);
}

int ep_plan_regenerative_sol(const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                             double D, double tf, ep_out_t *out, ep_regen_sol_t *sol_out,
                             char *reason, size_t cap)
{
    rs_t rs;
    rs_sol_t sol;
    rs_err_t err;
    struct rs_entry_memo memo;
    rs_hint_t hints[4];
    size_t n;
    int i;
    memo.n = memo.next = 0;
    rs.memo = &memo;
    for (i = 0; i < 4; ++i)
        hints[i].ok = 0; /* the other fields are set with ok */
    rs.hints = hints;
    ep_coefficients(m_frame, &rs.coef);
    rs.motor = m_frame;
    rs.lam = sqrt(rs.coef.Q / rs.coef.R);
    rs.vlim = lim->velocity;
    rs.alim = lim->acceleration;
    rs.jlim = lim->jerk;
    rs.D = D;
    rs.tf = tf;
    rs.t1 = isfinite(rs.jlim) ? rs.alim / rs.jlim : 0.0;
    rs.t1_sq = pow(rs.t1, 2.0);
    err.text[0] = '\0';
    out->n = 0;
    out->fallback = 0;
    out->family[0] = '\0';
    out->case_name[0] = '\0';
    if (rs_solve(&rs, &sol, &err)) {
        snprintf(reason, cap,
                 "regenerative planner found no profile structure for this move (%s)", err.text);
        return EMTRAJ_PLAN_E_NO_MEMBER;
    }
    n = build_arcs(&rs, &sol, out->arcs, out->cap);
    if (n == 0) {
        snprintf(reason, cap, "regenerative planner: the profile's arcs do not fit in %lu",
                 (unsigned long)out->cap);
        return EMTRAJ_PLAN_E_CAPACITY;
    }
    out->n = n;
    ep_copy_text(out->family, sizeof out->family, RS_NAMES[sol.structure]);
    case_name(&sol, out->case_name, sizeof out->case_name);
    if (sol_out != NULL) { /* the solution dict the dissipative planner starts from */
        memset(sol_out, 0, sizeof *sol_out);
        ep_copy_text(sol_out->structure, sizeof sol_out->structure, RS_NAMES[sol.structure]);
        sol_out->ts = sol.ts;
        sol_out->h = sol.h;
        sol_out->jm = sol.jm;
        sol_out->scale = sol.scale;
        sol_out->cruise = sol.cruise;
        /* only the free start has an entry acceleration (the others leave it 0) */
        sol_out->a_entry = sol.a_entry != 0.0 ? sol.a_entry : (double)NAN;
        memcpy(sol_out->pieces, sol.pieces, sizeof sol_out->pieces);
    }
    return EMTRAJ_PLAN_OK;
}
