/*
 * emtraj_plan_dissip_search.h - the dissipative search's own types and functions (internal to
 * firmware/plan), shared by the files of the search, one beside each Python module of
 * host/emtraj/planners/dissipative (imports point down the list):
 *
 *   emtraj_plan_dissip.c           the entry (__init__.py): the structures tried, the member
 *                                  choice, the case name and the fallback;
 *   emtraj_plan_dissip_ramps.c     ramps.py: "ramp/brake", "ramp-cruise/brake" and their "step"
 *                                  forms, their builders and their searches;
 *   emtraj_plan_dissip_hoist.c     hoist.py: the members in which gravity does the work ("rise",
 *                                  "driven-rise", "driven-arc-rise", "rise/short");
 *   emtraj_plan_dissip_members.c   members.py: a member outside the families by its end
 *                                  conditions, isolated or with one free length (Eq. 48);
 *   emtraj_plan_dissip_families.c  families.py: a family prefix x suffix, its continuation over
 *                                  the free lengths and Eq. 48's minimisation;
 *   emtraj_plan_dissip_search.c    search.py: the numerics with no physics in them (the member
 *                                  solve by hybr, the continuation's table and predictor, the line
 *                                  and plane descents);
 *   emtraj_plan_dissip_pieces.c    pieces.py: the geometry every structure is built from
 *                                  (emtraj_plan_dissip.h).
 */
#ifndef EMTRAJ_PLAN_DISSIP_SEARCH_H
#define EMTRAJ_PLAN_DISSIP_SEARCH_H

#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip_pieces.h"

/* ---- constants (planners/dissipative) -------------------------------------------------------- */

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

/* The cost of a length with no member, at the anchor whose energy is e_ref (J)
 * (search.penalty_scale). */
static inline double penalty_scale(double e_ref)
{
    return PENALTY_FACTOR * e_ref + PENALTY_FLOOR;
}

/* e, or where the length has no member (e not finite) big (1 + dist): dearer than any member,
 * and more so at the relative distance dist from the anchor (search.with_penalty). */
static inline double with_penalty(double e, double big, double dist)
{
    return isfinite(e) ? e : big * (1.0 + dist);
}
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

/* ---- arc sinks, candidates, the tables of the continuation ----------------------------------- */

static inline void sink_init(ep_arcs_t *sink, ep_arc_t *buf, size_t cap)
{
    sink->a = buf;
    sink->n = 0;
    sink->cap = cap;
    sink->overflow = 0;
}

static inline void sink_reset(ep_arcs_t *sink)
{
    sink->n = 0;
    sink->overflow = 0;
}

/* The kinds of candidate (cand_t.kind). */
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

static inline void add_why(cands_t *C, const char *text)
{
    size_t i;
    for (i = 0; i < C->nwhy; ++i)
        if (strcmp(C->why[i], text) == 0)
            return;
    if (C->nwhy < MAX_WHY)
        snprintf(C->why[C->nwhy++], WHY_TEXT, "%s", text);
}

/* A member's build from its unknowns x (unscaled): its end-condition residuals (v, p[, t]),
 * its shortest piece, its arcs into a sink (or none); nonzero where it is not defined. */
typedef int (*raw_build_fn)(const void *ctx, const double *x, ep_arcs_t *arcs, double res[3],
                            int *nres, double *dmin);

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

/* An anchor solved in T_b directly: the braking time and the guess of the unknowns. */
typedef struct {
    double T_b;
    double guess[3];
} direct_t;

/* The squared distance of two free-length tuples of n = 1 or 2 lengths: the sum of the squares
 * from 0.0 to the bit (0.0 plus a square is the square), written out for the table scans. */
static inline double dist2(const double *a, const double *b, int n)
{
    double d = (a[0] - b[0]) * (a[0] - b[0]);
    if (n == 2)
        d += (a[1] - b[1]) * (a[1] - b[1]);
    return d;
}

/* A builder of ep_ds_build_fn's type bound to the solver and its context. */
typedef struct {
    const ep_dsolver_t *s;
    ep_ds_build_fn build;
    const void *ctx;
} bound_build_t;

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

/* _driven_arc_rise_member's guesses: the same at every c. */
typedef struct {
    double g[3][2];
    size_t n;
} fixed_guesses_t;

typedef struct {
    double g[3][2];
    size_t n;
    double v0; /* rad/s */
} rise_guesses_t;

/* ---- search.py (emtraj_plan_dissip_search.c) ------------------------------------------------- */

/* _hybr: the unknowns x (in, the guess; out, the solution) that meet the end conditions of
 * build, each unknown scaled by scale and the residuals by (D/tf, D, tf); nonzero when the
 * solve fails (or is given up at an undefined start). */
int ep_solve_end_conditions(const ep_dsolver_t *s, raw_build_fn build, const void *ctx, int n,
                            const double *scale, double *x, int maxfev);
/* The index of the solved member nearest to params (the first of equals; skip: one to leave
 * out, -1 for none), or -1. */
long ep_solved_nearest(const solved_tab_t *t, const double *params, int np, long skip);
/* Put a solved member (params -> x) in the table (its entry replaced when the same params). */
void ep_solved_put(solved_tab_t *t, const double *params, int np, const double *x, int nx);
/* predict: the unknowns at params from the nearest solved member q1 (the secant predictor). */
void ep_predict(const solved_tab_t *t, long q1, const double *params, int np, int nx,
                double *out);
/* A cost of two free lengths (inf where no member fits). */
typedef double (*ep_plane_fn)(const double q[2], void *ctx);
/* descend_plane: Powell's cycle of line descents of cost from p0 (energy e0) in the box
 * [lo_b, hi_b], the energies of each line memoised in memo.  Returns 1 for None; else 0 with
 * p, e and *blocked. */
int ep_descend_plane(memo_t *memo, ep_plane_fn cost, void *ctx, const double p0[2], double e0,
                     const double lo_b[2],
                     const double hi_b[2], double scale, double p[2], double *e, int *blocked);

/* ---- families.py (emtraj_plan_dissip_families.c) --------------------------------------------- */

/* Family.build with explicit by_sigma: the member's arcs (or none), residuals, shortest piece
 * and (T_b or NULL) tf minus the end of its prefix. */
int ep_family_build(const family_t *f, int by_sigma, const double *x, const double *params,
                    ep_arcs_t *arcs, double res[3], int *nres, double *dmin, double *T_b);
void ep_family_init(family_t *f, const ep_dsolver_t *s, int prefix, int suffix,
                    ep_arc_t *buf, const family_bufs_t *bufs);
/* The family's cheapest member rebuilt into sink; nonzero if it does not rebuild. */
int ep_family_rebuild(const family_t *f, ep_arcs_t *sink);
/* A family solved (Family.minimise from the cold guess, the starts and the direct anchors) and,
 * when a member fits, recorded in C; 0, or nonzero with the reason added. */
int ep_run_family(cands_t *C, family_t *f, const double *cold, const double (*starts)[2],
                  size_t nstarts, int by_braking_time, const direct_t *direct,
                  size_t ndirect, ep_arcs_t *sink);

/* ---- members.py (emtraj_plan_dissip_members.c) ----------------------------------------------- */

/* A builder bound to the solver and its context, as a raw build. */
int ep_bound_raw_build(const void *vctx, const double *x, ep_arcs_t *arcs, double res[3],
                       int *nres, double *dmin);
/* solve_unknowns: the member's unknowns z from the guess, its arcs in sink; 0, or nonzero. */
int ep_solve_unknowns(const ep_dsolver_t *s, const bound_build_t *b, int n,
                      const double *guess, const double *scale, ep_arcs_t *sink, double *z);
/* A candidate of a member outside the families (its builder and unknowns); NULL when full. */
cand_t *ep_new_build_cand(cands_t *C, double e, ep_ds_build_fn build, int nz, const double *z,
                          const ep_arcs_t *sink, const ep_dsolver_t *s, const char *name);
/* isolated_member: the first of the guesses that solves, as a candidate. */
void ep_isolated_member(cands_t *C, const ep_dsolver_t *s, ep_ds_build_fn build,
                        const void *ctx, int ctx_kind, const double (*guesses)[2],
                        size_t ng, const char *name, ep_arcs_t *sink);
/* free_length_member over (lo, hi) from the first of the anchors that fits. */
void ep_free_length_member(cands_t *C, free_t *m, const double *anchors, size_t na,
                           double lo, double hi, double scale, const char *name);
void ep_free_init(free_t *m, const ep_dsolver_t *s, ep_ds_build_fn build, int nz,
                  int ctx_kind, guesses_fn guesses, const void *gctx, ep_arcs_t *sink);
/* Guesses that do not depend on the free length (gctx: const fixed_guesses_t *). */
size_t ep_fixed_guesses(const ep_dsolver_t *s, const void *gctx, double x, double (*out)[3]);

/* ---- ramps.py (emtraj_plan_dissip_ramps.c) --------------------------------------------------- */

/* ramp_members: "ramp/brake" (or "step/brake") from each guess (t*, T_b), or at vlim. */
void ep_ramp_members(cands_t *C, const ep_dsolver_t *s, const double (*guesses)[2],
                     size_t ng, int to_vlim, ep_arcs_t *sink);
/* ramp_cruise_member: "ramp-cruise/brake" with a free cruise speed (stiff axes only). */
void ep_ramp_cruise_member(cands_t *C, const ep_dsolver_t *s, free_t *m, ep_arcs_t *sink);

/* ---- hoist.py (emtraj_plan_dissip_hoist.c) --------------------------------------------------- */

/* rise_short_member in one of its modes (EP_RISE_SHORT_*), from the guesses of rise_guesses_t. */
void ep_rise_short_member(cands_t *C, const ep_dsolver_t *s, free_t *m,
                          const rise_guesses_t *g, int mode, ep_arcs_t *sink);

#endif /* EMTRAJ_PLAN_DISSIP_SEARCH_H */
