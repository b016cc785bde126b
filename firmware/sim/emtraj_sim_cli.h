/*
 * emtraj_sim_cli.h - the simulator's command line, shared by the native main
 * (sim_main.c, generated trajectory) and the test harnesses (their own
 * trajectories).
 *
 *   emtraj_sim [--NAME VALUE ...] [--runs N] [--seed S] [--log FILE] [--quiet]
 *
 * NAME is any field of the config (see emtraj_sim_cli.c: `--help` lists them
 * with their current values).  Controller and feed-forward model: period kp ki
 * kd derivative_cutoff integral_limit output_delay inertia viscous_friction
 * constant_torque gravity_torque resistance torque_constant drive_gain
 * reference_limit supply_voltage following_error_limit max_encoder_step
 * stop_deceleration coulomb_deadband.
 * Plant (default: the feed-forward model, i.e. the nominal plant):
 * plant_inertia plant_viscous_friction plant_coulomb_torque
 * plant_gravity_torque plant_resistance plant_torque_constant inductance
 * voltage_noise current_noise counts_per_rev substeps.  Run: start_pos
 * duration hold.
 *
 * Output: a CSV summary on stdout, a header and one line per run (run r uses
 * seed S + r); --log FILE writes the tick log of run 0.  Exit status 0, or 2
 * on a bad argument or config (one line on stderr).
 */
#ifndef EMTRAJ_SIM_CLI_H
#define EMTRAJ_SIM_CLI_H

#include "emtraj_sim.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Fill cfg with the lab defaults of the SCHEMA (used only where a main has no
 * generated parameters): 1 ms, Gv 2.4, +-10 V, 24 V, 4096 counts, La 1 mH,
 * 10 sub-steps, 0.1 s hold; the model fields are left for the caller. */
void emtraj_sim_cli_defaults(emtraj_sim_config_t *cfg);

/* Parse argv over cfg (whose fields are the defaults), run, print.  NaN in a
 * plant_* field means "same as the feed-forward model". */
int emtraj_sim_cli_main(int argc, char **argv, emtraj_sim_config_t *cfg, emtraj_sim_ref_fn ref, void *ctx);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_SIM_CLI_H */
