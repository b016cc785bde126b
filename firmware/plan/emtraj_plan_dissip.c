/*
 * emtraj_plan_dissip.c - the dissipative planner: the structures tried, the member choice and
 * the case name (the C twin of host/emtraj/planners/dissipative/__init__.py).  The search is
 * split as the Python package is (emtraj_plan_dissip_search.h lists the files): the families
 * and Eq. 48 in emtraj_plan_dissip_families.c, the members outside them in _members.c, _ramps.c
 * and _hoist.c, the numerics in _search.c, the geometry in _pieces.c; the root finder and the
 * direction-set search are emtraj_plan_hybr.c's, Brent's bounded minimiser emtraj_plan_num.c's.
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

#include "emtraj_plan_dissip_search.h"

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
        return ep_family_build(&f, c->by_sigma, c->x, c->params, sink, res, &nres, &dmin, NULL);
    } else {
        bound_build_t b;
        b.s = s;
        b.build = c->build;
        b.ctx = c->ctx_kind == 1 ? (const void *)&c->value
                : c->ctx_kind == 2 ? (const void *)&c->rs : NULL;
        return ep_bound_raw_build(&b, c->x, sink, res, &nres, &dmin);
    }
}

/* ---- the structures tried (_candidates) ------------------------------------------------------ */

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
            ep_ramp_members(C, s, (const double(*)[2])g, ng, 0, &other);
        }
        ep_ramp_cruise_member(C, s, fm, &other);
        if (isfinite(vl)) {
            const double ta_v = ep_accel_phase_time(vl, al, jl);
            const double tv = py_max(tf - 2.0 * ta_v, 0.0); /* room for a coast */
            const double g[4][2] = {{0.9 * tv, ta_v}, {0.75 * tv, ta_v}, {0.5 * tv, ta_v},
                                    {0.25 * tv, ta_v}};
            ep_ramp_members(C, s, g, 4, 1, &other);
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
            ep_isolated_member(C, s, ep_ds_build_rise, NULL, 0, g, 3, "rise/brake", &other);
        }
        v0 = py_max(-s->C / (s->I * s->mu2), 1e-9 * v_ds); /* the short's holding speed */
        rg3.v0 = v0;
        rg3.n = 2; /* coast to ~ the double-S speed, a cruise over most of tf */
        for (i = 0; i < 2; ++i) {
            const double f = i == 0 ? 1.0 : 0.5;
            rg3.g[i][0] = f * v_ds / a_c;
            rg3.g[i][1] = (1.0 - f * v_ds / a_c / tf) * 0.8 * tf;
        }
        ep_rise_short_member(C, s, fm, &rg3, EP_RISE_SHORT_CRUISE, &other);
        ride = py_min(1.0 / s->mu2, 0.05 * tf); /* a few time constants of the short */
        rg3.n = 3; /* the rise over a third to half of tf, then the stop */
        rg3.g[0][0] = 0.4 * tf;
        rg3.g[1][0] = 0.3 * tf;
        rg3.g[2][0] = 0.2 * tf;
        rg3.g[0][1] = rg3.g[1][1] = rg3.g[2][1] = ride;
        ep_rise_short_member(C, s, fm, &rg3, EP_RISE_SHORT_NO_CRUISE, &other);
        rg3.g[0][0] = 0.6 * tf; /* a cruise at vlim over most of what is left */
        rg3.g[1][0] = 0.4 * tf;
        rg3.g[2][0] = 0.2 * tf;
        ep_rise_short_member(C, s, fm, &rg3, EP_RISE_SHORT_AT_VLIM, &other);
        if (isfinite(vl) && !unlimited) {
            const double t_stop = ep_accel_phase_time(vl, al, jl); /* from vlim */
            const double g[5][2] = {{tj + tp, 1.0 * ta}, {tj + tp, 0.5 * ta},
                                    {0.1 * tf, t_stop}, {0.05 * tf, t_stop}, {0.2 * tf, t_stop}};
            fixed_guesses_t fg;
            const double c_starts[4] = {0.1 * tf, 0.05 * tf, 0.2 * tf, 0.3 * tf};
            ep_isolated_member(C, s, ep_ds_build_driven_rise, NULL, 0, g, 5, "driven-rise/brake",
                               &other);
            fg.n = 3;
            memcpy(fg.g, g + 2, sizeof fg.g);
            ep_free_init(fm, s, ep_ds_build_driven_arc_rise, 2, 1, ep_fixed_guesses, &fg, &other);
            ep_free_length_member(C, fm, c_starts, 4, 0.0, tf, tf, "driven-arc-rise/brake");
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
            ep_family_init(&fam, s, p->prefix, EP_SUFFIX_BRAKE, sc->arcs, &bufs);
            if (ep_run_family(C, &fam, p->guess, (const double(*)[2])starts, 12, 1, p->direct,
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
            ep_family_init(&fam, s, p->prefix, EP_SUFFIX_SHORT, sc->arcs, &bufs);
            if (ep_run_family(C, &fam, colds[ic], (const double(*)[2])starts, nst, 0, NULL, 0,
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
            ep_family_init(&fam, s, pre[ip].prefix, EP_SUFFIX_BRAKE, sc->arcs, &bufs);
            (void)ep_run_family(C, &fam, pre[ip].guess, NULL, 0, 1, d, 3, &fam.sink);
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
                ep_family_init(&fam, s, pre[ip].prefix, EP_SUFFIX_ARC2, sc->arcs, &bufs);
                (void)ep_run_family(C, &fam, g, (const double(*)[2])starts, 12, 1, NULL, 0,
                                    &fam.sink);
            }
        }
    }
}

/* ---- plan_dissipative's member choice -------------------------------------------------------- */

/* _case of move-frame arcs. */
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
    ep_copy_text(out->family, sizeof out->family, C->c[best].name);
    case_name(out->arcs, w, lim->velocity, out->case_name, sizeof out->case_name);
    return EMTRAJ_PLAN_OK;
}
