/* emtraj_glue.h - see emtraj_glue.c. */
#ifndef EMTRAJ_GLUE_H
#define EMTRAJ_GLUE_H

#include "emtraj_ctrl.h"
#include "emtraj_energy.h"

#ifdef __cplusplus
extern "C" {
#endif

void emtraj_glue_config(emtraj_ctrl_config_t *cfg);     /* from gen/emtraj_params.h, encoder scale included */
int emtraj_glue_eval(emtraj_real t, emtraj_ref_t *out);  /* the generated trajectory at t */
emtraj_real emtraj_glue_duration(void);                 /* s, tf */
const char *emtraj_glue_planner(void);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_GLUE_H */
