/*
 * emtraj_sim.h - the closed loop on the host: firmware/core against the simulated plant.
 *
 * Timeline of one run (T = controller period, h = T / substeps):
 *   arm + start at t = 0; ticks k = 0 .. N at t_k = k T, N = round((tf + hold) / T).
 *   At each tick: read the encoder, evaluate the reference at emtraj_ctrl_ref_time(),
 *   emtraj_ctrl_step(), write a log row, then apply the output for [t_k, t_k + T)
 *   and advance the plant by `substeps` exact sub-steps.  After each sub-step the
 *   meters sample v and i (with noise) and the energy meter integrates them, like
 *   the paper's NI module at 10 kHz.  The energy window is [0, N T] (move + hold),
 *   decided by emtraj_ctrl_energy_window() as on the Teensy (energy_hold = hold).
 *   The controller reads the encoder's integer count (emtraj_ctrl_step_counts(),
 *   origin start_pos), as the Teensy does.
 *
 * Log (CSV, one row per tick, header first); the Teensy streams the first ten
 * columns in the same format:
 *   t          s, time since the start of the move
 *   ref_pos    rad, ref_vel rad/s, ref_acc rad/s^2: the reference of this tick
 *   pos        rad, encoder position
 *   vel        rad/s, encoder difference / T
 *   voltage    V, measured armature voltage (last sample before the tick:
 *              the voltage of the previous interval)
 *   current    A, measured armature current at the tick
 *   power      W, voltage * current
 *   state      controller state (0 idle, 1 armed, 2 moving, 3 holding, 4 fault,
 *              5 stopping)
 * and, simulator only:
 *   drive_ref  V, the controller's output at this tick
 *   pos_true   rad, vel_true rad/s, current_true A: the plant's state
 * Numbers are printed with %.9g: the same seed gives the same bytes.
 */
#ifndef EMTRAJ_SIM_H
#define EMTRAJ_SIM_H

#include <stdint.h>
#include <stdio.h>

#include "emtraj_ctrl.h"
#include "emtraj_energy.h"
#include "emtraj_plant.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The reference at time t (s since the start of the move). */
typedef void (*emtraj_sim_ref_fn)(void *ctx, emtraj_real t, emtraj_ref_t *out);

typedef struct {
    emtraj_ctrl_config_t ctrl;
    emtraj_plant_params_t plant; /* plant.dt is set from ctrl.period / substeps */
    uint32_t substeps;           /* plant sub-steps per tick (>= 1) */
    double start_pos;            /* rad, where the plant starts (the move's start) */
    double duration;             /* s, tf */
    double hold;                 /* s, simulated after tf (>= 0) */
} emtraj_sim_config_t;

typedef struct {
    double e_regen, e_no_regen;           /* J, measured (noisy v, i at the plant rate) */
    double e_true_regen, e_true_no_regen; /* J, the plant's exact v i */
    double rms_err, max_err;              /* rad, ref_pos - encoder pos over all ticks */
    double rms_err_true, max_err_true;    /* rad, ref_pos - true position */
    double final_err;                     /* rad, ref_pos - true position at the last tick */
    double peak_drive_ref;                /* V, max |drive reference| */
    double peak_voltage;                  /* V, max |motor voltage| applied */
    uint32_t saturated_ticks;             /* ticks whose output was clipped */
    uint32_t ticks;                       /* ticks run */
    double time;                          /* s, metered */
    emtraj_state_t final_state;
    emtraj_fault_t fault;
    double fault_time;                    /* s, -1 if none */
} emtraj_sim_result_t;

/* Run once.  log may be NULL.  Returns 0, or a negative code if a config is
 * invalid (-1 controller, -2 plant, -3 sim). */
int emtraj_sim_run(const emtraj_sim_config_t *cfg, emtraj_sim_ref_fn ref, void *ctx, uint64_t seed,
                   FILE *log, emtraj_sim_result_t *res);

/* The CSV header line of the log (with the trailing newline). */
const char *emtraj_sim_log_header(void);

/* The pieces a run is made of, shared by emtraj_sim_run and the on-target sequence runner
 * (emtraj_sim_moves.c), so both step, log and meter a tick the same way. */
typedef struct {
    emtraj_ctrl_t ctrl;
    emtraj_plant_t plant;
    double dt;             /* s, one plant sub-step: ctrl.period / substeps */
    uint32_t substeps;
    double v_meas, i_meas; /* V, A: the meter's last reading */
} emtraj_sim_rig_t;

/* running sums of one stretch of ticks (a move, or the whole run) */
typedef struct {
    double sum2, sum2_true; /* rad^2 */
} emtraj_sim_sums_t;

/* Controller and plant from cfg (the plant's dt from the period, the encoder's scale from its
 * counts per rev).  0, or -1 (controller config), -2 (plant config), -3 (substeps, hold or
 * start not valid). */
int emtraj_sim_rig_init(emtraj_sim_rig_t *rig, const emtraj_sim_config_t *cfg, uint64_t seed);

/* One controller step on the plant's encoder counts (NaN past a 32-bit decoder: a fault);
 * returns the drive reference, V. */
double emtraj_sim_rig_control(emtraj_sim_rig_t *rig, const emtraj_ref_t *r);

/* One log row at time t (s); vel is the logged encoder velocity, rad/s. */
void emtraj_sim_rig_log(FILE *log, const emtraj_sim_rig_t *rig, double t, const emtraj_ref_t *r, double pos,
                        double vel, double out);

/* Apply the drive reference `out` over one tick of sub-steps, metering them when `metering`;
 * returns the motor voltage applied, V. */
double emtraj_sim_rig_advance(emtraj_sim_rig_t *rig, double out, int metering, emtraj_energy_t *meter);

/* Add one tick's tracking errors (rad) and output (V) to res and its sums. */
void emtraj_sim_account(emtraj_sim_result_t *res, emtraj_sim_sums_t *s, double err, double err_true, double out,
                        int saturated);

/* The RMS errors of res from its sums. */
void emtraj_sim_finish(emtraj_sim_result_t *res, const emtraj_sim_sums_t *s);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_SIM_H */
