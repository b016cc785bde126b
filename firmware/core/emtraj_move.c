/* emtraj_move.c - the on-target move command; see emtraj_move.h. */
#include "emtraj_move.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* The longest move the controller's clock takes, s: emtraj_ctrl_arm() refuses 2e9 ticks; go
 * checks it before it stops the hold, so that a refusal leaves the axis servoed.  At the
 * default 1 ms tick this is 23 days. */
#define MOVE_MAX_TICKS 1.9e9 /* ticks, below the controller's 2e9 */

/* The positions a move may start and end at, in encoder counts.  The sketch's encoder count is
 * an int32 (QuadEncoder): a move that crossed its wrap would jump by 2^32 counts mid-move, trip
 * encoder_jump and cut the drive at speed; the margin of 2^24 counts leaves room for an
 * overshoot by the following-error limit and a coast after a trip.  Moves from HOLDING never
 * re-zero the count, so it adds up over a sequence of moves. */
#define MOVE_MAX_COUNTS (2147483647.0 - 16777216.0) /* counts from the encoder's zero */
/* In a float build the tick's reference is a float of the absolute position, whose resolution
 * is 2^-23 of its magnitude: within 2^23 counts of 0 it resolves one count (12,868 rad at 4096
 * counts/rev).  Beyond, the reference moves in steps coarser than the encoder (0.25 rad near
 * the int32 wrap), each a kick of the PID. */
#define MOVE_FLOAT_COUNTS 8388608.0 /* counts from 0, 2^(FLT_MANT_DIG - 1) */

static void set_reason(emtraj_move_t *m, const char *text)
{
    size_t n = strlen(text);
    if (n >= sizeof m->reason)
        n = sizeof m->reason - 1u;
    memcpy(m->reason, text, n);
    m->reason[n] = '\0';
}

/* A double of the planner as the build's emtraj_real, as the generator writes it: in a float
 * build a magnitude below FLT_MIN becomes 0 (no denormal, no flush surprise). */
static emtraj_real to_real(double x)
{
#ifdef EMTRAJ_FLOAT
    if (fabs(x) < (double)FLT_MIN)
        return EMTRAJ_R(0.0);
#endif
    return (emtraj_real)x;
}

int emtraj_move_init(emtraj_move_t *m, const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                     const emtraj_traj_t *boot, double encoder_rad_per_count)
{
    if (!m || !motor || !limits)
        return -1;
    memset(m, 0, sizeof *m);
    m->motor = *motor;
    m->limits = *limits;
    emtraj_plan_default_options(&m->options);
    m->start_tolerance = (encoder_rad_per_count > 0.0 && isfinite(encoder_rad_per_count))
                             ? 2.0 * encoder_rad_per_count
                             : 1e-3;
    m->boot = boot;
    m->current = boot;
    m->active = -1;
    m->staged = -1;
    m->profile = EMTRAJ_PROFILE_REGENERATIVE;
    m->plan_status = EMTRAJ_PLAN_OK;
    return 0;
}

double emtraj_move_position(const emtraj_move_t *m, const emtraj_ctrl_t *c, double measured)
{
    const int holding = emtraj_ctrl_state(c) == EMTRAJ_STATE_HOLDING;
    if (!holding && emtraj_ctrl_state(c) != EMTRAJ_STATE_ARMED)
        return measured;
    if (m->active >= 0)
        return holding ? m->tables[m->active].end : m->tables[m->active].start;
    if (m->boot)
        return holding ? (double)m->boot->end.pos : (double)m->boot->start.pos;
    return measured;
}

/* The state checks of plan and go: 0, or the refusal (with its reason). */
static int at_rest(emtraj_move_t *m, const emtraj_ctrl_t *c)
{
    char buf[96];
    switch (emtraj_ctrl_state(c)) {
    case EMTRAJ_STATE_MOVING:
    case EMTRAJ_STATE_STOPPING:
        set_reason(m, "the axis is moving: plan and go only at rest (idle, armed or holding)");
        return EMTRAJ_MOVE_E_BUSY;
    case EMTRAJ_STATE_FAULT:
        snprintf(buf, sizeof buf, "a fault is latched (%s): reset first", emtraj_fault_name(emtraj_ctrl_fault(c)));
        set_reason(m, buf);
        return EMTRAJ_MOVE_E_FAULT;
    default:
        return EMTRAJ_MOVE_OK;
    }
}

/* 1 when every number the tick will read from the table is finite in the build's precision:
 * the arcs (after the rounding to emtraj_real, which overflows a double beyond FLT_MAX to inf
 * in a float build), the start and end states, the duration and the feed-forward terms.  The
 * controller would trip on a non-finite reference anyway (EMTRAJ_FAULT_NONFINITE), but that is
 * a drive cut mid-move with the rotor coasting; a table the planner got wrong is refused here,
 * at rest, before anything runs it. */
static int table_finite(const emtraj_move_table_t *tb)
{
    const emtraj_traj_t *tr = &tb->traj;
    uint32_t i;
    if (!isfinite(tb->start) || !isfinite(tb->end) || !EMTRAJ_ISFINITE(tr->duration)
        || !EMTRAJ_ISFINITE(tr->start.pos) || !EMTRAJ_ISFINITE(tr->end.pos) || !EMTRAJ_ISFINITE(tr->ff_vel)
        || !EMTRAJ_ISFINITE(tr->ff_acc) || !EMTRAJ_ISFINITE(tr->ff_const) || !EMTRAJ_ISFINITE(tr->ff_hold))
        return 0;
    for (i = 0; i < tr->n_arcs; i++) {
        const emtraj_arc_t *a = &tb->arcs[i];
        if (!EMTRAJ_ISFINITE(a->t0) || !EMTRAJ_ISFINITE(a->tmid) || !EMTRAJ_ISFINITE(a->duration)
            || !EMTRAJ_ISFINITE(a->k) || !EMTRAJ_ISFINITE(a->p) || !EMTRAJ_ISFINITE(a->v) || !EMTRAJ_ISFINITE(a->a)
            || !EMTRAJ_ISFINITE(a->j))
            return 0;
    }
    return 1;
}

/* 0 when position x (rad) is one the controller measures and references without a wrap or a
 * step coarser than one count (MOVE_MAX_COUNTS, MOVE_FLOAT_COUNTS), with the refusal in
 * m->reason naming `what` ("start" or "end"); else 1. */
static int within_counts(emtraj_move_t *m, const emtraj_ctrl_t *c, const char *what, double x)
{
    const double q = c->cfg.encoder_rad_per_count, origin = c->cfg.encoder_origin;
    char buf[EMTRAJ_MOVE_TEXT];
    if (!(fabs(x - origin) <= MOVE_MAX_COUNTS * q)) {
        snprintf(buf, sizeof buf, "the %s is beyond the encoder's count range (%.0f to %.0f rad: a 32-bit count)",
                 what, origin - MOVE_MAX_COUNTS * q, origin + MOVE_MAX_COUNTS * q);
        set_reason(m, buf);
        return 0;
    }
#ifdef EMTRAJ_FLOAT
    if (!(fabs(x) <= MOVE_FLOAT_COUNTS * q)) {
        snprintf(buf, sizeof buf,
                 "the %s is beyond +-%.0f rad, where the controller's float reference is coarser than one count",
                 what, MOVE_FLOAT_COUNTS * q);
        set_reason(m, buf);
        return 0;
    }
#endif
    return 1;
}

/* The emtraj_traj_t of a planned table (coeffs mode; emtraj_traj.h's fields). */
static void fill_traj(emtraj_move_table_t *tb, const emtraj_plan_motor_t *mo, double duration, uint32_t n_arcs)
{
    emtraj_traj_t *tr = &tb->traj;
    /* the world-frame constant torque of this direction: C for a positive move (and the
     * hold), -(C - 2 G) for a negative one (Coulomb reverses, gravity does not) */
    const double dir = (tb->end < tb->start) ? -1.0 : 1.0;
    const double c_move = (dir > 0.0) ? mo->constant_torque : mo->constant_torque - 2.0 * mo->gravity_torque;
    const double ra_kt = mo->resistance / mo->torque_constant;
    memset(tr, 0, sizeof *tr);
    tr->schema = EMTRAJ_SCHEMA_VERSION;
    tr->mode = EMTRAJ_MODE_COEFFS;
    tr->duration = to_real(duration);
    tr->start.pos = to_real(tb->start);
    tr->end.pos = to_real(tb->end);
    /* the feed-forward of emtraj_traj_eval_ff: v_a = Ra/kt (I a + F v + C') + kt v */
    tr->ff_vel = to_real(ra_kt * mo->viscous_friction + mo->torque_constant);
    tr->ff_acc = to_real(ra_kt * mo->inertia);
    tr->ff_const = to_real(ra_kt * dir * c_move);
    tr->ff_hold = to_real(ra_kt * mo->gravity_torque);
    tr->n_arcs = n_arcs;
    tr->arcs = tb->arcs;
}

int emtraj_move_plan(emtraj_move_t *m, const emtraj_ctrl_t *c, double measured, double end, double duration,
                     int profile)
{
    emtraj_plan_move_t mv;
    emtraj_move_table_t *tb;
    int st, idx;
    uint32_t i;

    m->staged = -1; /* a new plan replaces the staged one, whatever its outcome */
    st = at_rest(m, c);
    if (st != EMTRAJ_MOVE_OK)
        return st;
    if (profile < EMTRAJ_PROFILE_REGENERATIVE || profile > EMTRAJ_PROFILE_TRAPEZOID) {
        set_reason(m, "the profile must be regenerative, dissipative, double-s or trapezoid");
        return EMTRAJ_MOVE_E_INPUT;
    }
    mv.start = emtraj_move_position(m, c, measured);
    mv.end = end;
    mv.duration = duration;
    if (!isfinite(mv.start) || !isfinite(end) || !isfinite(duration)) {
        set_reason(m, "the start, the end and the duration must be finite numbers");
        return EMTRAJ_MOVE_E_INPUT;
    }
    if (!within_counts(m, c, "start", mv.start) || !within_counts(m, c, "end", end))
        return EMTRAJ_MOVE_E_INPUT;
    st = emtraj_plan(&m->motor, &m->limits, &mv, profile, &m->options, &m->workspace, m->plan_arcs,
                    EMTRAJ_MOVE_MAX_ARCS, &m->result);
    m->plan_status = st;
    if (st != EMTRAJ_PLAN_OK) {
        set_reason(m, m->result.reason);
        return EMTRAJ_MOVE_E_PLAN;
    }
    /* the table the tick does not read */
    idx = (m->active == 0) ? 1 : 0;
    tb = &m->tables[idx];
    for (i = 0; i < m->result.n_arcs; i++) {
        const emtraj_plan_arc_t *a = &m->plan_arcs[i];
        emtraj_arc_t *b = &tb->arcs[i];
        b->t0 = to_real(a->t0);
        b->tmid = to_real(a->tmid);
        b->duration = to_real(a->duration);
        b->k = to_real(a->k);
        b->p = to_real(a->p);
        b->v = to_real(a->v);
        b->a = to_real(a->a);
        b->j = to_real(a->j);
        b->kind = a->kind;
    }
    tb->start = mv.start;
    tb->end = end;
    fill_traj(tb, &m->motor, duration, m->result.n_arcs);
    if (!emtraj_traj_valid(&tb->traj)) { /* the planner returns at least one arc: a bug */
        set_reason(m, "the planned table is not a valid trajectory");
        return EMTRAJ_MOVE_E_PLAN;
    }
    if (!table_finite(tb)) {
        set_reason(m, "the planned table is not finite in the controller's precision (a planner fault)");
        return EMTRAJ_MOVE_E_PLAN;
    }
    m->staged = idx;
    m->profile = profile;
    m->reason[0] = '\0';
    return EMTRAJ_MOVE_OK;
}

int emtraj_move_go(emtraj_move_t *m, emtraj_ctrl_t *c, double measured)
{
    const emtraj_move_table_t *tb;
    char buf[128];
    double here;
    int st = at_rest(m, c);
    if (st != EMTRAJ_MOVE_OK)
        return st;
    if (m->staged < 0) {
        set_reason(m, "no move planned: plan END DURATION first");
        return EMTRAJ_MOVE_E_NO_PLAN;
    }
    tb = &m->tables[m->staged];
    here = emtraj_move_position(m, c, measured);
    if (!(fabs(here - tb->start) <= m->start_tolerance)) {
        snprintf(buf, sizeof buf, "the axis is at %.6f rad, the plan starts at %.6f rad: plan again", here,
                 tb->start);
        set_reason(m, buf);
        m->staged = -1;
        return EMTRAJ_MOVE_E_MOVED;
    }
    if (!((double)tb->traj.duration / (double)c->cfg.period < MOVE_MAX_TICKS)) {
        set_reason(m, "the duration is longer than the controller's clock counts");
        return EMTRAJ_MOVE_E_INPUT;
    }
    /* the swap: between moves, at rest, with the tick masked by the caller */
    if (emtraj_ctrl_state(c) != EMTRAJ_STATE_IDLE)
        emtraj_ctrl_stop(c);
    m->current = &tb->traj;
    m->active = m->staged;
    m->staged = -1;
    if (emtraj_ctrl_arm(c, tb->traj.duration) != 0 || emtraj_ctrl_start(c) != 0) {
        set_reason(m, "the controller refused to arm"); /* not reached: checked above */
        return EMTRAJ_MOVE_E_INPUT;
    }
    m->reason[0] = '\0';
    return EMTRAJ_MOVE_OK;
}

int emtraj_move_use_default(emtraj_move_t *m, const emtraj_ctrl_t *c)
{
    const emtraj_state_t s = emtraj_ctrl_state(c);
    if (s == EMTRAJ_STATE_MOVING || s == EMTRAJ_STATE_STOPPING)
        return -1;
    m->current = m->boot;
    m->active = -1;
    m->staged = -1;
    return 0;
}

const emtraj_move_table_t *emtraj_move_staged(const emtraj_move_t *m)
{
    if (m->staged >= 0)
        return &m->tables[m->staged];
    return (m->active >= 0) ? &m->tables[m->active] : NULL;
}
