/*
 * emtraj_plan_dissip_members.c - members outside the prefix x suffix families (the C twin of
 * host/emtraj/planners/dissipative/members.py): the solve of a member's unknowns from its end
 * conditions, an isolated member (no free length) and a member with one free length (Eq. 48 by
 * the bounded scalar minimiser).  The builders themselves are in emtraj_plan_dissip_ramps.c and
 * emtraj_plan_dissip_hoist.c.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_dissip_search.h"

int ep_bound_raw_build(const void *vctx, const double *x, ep_arcs_t *arcs, double res[3],
                       int *nres, double *dmin)
{
    const bound_build_t *b = (const bound_build_t *)vctx;
    const int rc = b->build(b->s, b->ctx, x, arcs, res, nres, dmin);
    return rc || (arcs && arcs->overflow) ? EP_INFEASIBLE : 0;
}

/* members.solve_unknowns: the member from the guess, each unknown scaled by scale; 0 with its
 * arcs in sink and z, or nonzero. */
int ep_solve_unknowns(const ep_dsolver_t *s, const bound_build_t *b, int n,
                      const double *guess, const double *scale, ep_arcs_t *sink, double *z)
{
    double res[3], dmin;
    int nres, i;
    for (i = 0; i < n; ++i)
        z[i] = guess[i];
    if (ep_solve_end_conditions(s, ep_bound_raw_build, b, n, scale, z, ROOT_MAXFEV))
        return EP_INFEASIBLE;
    sink_reset(sink);
    if (ep_bound_raw_build(b, z, sink, res, &nres, &dmin))
        return EP_INFEASIBLE;
    if (dmin < -PIECE_SLACK * s->tf || !ep_ds_peak_ok(s, sink->a, sink->n))
        return EP_INFEASIBLE;
    return 0;
}

cand_t *ep_new_build_cand(cands_t *C, double e, ep_ds_build_fn build, int nz, const double *z,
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
    ep_copy_text(c->name, sizeof c->name, name);
    return c;
}

/* members.isolated_member: two unknowns (times, scaled by tf), no free length; the first guess
 * that solves gives the member. */
void ep_isolated_member(cands_t *C, const ep_dsolver_t *s, ep_ds_build_fn build,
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
        if (ep_solve_unknowns(s, &b, 2, guesses[i], scale, sink, z))
            continue;
        e = ep_ds_energy(s, sink->a, sink->n);
        if (isfinite(e)) {
            cand_t *c = ep_new_build_cand(C, e, build, 2, z, sink, s, name);
            if (c && ctx_kind == 1)
                c->value = *(const double *)ctx;
            if (c)
                c->ctx_kind = ctx_kind;
            return;
        }
    }
}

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
        if (ep_solve_unknowns(s, &b, m->nz, guesses[i], scale, m->sink, z))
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
    return with_penalty(e, p->big, fabs(x - p->anchor) / p->scale);
}

/* members.free_length_member: x by the bounded minimiser over (lo, hi) from the first anchor
 * that fits; the best member seen is the candidate. */
void ep_free_length_member(cands_t *C, free_t *m, const double *anchors, size_t na,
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
    p.big = penalty_scale(e);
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
    ep_copy_text(c->name, sizeof c->name, name);
}

void ep_free_init(free_t *m, const ep_dsolver_t *s, ep_ds_build_fn build, int nz,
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

size_t ep_fixed_guesses(const ep_dsolver_t *s, const void *gctx, double x, double (*out)[3])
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
