/* emtraj_glue.h - see emtraj_glue.c. */
#ifndef EMTRAJ_GLUE_H
#define EMTRAJ_GLUE_H

#include "emtraj_ctrl.h"
#include "emtraj_energy.h"

#ifdef __cplusplus
extern "C" {
#endif

void emtraj_glue_config(emtraj_ctrl_config_t *cfg);     /* from gen/emtraj_params.h */
int emtraj_glue_eval(emtraj_real t, emtraj_ref_t *out);  /* the generated trajectory at t */
emtraj_real emtraj_glue_duration(void);                 /* s, tf */
emtraj_real emtraj_glue_start(void);                    /* rad, the move's start */
emtraj_real emtraj_glue_rad_per_count(void);            /* rad per encoder count */
const char *emtraj_glue_planner(void);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_GLUE_H */
