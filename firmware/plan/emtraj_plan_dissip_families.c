/*
 * emtraj_plan_dissip_families.c - the structure families prefix x suffix and Eq. 48 over their
 * free lengths (the C twin of host/emtraj/planners/dissipative/families.py): a family's member
 * at given free lengths by continuation from its solved neighbours (the halvings of the gap, the
 * cold guess), its energy, and the minimisation over the lengths (the bounded minimiser on the
 * penalised energy, the plane descent, Powell's direction-set search).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip_search.h"

/* The failed cold solves a cost function remembers (16 bytes each). */
#define COLD_FAILED_CAP 24

/* The free lengths whose solve from the cold guess has failed (the last COLD_FAILED_CAP, a
 * ring): that solve depends on nothing but the lengths (the family, its cold guess and its
 * by_sigma mode are fixed while the ring is kept) and leaves nothing behind when it fails, so
 * the same lengths would fail again; they are not solved again (the halvings of several
 * probes, and the anchors' starts, meet the same lengths). */
typedef struct {
    double params[COLD_FAILED_CAP][2];
    int n, next;
} cold_failed_t;

static const char *const PREFIX_NAMES[3] = {"arc", "braked", "cruise"};
static const char *const SUFFIX_NAMES[3] = {"brake", "short", "arc2"};

typedef struct {
    family_t *f;
    int by_sigma;
    const double *params;
} fam_build_ctx_t;

/* Family.build with explicit by_sigma (the residual function's context). */
int ep_family_build(const family_t *f, int by_sigma, const double *x, const double *params,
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
    return ep_family_build(c->f, c->by_sigma, x, c->params, arcs, res, nres, dmin, NULL);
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
    if (f->prefix == EP_PREFIX_CRUISE && f->suffix == EP_SUFFIX_BRAKE && !f->by_sigma
        && ep_ds_brakes_past_rest(s, params[0]))
        return EP_INFEASIBLE; /* a start at vlim would stop before tf: no member, no solve */
    for (i = 0; i < f->nx; ++i)
        x[i] = guess[i];
    if (ep_solve_end_conditions(s, family_raw_build, &c, f->nx, f->scales, x, maxfev))
        return EP_INFEASIBLE;
    sink_reset(&f->sink);
    if (ep_family_build(f, f->by_sigma, x, params, &f->sink, res, &nres, &dmin, &T_b))
        return EP_INFEASIBLE;
    f->last_T_b = T_b;
    if (dmin < -PIECE_SLACK * s->tf)
        return EP_INFEASIBLE; /* negative piece duration */
    return 0;
}

/* One of Family.cost_function's cost functions: the family, its solved table, the cold guess. */
typedef struct {
    family_t *f;
    solved_tab_t *solved;
    double cold[3];
    int thorough;
    int unsolved; /* the last cost_eval found no member (its solve failed) */
    int past;     /* the length being solved lies beyond every solved member (penalised_params) */
    cold_failed_t *cold_failed; /* shared by the copies of a cost function (the walk's) */
} cost_t;

/* The cold solve at params failed before (in the same by_sigma mode: the ring is emptied
 * when the mode changes). */
static int cold_failed_before(const cold_failed_t *r, const double *params)
{
    int i;
    for (i = 0; i < r->n; ++i)
        if (memcmp(r->params[i], params, sizeof r->params[i]) == 0) /* to the bit */
            return 1;
    return 0;
}

static void note_cold_failed(cold_failed_t *r, const double *params)
{
    memcpy(r->params[r->next], params, sizeof r->params[r->next]);
    r->next = (r->next + 1) % COLD_FAILED_CAP;
    if (r->n < COLD_FAILED_CAP)
        r->n++;
}

/* cost_function's solve(params, depth) without its halving: the member from the nearest solved
 * one (predicted), then, at the first and the last depth, from the cold guess.  0 and the
 * member's arcs in f->sink, or nonzero with *near the nearest solved member (-1: none). */
static int solve_attempt(cost_t *c, const double *params, int depth, long *near_out)
{
    family_t *f = c->f;
    double guess[3], x[3];
    const long near = c->solved->n ? ep_solved_nearest(c->solved, params, f->np, -1) : -1;
    *near_out = near;
    if (near >= 0) {
        ep_predict(c->solved, near, params, f->np, f->nx, guess);
        if (solve_member(f, params, guess, ROOT_MAXFEV_WARM, x) == 0) {
            ep_solved_put(c->solved, params, f->np, x, f->nx);
            memcpy(f->last_x, x, sizeof x);
            return 0;
        }
    }
    if (!c->thorough)
        depth = near >= 0 ? 1 : 0; /* no cold guess, no halving */
    if (c->past && depth == 0 && near >= 0)
        return EP_INFEASIBLE; /* past the solved members: halve the gap before the cold guess */
    if ((depth == 0 || depth == HALVING_DEPTH) && !cold_failed_before(c->cold_failed, params)) {
        if (solve_member(f, params, c->cold, ROOT_MAXFEV, x) == 0) {
            ep_solved_put(c->solved, params, f->np, x, f->nx);
            memcpy(f->last_x, x, sizeof x);
            return 0;
        }
        note_cold_failed(c->cold_failed, params);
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

/* The penalised cost of Eq. 48's search.  With one free length it keeps the family's
 * feasible interval as the search has found it: a length whose member is not solved although
 * it lies beyond every solved one (the family has ended there, or the continuation cannot
 * reach past it) bounds the interval, and a later length at or past that bound costs the
 * penalty without a solve.  The bounded minimiser probes past the family's end again and
 * again as it narrows in (the optimum is often at the end), and each such probe's failed
 * continuation is the search's largest cost; so for a length beyond every solved member the
 * cold guess waits for the last halving of the gap (cost_t.past; families.Family.minimise's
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
        return with_penalty((double)INFINITY, p->big, dist); /* past the family's end: no solve */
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
    return with_penalty(e, p->big, dist);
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

/* The walk's cost of two lengths (ep_descend_plane's cost): cost_eval. */
static double walk_cost(const double q[2], void *ctx)
{
    return cost_eval((cost_t *)ctx, q);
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
    cold_failed_t cold_failed;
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
    cold_failed.n = cold_failed.next = 0;
    cost.cold_failed = &cold_failed;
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
        cold_failed.n = cold_failed.next = 0; /* the lengths are braking times now */
        for (i = 0; i < na; ++i)
            ep_solved_put(&solved, anchors[i].params, f->np, anchors[i].x, f->nx);
        for (i = 0; i < ndirect; ++i) {
            double params[2] = {direct[i].T_b, 0.0}, x[3] = {0.0, 0.0, 0.0}, e;
            if (solve_member(f, params, direct[i].guess, ROOT_MAXFEV, x))
                continue;
            ep_solved_put(&solved, params, f->np, x, f->nx);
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
    pen.big = penalty_scale(anchors[ia].e);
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
        none = ep_descend_plane(f->bufs.memo, walk_cost, &walk, anchors[ia].params,
                                anchors[ia].e, lo, hi, tf, p, &e, &blocked);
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

void ep_family_init(family_t *f, const ep_dsolver_t *s, int prefix, int suffix,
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
int ep_family_rebuild(const family_t *f, ep_arcs_t *sink)
{
    double res[3], dmin;
    int nres;
    sink_reset(sink);
    return ep_family_build(f, f->best_by_sigma, f->best_x, f->best_params, sink, res, &nres, &dmin,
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
int ep_run_family(cands_t *C, family_t *f, const double *cold, const double (*starts)[2],
                  size_t nstarts, int by_braking_time, const direct_t *direct,
                  size_t ndirect, ep_arcs_t *sink)
{
    char why[WHY_TEXT];
    if (minimise(f, cold, starts, nstarts, by_braking_time, direct, ndirect) == 0
        && ep_family_rebuild(f, sink) == 0) {
        add_family_cand(C, f, sink);
        return 0;
    }
    snprintf(why, sizeof why, "no member of the %s/%s family fits", PREFIX_NAMES[f->prefix],
             SUFFIX_NAMES[f->suffix]);
    add_why(C, why);
    return EP_INFEASIBLE;
}
