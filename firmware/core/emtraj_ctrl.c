/*
 * emtraj_ctrl.c - PID + feed-forward voltage loop and its state machine.
 * See emtraj_ctrl.h for the equations and the state machine.
 */
#include "emtraj_ctrl.h"

#ifdef EMTRAJ_FLOAT
#define CTRL_EXP expf
#define CTRL_CEIL ceilf
#else
#define CTRL_EXP exp
#define CTRL_CEIL ceil
#endif

#define CTRL_TWO_PI EMTRAJ_R(6.283185307179586)
/* the move's clock counts ticks in a uint32_t; keep well inside it */
#define CTRL_MAX_TICKS EMTRAJ_R(2.0e9)

static int finite_pos(emtraj_real x) { return EMTRAJ_ISFINITE(x) && x > EMTRAJ_R(0.0); }
static int finite_nonneg(emtraj_real x) { return EMTRAJ_ISFINITE(x) && x >= EMTRAJ_R(0.0); }

static emtraj_real clamp(emtraj_real x, emtraj_real lim)
{
    if (x > lim)
        return lim;
    if (x < -lim)
        return -lim;
    return x;
}

static emtraj_real sgn(emtraj_real x)
{
    return (x > EMTRAJ_R(0.0)) ? EMTRAJ_R(1.0) : ((x < EMTRAJ_R(0.0)) ? EMTRAJ_R(-1.0) : EMTRAJ_R(0.0));
}

void emtraj_ctrl_default_config(emtraj_ctrl_config_t *cfg)
{
    cfg->period = EMTRAJ_R(1e-3);
    cfg->kp = EMTRAJ_R(0.0);
    cfg->ki = EMTRAJ_R(0.0);
    cfg->kd = EMTRAJ_R(0.0);
    cfg->derivative_cutoff = EMTRAJ_R(200.0);
    cfg->integral_limit = EMTRAJ_R(2.0);
    cfg->output_delay = EMTRAJ_R(0.0);
    cfg->inertia = EMTRAJ_R(0.0);
    cfg->viscous_friction = EMTRAJ_R(0.0);
    cfg->constant_torque = EMTRAJ_R(0.0);
    cfg->gravity_torque = EMTRAJ_R(0.0);
    cfg->resistance = EMTRAJ_R(1.0);
    cfg->torque_constant = EMTRAJ_R(1.0);
    cfg->drive_gain = EMTRAJ_R(1.0);
    cfg->reference_limit = EMTRAJ_R(10.0);
    cfg->supply_voltage = EMTRAJ_R(24.0);
    cfg->following_error_limit = EMTRAJ_R(0.5);
    cfg->max_encoder_step = EMTRAJ_R(1.0);
}

int emtraj_ctrl_derive_gains(emtraj_ctrl_config_t *cfg, emtraj_real bandwidth_hz)
{
    const emtraj_real kt = cfg->torque_constant, ra = cfg->resistance;
    const emtraj_real den = kt * kt + ra * cfg->viscous_friction;
    emtraj_real K, tau, w;
    if (!finite_pos(bandwidth_hz) || !finite_pos(kt) || !finite_pos(ra) || !finite_pos(cfg->inertia)
        || !finite_nonneg(cfg->viscous_friction) || !finite_pos(den))
        return -1;
    K = kt / den;
    tau = ra * cfg->inertia / den;
    w = CTRL_TWO_PI * bandwidth_hz;
    if (EMTRAJ_R(3.0) * w * tau >= EMTRAJ_R(1.0)) {
        cfg->kp = EMTRAJ_R(3.0) * w * w * tau / K;
        cfg->ki = w * w * w * tau / K;
        cfg->kd = (EMTRAJ_R(3.0) * w * tau - EMTRAJ_R(1.0)) / K;
    } else {
        cfg->kp = EMTRAJ_R(2.0) * w / K;
        cfg->ki = w * w / K;
        cfg->kd = EMTRAJ_R(0.0);
    }
    return 0;
}

int emtraj_ctrl_check_config(const emtraj_ctrl_config_t *cfg)
{
    if (!finite_pos(cfg->period))
        return -1;
    if (!finite_nonneg(cfg->kp) || !finite_nonneg(cfg->ki) || !finite_nonneg(cfg->kd))
        return -2;
    if (!finite_pos(cfg->derivative_cutoff))
        return -3;
    if (!finite_nonneg(cfg->integral_limit))
        return -4;
    if (!finite_nonneg(cfg->output_delay))
        return -5;
    if (!finite_nonneg(cfg->inertia) || !finite_nonneg(cfg->viscous_friction)
        || !EMTRAJ_ISFINITE(cfg->constant_torque) || !EMTRAJ_ISFINITE(cfg->gravity_torque))
        return -6;
    if (!finite_pos(cfg->resistance) || !finite_pos(cfg->torque_constant))
        return -7;
    if (!finite_pos(cfg->drive_gain) || !finite_pos(cfg->reference_limit) || !finite_pos(cfg->supply_voltage))
        return -8;
    if (!finite_pos(cfg->following_error_limit) || !finite_pos(cfg->max_encoder_step))
        return -9;
    return 0;
}

static void clear_loop(emtraj_ctrl_t *c)
{
    c->tick = 0u;
    c->integral = EMTRAJ_R(0.0);
    c->d_filt = EMTRAJ_R(0.0);
    c->e_prev = EMTRAJ_R(0.0);
    c->pos_prev = EMTRAJ_R(0.0);
    c->have_prev = 0;
    c->error = EMTRAJ_R(0.0);
    c->u_ff = EMTRAJ_R(0.0);
    c->u_fb = EMTRAJ_R(0.0);
    c->u_motor = EMTRAJ_R(0.0);
    c->drive_ref = EMTRAJ_R(0.0);
    c->saturated = 0;
}

int emtraj_ctrl_init(emtraj_ctrl_t *c, const emtraj_ctrl_config_t *cfg)
{
    int rc = emtraj_ctrl_check_config(cfg);
    emtraj_real lim;
    c->cfg = *cfg;
    clear_loop(c);
    c->duration = EMTRAJ_R(0.0);
    c->duration_ticks = 0u;
    if (rc != 0) {
        c->d_alpha = EMTRAJ_R(0.0);
        c->out_limit = EMTRAJ_R(0.0);
        c->ff_k = EMTRAJ_R(0.0);
        c->state = EMTRAJ_STATE_FAULT;
        c->fault = EMTRAJ_FAULT_CONFIG;
        return rc;
    }
    c->d_alpha = EMTRAJ_R(1.0) - CTRL_EXP(-CTRL_TWO_PI * cfg->derivative_cutoff * cfg->period);
    lim = cfg->supply_voltage / cfg->drive_gain;
    c->out_limit = (cfg->reference_limit < lim) ? cfg->reference_limit : lim;
    c->ff_k = cfg->resistance / cfg->torque_constant;
    c->state = EMTRAJ_STATE_IDLE;
    c->fault = EMTRAJ_FAULT_NONE;
    return 0;
}

void emtraj_ctrl_reset(emtraj_ctrl_t *c)
{
    if (c->fault == EMTRAJ_FAULT_CONFIG)
        return; /* a bad config stays a fault: init() again with a good one */
    clear_loop(c);
    c->duration = EMTRAJ_R(0.0);
    c->duration_ticks = 0u;
    c->state = EMTRAJ_STATE_IDLE;
    c->fault = EMTRAJ_FAULT_NONE;
}

int emtraj_ctrl_arm(emtraj_ctrl_t *c, emtraj_real duration)
{
    emtraj_real n;
    if (c->state != EMTRAJ_STATE_IDLE || !finite_nonneg(duration))
        return -1;
    n = duration / c->cfg.period;
    if (!(n < CTRL_MAX_TICKS))
        return -1;
    clear_loop(c);
    c->duration = duration;
    /* ticks until t >= tf; a rounding residue below 1e-4 tick is not a tick */
    n = CTRL_CEIL(n - EMTRAJ_R(1e-4));
    c->duration_ticks = (n > EMTRAJ_R(0.0)) ? (uint32_t)n : 0u;
    c->state = EMTRAJ_STATE_ARMED;
    return 0;
}

int emtraj_ctrl_start(emtraj_ctrl_t *c)
{
    if (c->state != EMTRAJ_STATE_ARMED)
        return -1;
    c->tick = 0u;
    c->state = (c->duration_ticks == 0u) ? EMTRAJ_STATE_HOLDING : EMTRAJ_STATE_MOVING;
    return 0;
}

void emtraj_ctrl_stop(emtraj_ctrl_t *c)
{
    if (c->state == EMTRAJ_STATE_FAULT)
        return;
    clear_loop(c);
    c->state = EMTRAJ_STATE_IDLE;
}

emtraj_real emtraj_ctrl_ref_time(const emtraj_ctrl_t *c)
{
    switch (c->state) {
    case EMTRAJ_STATE_MOVING:
        return (emtraj_real)c->tick * c->cfg.period;
    case EMTRAJ_STATE_HOLDING:
        return c->duration;
    default:
        return EMTRAJ_R(0.0);
    }
}

emtraj_real emtraj_ctrl_feedforward(const emtraj_ctrl_t *c, const emtraj_ref_t *ref)
{
    const emtraj_ctrl_config_t *k = &c->cfg;
    const emtraj_real T = k->period, d = k->output_delay;
    const emtraj_real h = d + EMTRAJ_R(0.5) * T;
    const emtraj_real a_bar = ref->acc + ref->jerk * h;
    const emtraj_real v_bar = ref->vel + ref->acc * h
        + ref->jerk * EMTRAJ_R(0.5) * (d * d + d * T + T * T / EMTRAJ_R(3.0));
    const emtraj_real coulomb = k->constant_torque - k->gravity_torque;
    const emtraj_real tau = k->inertia * a_bar + k->viscous_friction * v_bar + coulomb * sgn(v_bar)
        + k->gravity_torque;
    return c->ff_k * tau + k->torque_constant * v_bar;
}

static emtraj_real trip(emtraj_ctrl_t *c, emtraj_fault_t why)
{
    c->state = EMTRAJ_STATE_FAULT;
    c->fault = why;
    c->u_ff = EMTRAJ_R(0.0);
    c->u_fb = EMTRAJ_R(0.0);
    c->u_motor = EMTRAJ_R(0.0);
    c->drive_ref = EMTRAJ_R(0.0);
    c->saturated = 0;
    c->integral = EMTRAJ_R(0.0);
    return EMTRAJ_R(0.0);
}

emtraj_real emtraj_ctrl_step(emtraj_ctrl_t *c, const emtraj_ref_t *ref, emtraj_real pos)
{
    const emtraj_ctrl_config_t *k = &c->cfg;
    emtraj_ref_t r;
    emtraj_real e, raw_d, u, out, di;
    int sat = 0;

    if (c->state == EMTRAJ_STATE_FAULT || c->state == EMTRAJ_STATE_IDLE) {
        c->drive_ref = EMTRAJ_R(0.0);
        c->u_motor = EMTRAJ_R(0.0);
        return EMTRAJ_R(0.0);
    }
    if (!EMTRAJ_ISFINITE(pos) || !EMTRAJ_ISFINITE(ref->pos) || !EMTRAJ_ISFINITE(ref->vel)
        || !EMTRAJ_ISFINITE(ref->acc) || !EMTRAJ_ISFINITE(ref->jerk))
        return trip(c, EMTRAJ_FAULT_NONFINITE);
    if (c->have_prev && EMTRAJ_FABS(pos - c->pos_prev) > k->max_encoder_step)
        return trip(c, EMTRAJ_FAULT_ENCODER_JUMP);
    e = ref->pos - pos;
    c->error = e;
    if (EMTRAJ_FABS(e) > k->following_error_limit)
        return trip(c, EMTRAJ_FAULT_FOLLOWING);

    r = *ref;
    if (c->state != EMTRAJ_STATE_MOVING) { /* ARMED, HOLDING: hold at rest */
        r.vel = EMTRAJ_R(0.0);
        r.acc = EMTRAJ_R(0.0);
        r.jerk = EMTRAJ_R(0.0);
    }
    c->u_ff = emtraj_ctrl_feedforward(c, &r);

    raw_d = c->have_prev ? (e - c->e_prev) / k->period : EMTRAJ_R(0.0);
    c->d_filt += c->d_alpha * (raw_d - c->d_filt);
    c->u_fb = k->kp * e + c->integral + k->kd * c->d_filt;
    u = c->u_ff + c->u_fb;
    out = u / k->drive_gain;
    if (!EMTRAJ_ISFINITE(out))
        return trip(c, EMTRAJ_FAULT_NONFINITE);
    if (out > c->out_limit) {
        out = c->out_limit;
        sat = 1;
    } else if (out < -c->out_limit) {
        out = -c->out_limit;
        sat = -1;
    }
    /* conditional integration + clamp: no windup while saturated */
    di = k->ki * e * k->period;
    if (!((sat > 0 && di > EMTRAJ_R(0.0)) || (sat < 0 && di < EMTRAJ_R(0.0))))
        c->integral = clamp(c->integral + di, k->integral_limit);

    c->e_prev = e;
    c->pos_prev = pos;
    c->have_prev = 1;
    c->saturated = sat != 0;
    c->drive_ref = out;
    c->u_motor = out * k->drive_gain;

    if (c->state == EMTRAJ_STATE_MOVING) {
        c->tick++;
        if (c->tick >= c->duration_ticks)
            c->state = EMTRAJ_STATE_HOLDING;
    }
    return out;
}

const char *emtraj_state_name(emtraj_state_t s)
{
    switch (s) {
    case EMTRAJ_STATE_IDLE: return "idle";
    case EMTRAJ_STATE_ARMED: return "armed";
    case EMTRAJ_STATE_MOVING: return "moving";
    case EMTRAJ_STATE_HOLDING: return "holding";
    case EMTRAJ_STATE_FAULT: return "fault";
    }
    return "?";
}

const char *emtraj_fault_name(emtraj_fault_t f)
{
    switch (f) {
    case EMTRAJ_FAULT_NONE: return "none";
    case EMTRAJ_FAULT_FOLLOWING: return "following_error";
    case EMTRAJ_FAULT_NONFINITE: return "non_finite";
    case EMTRAJ_FAULT_ENCODER_JUMP: return "encoder_jump";
    case EMTRAJ_FAULT_CONFIG: return "config";
    }
    return "?";
}
