/*
 * emtraj_plan.c - the public functions of the C planner (emtraj_plan.h): input validation,
 * the feasibility and rate checks, the zero-length hold, the dispatch per profile, and
 * what every Python planner does on the way out (host/emtraj/profile.py and regen.py):
 *
 *   1. the planner's move-frame arcs (WORK_ARCS of them, in the caller's workspace);
 *   2. to the world frame (profile.to_world: p -> start + d p, v, a, j -> d v, d a, d j);
 *   3. split into pieces of k duration <= EP_MAX_ARC_KT, each from the state at its own
 *      midpoint (profile.split_arcs), straight into the caller's table;
 *   4. checked (profile.finish: boundary conditions, continuity, limits to
 *      EMTRAJ_PLAN_CHECK_TOL; the trapezoid without the limits);
 *   5. for the regenerative braked entry ("B" families): the double-S of the same move
 *      replaces it when it is cheaper (regen.plan_regenerative's guard);
 *   6. both energies with Trajectory.energy's semantics: the world arcs evaluated in the
 *      move frame of the motor (C' = C - 2 G for a negative move), the hold with C = G.
 *
 * The splitting and the world conversion happen in the same order as in Python, so the
 * output table equals the Python planners' arcs to the bit wherever the planners agree.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "emtraj_plan_internal.h"
#include "emtraj_plan_dissip.h"

/* Move-frame arcs of one planner result before the split (72 bytes each on the host, 64 on
 * the Cortex-M7): the regenerative planner needs at most 41 (emtraj_plan_regen.c), the
 * baselines 7, a dissipative member MEMBER_ARCS = 64 (emtraj_plan_dissip.c). */
#define WORK_ARCS 64

/* The caller's workspace (emtraj_plan_workspace_t) as the planner uses it: the arc tables,
 * and the texts and the double-S of the dissipative plan's fallbacks (kept off the stack,
 * which a plan nests deepest under plan_dissipative). */
typedef struct {
    ep_arc_t work[WORK_ARCS];      /* the planner's move-frame arcs before the split */
    ep_arc_t regen[WORK_ARCS];     /* the dissipative plan: the regenerative plan's arcs */
    ep_arc_t ds[7];                /* the double-S of the dissipative plan's fallback */
    ep_out_t out;                  /* the planner's output (its arcs: work) */
    char regen_case[EMTRAJ_PLAN_TEXT]; /* the regenerative plan's case */
    char why[EMTRAJ_PLAN_TEXT];        /* why the dissipative search found no member */
    char no_member[EMTRAJ_PLAN_TEXT];  /* "no structure fits: <why>" */
    char ds_case[EMTRAJ_PLAN_TEXT];    /* the double-S's case */
    char opt_case[EMTRAJ_PLAN_TEXT];   /* the regenerative case while the double-S guard runs */
    char note[EMTRAJ_PLAN_TEXT];       /* the fallback's note */
    ep_dissip_workspace_t dissip;  /* the dissipative search's scratch */
} plan_ws_t;

/* The layout fits the public size (a negative array size otherwise: C99 has no
 * _Static_assert). */
typedef char emtraj_plan_workspace_fits[sizeof(plan_ws_t) <= sizeof(emtraj_plan_workspace_t) ? 1
                                                                                          : -1];

void emtraj_plan_default_options(emtraj_plan_options_t *opt)
{
    opt->tau_a = 0.2; /* the paper's test 5 */
}

int emtraj_plan_abi_version(void)
{
    return EMTRAJ_PLAN_ABI_VERSION;
}

double emtraj_plan_tmin(double distance, const emtraj_plan_limits_t *limits)
{
    return ep_tmin(distance, limits->velocity, limits->acceleration, limits->jerk);
}

/* ---- energies ------------------------------------------------------------------------------ */

/* A world arc of a move of direction dir as a move-frame ep_arc_t (p is not used by the
 * energies: it is only negated, as Trajectory._arc_regen_energy does). */
static ep_arc_t frame_arc(const emtraj_plan_arc_t *w, double dir)
{
    ep_arc_t a;
    a.kind = w->kind;
    a.t0 = w->t0;
    a.duration = w->duration;
    a.k = w->k;
    a.p = dir * w->p;
    a.v = dir * w->v;
    a.a = dir * w->a;
    a.j = dir * w->j;
    a.scale = 0.0;
    return a;
}

/* The motor whose power the arcs of `move` are charged with: the move frame's, and at a
 * zero-length move (the hold) only gravity loads the motor (profile.hold_trajectory). */
static emtraj_plan_motor_t energy_motor(const emtraj_plan_motor_t *motor,
                                        const emtraj_plan_move_t *move)
{
    emtraj_plan_motor_t m = *motor;
    if (move->end == move->start)
        m.constant_torque = m.gravity_torque;
    return ep_in_move_frame(&m, move->end >= move->start ? 1 : -1);
}

/* The regenerative energies of a plan's arcs met so far, for the arcs it repeats: a profile's
 * ramps come back mirrored (a -> -a, the rest equal: the braking ramps of the accelerating
 * ones, whose energy ep_arc_regen_energy_pair forms with the arc's own, to the bit), and an arc
 * equal to an earlier one has its energy.  Only arcs of the closed form (k h <=
 * EP_ENERGY_MAX_KH: the pair's mirror is exact there), at most ENERGY_MEMO of them. */
#define ENERGY_MEMO 8
typedef struct {
    double k, duration, v, a, j; /* the arc: 1/s, s, rad/s, rad/s^2, rad/s^3 */
    double e, e_mirror;          /* J, its regenerative energy and its mirror image's */
} regen_memo_t;

static double memo_regen_energy(const ep_arc_t *a, const ep_coef_t *c, regen_memo_t *memo,
                                size_t *n_memo)
{
    double e, e_mirror;
    size_t i;
    if (!(a->k * (0.5 * a->duration) <= EP_ENERGY_MAX_KH) || a->scale != 0.0)
        return ep_arc_regen_energy(a, c); /* summed over pieces: no mirror in closed form */
    for (i = 0; i < *n_memo; ++i) {
        const regen_memo_t *m = &memo[i];
        if (m->duration == a->duration && m->k == a->k && m->v == a->v && m->j == a->j) {
            if (m->a == a->a) /* (+0 and -0 alike: their energies are the same) */
                return m->e;
            if (m->a == -a->a)
                return m->e_mirror;
        }
    }
    e = ep_arc_regen_energy_pair(a, c, &e_mirror);
    if (*n_memo < ENERGY_MEMO) {
        regen_memo_t *m = &memo[(*n_memo)++];
        m->k = a->k;
        m->duration = a->duration;
        m->v = a->v;
        m->a = a->a;
        m->j = a->j;
        m->e = e;
        m->e_mirror = e_mirror;
    }
    return e;
}

void emtraj_plan_energies(const emtraj_plan_motor_t *motor, const emtraj_plan_move_t *move,
                          const emtraj_plan_arc_t *arcs, uint32_t n_arcs,
                          double *energy_regen, double *energy_no_regen)
{
    const emtraj_plan_motor_t m = energy_motor(motor, move);
    const double dir = move->end >= move->start ? 1.0 : -1.0;
    ep_coef_t c;
    regen_memo_t memo[ENERGY_MEMO];
    size_t n_memo = 0;
    double er = 0.0, enr = 0.0;
    uint32_t i;
    ep_coefficients(&m, &c);
    for (i = 0; i < n_arcs; ++i) {
        const ep_arc_t a = frame_arc(&arcs[i], dir);
        const double e = memo_regen_energy(&a, &c, memo, &n_memo);
        er += e;
        enr += ep_arc_positive_energy_closed(&a, &m, &c, e);
    }
    if (energy_regen != NULL)
        *energy_regen = er;
    if (energy_no_regen != NULL)
        *energy_no_regen = enr;
}

/* ---- input validation ---------------------------------------------------------------------- */

enum { VAL_REAL, VAL_POS, VAL_NONNEG, VAL_LIMIT };

static const char *nonfinite_name(double x)
{
    return isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
}

/* The magnitudes an axis file may hold (config.MIN_MAGNITUDE, MAX_MAGNITUDE); zero too. */
#define MIN_MAGNITUDE 1e-100
#define MAX_MAGNITUDE 1e100

/* config._check_value's tests and messages: 0 when x is valid, else 1 with the reason. */
static int bad_value(const char *where, double x, int kind, char *reason, size_t cap)
{
    if (isfinite(x) && (fabs(x) > MAX_MAGNITUDE || (x != 0.0 && fabs(x) < MIN_MAGNITUDE))) {
        snprintf(reason, cap, "%s = %g is outside the supported magnitude range [%g, %g]", where,
                 x, MIN_MAGNITUDE, MAX_MAGNITUDE);
        return 1;
    }
    if (kind == VAL_LIMIT) { /* positive; INFINITY is no limit */
        if (isnan(x)) {
            snprintf(reason, cap, "%s must be a number (INFINITY: no limit), not nan", where);
            return 1;
        }
        if (x <= 0.0) {
            snprintf(reason, cap, "%s must be positive, not %g", where, x);
            return 1;
        }
        return 0;
    }
    if (!isfinite(x)) {
        snprintf(reason, cap, "%s must be finite, not %s", where, nonfinite_name(x));
        return 1;
    }
    if (kind == VAL_POS && x <= 0.0) {
        snprintf(reason, cap, "%s must be positive, not %g", where, x);
        return 1;
    }
    if (kind == VAL_NONNEG && x < 0.0) {
        snprintf(reason, cap, "%s must be zero or positive, not %g", where, x);
        return 1;
    }
    return 0;
}

static int bad_input(const emtraj_plan_motor_t *m, const emtraj_plan_limits_t *lim,
                     const emtraj_plan_move_t *mv, char *reason, size_t cap)
{
    ep_coef_t c;
    if (bad_value("[motor] inertia", m->inertia, VAL_POS, reason, cap)
        || bad_value("[motor] viscous_friction", m->viscous_friction, VAL_NONNEG, reason, cap)
        || bad_value("[motor] constant_torque", m->constant_torque, VAL_REAL, reason, cap)
        || bad_value("[motor] resistance", m->resistance, VAL_POS, reason, cap)
        || bad_value("[motor] torque_constant", m->torque_constant, VAL_POS, reason, cap)
        || bad_value("[motor] gravity_torque", m->gravity_torque, VAL_REAL, reason, cap)
        || bad_value("[limits] velocity", lim->velocity, VAL_LIMIT, reason, cap)
        || bad_value("[limits] acceleration", lim->acceleration, VAL_LIMIT, reason, cap)
        || bad_value("[limits] jerk", lim->jerk, VAL_LIMIT, reason, cap)
        || bad_value("[move] start", mv->start, VAL_REAL, reason, cap)
        || bad_value("[move] end", mv->end, VAL_REAL, reason, cap)
        || bad_value("[move] duration", mv->duration, VAL_POS, reason, cap))
        return 1;
    if (!(fabs(mv->end - mv->start) <= MAX_MAGNITUDE)) {
        snprintf(reason, cap, "[move] distance %g rad is absurd", mv->end - mv->start);
        return 1;
    }
    /* products that overflow in Eq. 5 are absurd too (config.axis_from_dict); so is a
     * constant torque whose move-frame twin C - 2 G overflows */
    ep_coefficients(m, &c);
    if (!(isfinite(c.R) && isfinite(c.Q) && isfinite(c.alpha) && isfinite(c.beta)
          && isfinite(c.gamma) && isfinite(c.delta) && c.R != 0.0)
        || !isfinite(m->constant_torque - 2.0 * m->gravity_torque)) {
        snprintf(reason, cap,
                 "[motor] values give non-finite power coefficients (Eq. 5): magnitudes are absurd");
        return 1;
    }
    return 0;
}

/* ---- the steps every planner shares (profile.py) ------------------------------------------- */

/* profile.require_feasible's refusal. */
static int infeasible(const emtraj_plan_limits_t *lim, double D, double tf, double tm,
                      char *reason, size_t cap)
{
    char active[128];
    size_t len = 0;
    const char *names[3] = {"velocity", "acceleration", "jerk"};
    const double vals[3] = {lim->velocity, lim->acceleration, lim->jerk};
    int i;
    if (!(D > 0.0 && tf <= tm))
        return 0;
    active[0] = '\0';
    for (i = 0; i < 3; ++i) {
        if (!isfinite(vals[i]))
            continue;
        len += (size_t)snprintf(active + len, sizeof active - len, "%s%s %g",
                                len ? ", " : "", names[i], vals[i]);
        if (len >= sizeof active)
            len = sizeof active - 1;
    }
    snprintf(reason, cap,
             "move duration %g s is at or below t_min = %.6g s for a move of %g rad under the "
             "limits (%s)", tf, tm, D, len ? active : "none");
    return 1;
}

/* profile.check_rate's refusal. */
static int rate_out_of_range(double k, double tf, char *reason, size_t cap)
{
    if (!(k * tf > EMTRAJ_PLAN_MAX_LAMBDA_TF))
        return 0;
    snprintf(reason, cap,
             "lambda * duration = %.4g exceeds %g: viscous losses dominate so strongly (lambda = "
             "sqrt(Q/R) = %.4g 1/s) that the optimal arc would be cut into over %.0f pieces, past "
             "the tested range; shorten the move or check [motor] viscous_friction",
             k * tf, EMTRAJ_PLAN_MAX_LAMBDA_TF, k, EMTRAJ_PLAN_MAX_LAMBDA_TF / EP_MAX_ARC_KT);
    return 1;
}

/* dst += src, truncated to cap bytes with the NUL. */
static void append_text(char *dst, size_t cap, const char *src)
{
    const size_t len = strlen(dst);
    if (len + 1 < cap)
        ep_copy_text(dst + len, cap - len, src);
}

static int fail(emtraj_plan_result_t *res, int status)
{
    res->status = status;
    res->n_arcs = 0;
    return status;
}

/* profile.to_world, then profile.split_arcs into the caller's table (world emtraj_plan_arc_t).
 * Returns 0, or EMTRAJ_PLAN_E_CAPACITY with the reason. */
static int write_world(ep_arc_t *work, size_t n, const emtraj_plan_move_t *move,
                       emtraj_plan_arc_t *out, uint32_t cap, uint32_t *n_out,
                       emtraj_plan_result_t *res)
{
    const double d = move->end >= move->start ? 1.0 : -1.0;
    size_t need = 0, i, w = 0;
    for (i = 0; i < n; ++i) {
        ep_arc_t *a = &work[i];
        const size_t pieces = (a->scale == 0.0 && !(a->k * a->duration > EP_MAX_ARC_KT))
                                  ? 1 : ep_span_count(a->k, a->duration, EP_MAX_ARC_KT);
        a->p = move->start + d * a->p;
        a->v = d * a->v;
        a->a = d * a->a;
        a->j = d * a->j;
        if (pieces > (size_t)cap - need) { /* need <= cap: no overflow */
            snprintf(res->reason, sizeof res->reason,
                     "the profile's arcs do not fit in the caller's table of %lu",
                     (unsigned long)cap);
            return EMTRAJ_PLAN_E_CAPACITY;
        }
        need += pieces;
    }
    for (i = 0; i < n; ++i) {
        const ep_arc_t *a = &work[i];
        size_t np = 1, q;
        if (!(a->scale == 0.0 && !(a->k * a->duration > EP_MAX_ARC_KT)))
            np = ep_span_count(a->k, a->duration, EP_MAX_ARC_KT);
        for (q = 0; q < np; ++q) {
            const ep_arc_t piece = np == 1 && a->scale == 0.0
                                       ? *a
                                       : ep_span_piece(a, a->kind, a->t0, -0.5 * a->duration,
                                                       a->duration, np, q);
            emtraj_plan_arc_t *o = &out[w++];
            o->t0 = piece.t0;
            o->tmid = piece.t0 + 0.5 * piece.duration;
            o->duration = piece.duration;
            o->k = piece.k;
            o->p = piece.p;
            o->v = piece.v;
            o->a = piece.a;
            o->j = piece.j;
            o->kind = (uint8_t)piece.kind;
        }
    }
    *n_out = (uint32_t)w;
    return 0;
}

/* profile.finish's refusal: "<planner> planner produced an invalid profile (<case>): why". */
static int invalid_profile(emtraj_plan_result_t *res, const char *why)
{
    ep_copy_text(res->reason, sizeof res->reason, res->planner);
    append_text(res->reason, sizeof res->reason, " planner produced an invalid profile (");
    append_text(res->reason, sizeof res->reason, res->case_name);
    append_text(res->reason, sizeof res->reason, "): ");
    append_text(res->reason, sizeof res->reason, why);
    return EMTRAJ_PLAN_E_INVALID;
}

/* Steps 2-4 and the energies for one planner result; EMTRAJ_PLAN_OK or a status. */
static int finish(ep_arc_t *work, size_t n, const emtraj_plan_motor_t *motor,
                  const emtraj_plan_limits_t *lim, const emtraj_plan_move_t *move,
                  int check_limits, emtraj_plan_arc_t *arcs, uint32_t cap,
                  emtraj_plan_result_t *res)
{
    const emtraj_plan_motor_t m_frame = ep_in_move_frame(motor, move->end >= move->start ? 1 : -1);
    const int jerk_limited = isfinite(lim->jerk) && strcmp(res->planner, "trapezoid") != 0;
    char why[EMTRAJ_PLAN_TEXT];
    uint32_t n_out = 0;
    int st = write_world(work, n, move, arcs, cap, &n_out, res);
    if (st != 0)
        return st;
    if (ep_violations_world(arcs, n_out, &m_frame, lim, move, EMTRAJ_PLAN_CHECK_TOL,
                            check_limits, jerk_limited, why, sizeof why))
        return invalid_profile(res, why);
    emtraj_plan_energies(motor, move, arcs, n_out, &res->energy_regen, &res->energy_no_regen);
    if (!(isfinite(res->energy_regen) && isfinite(res->energy_no_regen)))
        return invalid_profile(res, "its energy is not finite");
    res->n_arcs = n_out;
    return EMTRAJ_PLAN_OK;
}

/* profile.hold_trajectory: the axis holds still at the start for the whole duration. */
static int hold(const emtraj_plan_motor_t *motor, const emtraj_plan_move_t *move,
                emtraj_plan_arc_t *arcs, uint32_t cap, emtraj_plan_result_t *res)
{
    emtraj_plan_arc_t *a = arcs;
    if (cap < 1) {
        ep_copy_text(res->reason, sizeof res->reason,
                  "the profile's arcs do not fit in the caller's table of 0");
        return fail(res, EMTRAJ_PLAN_E_CAPACITY);
    }
    a->t0 = 0.0;
    a->tmid = 0.5 * move->duration;
    a->duration = move->duration;
    a->k = 0.0;
    a->p = move->start;
    a->v = a->a = a->j = 0.0;
    a->kind = EMTRAJ_PLAN_ARC_HOLD;
    res->n_arcs = 1;
    res->tmin = 0.0;
    ep_copy_text(res->family, sizeof res->family, "hold");
    ep_copy_text(res->case_name, sizeof res->case_name, "hold");
    emtraj_plan_energies(motor, move, arcs, 1, &res->energy_regen, &res->energy_no_regen);
    res->status = EMTRAJ_PLAN_OK;
    return EMTRAJ_PLAN_OK;
}

/* The double-S of exactly the duration, move frame, with its case name; the count or 0. */
static size_t double_s(const emtraj_plan_limits_t *lim, double D, double tf, ep_arc_t *out,
                       size_t cap, char *case_name, size_t case_cap)
{
    double V, tj, tp, ta;
    ep_double_s_phases(lim, D, tf, &V, &tj, &tp, &ta);
    snprintf(case_name, case_cap, "double-S, V = %.6g rad/s", V);
    return ep_double_s_arcs(lim, D, tf, out, cap);
}

static int plan_double_s(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *lim,
                         const emtraj_plan_move_t *move, double D, plan_ws_t *ws,
                         emtraj_plan_arc_t *arcs, uint32_t cap, emtraj_plan_result_t *res)
{
    ep_arc_t *const work = ws->work;
    size_t n;
    int st;
    if (isinf(lim->acceleration) && isinf(lim->jerk)) {
        ep_copy_text(res->reason, sizeof res->reason,
                  "a double-S profile needs an acceleration or a jerk limit");
        return fail(res, EMTRAJ_PLAN_E_INFEASIBLE);
    }
    n = double_s(lim, D, move->duration, work, 7, res->case_name, sizeof res->case_name);
    if (n == 0) {
        ep_copy_text(res->reason, sizeof res->reason,
                  "double-S: no cruise velocity gives the move's duration");
        return fail(res, EMTRAJ_PLAN_E_INVALID);
    }
    ep_copy_text(res->family, sizeof res->family, "double-s");
    st = finish(work, n, motor, lim, move, 1, arcs, cap, res);
    return st == EMTRAJ_PLAN_OK ? (res->status = st) : fail(res, st);
}

static int plan_trapezoid(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *lim,
                          const emtraj_plan_move_t *move, double D, double tau_a, plan_ws_t *ws,
                          emtraj_plan_arc_t *arcs, uint32_t cap, emtraj_plan_result_t *res)
{
    ep_arc_t *const work = ws->work;
    const size_t n = ep_trapezoid_arcs(D, move->duration, tau_a, work, 3);
    int st;
    snprintf(res->case_name, sizeof res->case_name, "trapezoid, tau_a = %g", tau_a);
    ep_copy_text(res->family, sizeof res->family, "trapezoid");
    st = finish(work, n, motor, lim, move, 0, arcs, cap, res);
    return st == EMTRAJ_PLAN_OK ? (res->status = st) : fail(res, st);
}

/* The regenerative plan into the caller's table, its move-frame arcs made in ws->work; keep
 * (ws->regen, or NULL) gets a copy of them (*n_keep of them: the double-S's when the guard
 * below takes it; finish turns its input into the world frame) and sol (or NULL) its
 * solution, for the dissipative planner. */
static int plan_regen_into(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *lim,
                           const emtraj_plan_move_t *move, double D, plan_ws_t *ws,
                           emtraj_plan_arc_t *arcs, uint32_t cap, emtraj_plan_result_t *res,
                           ep_arc_t *keep, size_t *n_keep, ep_regen_sol_t *sol)
{
    const emtraj_plan_motor_t m_frame = ep_in_move_frame(motor, move->end >= move->start ? 1 : -1);
    ep_arc_t *const work = ws->work;
    ep_out_t *const out = &ws->out;
    int st;
    out->arcs = work;
    out->cap = WORK_ARCS;
    out->n = 0;
    *n_keep = 0;
    st = ep_plan_regenerative_sol(&m_frame, lim, D, move->duration, out, sol, res->reason,
                                  sizeof res->reason);
    if (st != EMTRAJ_PLAN_OK)
        return fail(res, st);
    ep_copy_text(res->family, sizeof res->family, out->family);
    ep_copy_text(res->case_name, sizeof res->case_name, out->case_name);
    *n_keep = out->n;
    if (keep != NULL)
        memcpy(keep, work, out->n * sizeof *work);
    st = finish(work, out->n, motor, lim, move, 1, arcs, cap, res);
    if (st != EMTRAJ_PLAN_OK)
        return fail(res, st);
    if (out->family[0] == 'B') {
        /* Near t_min with a cruise at vlim the braked-entry family can come out a hair
         * (~1e-5) above the feasible double-S, whose structure lies outside it: never
         * return more than a feasible baseline costs.  The double-S's energy is taken from
         * its move-frame arcs (the same numbers as from its world table). */
        char *const ds_case = ws->ds_case, *const opt_case = ws->opt_case;
        const size_t n = double_s(lim, D, move->duration, work, WORK_ARCS, ds_case,
                                  EMTRAJ_PLAN_TEXT);
        if (n > 0 && ep_energy_regen(work, n, &m_frame) < res->energy_regen) {
            ep_copy_text(opt_case, EMTRAJ_PLAN_TEXT, res->case_name);
            ep_copy_text(res->planner, sizeof res->planner, "double-s");
            ep_copy_text(res->case_name, sizeof res->case_name, ds_case);
            *n_keep = n;
            if (keep != NULL)
                memcpy(keep, work, n * sizeof *work);
            st = finish(work, n, motor, lim, move, 1, arcs, cap, res);
            if (st != EMTRAJ_PLAN_OK)
                return fail(res, st);
            ep_copy_text(res->planner, sizeof res->planner, "regenerative");
            ep_copy_text(res->case_name, sizeof res->case_name, opt_case);
            append_text(res->case_name, sizeof res->case_name, ": the double-S is cheaper here");
        }
    }
    res->status = EMTRAJ_PLAN_OK;
    return EMTRAJ_PLAN_OK;
}

static int plan_regenerative(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *lim,
                             const emtraj_plan_move_t *move, double D, plan_ws_t *ws,
                             emtraj_plan_arc_t *arcs, uint32_t cap, emtraj_plan_result_t *res)
{
    size_t n;
    return plan_regen_into(motor, lim, move, D, ws, arcs, cap, res, NULL, &n, NULL);
}
/* ---- the dissipative profile (dissip.plan_dissipative) ------------------------------------- */

/* Members within this (relative) of each other are the same optimum (dissip.TIE_REL). */
#define DISSIP_TIE_REL 1e-9
/* The regenerative optimum has no negative power when its energy without regeneration is
 * within this (relative) of its regenerative energy. */
#define NO_NEGATIVE_POWER_REL 1e-14

/* A baseline (the regenerative plan in ws->regen, or the double-S) as the dissipative result:
 * its move-frame arcs finished into the caller's table (from a copy in ws->work), the case
 * "<case> (<note>)". */
static int from_baseline(const ep_arc_t *work, size_t n, const char *case_name, const char *note,
                         int fallback, const emtraj_plan_motor_t *motor,
                         const emtraj_plan_limits_t *lim, const emtraj_plan_move_t *move,
                         plan_ws_t *ws, emtraj_plan_arc_t *arcs, uint32_t cap,
                         emtraj_plan_result_t *res)
{
    int st;
    ep_arc_t *const copy = ws->work;
    if (n > WORK_ARCS)
        n = WORK_ARCS;
    if (copy != work) /* finish turns its input into the world frame */
        memcpy(copy, work, n * sizeof *work);
    /* "<case> (<note>)", truncated to the text (case_name and note are not res's) */
    ep_copy_text(res->case_name, sizeof res->case_name, case_name);
    append_text(res->case_name, sizeof res->case_name, " (");
    append_text(res->case_name, sizeof res->case_name, note);
    append_text(res->case_name, sizeof res->case_name, ")");
    ep_copy_text(res->planner, sizeof res->planner, "dissipative");
    res->family[0] = '\0'; /* no dissipative family */
    res->fallback = fallback;
    st = finish(copy, n, motor, lim, move, 1, arcs, cap, res);
    if (st != EMTRAJ_PLAN_OK)
        return fail(res, st);
    res->status = EMTRAJ_PLAN_OK;
    return EMTRAJ_PLAN_OK;
}

/* dissip._fallback: the cheaper without regeneration of the regenerative plan (energy e_regen)
 * and the double-S (when a jerk or an acceleration limit makes one); *e_out its energy.
 * Only chooses (ds_work holds the double-S's arcs, *use_ds says which). */
static void choose_fallback(const emtraj_plan_limits_t *lim, const emtraj_plan_motor_t *m_frame,
                            double D, double tf, double e_regen, ep_arc_t *ds_work, size_t *n_ds,
                            char *ds_case, size_t ds_cap, int *use_ds, double *e_out)
{
    *use_ds = 0;
    *e_out = e_regen;
    *n_ds = 0;
    if (isfinite(lim->jerk) || isfinite(lim->acceleration)) {
        *n_ds = double_s(lim, D, tf, ds_work, 7, ds_case, ds_cap);
        if (*n_ds > 0) {
            const double e_ds = ep_energy_no_regen(ds_work, *n_ds, m_frame);
            if (e_ds < e_regen) {
                *use_ds = 1;
                *e_out = e_ds;
            }
        }
    }
}

static int fallback(const ep_arc_t *regen_work, size_t n_regen, const char *regen_case,
                    double e_regen, const char *why, const emtraj_plan_motor_t *motor,
                    const emtraj_plan_limits_t *lim, const emtraj_plan_move_t *move, double D,
                    plan_ws_t *ws, emtraj_plan_arc_t *arcs, uint32_t cap,
                    emtraj_plan_result_t *res)
{
    const emtraj_plan_motor_t m_frame = ep_in_move_frame(motor, move->end >= move->start ? 1 : -1);
    ep_arc_t *const ds = ws->ds;
    size_t n_ds;
    char *const ds_case = ws->ds_case, *const note = ws->note;
    int use_ds;
    double e;
    choose_fallback(lim, &m_frame, D, move->duration, e_regen, ds, &n_ds, ds_case,
                    EMTRAJ_PLAN_TEXT, &use_ds, &e);
    ep_copy_text(note, EMTRAJ_PLAN_TEXT, use_ds ? "fallback to the double-S: "
                                             : "fallback to the regenerative profile: ");
    append_text(note, EMTRAJ_PLAN_TEXT, why);
    if (use_ds)
        return from_baseline(ds, n_ds, ds_case, note, 1, motor, lim, move, ws, arcs, cap, res);
    return from_baseline(regen_work, n_regen, regen_case, note, 1, motor, lim, move, ws, arcs,
                         cap, res);
}

static int plan_dissipative(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *lim,
                            const emtraj_plan_move_t *move, double D, plan_ws_t *ws,
                            emtraj_plan_arc_t *arcs, uint32_t cap, emtraj_plan_result_t *res)
{
    const emtraj_plan_motor_t m_frame = ep_in_move_frame(motor, move->end >= move->start ? 1 : -1);
    ep_arc_t *const regen_work = ws->regen, *const work = ws->work;
    size_t n_regen;
    ep_regen_sol_t sol;
    ep_out_t *const out = &ws->out;
    char *const regen_case = ws->regen_case, *const why = ws->why;
    double e_regen_nr, e_fb;
    int st;
    /* the regenerative plan of the move (with its double-S guard) */
    ep_copy_text(res->planner, sizeof res->planner, "regenerative");
    st = plan_regen_into(motor, lim, move, D, ws, arcs, cap, res, regen_work, &n_regen, &sol);
    ep_copy_text(res->planner, sizeof res->planner, "dissipative");
    if (st != EMTRAJ_PLAN_OK)
        return fail(res, st);
    ep_copy_text(regen_case, EMTRAJ_PLAN_TEXT, res->case_name);
    e_regen_nr = res->energy_no_regen;
    if (res->energy_no_regen <= res->energy_regen * (1 + NO_NEGATIVE_POWER_REL) + 1e-300)
        /* no negative power anywhere: the regenerative optimum is also this one */
        return from_baseline(regen_work, n_regen, regen_case,
                             "no negative power: the regenerative optimum", 0, motor, lim, move,
                             ws, arcs, cap, res);
    out->arcs = work;
    out->cap = WORK_ARCS;
    out->n = 0;
    why[0] = '\0';
    st = ep_plan_dissipative(&m_frame, lim, D, move->duration, &sol, e_regen_nr, &ws->dissip,
                             out, why, EMTRAJ_PLAN_TEXT);
    if (st == EMTRAJ_PLAN_E_NO_MEMBER) {
        char *const text = ws->no_member;
        ep_copy_text(text, EMTRAJ_PLAN_TEXT, "no structure fits: "); /* truncated to the text */
        append_text(text, EMTRAJ_PLAN_TEXT, why);
        return fallback(regen_work, n_regen, regen_case, e_regen_nr, text, motor, lim, move, D,
                        ws, arcs, cap, res);
    }
    if (st != EMTRAJ_PLAN_OK) {
        ep_copy_text(res->reason, sizeof res->reason, why);
        return fail(res, st);
    }
    ep_copy_text(res->family, sizeof res->family, out->family);
    ep_copy_text(res->case_name, sizeof res->case_name, out->case_name);
    res->fallback = 0;
    st = finish(work, out->n, motor, lim, move, 1, arcs, cap, res);
    if (st != EMTRAJ_PLAN_OK)
        return fail(res, st);
    {
        /* never worse than the feasible baselines, to TIE_REL: a member that degenerates to
         * the double-S is kept, not flagged as a fallback */
        size_t n_ds;
        int use_ds;
        choose_fallback(lim, &m_frame, D, move->duration, e_regen_nr, ws->ds, &n_ds,
                        ws->ds_case, EMTRAJ_PLAN_TEXT, &use_ds, &e_fb);
        if (e_fb < res->energy_no_regen * (1 - DISSIP_TIE_REL))
            return fallback(regen_work, n_regen, regen_case, e_regen_nr,
                            "the best member costs more", motor, lim, move, D, ws, arcs, cap,
                            res);
    }
    res->status = EMTRAJ_PLAN_OK;
    return EMTRAJ_PLAN_OK;
}

/* ---- the public entry point ---------------------------------------------------------------- */

static const char *planner_name(int profile)
{
    switch (profile) {
    case EMTRAJ_PROFILE_REGENERATIVE:
        return "regenerative";
    case EMTRAJ_PROFILE_DISSIPATIVE:
        return "dissipative";
    case EMTRAJ_PROFILE_DOUBLE_S:
        return "double-s";
    default:
        return "trapezoid";
    }
}

int emtraj_plan(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                const emtraj_plan_move_t *move, int profile, const emtraj_plan_options_t *opt,
                emtraj_plan_workspace_t *workspace,
                emtraj_plan_arc_t *arcs, uint32_t capacity, emtraj_plan_result_t *res)
{
    plan_ws_t *const ws = (plan_ws_t *)(void *)workspace;
    emtraj_plan_options_t defaults;
    emtraj_plan_motor_t m_frame;
    ep_coef_t coef;
    double D, tf;
    if (res == NULL)
        return EMTRAJ_PLAN_E_INPUT;
    memset(res, 0, sizeof *res);
    res->tmin = NAN;
    res->energy_regen = res->energy_no_regen = res->lambda = NAN;
    if (motor == NULL || limits == NULL || move == NULL || (arcs == NULL && capacity > 0)) {
        ep_copy_text(res->reason, sizeof res->reason, "a NULL motor, limits, move or arc table");
        return fail(res, EMTRAJ_PLAN_E_INPUT);
    }
    if (workspace == NULL) {
        ep_copy_text(res->reason, sizeof res->reason,
                  "a NULL workspace: the caller provides one emtraj_plan_workspace_t per plan "
                  "running at a time");
        return fail(res, EMTRAJ_PLAN_E_INPUT);
    }
    if (profile < EMTRAJ_PROFILE_REGENERATIVE || profile > EMTRAJ_PROFILE_TRAPEZOID) {
        snprintf(res->reason, sizeof res->reason, "unknown profile %d", profile);
        return fail(res, EMTRAJ_PLAN_E_INPUT);
    }
    ep_copy_text(res->planner, sizeof res->planner, planner_name(profile));
    if (opt == NULL) {
        emtraj_plan_default_options(&defaults);
        opt = &defaults;
    }
    if (bad_input(motor, limits, move, res->reason, sizeof res->reason))
        return fail(res, EMTRAJ_PLAN_E_INPUT);
    D = fabs(move->end - move->start);
    tf = move->duration;
    m_frame = ep_in_move_frame(motor, move->end >= move->start ? 1 : -1);
    ep_coefficients(&m_frame, &coef);
    res->lambda = sqrt(coef.Q / coef.R);
    res->tmin = ep_tmin(D, limits->velocity, limits->acceleration, limits->jerk);

    if (profile == EMTRAJ_PROFILE_TRAPEZOID) { /* baselines.plan_trapezoid's order */
        if (!(opt->tau_a > 0.0 && opt->tau_a <= 0.5)) {
            snprintf(res->reason, sizeof res->reason,
                     "trapezoid acceleration ratio tau_a must be in (0, 0.5], not %g", opt->tau_a);
            return fail(res, EMTRAJ_PLAN_E_INPUT);
        }
        if (D == 0.0)
            return hold(motor, move, arcs, capacity, res);
        if (infeasible(limits, D, tf, res->tmin, res->reason, sizeof res->reason))
            return fail(res, EMTRAJ_PLAN_E_INFEASIBLE);
        return plan_trapezoid(motor, limits, move, D, opt->tau_a, ws, arcs, capacity, res);
    }
    if (infeasible(limits, D, tf, res->tmin, res->reason, sizeof res->reason))
        return fail(res, EMTRAJ_PLAN_E_INFEASIBLE);
    if (D == 0.0)
        return hold(motor, move, arcs, capacity, res);
    if (profile == EMTRAJ_PROFILE_DOUBLE_S)
        return plan_double_s(motor, limits, move, D, ws, arcs, capacity, res);
    if (rate_out_of_range(res->lambda, tf, res->reason, sizeof res->reason))
        return fail(res, EMTRAJ_PLAN_E_RANGE);
    if (profile == EMTRAJ_PROFILE_REGENERATIVE)
        return plan_regenerative(motor, limits, move, D, ws, arcs, capacity, res);
    return plan_dissipative(motor, limits, move, D, ws, arcs, capacity, res);
}
