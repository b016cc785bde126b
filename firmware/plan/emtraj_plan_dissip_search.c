/*
 * emtraj_plan_dissip_search.c - the numerics of the dissipative search with no physics in them
 * (the C twin of host/emtraj/planners/dissipative/search.py): the member solve by Powell's
 * hybrid method on the scaled end conditions (with its early exit and the undefined start),
 * the continuation's table of solved members and its secant predictor, and the walking line
 * and plane descents of Eq. 48's two-length search.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip_search.h"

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

/* search.hybr's undefined start: 1 when the member is not defined at the guess z nor at any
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

/* search.hybr: the unknowns x (in, the guess; out, the solution) that meet the end
 * conditions, or nonzero when the solve fails. */
int ep_solve_end_conditions(const ep_dsolver_t *s, raw_build_fn build, const void *ctx, int n,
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

/* The index of the solved member nearest to params (the first of equals), or -1. */
/* The nearest of entries [from, to) of the table to params, against (best, dbest) so far. */
static long nearest_in(const solved_tab_t *t, const double *params, int np, size_t from,
                       size_t to, long best, double *dbest)
{
    size_t i;
    for (i = from; i < to; ++i) {
        const double d = dist2(t->tab[i].params, params, np);
        if (best < 0 || d < *dbest) {
            best = (long)i;
            *dbest = d;
        }
    }
    return best;
}

long ep_solved_nearest(const solved_tab_t *t, const double *params, int np, long skip)
{
    double dbest = 0.0;
    long best;
    if (skip < 0 || (size_t)skip >= t->n) /* the scan in two parts round the entry left out */
        return nearest_in(t, params, np, 0, t->n, -1, &dbest);
    best = nearest_in(t, params, np, 0, (size_t)skip, -1, &dbest);
    return nearest_in(t, params, np, (size_t)skip + 1, t->n, best, &dbest);
}

void ep_solved_put(solved_tab_t *t, const double *params, int np, const double *x, int nx)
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

/* search.predict: the unknowns at params from the nearest solved member q1. */
void ep_predict(const solved_tab_t *t, long q1, const double *params, int np, int nx,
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
    q2 = ep_solved_nearest(t, m1->params, np, q1);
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
    return with_penalty(e, p->big, fabs(x - p->x_best) / p->scale);
}

static double clip(double x, double lo, double hi)
{
    return py_min(py_max(x, lo), hi);
}

/* search._descend: the cheapest (x, e) along one line from x0 (energy e0), its energies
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
        p.big = penalty_scale(e0);
        p.scale = scale;
        (void)ep_brent_min(descend_penalised, &p, a, b, tol, BOUNDED_MAXITER, NULL);
    }
    memo_best(m, x_out, e_out);
    return 0;
}

/* The walk along a line of the plane: cost(p + t d). */
typedef struct {
    ep_plane_fn cost;
    void *ctx;
    double p[2], d[2];
} line_ctx_t;

static double line_cost(double t, void *vctx)
{
    line_ctx_t *l = (line_ctx_t *)vctx;
    double q[2];
    q[0] = l->p[0] + t * l->d[0];
    q[1] = l->p[1] + t * l->d[1];
    return l->cost(q, l->ctx);
}

/* search._descend_line: descend from p along the unit direction d inside the box; nonzero: None. */
static int descend_line(memo_t *memo, ep_plane_fn cost, void *ctx, const double p[2], double e,
                        const double d[2],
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
    l.cost = cost;
    l.ctx = ctx;
    l.p[0] = p[0];
    l.p[1] = p[1];
    l.d[0] = d[0];
    l.d[1] = d[1];
    if (descend(memo, line_cost, &l, 0.0, e, py_min(lo, 0.0), py_max(hi, 0.0),
                scale, &t, &e_t))
        return 1;
    q[0] = p[0] + t * d[0];
    q[1] = p[1] + t * d[1];
    *e_q = e_t;
    return 0;
}

/* search.descend_plane: Powell's cycle of line descents from p0 (energy e0).  Returns 1 for
 * None; else 0 with p, e and *blocked. */
int ep_descend_plane(memo_t *memo, ep_plane_fn cost, void *ctx, const double p0[2], double e0,
                     const double lo_b[2],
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
            const int none = descend_line(memo, cost, ctx, p, *e, d, lo_b, hi_b, scale, q, &eq);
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
            if (!descend_line(memo, cost, ctx, p, *e, d, lo_b, hi_b, scale, q, &eq) && eq < *e) {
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
