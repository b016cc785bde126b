/*
 * emtraj_sim_moves.h - the closed loop with planning on the target: each move of a sequence is
 * planned by the simulated firmware (firmware/core/emtraj_move.h, firmware/plan) while the axis
 * holds, then run, one after another in one simulation (`emtraj sim --on-target [--moves]`).
 *
 * Timeline (T = controller period): the first move is planned from the encoder position at
 * t = 0 (the plant starts at start_pos, the encoder's origin), then emtraj_move_go() arms and
 * starts it; ticks k = 0 .. N_i - 1 of move i, N_i = round((tf_i + hold) / T), run as in
 * emtraj_sim_run() (emtraj_sim.h); at the tick where move i's hold ends, "loop()" plans
 * move i + 1 from the position the axis holds (the end of move i) and swaps it in, and that
 * tick is tick 0 of move i + 1.  The last move also runs its tick N (as emtraj_sim_run does),
 * so a sequence of one move is the same run as emtraj_sim_run() of the same table.  Each
 * move's energy window is its own [0, tf_i + hold] (the meter restarts at go); the plant's
 * exact energies are split at the same ticks.  The log's t is the time since the first move
 * started.
 */
#ifndef EMTRAJ_SIM_MOVES_H
#define EMTRAJ_SIM_MOVES_H

#include <stdint.h>
#include <stdio.h>

#include "emtraj_move.h"
#include "emtraj_sim.h"
#include "emtraj_sim_cli.h"

#ifdef __cplusplus
extern "C" {
#endif

#define EMTRAJ_SIM_MAX_MOVES 64 /* moves in one --moves sequence */

typedef struct {
    double end;      /* rad */
    double duration; /* s */
} emtraj_sim_move_t;

/* "END:DURATION,END:DURATION,..." into out (at most cap); 0, or -1 with a message on stderr. */
int emtraj_sim_parse_moves(const char *text, emtraj_sim_move_t *out, uint32_t cap, uint32_t *n);

/* Run the sequence once.  mv is initialised (model, limits) by the caller; per_move[i] gets
 * move i's result (ticks, window energies, tracking), total the whole run's.  log and
 * plan_log may be NULL; plan_log gets one "plan" line per move and one "arc" line per arc
 * (%.17g, the planner's double arcs).  Returns 0, -1/-2/-3 for an invalid config (as
 * emtraj_sim_run), or -4 when move *refused was refused (mv->reason says why; the runs before
 * it are in per_move). */
int emtraj_sim_run_moves(const emtraj_sim_config_t *cfg, emtraj_move_t *mv, int profile,
                         const emtraj_sim_move_t *moves, uint32_t n_moves, uint64_t seed, FILE *log,
                         FILE *plan_log, emtraj_sim_result_t *per_move, emtraj_sim_result_t *total,
                         uint32_t *refused);

/* The command line of the on-target simulator (sim_main.c): opts from emtraj_sim_cli_parse();
 * without --moves the sequence is the one move to cfg->duration's [move] end (end_default).
 * Prints the summary: one row per run and move ("run,seed,move,..." with move "all" for the
 * run's total).  Exit status 0, or 2 with one line on stderr (a refused plan: its reason). */
int emtraj_sim_moves_main(emtraj_sim_config_t *cfg, const emtraj_sim_cli_opts_t *opts, emtraj_move_t *mv,
                          double end_default);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_SIM_MOVES_H */
