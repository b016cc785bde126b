/*
 * plan_stub.c - an emtraj_plan() that plans nothing, linked instead of the engine into
 * build/baseline.elf (`make size`): the difference between harness.elf and baseline.elf is
 * what the engine and the libm functions it calls add to the image.
 */
#include "emtraj_plan.h"

int emtraj_plan(const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                const emtraj_plan_move_t *move, int profile, const emtraj_plan_options_t *opt,
                emtraj_plan_workspace_t *ws,
                emtraj_plan_arc_t *arcs, uint32_t capacity, emtraj_plan_result_t *res)
{
    (void)motor, (void)limits, (void)move, (void)profile, (void)opt, (void)ws, (void)arcs,
        (void)capacity;
    res->status = EMTRAJ_PLAN_E_UNSUPPORTED;
    return res->status;
}

/* the on-target baseline (`make ontarget-size`): the move command sets the default options */
void emtraj_plan_default_options(emtraj_plan_options_t *opt) { opt->tau_a = 0.2; }
