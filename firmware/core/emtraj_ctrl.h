/*
 * emtraj_ctrl.h - the 1 kHz PID + feed-forward voltage loop (paper Fig. 8, section 6).
 *
 * Portable C99: no Arduino headers, no malloc, no globals.  All state lives in
 * an emtraj_ctrl_t that the caller owns; emtraj_ctrl_init() fills it from a
 * config, emtraj_ctrl_reset() puts it back to IDLE.
 *
 * One tick (period T, 1 ms by default):
 *
 *   t   = emtraj_ctrl_ref_time(&c)        time into the move, clamped to [0, tf]
 *   ref = trajectory(t)                    caller: emtraj_traj_eval() or anything else
 *   u   = emtraj_ctrl_step(&c, &ref, pos)  drive reference, V (write it to the DAC)
 *
 * Motor voltage command (V), with e = ref.pos - pos:
 *
 *   u_ff  = Ra/kt (I a_bar + F v_bar + Cc sgn(v_bar) + G) + kt v_bar     (kv = kt)
 *   u_fb  = kp e + I_int + kd D,    D = first-order low-pass of (e_k - e_{k-1}) / T
 *   drive reference = (u_ff + u_fb) / Gv, saturated at +-min(reference_limit, supply/Gv)
 *
 * v_bar and a_bar are the means of the reference velocity and acceleration over
 * the interval in which this tick's output is applied, [t + d, t + d + T]
 * (d = output_delay, 0 when the output is written right after the encoder is
 * read), from the reference's Taylor expansion:
 *   a_bar = a + j (d + T/2),   v_bar = v + a (d + T/2) + j (d^2 + d T + T^2/3) / 2.
 * The drive holds the voltage for a whole tick (zero-order hold), so feeding
 * the interval mean instead of the sample at t removes the half-tick lag of a
 * ZOH: with the nominal plant (La = 0) the feed-forward alone then tracks to
 * within a few 1e-5 rad (test_ctrl.c states the bound).
 *
 * It is the exact ZOH inverse at any T / tau_m (tau_m = I / beta, beta = kt^2/Ra
 * + F; docs/method.md, "Fast axes"): a constant u over a tick drives w towards
 * w_ss = (kt u / Ra - load) / beta = v_bar + tau_m a_bar, and the first-order
 * lag of w behind w_ss, averaged over the tick, settles at exactly tau_m a under
 * a constant acceleration a (to O(j T tau_m) with jerk), so the tick's mean
 * velocity is v_bar and its mean current (I a_bar + F v_bar + load) / kt: the
 * plan's, even at T = 8 tau_m (test_ctrl.c).  What no tick
 * voltage can remove is the ripple inside the tick: the current swings by
 * about kt a T / Ra around its mean, and where the plan's current is zero
 * max(P, 0) counts half of it.  Hence the period rule (emtraj.rig.control).
 *
 * Coulomb friction in the feed-forward: Cc = C - G is the Coulomb part of the
 * constant torque C (model.py: C is gravity + Coulomb for positive motion, G the
 * gravity part).  Its sign is sgn(v_bar) through a linear deadband: the term is
 * Cc clamp(v_bar / coulomb_deadband, -1, 1), so a reference that hovers around
 * rest (v_bar = +-1e-6 rad/s from rounding) does not flip the friction
 * feed-forward between +-Ra Cc/kt (73 mV on the lab axis, about six DAC codes,
 * above its breakaway), and is 0 at v_bar = 0 (a reference at rest needs no
 * friction torque: the rotor sticks).  coulomb_deadband = 0 gives the plain sgn.
 *
 * Integrator: I_int += ki e T, clamped to +-integral_limit (V), and frozen
 * (conditional integration) while the output is saturated in the direction the
 * error would push it: no windup under saturation.
 *
 * Position: emtraj_ctrl_step() takes it in rad; emtraj_ctrl_step_counts() takes
 * the encoder's integer count and forms the error in double,
 *   e = ref.pos - (encoder_origin + count * encoder_rad_per_count),
 * so a float build keeps a whole count's resolution far from the origin (a float
 * position at 2154 rad has a step of 0.16 count at 4096 counts/rev).  The encoder
 * jump check then compares whole counts.
 *
 * State machine (the drive column: emtraj_ctrl_drive_enabled(); the caller
 * applies it to the drive's enable pin every tick):
 *
 *   IDLE --arm()--> ARMED --start()--> MOVING --t >= tf--> HOLDING
 *     ^               |                   |                   |
 *     +----stop()-----+-------------------+-------------------+   (stop(): at once)
 *   MOVING --abort(why)--> STOPPING --at rest--> FAULT(why)
 *   ARMED, HOLDING --abort(why)--> FAULT(why)   (already at rest)
 *   any state --trip(why) or a fault in step()--> FAULT --reset()--> IDLE
 *
 *   state     drive    output
 *   IDLE      off      0   servo off
 *   ARMED     on       servo: holds the reference the caller passes (the start);
 *                      the move's clock does not run
 *   MOVING    on       servo: the move's clock runs, tick k of the move at t = k T
 *   HOLDING   on       servo: t >= tf, the clock stops at tf, holds the end state
 *   STOPPING  on       servo on the controller's own ramp to rest: from the last
 *                      reference (position p0, velocity v0) at stop_deceleration,
 *                      ignoring the caller's reference; at rest -> FAULT(why)
 *   FAULT     off      0   latched whatever the inputs, until emtraj_ctrl_reset()
 *
 * Fault causes: following error |e| > following_error_limit; a non-finite
 * reference, position or output; an encoder step |pos_k - pos_{k-1}| larger
 * than max_encoder_step (physically impossible in one tick); an invalid config
 * at init (the controller starts in FAULT with EMTRAJ_FAULT_CONFIG); and the
 * causes the supervisor (emtraj_safety.h) reports: the drive's own fault output
 * (trip), the USB host gone or no longer reading, loop() stalled (abort: a
 * controlled ramp to rest first), the control tick stalled (trip).
 *
 * Energy window: emtraj_ctrl_energy_window() is 1 while the interval that ends at
 * the move's tick k lies in [0, tf + energy_hold] (1 <= k <= round((tf +
 * energy_hold) / T)), k counted from start() through MOVING, HOLDING and
 * STOPPING: the window of the simulator and of the planner's prediction (which
 * covers [0, tf]; the hold at rest adds only the holding loss).
 */
#ifndef EMTRAJ_CTRL_H
#define EMTRAJ_CTRL_H

#include <stdint.h>

#include "emtraj_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    EMTRAJ_STATE_IDLE = 0,
    EMTRAJ_STATE_ARMED = 1,
    EMTRAJ_STATE_MOVING = 2,
    EMTRAJ_STATE_HOLDING = 3,
    EMTRAJ_STATE_FAULT = 4,
    EMTRAJ_STATE_STOPPING = 5
} emtraj_state_t;

typedef enum {
    EMTRAJ_FAULT_NONE = 0,
    EMTRAJ_FAULT_FOLLOWING = 1,    /* |ref.pos - pos| > following_error_limit */
    EMTRAJ_FAULT_NONFINITE = 2,    /* NaN/inf in the reference, the position or the output */
    EMTRAJ_FAULT_ENCODER_JUMP = 3, /* |pos_k - pos_{k-1}| > max_encoder_step */
    EMTRAJ_FAULT_CONFIG = 4,       /* emtraj_ctrl_init() rejected the config */
    EMTRAJ_FAULT_DRIVE = 5,        /* the drive's fault output, debounced (emtraj_safety.h) */
    EMTRAJ_FAULT_HOST_LOST = 6,    /* the USB host closed the port or went away (DTR low) */
    EMTRAJ_FAULT_HOST_STALLED = 7, /* the host stopped reading the stream */
    EMTRAJ_FAULT_LOOP_STALL = 8,   /* the main loop (commands, stream) stopped running */
    EMTRAJ_FAULT_TICK_STALL = 9    /* the control tick stopped running (seen by the main loop) */
} emtraj_fault_t;

/* Filled by the caller (the sim main from its command line, the Teensy sketch
 * from gen/emtraj_params.h).  SI units; voltages are motor volts unless said. */
typedef struct {
    emtraj_real period;            /* T, s (> 0) */
    emtraj_real kp;                /* V/rad */
    emtraj_real ki;                /* V/(rad s) */
    emtraj_real kd;                /* V s/rad */
    emtraj_real derivative_cutoff; /* Hz, first-order filter on the derivative (> 0) */
    emtraj_real integral_limit;    /* V, clamp of the integral term (>= 0) */
    emtraj_real output_delay;      /* s, tick-to-output delay d (>= 0; 0: written at once) */
    /* model for the feed-forward (the planner's) */
    emtraj_real inertia;           /* I, kg m^2 */
    emtraj_real viscous_friction;  /* F, N m s/rad */
    emtraj_real constant_torque;   /* C, N m: gravity + Coulomb for positive motion */
    emtraj_real gravity_torque;    /* G, N m: the gravity part of C */
    emtraj_real resistance;        /* Ra, ohm (> 0) */
    emtraj_real torque_constant;   /* kt = kv, N m/A (> 0) */
    /* drive */
    emtraj_real drive_gain;        /* Gv, motor V per reference V (> 0) */
    emtraj_real reference_limit;   /* V, +- range of the drive reference (> 0) */
    emtraj_real supply_voltage;    /* V, bus: |motor voltage| <= supply (> 0) */
    /* safety */
    emtraj_real following_error_limit; /* rad (> 0) */
    emtraj_real max_encoder_step;      /* rad per tick (> 0) */
    emtraj_real stop_deceleration;     /* rad/s^2, the ramp to rest of a controlled stop (> 0) */
    emtraj_real coulomb_deadband;      /* rad/s, linear zone of the Coulomb feed-forward's sign (>= 0) */
    emtraj_real energy_hold;           /* s, the energy window runs to tf + energy_hold (>= 0) */
    /* encoder, for emtraj_ctrl_step_counts() (double: exact far from the origin) */
    double encoder_rad_per_count;      /* rad per count (> 0) */
    double encoder_origin;             /* rad, the position at count 0 (finite) */
} emtraj_ctrl_config_t;

typedef struct {
    emtraj_ctrl_config_t cfg;
    /* derived at init */
    emtraj_real d_alpha;      /* derivative filter coefficient, 1 - exp(-2 pi fc T) */
    emtraj_real out_limit;    /* drive reference limit, min(reference_limit, supply/Gv) */
    emtraj_real ff_k;         /* Ra / kt */
    /* state */
    emtraj_state_t state;
    emtraj_fault_t fault;
    uint32_t tick;            /* ticks since start() (the move's clock) */
    uint32_t duration_ticks;  /* tf / T, rounded up */
    uint32_t run_ticks;       /* ticks stepped since start() (MOVING, HOLDING, STOPPING) */
    uint32_t window_ticks;    /* round((tf + energy_hold) / T): the energy window's last tick */
    emtraj_real duration;     /* tf, s */
    emtraj_real integral;     /* V */
    emtraj_real d_filt;       /* rad/s, filtered error derivative */
    emtraj_real e_prev;       /* rad */
    emtraj_real pos_prev;     /* rad */
    int32_t count_prev;       /* counts, the last step_counts() count */
    int have_prev;            /* e_prev / pos_prev / count_prev valid */
    /* the reference the last step servoed on (the start of a controlled stop) */
    emtraj_real ref_pos;      /* rad */
    emtraj_real ref_vel;      /* rad/s */
    /* controlled stop (STOPPING) */
    emtraj_fault_t stop_reason; /* latched when the ramp reaches rest */
    uint32_t stop_tick;       /* ticks since abort() */
    emtraj_real stop_pos0;    /* rad, ramp start */
    emtraj_real stop_vel0;    /* rad/s, ramp start */
    /* last tick, for logging */
    emtraj_real error;        /* rad, ref.pos - pos */
    emtraj_real u_ff;         /* V, motor */
    emtraj_real u_fb;         /* V, motor */
    emtraj_real u_motor;      /* V, motor voltage commanded after saturation (= drive_ref * Gv) */
    emtraj_real drive_ref;    /* V, drive reference output */
    int saturated;            /* the last output was clipped */
} emtraj_ctrl_t;

/* Fill cfg with neutral defaults (1 ms, zero gains, AMC 25A8 +-10 V, Gv 1,
 * 24 V, 0.5 rad following error, 1 rad per tick, a 100 rad/s^2 stop ramp, a
 * 1e-4 rad/s Coulomb deadband, a 0.1 s energy hold, 4096 counts/rev at origin 0);
 * the caller then sets the model and its gains. */
void emtraj_ctrl_default_config(emtraj_ctrl_config_t *cfg);

/* The default gains when the axis file gives none: pole placement of a triple
 * closed-loop pole at 2 pi bandwidth_hz on theta/u = K / (s (tau_m s + 1)),
 * K = kt / (kt^2 + Ra F), tau_m = Ra I / (kt^2 + Ra F) (La neglected):
 *   kp = 3 w^2 tau_m / K,  ki = w^3 tau_m / K,  kd = (3 w tau_m - 1) / K,
 * and when 3 w tau_m < 1: kp = 2 w / K, ki = w^2 / K, kd = 0.  This mirrors
 * emtraj.rig.control.derive_gains (the source; a test keeps the two equal).  Sets
 * cfg->kp, ki, kd from cfg's model fields; returns 0, or -1 (nothing changed)
 * if the bandwidth or the model is invalid. */
int emtraj_ctrl_derive_gains(emtraj_ctrl_config_t *cfg, emtraj_real bandwidth_hz);

/* Check cfg; 0 if valid, else a negative code (which field, see the .c). */
int emtraj_ctrl_check_config(const emtraj_ctrl_config_t *cfg);

/* The init functions carry the precision in their symbol (emtraj_types.h). */
#define emtraj_ctrl_init EMTRAJ_PRECISION_NAME(emtraj_ctrl_init)

/* Copy cfg, derive constants, go to IDLE.  Returns 0, or the check's code
 * (then the controller is in FAULT with EMTRAJ_FAULT_CONFIG and outputs 0). */
int emtraj_ctrl_init(emtraj_ctrl_t *c, const emtraj_ctrl_config_t *cfg);

/* Back to IDLE from any state (clears a fault and the integrator). */
void emtraj_ctrl_reset(emtraj_ctrl_t *c);

/* IDLE -> ARMED for a move of duration tf (s, finite, >= 0).  Returns 0, or -1
 * if not IDLE or tf is invalid (the state is unchanged). */
int emtraj_ctrl_arm(emtraj_ctrl_t *c, emtraj_real duration);

/* ARMED -> MOVING: the next step() is tick 0 of the move (t = 0).  Returns 0 or -1. */
int emtraj_ctrl_start(emtraj_ctrl_t *c);

/* ARMED/MOVING/HOLDING/STOPPING -> IDLE at once (servo off, drive off: the
 * rotor coasts).  A FAULT stays latched. */
void emtraj_ctrl_stop(emtraj_ctrl_t *c);

/* A controlled stop for a reason that is not the drive's (the host gone, loop()
 * stalled): MOVING -> STOPPING (the ramp to rest, then FAULT(why)); ARMED,
 * HOLDING -> FAULT(why) at once (at rest already).  In STOPPING the first reason
 * is kept.  IDLE and FAULT: nothing (the drive is off).  Returns 1 if it acted. */
int emtraj_ctrl_abort(emtraj_ctrl_t *c, emtraj_fault_t why);

/* Latch FAULT(why) now: output 0, drive off (the drive's own fault, a stalled
 * tick).  A latched fault keeps its first cause. */
void emtraj_ctrl_trip(emtraj_ctrl_t *c, emtraj_fault_t why);

/* 1 when the drive may be enabled: ARMED, MOVING, HOLDING, STOPPING (the states
 * that servo); 0 in IDLE and FAULT.  The caller writes it to the enable pin. */
int emtraj_ctrl_drive_enabled(const emtraj_ctrl_t *c);

/* 1 while the interval that ends at the move's current tick lies in the energy
 * window [0, tf + energy_hold] (see above): sample the meter when it is 1. */
int emtraj_ctrl_energy_window(const emtraj_ctrl_t *c);

/* The time at which to evaluate the reference for the next step(): 0 in
 * ARMED (and IDLE/FAULT), k T while MOVING, tf while HOLDING (and STOPPING,
 * whose reference is the controller's own). */
emtraj_real emtraj_ctrl_ref_time(const emtraj_ctrl_t *c);

/* One tick.  ref: the reference at emtraj_ctrl_ref_time(); pos: the measured
 * position, rad.  Returns the drive reference, V (0 in IDLE and FAULT). */
emtraj_real emtraj_ctrl_step(emtraj_ctrl_t *c, const emtraj_ref_t *ref, emtraj_real pos);

/* The same tick from the encoder's count (see "Position" above). */
emtraj_real emtraj_ctrl_step_counts(emtraj_ctrl_t *c, const emtraj_ref_t *ref, int32_t count);

/* The feed-forward motor voltage for a reference sample (exposed for tests and
 * for the LUT generator's cross-check). */
emtraj_real emtraj_ctrl_feedforward(const emtraj_ctrl_t *c, const emtraj_ref_t *ref);

static inline emtraj_state_t emtraj_ctrl_state(const emtraj_ctrl_t *c) { return c->state; }
static inline emtraj_fault_t emtraj_ctrl_fault(const emtraj_ctrl_t *c) { return c->fault; }

const char *emtraj_state_name(emtraj_state_t s);
const char *emtraj_fault_name(emtraj_fault_t f);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_CTRL_H */
