/*
 * emtraj_glue.c - the C side of the Teensy sketch: the generated headers are C (static const
 * tables with designated initialisers), so they are compiled here, not in the .ino (C++).
 * It also owns the move command (firmware/core/emtraj_move.h): the planner's model and limits
 * are the generated ones (emtraj_move_params.h), the generated move is the default at boot.
 */
#include "emtraj_glue.h"

#include "emtraj_params.h"
#include "emtraj_trajectory.h"

#include "emtraj_ctrl_params.h"
#include "emtraj_move.h"
#include "emtraj_move_params.h"

/* 75 KB: on a Teensy 4 in RAM2 (DMAMEM, uninitialised: emtraj_move_init() clears it), which
 * leaves the tightly coupled RAM1 to the code, the stack and the generated tables */
#if defined(__IMXRT1062__) && defined(__arm__)
#define EMTRAJ_GLUE_MOVE_ATTR __attribute__((section(".dmabuffers"), used))
#else
#define EMTRAJ_GLUE_MOVE_ATTR
#endif
static emtraj_move_t mover EMTRAJ_GLUE_MOVE_ATTR;

void emtraj_glue_config(emtraj_ctrl_config_t *cfg) { emtraj_ctrl_config_from_params(cfg); }

void emtraj_glue_move_init(double encoder_rad_per_count)
{
    emtraj_plan_motor_t motor;
    emtraj_plan_limits_t limits;
    emtraj_move_model_from_params(&motor, &limits);
    (void)emtraj_move_init(&mover, &motor, &limits, &emtraj_trajectory, encoder_rad_per_count);
}

int emtraj_glue_eval(emtraj_real t, emtraj_ref_t *out)
{
    int st = emtraj_traj_eval(emtraj_move_current(&mover), t, out);
    if (st < 0)
        out->pos = (emtraj_real)NAN; /* the controller faults on a bad clock or table */
    return st;
}

emtraj_real emtraj_glue_duration(void)
{
    const emtraj_traj_t *tr = emtraj_move_current(&mover);
    return tr ? tr->duration : EMTRAJ_TRAJ_DURATION;
}

const char *emtraj_glue_planner(void) { return EMTRAJ_TRAJ_PLANNER; }

int emtraj_glue_plan(const emtraj_ctrl_t *c, double measured, double end, double duration, int profile,
                     emtraj_glue_plan_t *out)
{
    int st;
    if (profile == EMTRAJ_GLUE_PROFILE_DRIVE)
        profile = EMTRAJ_DRIVE_REGENERATIVE ? EMTRAJ_PROFILE_REGENERATIVE : EMTRAJ_PROFILE_DISSIPATIVE;
    out->start = emtraj_move_position(&mover, c, measured);
    st = emtraj_move_plan(&mover, c, measured, end, duration, profile);
    out->ok = st == EMTRAJ_MOVE_OK;
    out->end = end;
    out->duration = duration;
    out->tmin = mover.result.tmin;
    out->energy_regen = mover.result.energy_regen;
    out->energy_no_regen = mover.result.energy_no_regen;
    out->n_arcs = out->ok ? (unsigned)mover.result.n_arcs : 0u;
    out->planner = mover.result.planner;
    out->family = mover.result.family;
    out->reason = mover.reason;
    return st;
}

int emtraj_glue_go(emtraj_ctrl_t *c, double measured, const char **reason)
{
    int st = emtraj_move_go(&mover, c, measured);
    *reason = mover.reason;
    return st;
}

int emtraj_glue_use_default(const emtraj_ctrl_t *c) { return emtraj_move_use_default(&mover, c); }
