/* emtraj_glue.h - see emtraj_glue.c. */
#ifndef EMTRAJ_GLUE_H
#define EMTRAJ_GLUE_H

#include "emtraj_ctrl.h"
#include "emtraj_energy.h"

#ifdef __cplusplus
extern "C" {
#endif

/* profile of emtraj_glue_plan (emtraj_plan.h's EMTRAJ_PROFILE_* codes; -1: the drive's optimum) */
#define EMTRAJ_GLUE_PROFILE_DRIVE (-1)
#define EMTRAJ_GLUE_PROFILE_REGEN 0
#define EMTRAJ_GLUE_PROFILE_DISSIP 1

/* One plan's outcome, for the reply (the texts live in the move command until the next plan). */
typedef struct {
    int ok;                /* 1: staged, `go` runs it */
    double start, end;     /* rad */
    double duration, tmin; /* s */
    double energy_regen;   /* J, the integral of P */
    double energy_no_regen; /* J, the integral of max(P, 0) */
    unsigned n_arcs;
    const char *planner, *family; /* "regenerative"/"dissipative", the structure family */
    const char *reason;    /* why it was refused (ok = 0) */
} emtraj_glue_plan_t;

void emtraj_glue_config(emtraj_ctrl_config_t *cfg);     /* from gen/emtraj_params.h, encoder scale included */
void emtraj_glue_move_init(double encoder_rad_per_count); /* the move command: the generated move first */
int emtraj_glue_eval(emtraj_real t, emtraj_ref_t *out);  /* the current move (generated or planned) at t */
emtraj_real emtraj_glue_duration(void);                 /* s, tf of the current move */
const char *emtraj_glue_planner(void);                  /* the generated move's planner */
/* `plan`: in loop(), never in the tick (emtraj_move_plan); `go` and `use_default` with the tick masked */
int emtraj_glue_plan(const emtraj_ctrl_t *c, double measured, double end, double duration, int profile,
                     emtraj_glue_plan_t *out);
int emtraj_glue_go(emtraj_ctrl_t *c, double measured, const char **reason);
int emtraj_glue_use_default(const emtraj_ctrl_t *c);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_GLUE_H */
