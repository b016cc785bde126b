/*
 * sim_main.c - the native simulator: firmware/core (controller, energy meter,
 * trajectory evaluator) closed around the simulated plant, with the generated
 * trajectory of gen/ compiled in.
 *
 *   emtraj_sim [--NAME VALUE ...] [--runs N] [--seed S] [--log FILE]   (see emtraj_sim_cli.h)
 *
 * Built with -DEMTRAJ_SIM_ON_TARGET (and firmware/plan, core/emtraj_move.c,
 * emtraj_sim_moves.c), `--on-target [--moves END:DURATION,...]` plans each move in the
 * simulated firmware instead (emtraj_sim_moves.h), with the planner's model and limits of the
 * generated emtraj_params.h (emtraj_move_params.h), as the Teensy does.
 *
 * Defaults come from the generated emtraj_params.h, exactly as on the Teensy
 * (emtraj_ctrl_params.h), with the [plant] section for the simulated truth;
 * every value can be overridden on the command line (`emtraj sim` passes all
 * of them explicitly, resolved by emtraj.rig.control).
 */
#include <math.h>

#include "emtraj_params.h"
#include "emtraj_trajectory.h"

#include "emtraj_ctrl_params.h"
#include "emtraj_sim_cli.h"
#include "emtraj_traj.h"
#ifdef EMTRAJ_SIM_ON_TARGET
#include "emtraj_move_params.h"
#include "emtraj_sim_moves.h"
#endif

/* The reference for the controller; a status < 0 (NaN time, bad table)
 * becomes a NaN reference, which the controller turns into a fault. */
static void gen_ref(void *ctx, emtraj_real t, emtraj_ref_t *out)
{
    const emtraj_traj_t *tr = (const emtraj_traj_t *)ctx;
    if (emtraj_traj_eval(tr, t, out) < 0)
        out->pos = (emtraj_real)NAN;
}


int main(int argc, char **argv)
{
    emtraj_sim_config_t cfg;
    emtraj_sim_cli_defaults(&cfg);
    emtraj_ctrl_config_from_params(&cfg.ctrl);
    /* the simulated plant: [plant] overrides, NaN = the [motor] value */
#if EMTRAJ_PLANT_HAS_INERTIA
    cfg.plant.inertia = (double)EMTRAJ_PLANT_INERTIA;
#endif
#if EMTRAJ_PLANT_HAS_VISCOUS_FRICTION
    cfg.plant.viscous_friction = (double)EMTRAJ_PLANT_VISCOUS_FRICTION;
#endif
#if EMTRAJ_PLANT_HAS_COULOMB_TORQUE
    cfg.plant.coulomb_torque = (double)EMTRAJ_PLANT_COULOMB_TORQUE;
#endif
#if EMTRAJ_PLANT_HAS_GRAVITY_TORQUE
    cfg.plant.gravity_torque = (double)EMTRAJ_PLANT_GRAVITY_TORQUE;
#endif
#if EMTRAJ_PLANT_HAS_RESISTANCE
    cfg.plant.resistance = (double)EMTRAJ_PLANT_RESISTANCE;
#endif
#if EMTRAJ_PLANT_HAS_TORQUE_CONSTANT
    cfg.plant.torque_constant = (double)EMTRAJ_PLANT_TORQUE_CONSTANT;
#endif
    cfg.plant.inductance = (double)EMTRAJ_PLANT_INDUCTANCE;
    cfg.plant.voltage_noise = (double)EMTRAJ_PLANT_VOLTAGE_NOISE;
    cfg.plant.current_noise = (double)EMTRAJ_PLANT_CURRENT_NOISE;
    cfg.plant.counts_per_rev = (uint32_t)EMTRAJ_ENCODER_COUNTS_PER_REV;
    cfg.substeps = (uint32_t)EMTRAJ_PLANT_SUBSTEPS;
    cfg.start_pos = (double)EMTRAJ_TRAJ_START;
    cfg.duration = (double)EMTRAJ_TRAJ_DURATION;
#ifdef EMTRAJ_SIM_ON_TARGET
    {
        static emtraj_move_t mv; /* the firmware's move command (static: it is large) */
        emtraj_sim_config_t planned = cfg;
        emtraj_sim_cli_opts_t opts;
        emtraj_plan_motor_t motor;
        emtraj_plan_limits_t limits;
        int rc;
        /* the [move] in double, as the target plans it */
        planned.start_pos = EMTRAJ_PLAN_MOVE_START;
#ifdef EMTRAJ_PLAN_MOVE_DURATION
        planned.duration = EMTRAJ_PLAN_MOVE_DURATION;
#endif
        rc = emtraj_sim_cli_parse(argc, argv, &planned, &opts);
        if (rc >= 0)
            return rc;
        if (opts.on_target) {
            emtraj_move_model_from_params(&motor, &limits);
            /* no generated move in the tables: the first plan's start is the encoder's */
            (void)emtraj_move_init(&mv, &motor, &limits, NULL, planned.ctrl.encoder_rad_per_count);
            return emtraj_sim_moves_main(&planned, &opts, &mv, EMTRAJ_PLAN_MOVE_END);
        }
    }
#endif
    return emtraj_sim_cli_main(argc, argv, &cfg, gen_ref, (void *)&emtraj_trajectory);
}
