/*
 * emtraj_move.h - the move command on the target: plan a minimum-energy move at run time with
 * firmware/plan, into a fixed-capacity arc table, and run it with the evaluator and the
 * controller of firmware/core (portable C99, no malloc, no globals, no Arduino headers).
 *
 * API
 * ---
 *   static emtraj_move_t mv;                           // the caller owns it (75 KB in float)
 *   emtraj_move_init(&mv, &motor, &limits, &emtraj_trajectory, rad_per_count);
 *                                                      // the generated move: the default at boot
 *   // in loop(), never in the 1 kHz tick:
 *   st = emtraj_move_plan(&mv, &ctrl, pos_measured, end, duration, EMTRAJ_PROFILE_DISSIPATIVE);
 *   if (st != EMTRAJ_MOVE_OK) puts(mv.reason);         // refused: nothing changed
 *   ...
 *   mask the tick; st = emtraj_move_go(&mv, &ctrl, pos_measured); unmask
 *   // the tick:
 *   emtraj_traj_eval(emtraj_move_current(&mv), emtraj_ctrl_ref_time(&ctrl), &ref);
 *
 * Planning.  emtraj_move_plan() plans the rest-to-rest move from the position the axis holds
 * now (emtraj_move_position(): the end of the active move while HOLDING, its start while ARMED,
 * the measured position when IDLE) to `end` in `duration`, with the model and limits given at
 * init (the generated emtraj_params.h on the Teensy: the identified model).  The planner
 * (emtraj_plan(), double precision) writes its arcs into the staging table plan_arcs; they are
 * then rounded into the build's emtraj_real arcs of the table the tick does not read (the
 * generator's rule: |x| below FLT_MIN is 0 in a float build) and that table's emtraj_traj_t is
 * filled (start and end state, the feed-forward coefficients of emtraj_traj.h).  The tick is
 * never touched: planning may take milliseconds (the dissipative planner) and runs in loop().
 *
 * Refusals (a status and a one-line reason in mv.reason; nothing is latched, the axis keeps
 * doing what it did; a refused plan drops the plan staged before it, and so does go's
 * EMTRAJ_MOVE_E_MOVED):
 *   EMTRAJ_MOVE_E_BUSY      the axis is moving (MOVING, STOPPING): plan and go only at rest;
 *   EMTRAJ_MOVE_E_FAULT     a fault is latched: reset first;
 *   EMTRAJ_MOVE_E_INPUT     end, duration or the profile is not a number or not meaningful,
 *                           or the start or end lies where the encoder's int32 count would
 *                           wrap (2^31 - 2^24 counts from its zero) or, in a float build,
 *                           beyond 2^23 counts of 0, where the float reference is coarser than
 *                           one count (12,868 rad at 4096 counts/rev);
 *   EMTRAJ_MOVE_E_PLAN      the planner refused (infeasible duration, out of range, no member,
 *                           the table's EMTRAJ_MOVE_MAX_ARCS exceeded, ...): plan_status holds
 *                           its EMTRAJ_PLAN_E_* code and the reason is the planner's; or the
 *                           planned table is not finite in the build's precision (a planner
 *                           fault, refused before the tick can read it);
 *   EMTRAJ_MOVE_E_NO_PLAN   go without a plan ready;
 *   EMTRAJ_MOVE_E_MOVED     go while the position the axis holds is no longer the plan's start
 *                           (the rotor moved by more than start_tolerance while IDLE).
 *
 * The swap.  emtraj_move_go() runs the staged plan: the table the tick evaluates becomes the
 * new one, and the controller goes ARMED -> MOVING through stop() + arm() + start() (from
 * IDLE, ARMED or HOLDING; the integrator and the derivative start afresh, as for every move).
 * The caller masks the tick around the call (it is a few stores), so the tick never sees a
 * table of one move with the clock of another: the swap happens only between moves, at rest.
 * emtraj_move_use_default() puts the generated move back (the sketch's `move` and `arm`).
 *
 * Memory: all of it is in emtraj_move_t, 75,248 bytes in a float build (80,000 in double):
 * the planner's workspace (EMTRAJ_PLAN_WORKSPACE_BYTES, 64,608), its double output table
 * (4,608), two emtraj_real tables (2 x 2,416) and the last result (760).  The call itself uses
 * the planner's stack, under 8 KB (6.8 KB at most in QEMU; docs/firmware.md, "Planning on the
 * controller").  No heap.  Re-entrant per object.
 */
#ifndef EMTRAJ_MOVE_H
#define EMTRAJ_MOVE_H

#include <stdint.h>

#include "emtraj_ctrl.h"
#include "emtraj_plan.h"
#include "emtraj_traj.h"

#ifdef __cplusplus
extern "C" {
#endif

#if EMTRAJ_PLAN_ABI_VERSION != 3
#error "emtraj_move.c is written for emtraj_plan.h's ABI 3 (the caller's workspace)"
#endif

/* Arcs a planned move may have: every plan of the paper's cases, the lab tests and the bench
 * problems has at most 13; only stiff axes (lambda tf in the hundreds) cut the optimal arc
 * into more pieces, and those are refused with EMTRAJ_PLAN_E_CAPACITY. */
#define EMTRAJ_MOVE_MAX_ARCS 64

/* emtraj_move_plan / emtraj_move_go status (0 is success). */
#define EMTRAJ_MOVE_OK 0
#define EMTRAJ_MOVE_E_BUSY 1    /* the axis is moving */
#define EMTRAJ_MOVE_E_FAULT 2   /* a fault is latched */
#define EMTRAJ_MOVE_E_INPUT 3   /* a bad argument */
#define EMTRAJ_MOVE_E_PLAN 4    /* the planner refused: plan_status, reason */
#define EMTRAJ_MOVE_E_NO_PLAN 5 /* go without a plan */
#define EMTRAJ_MOVE_E_MOVED 6   /* go from somewhere else than the plan's start */

/* Capacity of the reason, bytes with the NUL (the planner's reasons fit). */
#define EMTRAJ_MOVE_TEXT EMTRAJ_PLAN_TEXT

/* One table the tick may evaluate. */
typedef struct {
    emtraj_arc_t arcs[EMTRAJ_MOVE_MAX_ARCS]; /* the plan in the build's precision */
    emtraj_traj_t traj;                      /* coeffs mode over arcs */
    double start;                            /* rad, the move's start (double: exact) */
    double end;                              /* rad, the move's end */
} emtraj_move_table_t;

typedef struct {
    /* the model and limits the target plans with (set at init) */
    emtraj_plan_motor_t motor;
    emtraj_plan_limits_t limits;
    emtraj_plan_options_t options;
    double start_tolerance;            /* rad, go refuses a start further than this (>= 0) */
    /* the generated move, the default at boot */
    const emtraj_traj_t *boot;
    /* the planner's buffers */
    emtraj_plan_workspace_t workspace;
    emtraj_plan_arc_t plan_arcs[EMTRAJ_MOVE_MAX_ARCS]; /* its output, double */
    emtraj_plan_result_t result;       /* the last plan's result (energies, t_min, family) */
    /* the two tables: the tick evaluates `current`; a plan is written to the other one */
    emtraj_move_table_t tables[2];
    const emtraj_traj_t *current;      /* boot or &tables[i].traj */
    int active;                        /* index of the table in use, -1: the generated move */
    int staged;                        /* index of the table with a plan ready, -1: none */
    int profile;                       /* EMTRAJ_PROFILE_* of the staged plan */
    int plan_status;                   /* EMTRAJ_PLAN_* of the last plan */
    char reason[EMTRAJ_MOVE_TEXT];     /* why the last call was refused ("" after success) */
} emtraj_move_t;

/* The functions carry the precision in their symbol, as emtraj_traj.h's do: the tables hold
 * emtraj_arc_t of the build's precision. */
#define emtraj_move_init EMTRAJ_PRECISION_NAME(emtraj_move_init)
#define emtraj_move_plan EMTRAJ_PRECISION_NAME(emtraj_move_plan)
#define emtraj_move_go EMTRAJ_PRECISION_NAME(emtraj_move_go)

/* Set the model, the limits (INFINITY: no limit) and the default move (boot: the generated
 * trajectory; may be NULL: then nothing runs before the first plan).  The start tolerance is
 * two counts of encoder_rad_per_count (0: the default of 1e-3 rad).  Returns 0, or -1 for a
 * NULL pointer. */
int emtraj_move_init(emtraj_move_t *m, const emtraj_plan_motor_t *motor, const emtraj_plan_limits_t *limits,
                     const emtraj_traj_t *boot, double encoder_rad_per_count);

/* The position a new move starts from (rad): the end of the active move while HOLDING, its
 * start while ARMED, `measured` (the encoder's position) otherwise. */
double emtraj_move_position(const emtraj_move_t *m, const emtraj_ctrl_t *c, double measured);

/* Plan a move from emtraj_move_position() to `end` (rad) in `duration` (s) with `profile`
 * (EMTRAJ_PROFILE_*).  Runs in loop(), never in the tick; reads the controller's state only.
 * Returns EMTRAJ_MOVE_OK (the plan is staged; m->result has its energies) or a refusal. */
int emtraj_move_plan(emtraj_move_t *m, const emtraj_ctrl_t *c, double measured, double end, double duration,
                     int profile);

/* Run the staged plan (see the top: the swap).  Call it with the tick masked.  Returns
 * EMTRAJ_MOVE_OK (the controller is MOVING, or HOLDING for a zero-length duration) or a
 * refusal (nothing changed). */
int emtraj_move_go(emtraj_move_t *m, emtraj_ctrl_t *c, double measured);

/* The generated move again (for the `move`/`arm` commands); drops a staged plan.  Call it with
 * the tick masked, at rest.  Returns 0, or -1 if the axis is moving (nothing changed). */
int emtraj_move_use_default(emtraj_move_t *m, const emtraj_ctrl_t *c);

/* The trajectory the tick evaluates (never NULL once init has run with a boot move). */
static inline const emtraj_traj_t *emtraj_move_current(const emtraj_move_t *m) { return m->current; }

/* 1 when a plan is staged (go will run it). */
static inline int emtraj_move_ready(const emtraj_move_t *m) { return m->staged >= 0; }

/* The staged (or running) plan's table; NULL if none. */
const emtraj_move_table_t *emtraj_move_staged(const emtraj_move_t *m);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_MOVE_H */
