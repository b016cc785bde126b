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
#define CTRL_TWO_PI_D 6.283185307179586 /* double, for the encoder scale */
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

/* sgn(v) through the linear zone |v| < band (band 0: the plain sgn) */
static emtraj_real sgn_deadband(emtraj_real v, emtraj_real band)
{
    if (band > EMTRAJ_R(0.0) && EMTRAJ_FABS(v) < band)
        return v / band;
    return sgn(v);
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
    cfg->stop_deceleration = EMTRAJ_R(100.0);
    cfg->coulomb_deadband = EMTRAJ_R(1e-4);
    cfg->energy_hold = EMTRAJ_R(0.1);
    cfg->encoder_rad_per_count = CTRL_TWO_PI_D / 4096.0;
    cfg->encoder_origin = 0.0;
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
    if (!finite_pos(cfg->stop_deceleration) || !finite_nonneg(cfg->coulomb_deadband)
        || !finite_nonneg(cfg->energy_hold))
        return -10;
    if (!(isfinite(cfg->encoder_rad_per_count) && cfg->encoder_rad_per_count > 0.0) || !isfinite(cfg->encoder_origin))
        return -11;
    return 0;
}

static void clear_loop(emtraj_ctrl_t *c)
{
    c->tick = 0u;
    c->run_ticks = 0u;
    c->count_prev = 0;
    c->ref_pos = EMTRAJ_R(0.0);
    c->ref_vel = EMTRAJ_R(0.0);
    c->stop_reason = EMTRAJ_FAULT_NONE;
    c->stop_tick = 0u;
    c->stop_pos0 = EMTRAJ_R(0.0);
    c->stop_vel0 = EMTRAJ_R(0.0);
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
    c->window_ticks = 0u;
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
    c->window_ticks = 0u;
    c->state = EMTRAJ_STATE_IDLE;
    c->fault = EMTRAJ_FAULT_NONE;
}

int emtraj_ctrl_arm(emtraj_ctrl_t *c, emtraj_real duration)
{
    emtraj_real n;
    double w;
    if (c->state != EMTRAJ_STATE_IDLE || !finite_nonneg(duration))
        return -1;
    n = duration / c->cfg.period;
    /* the energy window's last tick, in double as the simulator counts its ticks */
    w = floor(((double)duration + (double)c->cfg.energy_hold) / (double)c->cfg.period + 0.5);
    if (!(n < CTRL_MAX_TICKS) || !(w < (double)CTRL_MAX_TICKS))
        return -1;
    clear_loop(c);
    c->duration = duration;
    /* ticks until t >= tf; a rounding residue below 1e-4 tick is not a tick */
    n = CTRL_CEIL(n - EMTRAJ_R(1e-4));
    c->duration_ticks = (n > EMTRAJ_R(0.0)) ? (uint32_t)n : 0u;
    c->window_ticks = (uint32_t)w;
    c->state = EMTRAJ_STATE_ARMED;
    return 0;
}

int emtraj_ctrl_start(emtraj_ctrl_t *c)
{
    if (c->state != EMTRAJ_STATE_ARMED)
        return -1;
    c->tick = 0u;
    c->run_ticks = 0u;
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
    case EMTRAJ_STATE_STOPPING:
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
    const emtraj_real tau = k->inertia * a_bar + k->viscous_friction * v_bar
        + coulomb * sgn_deadband(v_bar, k->coulomb_deadband) + k->gravity_torque;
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

void emtraj_ctrl_trip(emtraj_ctrl_t *c, emtraj_fault_t why)
{
    if (c->state == EMTRAJ_STATE_FAULT)
        return; /* the first cause stays */
    (void)trip(c, why);
}

int emtraj_ctrl_abort(emtraj_ctrl_t *c, emtraj_fault_t why)
{
    switch (c->state) {
    case EMTRAJ_STATE_MOVING:
        if (c->have_prev) {
            c->state = EMTRAJ_STATE_STOPPING;
            c->stop_reason = why;
            /* the ramp's origin is the last servoed reference, one tick back */
            c->stop_tick = 1u;
            c->stop_pos0 = c->ref_pos;
            c->stop_vel0 = c->ref_vel;
            return 1;
        }
        (void)trip(c, why); /* no tick servoed yet: nothing moves */
        return 1;
    case EMTRAJ_STATE_ARMED:
    case EMTRAJ_STATE_HOLDING:
        (void)trip(c, why);
        return 1;
    case EMTRAJ_STATE_STOPPING:
        return 1;
    default:
        return 0;
    }
}

int emtraj_ctrl_drive_enabled(const emtraj_ctrl_t *c)
{
    return c->state == EMTRAJ_STATE_ARMED || c->state == EMTRAJ_STATE_MOVING || c->state == EMTRAJ_STATE_HOLDING
        || c->state == EMTRAJ_STATE_STOPPING;
}

int emtraj_ctrl_energy_window(const emtraj_ctrl_t *c)
{
    const int running = c->state == EMTRAJ_STATE_MOVING || c->state == EMTRAJ_STATE_HOLDING
        || c->state == EMTRAJ_STATE_STOPPING;
    return running && c->run_ticks >= 1u && c->run_ticks <= c->window_ticks;
}

/* The reference of this tick: the caller's (at rest in ARMED and HOLDING), or in
 * STOPPING the controller's own ramp from (p0, v0) at deceleration a:
 *   v(tau) = v0 - s a tau,  pos(tau) = p0 + v0 tau - s a tau^2 / 2,  s = sgn(v0),
 * for tau < |v0| / a, then rest at p0 + s v0^2 / (2 a).  Returns 1 when the ramp
 * has reached rest, -1 for a non-finite caller's reference, else 0. */
static int reference(const emtraj_ctrl_t *c, const emtraj_ref_t *ref, emtraj_ref_t *r)
{
    if (c->state == EMTRAJ_STATE_STOPPING) {
        const emtraj_real a = c->cfg.stop_deceleration, v0 = c->stop_vel0;
        const emtraj_real s = sgn(v0), tend = EMTRAJ_FABS(v0) / a;
        const emtraj_real tau = (emtraj_real)c->stop_tick * c->cfg.period;
        r->jerk = EMTRAJ_R(0.0);
        if (tau < tend) {
            r->pos = c->stop_pos0 + v0 * tau - s * a * tau * tau * EMTRAJ_R(0.5);
            r->vel = v0 - s * a * tau;
            r->acc = -s * a;
            return 0;
        }
        r->pos = c->stop_pos0 + s * v0 * v0 / (EMTRAJ_R(2.0) * a);
        r->vel = EMTRAJ_R(0.0);
        r->acc = EMTRAJ_R(0.0);
        return 1;
    }
    if (!EMTRAJ_ISFINITE(ref->pos) || !EMTRAJ_ISFINITE(ref->vel) || !EMTRAJ_ISFINITE(ref->acc)
        || !EMTRAJ_ISFINITE(ref->jerk))
        return -1;
    *r = *ref;
    if (c->state != EMTRAJ_STATE_MOVING) { /* ARMED, HOLDING: hold at rest */
        r->vel = EMTRAJ_R(0.0);
        r->acc = EMTRAJ_R(0.0);
        r->jerk = EMTRAJ_R(0.0);
    }
    return 0;
}

static int servoing(const emtraj_ctrl_t *c) { return emtraj_ctrl_drive_enabled(c); }

static emtraj_real output_off(emtraj_ctrl_t *c)
{
    c->drive_ref = EMTRAJ_R(0.0);
    c->u_motor = EMTRAJ_R(0.0);
    return EMTRAJ_R(0.0);
}

/* The PID + feed-forward on error e for reference r; then the clocks advance. */
static emtraj_real servo(emtraj_ctrl_t *c, const emtraj_ref_t *r, emtraj_real e)
{
    const emtraj_ctrl_config_t *k = &c->cfg;
    emtraj_real raw_d, u, out, di;
    int sat = 0;

    c->error = e;
    if (EMTRAJ_FABS(e) > k->following_error_limit)
        return trip(c, EMTRAJ_FAULT_FOLLOWING);
    c->u_ff = emtraj_ctrl_feedforward(c, r);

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
    c->have_prev = 1;
    c->saturated = sat != 0;
    c->drive_ref = out;
    c->u_motor = out * k->drive_gain;
    c->ref_pos = r->pos;
    c->ref_vel = r->vel;

    if (c->state != EMTRAJ_STATE_ARMED && c->run_ticks < UINT32_MAX)
        c->run_ticks++;
    if (c->state == EMTRAJ_STATE_MOVING) {
        c->tick++;
        if (c->tick >= c->duration_ticks)
            c->state = EMTRAJ_STATE_HOLDING;
    } else if (c->state == EMTRAJ_STATE_STOPPING && c->stop_tick < UINT32_MAX) {
        c->stop_tick++;
    }
    return out;
}

emtraj_real emtraj_ctrl_step(emtraj_ctrl_t *c, const emtraj_ref_t *ref, emtraj_real pos)
{
    emtraj_ref_t r;
    int st;

    if (!servoing(c))
        return output_off(c);
    st = reference(c, ref, &r);
    if (!EMTRAJ_ISFINITE(pos) || st < 0)
        return trip(c, EMTRAJ_FAULT_NONFINITE);
    if (c->have_prev && EMTRAJ_FABS(pos - c->pos_prev) > c->cfg.max_encoder_step)
        return trip(c, EMTRAJ_FAULT_ENCODER_JUMP);
    if (st == 1)
        return trip(c, c->stop_reason); /* the controlled stop is at rest */
    c->pos_prev = pos;
    return servo(c, &r, r.pos - pos);
}

emtraj_real emtraj_ctrl_step_counts(emtraj_ctrl_t *c, const emtraj_ref_t *ref, int32_t count)
{
    const double q = c->cfg.encoder_rad_per_count;
    emtraj_ref_t r;
    double pos;
    int st;

    if (!servoing(c))
        return output_off(c);
    st = reference(c, ref, &r);
    if (st < 0)
        return trip(c, EMTRAJ_FAULT_NONFINITE);
    if (c->have_prev) {
        const int64_t step = (int64_t)count - (int64_t)c->count_prev;
        const double moved = (double)(step < 0 ? -step : step) * q;
        if (moved > (double)c->cfg.max_encoder_step)
            return trip(c, EMTRAJ_FAULT_ENCODER_JUMP);
    }
    if (st == 1)
        return trip(c, c->stop_reason);
    pos = c->cfg.encoder_origin + (double)count * q;
    c->count_prev = count;
    c->pos_prev = (emtraj_real)pos;
    return servo(c, &r, (emtraj_real)((double)r.pos - pos));
}

const char *emtraj_state_name(emtraj_state_t s)
{
    switch (s) {
    case EMTRAJ_STATE_IDLE: return "idle";
    case EMTRAJ_STATE_ARMED: return "armed";
    case EMTRAJ_STATE_MOVING: return "moving";
    case EMTRAJ_STATE_HOLDING: return "holding";
    case EMTRAJ_STATE_FAULT: return "fault";
    case EMTRAJ_STATE_STOPPING: return "stopping";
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
    case EMTRAJ_FAULT_DRIVE: return "drive_fault";
    case EMTRAJ_FAULT_HOST_LOST: return "host_lost";
    case EMTRAJ_FAULT_HOST_STALLED: return "host_stalled";
    case EMTRAJ_FAULT_LOOP_STALL: return "loop_stall";
    case EMTRAJ_FAULT_TICK_STALL: return "tick_stall";
    }
    return "?";
}
