/*
 * emtraj_plan_dissip.c - the dissipative planner's search: the C twin of host/emtraj/dissip.py's
 * _hybr, _predict, Family, _descend*, the members outside the families, _families and
 * plan_dissipative's member choice.  The geometry (a member's arcs and end-condition residuals
 * from its unknowns and free lengths) is emtraj_plan_dissip_pieces.c's; the root finder and the
 * direction-set search are emtraj_plan_hybr.c's; Brent's bounded minimiser is
 * emtraj_plan_num.c's.
 *
 * The search (paper section 4).  Every structure is a family = prefix x suffix (prefix "arc",
 * "braked", "cruise"; suffix "brake", "short", "arc2") or a member outside the families.  A
 * member's unknowns (two or three times) are fixed by its end conditions at tf (v = 0 and
 * p = D, Eqs. 46-47, and the time for "short" and "arc2"): Powell's hybrid method from a
 * guess, each residual scaled by (D/tf, D, tf), accepted when every scaled residual is within
 * ROOT_ACCEPT (the step test alone can report no progress at a solution, or stop short of
 * one), and stopped early once they are within ROOT_FTOL.  A guess that is not defined (the
 * build is infeasible there) reads residuals of INFEASIBLE_RESIDUAL, as in Python; a solve
 * undefined at its guess and at all the points of hybr's first Jacobian is given up before
 * hybr runs (undefined_start: the Jacobian is zero), in both engines.
 *
 * Continuation.  A family's members are solved along its free lengths from their neighbours:
 * a table of solved members (params -> unknowns) seeds each new one from the nearest solved
 * member, extrapolated along the line to that member's own nearest (a secant predictor, used
 * within twice their gap), with ROOT_MAXFEV_WARM evaluations; then from the family's cold
 * guess (ROOT_MAXFEV) at the first and the last depth; when both fail the gap to the nearest
 * member is halved (HALVING_DEPTH times), so that the root finder follows the family instead of
 * jumping branches.  The "walk" used by the line descent seeds from the nearest member only.
 *
 * Eq. 48.  A family's free length is chosen by the bounded scalar minimiser on the exact
 * energy (ep_brent_min, the iterates of scipy's bounded minimize_scalar, xatol LENGTH_XTOL tf)
 * over the braking time T_b = tf - t_brake in (0, tf), after an anchor found along the coast
 * length sigma (the anchors `direct` solved in T_b at once add the fast start of the double-S,
 * the family's other end); infeasible members cost PENALTY_FACTOR times the anchor's energy,
 * growing with the distance to it.  Past the family's end (penalised_params): a length beyond
 * every solved member tries the cold guess only at the last halving, and once such a length
 * has found no member, the lengths at or past it cost the penalty without a solve.  The two
 * free lengths of "short" (sigma, sigma2) are searched by Powell's cycle of line descents
 * (descend_plane: from the anchor, downhill by continuation in steps that double and halve,
 * the bounded minimiser inside the bracket), or, where that is cut off or cornered, by the
 * bounded direction-set search (ep_powell).
 *
 * The families are skipped where they cannot matter (SHORT_GAIN_MIN, BRAKED_ENTRY_JERK,
 * CRUISE_MARGIN), rescued by anchors of a given braking time (RESCUE_T_B) when none anchors
 * along sigma, and the "arc2" families (the regenerative optimum's second half after a coast)
 * are tried when nothing beats the regenerative profile.  The cheapest member wins; members
 * within TIE_REL of it tie, and the one with the fewest arcs is taken.
 *
 * Memory.  No heap, no globals: the fixed arrays (scratch_t) are in the caller's workspace,
 * the rest on the stack.  A member has at most MEMBER_ARCS arcs before splitting (an optimal arc
 * spans ceil(k d / 600) pieces, and the optimal arcs of a member together last at most tf,
 * lambda tf <= 2e4: at most 37 pieces, plus a dozen polynomial pieces); a member that would
 * need more is infeasible.  The candidates keep
 * their unknowns and free lengths, not their arcs: the winner (and the few members whose arcs
 * the family rules read) is rebuilt from them, which gives the same arcs to the bit (the build
 * is deterministic).  A family's solved-member table holds SOLVED_CAP members (past that the
 * oldest entry is overwritten, which only changes which neighbour seeds a member); a line
 * descent memoises DESCENT_MEMO energies.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip.h"

/* ---- constants (dissip.py) ---------------------------------------------------------------- */

/* The member solve: the step tolerance (dimensionless, in units of the unknowns' scales, tf);
 * the early exit once the scaled residuals (v, p, t: relative to D/tf, D, tf) are within
 * ROOT_FTOL; the acceptance of a solve's result, each scaled residual within ROOT_ACCEPT;
 * the evaluation budgets from a cold guess and from a solved neighbour. */
#define ROOT_XTOL 1e-13
static const double ROOT_FTOL[3] = {1e-13, 1e-13, 1e-15};
#define ROOT_ACCEPT 1e-10
#define ROOT_MAXFEV 100
#define ROOT_MAXFEV_WARM 40
/* The scaled residuals of a guess where the member is not defined (dimensionless). */
#define INFEASIBLE_RESIDUAL 1e3
/* A member's shortest piece may be negative by this much of tf (rounding). */
#define PIECE_SLACK 1e-12
/* The free lengths' tolerance, relative to their scale (tf). */
#define LENGTH_XTOL 1e-6
/* scipy's bounded minimize_scalar default iteration budget. */
#define BOUNDED_MAXITER 500
/* The continuation's halvings of the gap to the nearest solved member. */
#define HALVING_DEPTH 3
/* Infeasible members cost this many times the anchor's energy (times 1 + distance/tf); the
 * floor keeps it positive at zero energy (J). */
#define PENALTY_FACTOR 10.0
#define PENALTY_FLOOR 1e-300
/* Powell's search over the two lengths of "short": xtol (relative to the box), ftol (relative
 * energy), the evaluation budget. */
#define POWELL_MAXFEV 400
/* descend_plane: at most PLANE_CYCLES cycles, stopping when one gains less than PLANE_FTOL
 * (relative); descend's first and largest steps relative to the length's scale (tf). */
#define PLANE_CYCLES 20
#define PLANE_FTOL 1e-8
#define DESCENT_STEP 1e-3
#define DESCENT_STEP_MAX 0.1
/* The longest zero-voltage ride searched, in time constants 1/mu2 of the shorted motor. */
#define SHORT_RIDE_MAX 40.0
/* The short family is skipped (with a jerk limit) when the best brake member spends less than
 * this fraction of its energy in the braking piece (dimensionless). */
#define SHORT_GAIN_MIN 3e-3
/* The braked-entry families are solved when the regenerative optimum has a braked entry, or the
 * best "arc" member's start jerk is within this fraction of jlim (dimensionless). */
#define BRAKED_ENTRY_JERK 0.9
/* The cruise families are solved only when the cheapest member so far comes within this
 * fraction of vlim: an optimum further inside is not held by the limit (the ramps to vlim ride
 * there by construction, and say nothing about it unless they are the cheapest). */
#define CRUISE_MARGIN 1e-3
/* The braking times (fractions of tf) of the anchors tried when no family anchors along sigma. */
static const double RESCUE_T_B[3] = {1e-3, 1e-2, 0.1};
/* "ramp-cruise/brake" with a free cruise speed: lambda alim/jlim above this (dimensionless). */
#define STIFF_CORNERS 5.0
/* The zero-voltage ride of "rise/short", in time constants 1/mu2. */
#define SHORT_RIDE 30.0
/* Members whose energies differ by less than this (relative) are the same optimum. */
#define TIE_REL 1e-9
/* The coast lengths (fractions of tf) at which a family's anchor is looked for, in order. */
static const double FRACS[12] = {0.0, 0.1, 0.2, 0.05, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, -0.05};

/* ---- capacities ------------------------------------------------------------------------------ */

/* Arcs of one member before splitting (72 bytes each; see the header comment). */
#define MEMBER_ARCS 64
/* Solved members in a family's continuation table (40 bytes each; the most seen on the 2,000
 * bench problems is 665, where Powell's search runs its 400 evaluations). */
#define SOLVED_CAP 768
/* Memoised energies of one line descent (16 bytes each; the most seen is 208). */
#define DESCENT_MEMO 256
/* Anchors of one family (48 bytes each): one per start, and one per direct anchor. */
#define MAX_ANCHORS 24
/* Solved lengths of a member with one free length (32 bytes each). */
#define FREE_CAP 160
/* Candidates (members that won their family) and the distinct reasons collected. */
#define MAX_CANDS 32
#define MAX_WHY 12
#define WHY_TEXT 64

/* ---- small helpers ------------------------------------------------------------------------ */

static double py_min(double a, double b)
{
    return b < a ? b : a;
}

static double py_max(double a, double b)
{
    return b > a ? b : a;
}

static void sink_init(ep_arcs_t *sink, ep_arc_t *buf, size_t cap)
{
    sink->a = buf;
    sink->n = 0;
    sink->cap = cap;
    sink->overflow = 0;
}

static void sink_reset(ep_arcs_t *sink)
{
    sink->n = 0;
    sink->overflow = 0;
}

/* ---- the candidates and the reasons --------------------------------------------------------- */

enum { CAND_FAMILY, CAND_BUILD };

/* A member that won its family or is a member outside the families: enough to rebuild it. */
typedef struct {
    double e;                    /* J, energy without regeneration */
    int kind;                    /* CAND_* */
    int prefix, suffix, by_sigma; /* CAND_FAMILY */
    double params[2];            /* s, the free lengths */
    double x[3];                 /* s (and rad/s^3 for rise/short's j2): the unknowns */
    ep_ds_build_fn build;        /* CAND_BUILD */
    int nz;                      /* its unknowns */
    double value;                /* rad/s or s: the builder's parameter (V or c) */
    ep_ds_rise_short_t rs;       /* the rise/short builder's parameters */
    int ctx_kind;                /* 0: none, 1: &value, 2: &rs */
    double v_peak;               /* rad/s, the member's peak speed */
    size_t narcs;                /* its arcs before splitting */
    char name[40];               /* the family name */
} cand_t;

typedef struct {
    cand_t c[MAX_CANDS];
    size_t n;
    char why[MAX_WHY][WHY_TEXT];
    size_t nwhy;
} cands_t;

static void add_why(cands_t *C, const char *text)
{
    size_t i;
    for (i = 0; i < C->nwhy; ++i)
        if (strcmp(C->why[i], text) == 0)
            return;
    if (C->nwhy < MAX_WHY)
        snprintf(C->why[C->nwhy++], WHY_TEXT, "%s", text);
}

static const char *const PREFIX_NAMES[3] = {"arc", "braked", "cruise"};
static const char *const SUFFIX_NAMES[3] = {"brake", "short", "arc2"};

/* ---- _hybr ------------------------------------------------------------------------------------ */

/* A member's build from its unknowns x (unscaled): its end-condition residuals (v, p[, t]),
 * its shortest piece, its arcs into a sink (or none); nonzero where it is not defined. */
typedef int (*raw_build_fn)(const void *ctx, const double *x, ep_arcs_t *arcs, double res[3],
                            int *nres, double *dmin);

/* The points the undefined-start test evaluates before hybr runs: the guess and its n
 * Jacobian points, whose residuals hybr then reads back instead of building them again. */
#define START_POINTS 4

typedef struct {
    raw_build_fn build;
    const void *ctx;
    const double *scale; /* of the unknowns */
    double res_scale[3];
    int n;
    double start_z[START_POINTS][3], start_f[START_POINTS][3];
    int n_start;
} hybr_ctx_t;

static void build_residuals(const hybr_ctx_t *h, const double *z, double *fz)
{
    double x[3], res[3], dmin;
    int nres = 0, i;
    for (i = 0; i < h->n; ++i)
        x[i] = z[i] * h->scale[i];
    if (h->build(h->ctx, x, NULL, res, &nres, &dmin) || nres != h->n) {
        for (i = 0; i < h->n; ++i)
            fz[i] = INFEASIBLE_RESIDUAL;
        return;
    }
    for (i = 0; i < h->n; ++i)
        fz[i] = res[i] / h->res_scale[i];
}

static void hybr_residuals(const double *z, double *fz, void *vctx)
{
    const hybr_ctx_t *h = (const hybr_ctx_t *)vctx;
    int k;
    for (k = 0; k < h->n_start; ++k) /* the same point, to the bit: the same residuals */
        if (h->start_z[k][0] == z[0] /* first the cheap necessary condition */
            && memcmp(h->start_z[k], z, (size_t)h->n * sizeof *z) == 0) {
            memcpy(fz, h->start_f[k], (size_t)h->n * sizeof *fz);
            return;
        }
    build_residuals(h, z, fz);
}

static int undefined_residuals(const double *fz, int n)
{
    int i;
    for (i = 0; i < n; ++i)
        if (fz[i] != INFEASIBLE_RESIDUAL)
            return 0;
    return 1;
}

/* dissip._hybr's undefined start: 1 when the member is not defined at the guess z nor at any
 * point of hybr's first Jacobian (z + h_j e_j, in hybr's order), so that the Jacobian is zero
 * and the solve is given up before it starts (it could only wander: of the 1,384 such solves
 * of the 53 problems of BENCHMARKS.md, 2 ended at a member).  The points are kept in h for
 * hybr to read back. */
static int undefined_start(hybr_ctx_t *h, const double *z)
{
    const int n = h->n;
    int j, all = 1;
    h->n_start = 0;
    memcpy(h->start_z[0], z, (size_t)n * sizeof *z);
    build_residuals(h, z, h->start_f[0]);
    h->n_start = 1;
    if (!undefined_residuals(h->start_f[0], n))
        return 0;
    for (j = 0; j < n && all; ++j) {
        double *zj = h->start_z[h->n_start];
        memcpy(zj, z, (size_t)n * sizeof *z);
        zj[j] = z[j] + ep_hybr_fd_step(z[j]);
        build_residuals(h, zj, h->start_f[h->n_start]);
        all = undefined_residuals(h->start_f[h->n_start], n);
        h->n_start++;
    }
    return all;
}

/* dissip._hybr: the unknowns x (in, the guess; out, the solution) that meet the end
 * conditions, or nonzero when the solve fails. */
static int solve_end_conditions(const ep_dsolver_t *s, raw_build_fn build, const void *ctx, int n,
                                const double *scale, double *x, int maxfev)
{
    hybr_ctx_t h;
    double z[3] = {0.0, 0.0, 0.0}, fz[3];
    int i;
    h.build = build;
    h.ctx = ctx;
    h.scale = scale;
    h.res_scale[0] = s->D / s->tf;
    h.res_scale[1] = s->D;
    h.res_scale[2] = s->tf;
    h.n = n;
    for (i = 0; i < n; ++i) {
        z[i] = x[i] / scale[i];
        fz[i] = (double)NAN; /* rejected unless the solve writes its residuals */
    }
    if (undefined_start(&h, z))
        return EP_INFEASIBLE;
    (void)ep_hybr(hybr_residuals, &h, n, z, ROOT_XTOL, maxfev, ROOT_FTOL, fz);
    for (i = 0; i < n; ++i)
        if (!(fabs(fz[i]) <= ROOT_ACCEPT))
            return EP_INFEASIBLE;
    for (i = 0; i < n; ++i)
        x[i] = z[i] * scale[i];
    return 0;
}

/* ---- the family ------------------------------------------------------------------------------ */

typedef struct {
    double params[2];
    double x[3];
} solved_t;

typedef struct {
    solved_t *tab;
    size_t n, cap, next; /* next: the slot overwritten once full */
} solved_tab_t;

/* A line descent's memoised energies. */
typedef double (*line_fn)(double t, void *ctx);

typedef struct {
    line_fn f;
    void *ctx;
    double x[DESCENT_MEMO], e[DESCENT_MEMO];
    size_t n;
} memo_t;

/* A family's anchor: a member solved at a start of the search. */
typedef struct {
    double params[2];
    double e;
    double x[3];
} anchor_t;

/* The search's buffers in the caller's workspace, shared by every family (one family is
 * solved at a time, and one line descent runs at a time inside it). */
typedef struct {
    solved_t *solved;  /* SOLVED_CAP */
    anchor_t *anchors; /* MAX_ANCHORS */
    memo_t *memo;
} family_bufs_t;

typedef struct {
    const ep_dsolver_t *s;
    int prefix, suffix;
    int nx, np;          /* unknowns (2, 3), free lengths (1, 2) */
    double scales[3];    /* s */
    int by_sigma;        /* the first free length: sigma, or T_b */
    double last_T_b;     /* s, tf - t after the prefix of the last build */
    ep_arcs_t sink;      /* the member's arcs */
    family_bufs_t bufs;  /* the continuation table, the anchors, the descent's memo */
    /* the cheapest member (Family.members' minimum) */
    int have_best;
    double best_e, best_params[2], best_x[3], best_T_b;
    int best_by_sigma;
    /* the last member cost() solved: its unknowns and T_b */
    double last_x[3];
} family_t;

typedef struct {
    family_t *f;
    int by_sigma;
    const double *params;
} fam_build_ctx_t;

/* Family.build with explicit by_sigma (the residual function's context). */
static int family_build(const family_t *f, int by_sigma, const double *x, const double *params,
                        ep_arcs_t *arcs, double res[3], int *nres, double *dmin, double *T_b)
{
    const ep_dsolver_t *s = f->s;
    const double first = params[0], sigma2 = f->np == 2 ? params[1] : 0.0;
    ep_ds_state_t st;
    int rc;
    rc = ep_ds_prefix(s, f->prefix, x, by_sigma ? EP_LENGTH_SIGMA : EP_LENGTH_BRAKE,
                      by_sigma ? first : s->tf - first, arcs, &st);
    if (rc)
        return EP_INFEASIBLE;
    rc = ep_ds_suffix(s, f->suffix, &st, x + 2, sigma2, arcs, res, nres);
    if (rc)
        return EP_INFEASIBLE;
    if (T_b)
        *T_b = s->tf - st.t;
    *dmin = st.dmin;
    if (arcs && arcs->overflow)
        return EP_INFEASIBLE;
    return 0;
}

static int family_raw_build(const void *vctx, const double *x, ep_arcs_t *arcs, double res[3],
                            int *nres, double *dmin)
{
    const fam_build_ctx_t *c = (const fam_build_ctx_t *)vctx;
    return family_build(c->f, c->by_sigma, x, c->params, arcs, res, nres, dmin, NULL);
}

/* Family.solve_member: the member at params from the guess; its arcs in f->sink, x out. */
static int solve_member(family_t *f, const double *params, const double *guess, int maxfev,
                        double *x)
{
    const ep_dsolver_t *s = f->s;
    fam_build_ctx_t c;
    double res[3], dmin, T_b;
    int nres, i;
    c.f = f;
    c.by_sigma = f->by_sigma;
    c.params = params;
    for (i = 0; i < f->nx; ++i)
        x[i] = guess[i];
    if (solve_end_conditions(s, family_raw_build, &c, f->nx, f->scales, x, maxfev))
        return EP_INFEASIBLE;
    sink_reset(&f->sink);
    if (family_build(f, f->by_sigma, x, params, &f->sink, res, &nres, &dmin, &T_b))
        return EP_INFEASIBLE;
    f->last_T_b = T_b;
    if (dmin < -PIECE_SLACK * s->tf)
        return EP_INFEASIBLE; /* negative piece duration */
    return 0;
}

/* The squared distance of two free-length tuples of n = 1 or 2 lengths: the sum of the squares
 * from 0.0 to the bit (0.0 plus a square is the square), written out for the table scans. */
static double dist2(const double *a, const double *b, int n)
{
    double d = (a[0] - b[0]) * (a[0] - b[0]);
    if (n == 2)
        d += (a[1] - b[1]) * (a[1] - b[1]);
    return d;
}

/* The index of the solved member nearest to params (the first of equals), or -1. */
static long nearest(const solved_tab_t *t, const double *params, int np, long skip)
{
    long best = -1;
    double dbest = 0.0;
    size_t i;
    for (i = 0; i < t->n; ++i) {
        double d;
        if ((long)i == skip)
            continue;
        d = dist2(t->tab[i].params, params, np);
        if (best < 0 || d < dbest) {
            best = (long)i;
            dbest = d;
        }
    }
    return best;
}

static void solved_put(solved_tab_t *t, const double *params, int np, const double *x, int nx)
{
    size_t i;
    solved_t *e = NULL;
    for (i = 0; i < t->n; ++i)
        if (t->tab[i].params[0] == params[0] /* first the cheap necessary condition */
            && memcmp(t->tab[i].params, params, (size_t)np * sizeof(double)) == 0
            && dist2(t->tab[i].params, params, np) == 0.0) {
            e = &t->tab[i];
            break;
        }
    if (e == NULL) {
        if (t->n < t->cap) {
            e = &t->tab[t->n++];
        } else { /* full: overwrite the oldest */
            e = &t->tab[t->next];
            t->next = (t->next + 1) % t->cap;
        }
    }
    memset(e, 0, sizeof *e);
    memcpy(e->params, params, (size_t)np * sizeof(double));
    memcpy(e->x, x, (size_t)nx * sizeof(double));
}

/* dissip._predict: the unknowns at params from the nearest solved member q1. */
static void predict(const solved_tab_t *t, long q1, const double *params, int np, int nx,
                    double *out)
{
    const solved_t *m1 = &t->tab[q1];
    const solved_t *m2;
    double d[2], step[2], dd = 0.0, ss = 0.0, u = 0.0;
    long q2;
    int i;
    memcpy(out, m1->x, (size_t)nx * sizeof(double));
    if (t->n < 2)
        return;
    q2 = nearest(t, m1->params, np, q1);
    m2 = &t->tab[q2];
    for (i = 0; i < np; ++i) {
        d[i] = m1->params[i] - m2->params[i];
        step[i] = params[i] - m1->params[i];
        dd += d[i] * d[i];
        ss += step[i] * step[i];
    }
    if (dd == 0.0 || ss > 4.0 * dd)
        return;
    for (i = 0; i < np; ++i)
        u += step[i] * d[i];
    u /= dd;
    for (i = 0; i < nx; ++i)
        out[i] = m1->x[i] + u * (m1->x[i] - m2->x[i]);
}

/* One of Family.cost_function's cost functions: the family, its solved table, the cold guess. */
typedef struct {
    family_t *f;
    solved_tab_t *solved;
    double cold[3];
    int thorough;
    int unsolved; /* the last cost_eval found no member (its solve failed) */
    int past;     /* the length being solved lies beyond every solved member (penalised_params) */
} cost_t;

/* cost_function's solve(params, depth) without its halving: the member from the nearest solved
 * one (predicted), then, at the first and the last depth, from the cold guess.  0 and the
 * member's arcs in f->sink, or nonzero with *near the nearest solved member (-1: none). */
static int solve_attempt(cost_t *c, const double *params, int depth, long *near_out)
{
    family_t *f = c->f;
    double guess[3], x[3];
    const long near = c->solved->n ? nearest(c->solved, params, f->np, -1) : -1;
    *near_out = near;
    if (near >= 0) {
        predict(c->solved, near, params, f->np, f->nx, guess);
        if (solve_member(f, params, guess, ROOT_MAXFEV_WARM, x) == 0) {
            solved_put(c->solved, params, f->np, x, f->nx);
            memcpy(f->last_x, x, sizeof x);
            return 0;
        }
    }
    if (!c->thorough)
        depth = near >= 0 ? 1 : 0; /* no cold guess, no halving */
    if (c->past && depth == 0 && near >= 0)
        return EP_INFEASIBLE; /* past the solved members: halve the gap before the cold guess */
    if (depth == 0 || depth == HALVING_DEPTH) {
        if (solve_member(f, params, c->cold, ROOT_MAXFEV, x) == 0) {
            solved_put(c->solved, params, f->np, x, f->nx);
            memcpy(f->last_x, x, sizeof x);
            return 0;
        }
    }
    return EP_INFEASIBLE;
}

/* The midpoint of params and the solved member `near`; nonzero when the gap is not halved
 * (no solved member, the last depth, or the walk). */
static int halve(const cost_t *c, const double *params, long near, int depth, double mid[2])
{
    const double *q;
    int i;
    if (near < 0 || depth >= HALVING_DEPTH || !c->thorough)
        return 1;
    q = c->solved->tab[near].params;
    mid[1] = 0.0;
    for (i = 0; i < c->f->np; ++i)
        mid[i] = 0.5 * (params[i] + q[i]);
    return 0;
}

/* solve(params, depth) for each depth (HALVING_DEPTH = 3): when the attempt fails, the gap to
 * the nearest solved member is halved and the midpoint solved first, one depth deeper.  Written
 * out per depth so that the call graph has no recursion (its stack is bounded statically). */
static int solve_d3(cost_t *c, const double *params)
{
    long near;
    return solve_attempt(c, params, 3, &near);
}

static int solve_d2(cost_t *c, const double *params)
{
    long near;
    double mid[2];
    if (solve_attempt(c, params, 2, &near) == 0)
        return 0;
    if (halve(c, params, near, 2, mid) == 0 && solve_d3(c, mid) == 0)
        return solve_d3(c, params);
    return EP_INFEASIBLE;
}

static int solve_d1(cost_t *c, const double *params)
{
    long near;
    double mid[2];
    if (solve_attempt(c, params, 1, &near) == 0)
        return 0;
    if (halve(c, params, near, 1, mid) == 0 && solve_d2(c, mid) == 0)
        return solve_d2(c, params);
    return EP_INFEASIBLE;
}

static int cost_solve(cost_t *c, const double *params)
{
    long near;
    double mid[2];
    if (solve_attempt(c, params, 0, &near) == 0)
        return 0;
    if (halve(c, params, near, 0, mid) == 0 && solve_d1(c, mid) == 0)
        return solve_d1(c, params);
    return EP_INFEASIBLE;
}

/* cost_function's cost(params): the member's energy, inf when none fits; the family's cheapest
 * member is kept. */
static double cost_eval(cost_t *c, const double *params_in)
{
    family_t *f = c->f;
    const ep_dsolver_t *s = f->s;
    double params[2] = {params_in[0], f->np == 2 ? params_in[1] : 0.0};
    double e;
    c->unsolved = cost_solve(c, params) != 0;
    if (c->unsolved)
        return (double)INFINITY;
    if (!ep_ds_peak_ok(s, f->sink.a, f->sink.n))
        return (double)INFINITY;
    e = ep_ds_energy(s, f->sink.a, f->sink.n);
    if (!isfinite(e))
        return (double)INFINITY;
    if (!f->have_best || e < f->best_e) {
        f->have_best = 1;
        f->best_e = e;
        f->best_by_sigma = f->by_sigma;
        memcpy(f->best_params, params, sizeof params);
        memcpy(f->best_x, f->last_x, sizeof f->best_x);
        f->best_T_b = f->last_T_b;
    }
    return e;
}

/* ---- the line and plane descents --------------------------------------------------------- */

static double memo_f(memo_t *m, double x)
{
    size_t i;
    double e;
    for (i = 0; i < m->n; ++i)
        if (m->x[i] == x)
            return m->e[i];
    e = m->f(x, m->ctx);
    if (m->n < DESCENT_MEMO) {
        m->x[m->n] = x;
        m->e[m->n++] = e;
    }
    return e;
}

/* The cheapest memoised point (the first of equals). */
static void memo_best(const memo_t *m, double *x, double *e)
{
    size_t i, b = 0;
    for (i = 1; i < m->n; ++i)
        if (m->e[i] < m->e[b])
            b = i;
    *x = m->x[b];
    *e = m->e[b];
}

typedef struct {
    memo_t *m;
    double x_best, big, scale;
} descend_pen_t;

static double descend_penalised(double x, void *vctx)
{
    descend_pen_t *p = (descend_pen_t *)vctx;
    const double e = memo_f(p->m, x);
    return isfinite(e) ? e : p->big * (1.0 + fabs(x - p->x_best) / p->scale);
}

static double clip(double x, double lo, double hi)
{
    return py_min(py_max(x, lo), hi);
}

/* dissip._descend: the cheapest (x, e) along one line from x0 (energy e0), its energies
 * memoised in m; nonzero when no neighbour follows from x0. */
static int descend(memo_t *m, line_fn fn, void *ctx, double x0, double e0, double lo,
                   double hi, double scale, double *x_out, double *e_out)
{
    const double tol = LENGTH_XTOL * scale;
    double xp = x0, hp = 0.0, xm = x0, hm = 0.0, a, b, y = x0;
    int side;
    m->f = fn;
    m->ctx = ctx;
    m->x[0] = x0;
    m->e[0] = e0;
    m->n = 1;
    for (side = 0; side < 2; ++side) { /* first_member(+1), first_member(-1) */
        const double d = side == 0 ? 1.0 : -1.0;
        double step = DESCENT_STEP * scale, xr = x0, hr = 0.0;
        while (step >= tol) {
            const double x = clip(x0 + d * step, lo, hi);
            if (x == x0)
                break;
            if (isfinite(memo_f(m, x))) {
                xr = x;
                hr = step;
                break;
            }
            step *= 0.5;
        }
        if (side == 0) {
            xp = xr;
            hp = hr;
        } else {
            xm = xr;
            hm = hr;
        }
    }
    if (xp == x0 && xm == x0)
        return 1;
    if (memo_f(m, xp) >= e0 && memo_f(m, xm) >= e0) {
        a = xm;
        b = xp;
    } else {
        const int up = memo_f(m, xp) < memo_f(m, xm);
        const double d = up ? 1.0 : -1.0;
        double x = up ? xp : xm, step = up ? hp : hm, ex;
        a = x0;
        ex = memo_f(m, x);
        for (;;) {
            step = py_min(2.0 * step, DESCENT_STEP_MAX * scale);
            for (;;) {
                y = clip(x + d * step, lo, hi);
                if (y == x || isfinite(memo_f(m, y)) || step < tol)
                    break;
                step *= 0.5;
            }
            if (y == x || !isfinite(memo_f(m, y))) {
                *x_out = x; /* at the bound, or the family's end */
                *e_out = ex;
                return 0;
            }
            if (memo_f(m, y) >= ex)
                break;
            a = x;
            x = y;
            ex = memo_f(m, y);
        }
        if (d > 0) {
            b = y;
        } else {
            b = a;
            a = y;
        }
    }
    if (!(b - a <= tol)) {
        descend_pen_t p;
        double e_best;
        p.m = m;
        memo_best(m, &p.x_best, &e_best);
        p.big = PENALTY_FACTOR * e0 + PENALTY_FLOOR;
        p.scale = scale;
        (void)ep_brent_min(descend_penalised, &p, a, b, tol, BOUNDED_MAXITER, NULL);
    }
    memo_best(m, x_out, e_out);
    return 0;
}

/* The walk along a line of the plane: cost(p + t d). */
typedef struct {
    cost_t *c;
    double p[2], d[2];
} line_ctx_t;

static double line_cost(double t, void *vctx)
{
    line_ctx_t *l = (line_ctx_t *)vctx;
    double q[2];
    q[0] = l->p[0] + t * l->d[0];
    q[1] = l->p[1] + t * l->d[1];
    return cost_eval(l->c, q);
}

/* dissip._descend_line: descend from p along the unit direction d inside the box; nonzero: None. */
static int descend_line(cost_t *walk, const double p[2], double e, const double d[2],
                        const double lo_b[2], const double hi_b[2], double scale, double q[2],
                        double *e_q)
{
    line_ctx_t l;
    double lo = -(double)INFINITY, hi = (double)INFINITY, t, e_t;
    int i;
    for (i = 0; i < 2; ++i)
        if (d[i] != 0.0) {
            const double t1 = (lo_b[i] - p[i]) / d[i], t2 = (hi_b[i] - p[i]) / d[i];
            lo = py_max(lo, py_min(t1, t2));
            hi = py_min(hi, py_max(t1, t2));
        }
    l.c = walk;
    l.p[0] = p[0];
    l.p[1] = p[1];
    l.d[0] = d[0];
    l.d[1] = d[1];
    if (descend(walk->f->bufs.memo, line_cost, &l, 0.0, e, py_min(lo, 0.0), py_max(hi, 0.0),
                scale, &t, &e_t))
        return 1;
    q[0] = p[0] + t * d[0];
    q[1] = p[1] + t * d[1];
    *e_q = e_t;
    return 0;
}

/* dissip._descend_plane: Powell's cycle of line descents from p0 (energy e0).  Returns 1 for
 * None; else 0 with p, e and *blocked. */
static int descend_plane(cost_t *walk, const double p0[2], double e0, const double lo_b[2],
                         const double hi_b[2], double scale, double p[2], double *e, int *blocked)
{
    int cycle, k;
    p[0] = p0[0];
    p[1] = p0[1];
    *e = e0;
    *blocked = 0;
    for (cycle = 0; cycle < PLANE_CYCLES; ++cycle) {
        const double p_start[2] = {p[0], p[1]}, e_start = *e;
        double move[2], norm;
        *blocked = 0;
        for (k = 0; k < 2; ++k) {
            const double d[2] = {k == 0 ? 1.0 : 0.0, k == 0 ? 0.0 : 1.0};
            double q[2], eq;
            const int none = descend_line(walk, p, *e, d, lo_b, hi_b, scale, q, &eq);
            if (none && cycle == 0 && k == 1 && p[0] == p0[0] && p[1] == p0[1])
                return 1;
            *blocked |= none;
            if (!none && eq < *e) {
                p[0] = q[0];
                p[1] = q[1];
                *e = eq;
            }
        }
        move[0] = p[0] - p_start[0];
        move[1] = p[1] - p_start[1];
        norm = hypot(move[0], move[1]);
        if (norm > 0.0) {
            const double d[2] = {move[0] / norm, move[1] / norm};
            double q[2], eq;
            if (!descend_line(walk, p, *e, d, lo_b, hi_b, scale, q, &eq) && eq < *e) {
                p[0] = q[0];
                p[1] = q[1];
                *e = eq;
            }
        }
        if (!(e_start - *e > PLANE_FTOL * fabs(e_start)))
            break;
    }
    return 0;
}

/* ---- Family.minimise (Eq. 48) --------------------------------------------------------------- */

/* An anchor solved in T_b directly: the braking time and the guess of the unknowns. */
typedef struct {
    double T_b;
    double guess[3];
} direct_t;

/* The penalised cost of Eq. 48's search.  With one free length it keeps the family's
 * feasible interval as the search has found it: a length whose member is not solved although
 * it lies beyond every solved one (the family has ended there, or the continuation cannot
 * reach past it) bounds the interval, and a later length at or past that bound costs the
 * penalty without a solve.  The bounded minimiser probes past the family's end again and
 * again as it narrows in (the optimum is often at the end), and each such probe's failed
 * continuation is the search's largest cost; so for a length beyond every solved member the
 * cold guess waits for the last halving of the gap (cost_t.past; dissip.Family.minimise's
 * `penalised`). */
typedef struct {
    cost_t *c;
    double anchor[2];
    int np;
    double big, tf;
    double unsolved_lo, unsolved_hi; /* s, the free length's bounds found unsolved (np = 1) */
} pen_ctx_t;

/* The range [lo, hi] of the solved members' first free length. */
static void solved_range(const solved_tab_t *t, double *lo, double *hi)
{
    size_t i;
    *lo = (double)INFINITY;
    *hi = -(double)INFINITY;
    for (i = 0; i < t->n; ++i) {
        *lo = fmin(*lo, t->tab[i].params[0]);
        *hi = fmax(*hi, t->tab[i].params[0]);
    }
}

static double penalised_params(pen_ctx_t *p, const double *params_in)
{
    double params[2] = {params_in[0], p->np == 2 ? fabs(params_in[1]) : 0.0};
    const double dist = sqrt(dist2(params, p->anchor, p->np)) / p->tf;
    double e;
    double lo, hi;
    if (p->np == 1 && (params[0] <= p->unsolved_lo || params[0] >= p->unsolved_hi))
        return p->big * (1.0 + dist);
    if (p->np == 1) {
        solved_range(p->c->solved, &lo, &hi);
        p->c->past = params[0] > hi || params[0] < lo;
    }
    e = cost_eval(p->c, params);
    p->c->past = 0;
    if (p->np == 1 && p->c->unsolved) {
        solved_range(p->c->solved, &lo, &hi);
        if (params[0] > hi)
            p->unsolved_hi = fmin(p->unsolved_hi, params[0]);
        else if (params[0] < lo)
            p->unsolved_lo = fmax(p->unsolved_lo, params[0]);
    }
    return isfinite(e) ? e : p->big * (1.0 + dist);
}

static double penalised_1d(double x, void *vctx)
{
    const double params[2] = {x, 0.0};
    return penalised_params((pen_ctx_t *)vctx, params);
}

static double penalised_2d(const double *x, void *vctx)
{
    return penalised_params((pen_ctx_t *)vctx, x);
}

/* Family.minimise: 0 with the family's cheapest member in f->best_*, or nonzero (no member
 * fits). starts: nstarts free-length tuples (f->np each). */
static int minimise(family_t *f, const double *cold, const double (*starts)[2], size_t nstarts,
                    int by_braking_time, const direct_t *direct, size_t ndirect)
{
    const ep_dsolver_t *s = f->s;
    const double tf = s->tf;
    solved_tab_t solved;
    cost_t cost;
    anchor_t *const anchors = f->bufs.anchors;
    size_t na = 0, i, ia;
    pen_ctx_t pen;
    solved.tab = f->bufs.solved;
    solved.n = solved.next = 0;
    solved.cap = SOLVED_CAP;
    f->have_best = 0;
    f->by_sigma = 1;
    cost.f = f;
    cost.solved = &solved;
    memset(cost.cold, 0, sizeof cost.cold);
    memcpy(cost.cold, cold, (size_t)f->nx * sizeof(double));
    cost.thorough = 1;
    cost.unsolved = 0;
    cost.past = 0;
    for (i = 0; i < nstarts; ++i) {
        const double e = cost_eval(&cost, starts[i]);
        if (isfinite(e) && na < MAX_ANCHORS) {
            anchor_t *a = &anchors[na++];
            a->params[0] = by_braking_time ? f->last_T_b : starts[i][0];
            a->params[1] = f->np == 2 ? starts[i][1] : 0.0;
            a->e = e;
            memcpy(a->x, f->last_x, sizeof a->x);
            /* the cruise family anchors at each start that fits (its first has no coast) */
            if (!(by_braking_time && f->prefix == EP_PREFIX_CRUISE))
                break;
        }
    }
    if (by_braking_time) {
        f->by_sigma = 0;
        solved.n = solved.next = 0;
        for (i = 0; i < na; ++i)
            solved_put(&solved, anchors[i].params, f->np, anchors[i].x, f->nx);
        for (i = 0; i < ndirect; ++i) {
            double params[2] = {direct[i].T_b, 0.0}, x[3] = {0.0, 0.0, 0.0}, e;
            if (solve_member(f, params, direct[i].guess, ROOT_MAXFEV, x))
                continue;
            solved_put(&solved, params, f->np, x, f->nx);
            e = cost_eval(&cost, params);
            if (isfinite(e) && na < MAX_ANCHORS) {
                anchor_t *a = &anchors[na++];
                memcpy(a->params, params, sizeof params);
                a->e = e;
                /* solved[params] after cost(): the member cost() solved there */
                memcpy(a->x, f->last_x, sizeof a->x);
            }
        }
    }
    if (na == 0)
        return EP_INFEASIBLE;
    for (ia = 0, i = 1; i < na; ++i)
        if (anchors[i].e < anchors[ia].e)
            ia = i;
    pen.c = &cost;
    pen.anchor[0] = anchors[ia].params[0];
    pen.anchor[1] = anchors[ia].params[1];
    pen.np = f->np;
    pen.big = PENALTY_FACTOR * anchors[ia].e + PENALTY_FLOOR;
    pen.tf = tf;
    pen.unsolved_lo = -(double)INFINITY;
    pen.unsolved_hi = (double)INFINITY;
    if (f->np == 1) {
        (void)ep_brent_min(penalised_1d, &pen, 0.0, tf, LENGTH_XTOL * tf, BOUNDED_MAXITER, NULL);
    } else {
        double lo[2], hi[2], p[2], e, x[2];
        int blocked = 0, none;
        cost_t walk = cost;
        lo[0] = by_braking_time ? 0.0 : -0.5 * tf;
        hi[0] = tf;
        lo[1] = 0.0;
        hi[1] = py_min(tf, py_max(SHORT_RIDE_MAX / s->mu2, anchors[ia].params[1]));
        walk.thorough = 0;
        none = descend_plane(&walk, anchors[ia].params, anchors[ia].e, lo, hi, tf, p, &e, &blocked);
        if (none || blocked) {
            /* cut off from the family, or in a corner of it: the direction-set search, each
             * member by the thorough continuation */
            x[0] = anchors[ia].params[0];
            x[1] = anchors[ia].params[1];
            (void)ep_powell(penalised_2d, &pen, 2, x, lo, hi, LENGTH_XTOL, PLANE_FTOL,
                            POWELL_MAXFEV);
        }
    }
    return f->have_best ? 0 : EP_INFEASIBLE;
}

static void family_init(family_t *f, const ep_dsolver_t *s, int prefix, int suffix,
                        ep_arc_t *buf, const family_bufs_t *bufs)
{
    memset(f, 0, sizeof *f);
    f->bufs = *bufs;
    f->s = s;
    f->prefix = prefix;
    f->suffix = suffix;
    f->nx = suffix == EP_SUFFIX_BRAKE ? 2 : 3;
    f->np = suffix == EP_SUFFIX_SHORT ? 2 : 1;
    f->scales[0] = f->scales[1] = f->scales[2] = s->tf;
    sink_init(&f->sink, buf, MEMBER_ARCS);
}

/* The family's cheapest member rebuilt into sink; nonzero if it does not rebuild. */
static int family_rebuild(const family_t *f, ep_arcs_t *sink)
{
    double res[3], dmin;
    int nres;
    sink_reset(sink);
    return family_build(f, f->best_by_sigma, f->best_x, f->best_params, sink, res, &nres, &dmin,
                        NULL);
}

/* Record a family's cheapest member as a candidate (its arcs are in sink). */
static void add_family_cand(cands_t *C, const family_t *f, const ep_arcs_t *sink)
{
    cand_t *c;
    if (C->n >= MAX_CANDS)
        return;
    c = &C->c[C->n++];
    memset(c, 0, sizeof *c);
    c->e = f->best_e;
    c->kind = CAND_FAMILY;
    c->prefix = f->prefix;
    c->suffix = f->suffix;
    c->by_sigma = f->best_by_sigma;
    memcpy(c->params, f->best_params, sizeof c->params);
    memcpy(c->x, f->best_x, sizeof c->x);
    c->v_peak = ep_ds_peak_velocity(f->s, sink->a, sink->n);
    c->narcs = sink->n;
    snprintf(c->name, sizeof c->name, "%s/%s", PREFIX_NAMES[f->prefix], SUFFIX_NAMES[f->suffix]);
}

/* A family solved and, when a member fits, recorded; 0, or nonzero with the reason added. */
static int run_family(cands_t *C, family_t *f, const double *cold, const double (*starts)[2],
                      size_t nstarts, int by_braking_time, const direct_t *direct,
                      size_t ndirect, ep_arcs_t *sink)
{
    char why[WHY_TEXT];
    if (minimise(f, cold, starts, nstarts, by_braking_time, direct, ndirect) == 0
        && family_rebuild(f, sink) == 0) {
        add_family_cand(C, f, sink);
        return 0;
    }
    snprintf(why, sizeof why, "no member of the %s/%s family fits", PREFIX_NAMES[f->prefix],
             SUFFIX_NAMES[f->suffix]);
    add_why(C, why);
    return EP_INFEASIBLE;
}

/* ---- members outside the families ---------------------------------------------------------- */

/* A builder of ep_ds_build_fn's type bound to the solver and its context. */
typedef struct {
    const ep_dsolver_t *s;
    ep_ds_build_fn build;
    const void *ctx;
} bound_build_t;

static int bound_raw_build(const void *vctx, const double *x, ep_arcs_t *arcs, double res[3],
                           int *nres, double *dmin)
{
    const bound_build_t *b = (const bound_build_t *)vctx;
    const int rc = b->build(b->s, b->ctx, x, arcs, res, nres, dmin);
    return rc || (arcs && arcs->overflow) ? EP_INFEASIBLE : 0;
}

/* dissip._solve_unknowns: the member from the guess, each unknown scaled by scale; 0 with its
 * arcs in sink and z, or nonzero. */
static int solve_unknowns(const ep_dsolver_t *s, const bound_build_t *b, int n,
                          const double *guess, const double *scale, ep_arcs_t *sink, double *z)
{
    double res[3], dmin;
    int nres, i;
    for (i = 0; i < n; ++i)
        z[i] = guess[i];
    if (solve_end_conditions(s, bound_raw_build, b, n, scale, z, ROOT_MAXFEV))
        return EP_INFEASIBLE;
    sink_reset(sink);
    if (bound_raw_build(b, z, sink, res, &nres, &dmin))
        return EP_INFEASIBLE;
    if (dmin < -PIECE_SLACK * s->tf || !ep_ds_peak_ok(s, sink->a, sink->n))
        return EP_INFEASIBLE;
    return 0;
}

static cand_t *new_build_cand(cands_t *C, double e, ep_ds_build_fn build, int nz, const double *z,
                              const ep_arcs_t *sink, const ep_dsolver_t *s, const char *name)
{
    cand_t *c;
    if (C->n >= MAX_CANDS)
        return NULL;
    c = &C->c[C->n++];
    memset(c, 0, sizeof *c);
    c->e = e;
    c->kind = CAND_BUILD;
    c->build = build;
    c->nz = nz;
    memcpy(c->x, z, (size_t)nz * sizeof(double));
    c->v_peak = ep_ds_peak_velocity(s, sink->a, sink->n);
    c->narcs = sink->n;
    snprintf(c->name, sizeof c->name, "%s", name);
    return c;
}

/* dissip._isolated_member: two unknowns (times, scaled by tf), no free length; the first guess
 * that solves gives the member. */
static void isolated_member(cands_t *C, const ep_dsolver_t *s, ep_ds_build_fn build,
                            const void *ctx, int ctx_kind, const double (*guesses)[2],
                            size_t ng, const char *name, ep_arcs_t *sink)
{
    const double scale[2] = {s->tf, s->tf};
    bound_build_t b;
    size_t i;
    b.s = s;
    b.build = build;
    b.ctx = ctx;
    for (i = 0; i < ng; ++i) {
        double z[2], e;
        if (solve_unknowns(s, &b, 2, guesses[i], scale, sink, z))
            continue;
        e = ep_ds_energy(s, sink->a, sink->n);
        if (isfinite(e)) {
            cand_t *c = new_build_cand(C, e, build, 2, z, sink, s, name);
            if (c && ctx_kind == 1)
                c->value = *(const double *)ctx;
            if (c)
                c->ctx_kind = ctx_kind;
            return;
        }
    }
}

/* The guesses of a member with one free length, at that length. */
typedef size_t (*guesses_fn)(const ep_dsolver_t *s, const void *gctx, double x, double (*out)[3]);

/* What a member with one free length varies: the builder's parameter x is written into its
 * context (the cruise speed V, the arc's c, or rise/short's T2). */
typedef struct {
    const ep_dsolver_t *s;
    ep_ds_build_fn build;
    int nz;
    int ctx_kind;              /* 1: the parameter is a double; 2: ep_ds_rise_short_t.T2 */
    double value;
    ep_ds_rise_short_t rs;
    guesses_fn guesses;
    const void *gctx;
    int scale_j2;              /* the third unknown is scaled by max(|g2|, 1e-300) */
    /* the solved lengths */
    double qx[FREE_CAP], qz[FREE_CAP][3];
    size_t nq, next;
    /* the best member seen */
    int have_best;
    double best_e, best_value, best_z[3];
    size_t best_narcs;
    double best_v_peak;
    ep_arcs_t *sink;
} free_t;

static double free_cost(double x, void *vctx)
{
    free_t *m = (free_t *)vctx;
    const ep_dsolver_t *s = m->s;
    double guesses[4][3], z[3], scale[3];
    bound_build_t b;
    size_t ng, i, near = 0;
    int have_near = 0;
    b.s = s;
    b.build = m->build;
    if (m->ctx_kind == 2) {
        m->rs.T2 = x;
        b.ctx = &m->rs;
    } else {
        m->value = x;
        b.ctx = &m->value;
    }
    for (i = 0; i < m->nq; ++i) /* the nearest solved length (sorted()'s first of equals) */
        if (!have_near || fabs(m->qx[i] - x) < fabs(m->qx[near] - x)) {
            near = i;
            have_near = 1;
        }
    ng = 0;
    if (have_near)
        memcpy(guesses[ng++], m->qz[near], sizeof guesses[0]);
    ng += m->guesses(s, m->gctx, x, guesses + ng);
    for (i = 0; i < ng; ++i) {
        double e;
        scale[0] = scale[1] = s->tf;
        scale[2] = m->scale_j2 ? py_max(fabs(guesses[i][2]), 1e-300) : s->tf;
        if (solve_unknowns(s, &b, m->nz, guesses[i], scale, m->sink, z))
            continue;
        { /* solved[x] = z */
            size_t k, slot = m->nq;
            for (k = 0; k < m->nq; ++k)
                if (m->qx[k] == x) {
                    slot = k;
                    break;
                }
            if (slot == m->nq) {
                if (m->nq < FREE_CAP) {
                    m->nq++;
                } else {
                    slot = m->next;
                    m->next = (m->next + 1) % FREE_CAP;
                }
            }
            m->qx[slot] = x;
            memset(m->qz[slot], 0, sizeof m->qz[slot]);
            memcpy(m->qz[slot], z, (size_t)m->nz * sizeof(double));
        }
        e = ep_ds_energy(s, m->sink->a, m->sink->n);
        if (isfinite(e) && (!m->have_best || e < m->best_e)) {
            m->have_best = 1;
            m->best_e = e;
            m->best_value = x;
            memset(m->best_z, 0, sizeof m->best_z);
            memcpy(m->best_z, z, (size_t)m->nz * sizeof(double));
            m->best_narcs = m->sink->n;
            m->best_v_peak = ep_ds_peak_velocity(s, m->sink->a, m->sink->n);
        }
        return e;
    }
    return (double)INFINITY;
}

typedef struct {
    free_t *m;
    double big, anchor, scale;
} free_pen_t;

static double free_penalised(double x, void *vctx)
{
    free_pen_t *p = (free_pen_t *)vctx;
    const double e = free_cost(x, p->m);
    return isfinite(e) ? e : p->big * (1.0 + fabs(x - p->anchor) / p->scale);
}

/* dissip._free_length_member: x by the bounded minimiser over (lo, hi) from the first anchor
 * that fits; the best member seen is the candidate. */
static void free_length_member(cands_t *C, free_t *m, const double *anchors, size_t na,
                               double lo, double hi, double scale, const char *name)
{
    free_pen_t p;
    double e = (double)INFINITY;
    size_t i;
    cand_t *c;
    m->nq = m->next = 0;
    m->have_best = 0;
    for (i = 0; i < na; ++i) {
        e = free_cost(anchors[i], m);
        if (isfinite(e))
            break;
    }
    if (i == na)
        return;
    p.m = m;
    p.big = PENALTY_FACTOR * e + PENALTY_FLOOR;
    p.anchor = anchors[i];
    p.scale = scale;
    (void)ep_brent_min(free_penalised, &p, lo, hi, LENGTH_XTOL * scale, BOUNDED_MAXITER, NULL);
    if (!m->have_best || C->n >= MAX_CANDS)
        return;
    c = &C->c[C->n++];
    memset(c, 0, sizeof *c);
    c->e = m->best_e;
    c->kind = CAND_BUILD;
    c->build = m->build;
    c->nz = m->nz;
    memcpy(c->x, m->best_z, sizeof c->x);
    c->ctx_kind = m->ctx_kind;
    c->value = m->best_value;
    c->rs = m->rs;
    c->rs.T2 = m->best_value;
    c->v_peak = m->best_v_peak;
    c->narcs = m->best_narcs;
    snprintf(c->name, sizeof c->name, "%s", name);
}

static void free_init(free_t *m, const ep_dsolver_t *s, ep_ds_build_fn build, int nz,
                      int ctx_kind, guesses_fn guesses, const void *gctx, ep_arcs_t *sink)
{
    memset(m, 0, sizeof *m);
    m->s = s;
    m->build = build;
    m->nz = nz;
    m->ctx_kind = ctx_kind;
    m->guesses = guesses;
    m->gctx = gctx;
    m->sink = sink;
}

/* _ramp_members: "ramp/brake" ("step/brake") from (t*, T_b), or to vlim "ramp-cruise/brake"
 * ("step-cruise/brake") from (tc, T_b). */
static void ramp_members(cands_t *C, const ep_dsolver_t *s, const double (*guesses)[2],
                         size_t ng, int to_vlim, ep_arcs_t *sink)
{
    const char *name = isinf(s->jlim) ? (to_vlim ? "step-cruise/brake" : "step/brake")
                                      : (to_vlim ? "ramp-cruise/brake" : "ramp/brake");
    if (to_vlim)
        isolated_member(C, s, ep_ds_build_accel_cruise, &s->vlim, 1, guesses, ng, name, sink);
    else
        isolated_member(C, s, ep_ds_build_ramp, NULL, 0, guesses, ng, name, sink);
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

static void ramp_cruise_member(cands_t *C, const ep_dsolver_t *s, free_t *m, ep_arcs_t *sink)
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
    free_init(m, s, ep_ds_build_accel_cruise, 2, 1, ramp_cruise_guesses, NULL, sink);
    free_length_member(C, m, anchors, na, v_lo, v_hi, v_hi, "ramp-cruise/brake");
}

/* _driven_arc_rise_member's guesses: the same at every c. */
typedef struct {
    double g[3][2];
    size_t n;
} fixed_guesses_t;

static size_t fixed_guesses(const ep_dsolver_t *s, const void *gctx, double x, double (*out)[3])
{
    const fixed_guesses_t *g = (const fixed_guesses_t *)gctx;
    size_t i;
    (void)s;
    (void)x;
    for (i = 0; i < g->n; ++i) {
        out[i][0] = g->g[i][0];
        out[i][1] = g->g[i][1];
        out[i][2] = 0.0;
    }
    return g->n;
}

/* _rise_short_member's guesses at T2: (a0, a1, -2 v0/T2^2) for each row. */
typedef struct {
    double g[3][2];
    size_t n;
    double v0; /* rad/s */
} rise_guesses_t;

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
static void rise_short_member(cands_t *C, const ep_dsolver_t *s, free_t *m,
                              const rise_guesses_t *g, int mode, ep_arcs_t *sink)
{
    const double tf = s->tf;
    double tries[7], t_stop;
    size_t nt = 0, i;
    static const double F[3] = {1.02, 1.1, 1.3};
    const char *name = mode == EP_RISE_SHORT_CRUISE ? "rise/short"
                       : mode == EP_RISE_SHORT_NO_CRUISE ? "rise/short (no cruise)"
                                                         : "rise/short (at vlim)";
    free_init(m, s, ep_ds_build_rise_short, 3, 2, rise_short_guesses, g, sink);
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
    free_length_member(C, m, tries, nt, 0.0, 0.5 * tf, tf, name);
}

/* Rebuild a candidate's arcs into sink (the winner, and members the rules read). */
static int cand_rebuild(const ep_dsolver_t *s, const cand_t *c, ep_arcs_t *sink)
{
    double res[3], dmin;
    int nres;
    sink_reset(sink);
    if (c->kind == CAND_FAMILY) {
        family_t f;
        memset(&f, 0, sizeof f);
        f.s = s;
        f.prefix = c->prefix;
        f.suffix = c->suffix;
        f.nx = c->suffix == EP_SUFFIX_BRAKE ? 2 : 3;
        f.np = c->suffix == EP_SUFFIX_SHORT ? 2 : 1;
        return family_build(&f, c->by_sigma, c->x, c->params, sink, res, &nres, &dmin, NULL);
    } else {
        bound_build_t b;
        b.s = s;
        b.build = c->build;
        b.ctx = c->ctx_kind == 1 ? (const void *)&c->value
                : c->ctx_kind == 2 ? (const void *)&c->rs : NULL;
        return bound_raw_build(&b, c->x, sink, res, &nres, &dmin);
    }
}

/* ---- _families ------------------------------------------------------------------------------- */

typedef struct {
    int prefix;
    double guess[2];       /* s: (t*, c) or (t*, tc) */
    direct_t direct[3];
    size_t ndirect;
} prefix_t;

static int is_braked_regen(const ep_regen_sol_t *rg)
{
    return rg->structure[0] == 'B';
}

/* Sorted distinct values (Python's sorted(set(...))). */
static size_t sorted_unique(double *v, size_t n)
{
    size_t i, j, m = 0;
    for (i = 1; i < n; ++i) { /* insertion sort */
        const double x = v[i];
        j = i;
        while (j > 0 && v[j - 1] > x) {
            v[j] = v[j - 1];
            --j;
        }
        v[j] = x;
    }
    for (i = 0; i < n; ++i)
        if (m == 0 || v[i] != v[m - 1])
            v[m++] = v[i];
    return m;
}

/* The search's scratch, in the caller's workspace (ep_dissip_workspace_t). */
typedef struct {
    ep_arc_t arcs[MEMBER_ARCS];    /* the member being solved or rebuilt (one at a time) */
    solved_t solved[SOLVED_CAP];   /* the family's continuation table */
    anchor_t anchors[MAX_ANCHORS]; /* the family's anchors */
    memo_t memo;                   /* the line descent's energies */
    cands_t cands;                 /* the members that won their family */
    free_t free_member;            /* a member with one free length */
} scratch_t;

/* The scratch fits the workspace (a negative array size otherwise: C99 has no
 * _Static_assert). */
typedef char ep_dissip_workspace_fits[sizeof(scratch_t) <= sizeof(ep_dissip_workspace_t) ? 1 : -1];

static void families(ep_dsolver_t *s, const ep_regen_sol_t *rg, double e_baseline, cands_t *C,
                     scratch_t *sc)
{
    const double tf = s->tf, jl = s->jlim, al = s->alim, vl = s->vlim;
    const int unlimited = isinf(jl) && isinf(al);
    prefix_t pre[3];
    size_t npre = 0, ip, i;
    double ts0, c0, tc0, v_ds = 0.0, tj = 0.0, tp = 0.0, ta = 0.0, arc_j0 = 0.0;
    int have_arc_j0 = 0;
    ep_arcs_t other;
    free_t *const fm = &sc->free_member;
    family_t fam;
    family_bufs_t bufs;
    double starts[18][2];

    bufs.solved = sc->solved;
    bufs.anchors = sc->anchors;
    bufs.memo = &sc->memo;
    sink_init(&other, sc->arcs, MEMBER_ARCS);
    ts0 = ep_ds_start_guess(s, rg);
    c0 = rg->h > 0.0 ? rg->h : 0.25 * tf; /* the regen arc: a = 0 at its centre */
    tc0 = rg->cruise > 0.0 ? rg->cruise : 0.05 * tf;
    memset(pre, 0, sizeof pre);
    pre[npre].prefix = EP_PREFIX_ARC;
    pre[npre].guess[0] = ts0;
    pre[npre++].guess[1] = c0;
    if (isfinite(jl)) {
        pre[npre].prefix = EP_PREFIX_BRAKED;
        if (is_braked_regen(rg)) {
            pre[npre].guess[0] = rg->pieces[0] + rg->pieces[1];
            pre[npre].guess[1] = rg->h;
        } else {
            ep_seg_t segs[2];
            size_t nseg;
            double avp[3];
            ep_ds_start(s, ts0, segs, &nseg, avp);
            pre[npre].guess[0] = ts0;
            pre[npre].guess[1] = ep_ds_braked_c(s, avp[0], 0.1 * s->t1);
        }
        ++npre;
    }
    if (isfinite(vl)) {
        pre[npre].prefix = EP_PREFIX_CRUISE;
        pre[npre].guess[0] = ep_ds_cruise_start(s, ts0);
        pre[npre++].guess[1] = tc0;
    }
    if (!unlimited) {
        double a_pk, rates[3];
        size_t nr = 0;
        ep_double_s_phases(&s->limits, s->D, tf, &v_ds, &tj, &tp, &ta);
        /* the fast start of the double-S: its ramp and plateau, then an arc that brings the
         * acceleration down at ~ jlim or a few times the arc's own rate lambda a* */
        a_pk = tj > 0.0 ? py_min(jl * tj, al) : al;
        rates[nr++] = py_min(0.99 * jl, 1.5 * s->lam * a_pk);
        rates[nr++] = py_min(0.99 * jl, 3.0 * s->lam * a_pk);
        if (isfinite(0.99 * jl))
            rates[nr++] = 0.99 * jl;
        nr = sorted_unique(rates, nr);
        for (ip = 0; ip < npre; ++ip) {
            prefix_t *p = &pre[ip];
            if (p->prefix == EP_PREFIX_ARC) {
                for (i = 0; i < nr; ++i)
                    if (rates[i] > 0.0) {
                        direct_t *d = &p->direct[p->ndirect++];
                        d->T_b = ta;
                        d->guess[0] = tj + tp;
                        d->guess[1] = a_pk / rates[i];
                        d->guess[2] = 0.0;
                    }
            } else {
                direct_t *d = &p->direct[p->ndirect++];
                d->T_b = ta;
                d->guess[0] = tj + tp;
                d->guess[1] = p->prefix == EP_PREFIX_BRAKED ? ep_ds_braked_c(s, a_pk, 0.5 * tj)
                                                            : py_max(tf - 2.0 * ta, 0.0);
                d->guess[2] = 0.0;
            }
        }
        { /* "ramp/brake": from the double-S's start, and from the ramp with a short coast */
            double g[2][2];
            size_t ng = 0;
            g[ng][0] = tj + tp;
            g[ng++][1] = ta;
            if (ep_ds_ramp_no_coast_guess(s, tj + tp, g[ng]))
                ++ng;
            ramp_members(C, s, (const double(*)[2])g, ng, 0, &other);
        }
        ramp_cruise_member(C, s, fm, &other);
        if (isfinite(vl)) {
            const double ta_v = ep_accel_phase_time(vl, al, jl);
            const double tv = py_max(tf - 2.0 * ta_v, 0.0); /* room for a coast */
            const double g[4][2] = {{0.9 * tv, ta_v}, {0.75 * tv, ta_v}, {0.5 * tv, ta_v},
                                    {0.25 * tv, ta_v}};
            ramp_members(C, s, g, 4, 1, &other);
        }
    }
    if (s->C < 0.0) { /* gravity does the work (a hoist lowering) */
        const double a_c = py_min(-s->C / s->I, al); /* the free fall's, or alim */
        double v0, ride;
        rise_guesses_t rg3;
        if (unlimited) { /* no double-S: its speed and acceleration time from the mean speed */
            v_ds = 1.5 * s->D / tf;
            tj = tp = 0.0;
            ta = 0.1 * tf;
        }
        {
            const double g[3][2] = {{1.0 * v_ds / a_c, ta}, {0.5 * v_ds / a_c, ta},
                                    {0.1 * v_ds / a_c, ta}};
            isolated_member(C, s, ep_ds_build_rise, NULL, 0, g, 3, "rise/brake", &other);
        }
        v0 = py_max(-s->C / (s->I * s->mu2), 1e-9 * v_ds); /* the short's holding speed */
        rg3.v0 = v0;
        rg3.n = 2; /* coast to ~ the double-S speed, a cruise over most of tf */
        for (i = 0; i < 2; ++i) {
            const double f = i == 0 ? 1.0 : 0.5;
            rg3.g[i][0] = f * v_ds / a_c;
            rg3.g[i][1] = (1.0 - f * v_ds / a_c / tf) * 0.8 * tf;
        }
        rise_short_member(C, s, fm, &rg3, EP_RISE_SHORT_CRUISE, &other);
        ride = py_min(1.0 / s->mu2, 0.05 * tf); /* a few time constants of the short */
        rg3.n = 3; /* the rise over a third to half of tf, then the stop */
        rg3.g[0][0] = 0.4 * tf;
        rg3.g[1][0] = 0.3 * tf;
        rg3.g[2][0] = 0.2 * tf;
        rg3.g[0][1] = rg3.g[1][1] = rg3.g[2][1] = ride;
        rise_short_member(C, s, fm, &rg3, EP_RISE_SHORT_NO_CRUISE, &other);
        rg3.g[0][0] = 0.6 * tf; /* a cruise at vlim over most of what is left */
        rg3.g[1][0] = 0.4 * tf;
        rg3.g[2][0] = 0.2 * tf;
        rise_short_member(C, s, fm, &rg3, EP_RISE_SHORT_AT_VLIM, &other);
        if (isfinite(vl) && !unlimited) {
            const double t_stop = ep_accel_phase_time(vl, al, jl); /* from vlim */
            const double g[5][2] = {{tj + tp, 1.0 * ta}, {tj + tp, 0.5 * ta},
                                    {0.1 * tf, t_stop}, {0.05 * tf, t_stop}, {0.2 * tf, t_stop}};
            fixed_guesses_t fg;
            const double c_starts[4] = {0.1 * tf, 0.05 * tf, 0.2 * tf, 0.3 * tf};
            isolated_member(C, s, ep_ds_build_driven_rise, NULL, 0, g, 5, "driven-rise/brake",
                            &other);
            fg.n = 3;
            memcpy(fg.g, g + 2, sizeof fg.g);
            free_init(fm, s, ep_ds_build_driven_arc_rise, 2, 1, fixed_guesses, &fg, &other);
            free_length_member(C, fm, c_starts, 4, 0.0, tf, tf, "driven-arc-rise/brake");
        }
    }
    for (ip = 0; ip < npre; ++ip) {
        const prefix_t *p = &pre[ip];
        int have_best = 0;
        double best_x[3] = {0.0, 0.0, 0.0}, best_sigma = 0.0, best_T_b = 0.0;
        double s2s[6], s2_short, sig0, colds[2][3];
        size_t ns2, nst = 0, ncold, ic;
        if (p->prefix == EP_PREFIX_BRAKED && !is_braked_regen(rg) && have_arc_j0
            && fabs(arc_j0) < BRAKED_ENTRY_JERK * jl)
            continue;
        if (p->prefix == EP_PREFIX_CRUISE && C->n > 0 && rg->cruise <= 0.0) {
            size_t ib = 0; /* the cheapest member so far (the first of equals) */
            for (i = 1; i < C->n; ++i)
                if (C->c[i].e < C->c[ib].e)
                    ib = i;
            if (C->c[ib].v_peak < (1.0 - CRUISE_MARGIN) * vl)
                continue;
        }
        if (!unlimited) { /* without both limits the paper's braking piece is undefined */
            for (i = 0; i < 12; ++i) {
                starts[i][0] = FRACS[i] * tf;
                starts[i][1] = 0.0;
            }
            family_init(&fam, s, p->prefix, EP_SUFFIX_BRAKE, sc->arcs, &bufs);
            if (run_family(C, &fam, p->guess, (const double(*)[2])starts, 12, 1, p->direct,
                           p->ndirect, &fam.sink) == 0) {
                const double e = fam.best_e;
                have_best = 1;
                memcpy(best_x, fam.best_x, sizeof best_x);
                best_T_b = fam.best_T_b;
                best_sigma = py_max(tf - best_T_b - ep_ds_coast_start(fam.sink.a, fam.sink.n),
                                    0.0); /* its coast length */
                if (p->prefix == EP_PREFIX_ARC) {
                    ep_seg_t segs[2];
                    size_t nseg;
                    double avp[3], lc;
                    ep_ds_start(s, best_x[0], segs, &nseg, avp);
                    lc = s->lam * best_x[1];
                    arc_j0 = -avp[0] / best_x[1] * (lc > 0.0 ? lc / tanh(lc) : 1.0);
                    have_arc_j0 = 1;
                }
                if (isfinite(jl) && ep_ds_braking_cost(s, fam.sink.a, fam.sink.n) < SHORT_GAIN_MIN * e)
                    continue; /* braking is (almost) free already: the short family cannot gain */
            } else if (p->prefix == EP_PREFIX_BRAKED) {
                continue; /* no braked entry fits: nor does it before the short */
            }
        }
        /* the short family: the short arc decays at mu2, its length a few 1/mu2 */
        s2s[0] = py_min(0.5 / s->mu2, 0.1 * tf);
        s2s[1] = py_min(1.0 / s->mu2, 0.1 * tf);
        s2s[2] = py_min(2.0 / s->mu2, 0.1 * tf);
        s2s[3] = 0.0;
        s2s[4] = 0.02 * tf;
        s2s[5] = 0.05 * tf;
        ns2 = sorted_unique(s2s, 6);
        if (have_best) {
            colds[0][0] = best_x[0];
            colds[0][1] = best_x[1];
            colds[0][2] = 0.5 * best_T_b;
            ncold = 1;
            sig0 = best_sigma;
        } else {
            /* no braking member to start from: the second arc over 0.02 tf, or over the
             * shorted motor's time constant */
            colds[0][0] = colds[1][0] = p->guess[0];
            colds[0][1] = colds[1][1] = p->guess[1];
            colds[0][2] = 0.02 * tf;
            colds[1][2] = py_min(0.02 * tf, 1.0 / s->mu2);
            ncold = colds[1][2] == colds[0][2] ? 1 : 2;
            sig0 = 0.3 * tf;
        }
        s2_short = py_min(0.5 / s->mu2, 0.02 * tf);
        for (i = 0; i < ns2; ++i) {
            starts[nst][0] = sig0;
            starts[nst++][1] = s2s[i];
        }
        for (i = 0; i < 12; ++i) {
            starts[nst][0] = FRACS[i] * tf;
            starts[nst++][1] = s2_short;
        }
        for (ic = 0; ic < ncold; ++ic) {
            family_init(&fam, s, p->prefix, EP_SUFFIX_SHORT, sc->arcs, &bufs);
            if (run_family(C, &fam, colds[ic], (const double(*)[2])starts, nst, 0, NULL, 0,
                           &fam.sink) == 0)
                break;
        }
    }
    if (C->n == 0 && !unlimited) {
        /* no anchor fitted at any coast length: anchors of a given braking time */
        for (ip = 0; ip < npre; ++ip) {
            direct_t d[3];
            for (i = 0; i < 3; ++i) {
                d[i].T_b = RESCUE_T_B[i] * tf;
                d[i].guess[0] = pre[ip].guess[0];
                d[i].guess[1] = pre[ip].guess[1];
                d[i].guess[2] = 0.0;
            }
            family_init(&fam, s, pre[ip].prefix, EP_SUFFIX_BRAKE, sc->arcs, &bufs);
            (void)run_family(C, &fam, pre[ip].guess, NULL, 0, 1, d, 3, &fam.sink);
        }
    }
    {
        double e_min = (double)INFINITY;
        for (i = 0; i < C->n; ++i)
            e_min = py_min(e_min, C->c[i].e);
        if (C->n == 0 || e_min >= e_baseline) {
            /* nothing beats the regenerative profile: its second half after a coast */
            for (i = 0; i < 12; ++i) {
                starts[i][0] = FRACS[i] * tf;
                starts[i][1] = 0.0;
            }
            for (ip = 0; ip < npre; ++ip) {
                double g[3];
                if (pre[ip].prefix == EP_PREFIX_BRAKED)
                    continue;
                g[0] = pre[ip].guess[0];
                g[1] = pre[ip].guess[1];
                g[2] = py_max(0.5 * tf - ts0, 0.05 * tf);
                family_init(&fam, s, pre[ip].prefix, EP_SUFFIX_ARC2, sc->arcs, &bufs);
                (void)run_family(C, &fam, g, (const double(*)[2])starts, 12, 1, NULL, 0,
                                 &fam.sink);
            }
        }
    }
}

/* ---- plan_dissipative's member choice -------------------------------------------------------- */

/* dissip._case of move-frame arcs. */
static void case_name(const ep_arc_t *arcs, size_t n, double vlim, char *out, size_t cap)
{
    int coast = 0, velocity = 0, shorted = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        coast |= arcs[i].kind == EMTRAJ_PLAN_ARC_COAST;
        shorted |= arcs[i].kind == EMTRAJ_PLAN_ARC_SHORT;
        velocity |= arcs[i].kind == EMTRAJ_PLAN_ARC_CRUISE && fabs(arcs[i].v) >= vlim * (1 - 1e-9);
    }
    snprintf(out, cap, "dissipative: %s%s%s", coast ? "coast" : "no coast",
             velocity ? ", velocity" : "", shorted ? ", zero-voltage braking, second arc" : "");
}

int ep_plan_dissipative(const emtraj_plan_motor_t *m_frame, const emtraj_plan_limits_t *lim,
                        double D, double tf, const ep_regen_sol_t *regen, double e_baseline,
                        ep_dissip_workspace_t *ws, ep_out_t *out, char *reason,
                        size_t cap)
{
    ep_dsolver_t s;
    scratch_t *const sc = (scratch_t *)ws->bytes;
    cands_t *const C = &sc->cands;
    ep_arcs_t sink;
    size_t i, best = 0, w = 0;
    double e_min;
    out->n = 0;
    out->fallback = 0;
    out->family[0] = '\0';
    out->case_name[0] = '\0';
    ep_dsolver_init(&s, m_frame, lim, D, tf);
    C->n = 0;
    C->nwhy = 0;
    families(&s, regen, e_baseline, C, sc);
    if (C->n == 0) {
        size_t len = 0;
        if (cap > 0)
            reason[0] = '\0';
        for (i = 0; i < C->nwhy && len + 1 < cap; ++i)
            len += (size_t)snprintf(reason + len, cap - len, "%s%s", i ? "; " : "", C->why[i]);
        return EMTRAJ_PLAN_E_NO_MEMBER;
    }
    /* the cheapest member; among members equal to rounding the one with the fewest arcs */
    e_min = C->c[0].e;
    for (i = 1; i < C->n; ++i)
        e_min = py_min(e_min, C->c[i].e);
    for (i = 0, best = C->n; i < C->n; ++i)
        if (C->c[i].e <= e_min + TIE_REL * fabs(e_min)
            && (best == C->n || C->c[i].narcs < C->c[best].narcs))
            best = i;
    sink_init(&sink, sc->arcs, MEMBER_ARCS);
    if (cand_rebuild(&s, &C->c[best], &sink)) {
        snprintf(reason, cap, "the dissipative member %s does not rebuild", C->c[best].name);
        return EMTRAJ_PLAN_E_INVALID;
    }
    for (i = 0; i < sink.n && w < out->cap; ++i) /* the zero-length arcs dropped */
        if (sink.a[i].duration > 0.0)
            out->arcs[w++] = sink.a[i];
    if (w == 0 || w > out->cap) {
        snprintf(reason, cap, "the dissipative member's arcs do not fit in %lu",
                 (unsigned long)out->cap);
        return EMTRAJ_PLAN_E_CAPACITY;
    }
    {
        ep_arc_t *last = &out->arcs[w - 1];
        if (last->t0 + last->duration != tf) { /* the time condition holds to the root
                                                * tolerance: snap the end */
            double st[4];
            ep_arc_start_state(last, st);
            *last = ep_arc_from_start(last->kind, last->t0, tf - last->t0, last->k, st[0], st[1],
                                      st[2], st[3]);
        }
    }
    out->n = w;
    snprintf(out->family, sizeof out->family, "%s", C->c[best].name);
    case_name(out->arcs, w, lim->velocity, out->case_name, sizeof out->case_name);
    return EMTRAJ_PLAN_OK;
}
