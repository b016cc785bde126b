/*
 * emtraj_sim_cli.h - the simulator's command line, shared by the native main
 * (sim_main.c, generated trajectory) and the test harnesses (their own
 * trajectories).
 *
 *   emtraj_sim [--NAME VALUE ...] [--runs N] [--seed S] [--log FILE] [--quiet]
 *              [--on-target [--moves END:DURATION,...] [--plan_profile P] [--plan_tau_a X]
 *               [--plan_log FILE]]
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

/* The options that are not config fields. */
typedef struct {
    unsigned long long runs;   /* --runs N (default 1) */
    unsigned long long seed;   /* --seed S (default 1); run r uses S + r */
    const char *log_path;      /* --log FILE: the tick log of run 0 (NULL: none) */
    int quiet;                 /* --quiet: no summary */
    /* planning on the target (sim_main.c built with EMTRAJ_SIM_ON_TARGET; emtraj_sim_moves.h) */
    int on_target;             /* --on-target: plan in the simulated firmware */
    const char *moves;         /* --moves END:DURATION,...: the sequence (NULL: the [move]) */
    int plan_profile;          /* --plan_profile P: EMTRAJ_PROFILE_* code (default 0) */
    double plan_tau_a;         /* --plan_tau_a X: the trapezoid's acceleration ratio (NaN: 0.2) */
    const char *plan_log_path; /* --plan_log FILE: every plan's result and arcs */
} emtraj_sim_cli_opts_t;

/* Parse argv over cfg (whose fields are the defaults) and opts.  NaN in a plant_* field
 * means "same as the feed-forward model" (resolved here).  Returns -1 to go on, 0 when
 * --help was printed (exit 0), 2 on a bad argument (one line on stderr). */
int emtraj_sim_cli_parse(int argc, char **argv, emtraj_sim_config_t *cfg, emtraj_sim_cli_opts_t *opts);

/* Parse argv over cfg (whose fields are the defaults), run, print.  Refuses --on-target
 * (this entry runs the caller's reference). */
int emtraj_sim_cli_main(int argc, char **argv, emtraj_sim_config_t *cfg, emtraj_sim_ref_fn ref, void *ctx);

/* The summary's header line (with the newline) and one run's row. */
void emtraj_sim_cli_print_header(FILE *f, const char *first_columns);
void emtraj_sim_cli_print_row(FILE *f, const emtraj_sim_result_t *res);
/* The one line for a run that emtraj_sim_run (or the sequence runner) refused with code rc < 0. */
void emtraj_sim_cli_config_error(const emtraj_sim_config_t *cfg, int rc);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_SIM_CLI_H */
