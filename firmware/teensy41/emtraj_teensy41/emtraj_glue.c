/*
 * emtraj_glue.c - the C side of the Teensy sketch: the generated headers are C (static const
 * tables with designated initialisers), so they are compiled here, not in the .ino (C++).
 */
#include "emtraj_glue.h"

#include "emtraj_params.h"
#include "emtraj_trajectory.h"

#include "emtraj_ctrl_params.h"

void emtraj_glue_config(emtraj_ctrl_config_t *cfg) { emtraj_ctrl_config_from_params(cfg); }

int emtraj_glue_eval(emtraj_real t, emtraj_ref_t *out)
{
    int st = emtraj_traj_eval(&emtraj_trajectory, t, out);
    if (st < 0)
        out->pos = (emtraj_real)NAN; /* the controller faults on a bad clock or table */
    return st;
}

emtraj_real emtraj_glue_duration(void) { return EMTRAJ_TRAJ_DURATION; }
const char *emtraj_glue_planner(void) { return EMTRAJ_TRAJ_PLANNER; }
