/* emtraj_sim_moves.c - a sequence of moves planned on the target, in one run; see emtraj_sim_moves.h. */
#include "emtraj_sim_moves.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int emtraj_sim_parse_moves(const char *text, emtraj_sim_move_t *out, uint32_t cap, uint32_t *n)
{
    const char *p = text;
    *n = 0;
    while (*p) {
        char *end = NULL;
        double e, d;
        errno = 0;
        e = strtod(p, &end);
        if (end == p || *end != ':' || errno == ERANGE)
            goto bad;
        p = end + 1;
        d = strtod(p, &end);
        if (end == p || (*end != ',' && *end != '\0') || errno == ERANGE)
            goto bad;
        if (*n >= cap) {
            fprintf(stderr, "emtraj_sim: error: --moves holds at most %u moves\n", (unsigned)cap);
            return -1;
        }
        out[*n].end = e;
        out[*n].duration = d;
        (*n)++;
        p = (*end == ',') ? end + 1 : end;
        if (*end == ',' && *p == '\0')
            goto bad;
    }
    if (*n == 0)
        goto bad;
    return 0;
bad:
    fprintf(stderr, "emtraj_sim: error: --moves must be END:DURATION[,END:DURATION...] (rad:s), not '%s'\n", text);
    return -1;
}

static void print_plan(FILE *f, uint32_t i, const emtraj_move_t *mv, int st, double start, const emtraj_sim_move_t *m)
{
    const emtraj_plan_result_t *r = &mv->result;
    uint32_t k;
    fprintf(f, "plan %u status=%d plan_status=%d start=%.17g end=%.17g duration=%.17g tmin=%.17g "
               "energy_regen=%.17g energy_no_regen=%.17g n_arcs=%u fallback=%d planner=%s family=%s\n",
            (unsigned)i, st, mv->plan_status, start, m->end, m->duration, r->tmin, r->energy_regen,
            r->energy_no_regen, (unsigned)(st == EMTRAJ_MOVE_OK ? r->n_arcs : 0u), r->fallback, r->planner,
            r->family[0] ? r->family : "-");
    fprintf(f, "reason %u %s\n", (unsigned)i, mv->reason);
    if (st != EMTRAJ_MOVE_OK)
        return;
    for (k = 0; k < r->n_arcs; k++) {
        const emtraj_plan_arc_t *a = &mv->plan_arcs[k];
        fprintf(f, "arc %u %u kind=%u t0=%.17g tmid=%.17g duration=%.17g k=%.17g p=%.17g v=%.17g a=%.17g j=%.17g\n",
                (unsigned)i, (unsigned)k, (unsigned)a->kind, a->t0, a->tmid, a->duration, a->k, a->p, a->v, a->a,
                a->j);
    }
}

int emtraj_sim_run_moves(const emtraj_sim_config_t *cfg, emtraj_move_t *mv, int profile,
                         const emtraj_sim_move_t *moves, uint32_t n_moves, uint64_t seed, FILE *log,
                         FILE *plan_log, emtraj_sim_result_t *per_move, emtraj_sim_result_t *total,
                         uint32_t *refused)
{
    emtraj_sim_rig_t rig;
    emtraj_energy_t meter;
    const double T = (double)cfg->ctrl.period;
    double pos_prev = 0.0;
    emtraj_sim_sums_t all = {0.0, 0.0};
    uint64_t g = 0; /* ticks since the first move started */
    uint32_t i;
    int rc;

    memset(total, 0, sizeof *total);
    total->fault_time = -1.0;
    *refused = 0;
    if ((rc = emtraj_sim_rig_init(&rig, cfg, seed)) != 0)
        return rc;
    if (log)
        fputs(emtraj_sim_log_header(), log);

    for (i = 0; i < n_moves; i++) {
        emtraj_sim_result_t *res = &per_move[i];
        emtraj_sim_sums_t mine = {0.0, 0.0};
        const int last = (i + 1u == n_moves);
        const int64_t count0 = emtraj_plant_encoder_counts(&rig.plant);
        /* loop(): the encoder's position, as the sketch reads it */
        const double measured = rig.ctrl.cfg.encoder_origin + (double)count0 * rig.ctrl.cfg.encoder_rad_per_count;
        const double start = emtraj_move_position(mv, &rig.ctrl, measured);
        const double e0_regen = rig.plant.e_true_regen, e0_no_regen = rig.plant.e_true_no_regen;
        uint32_t n_ticks, k;
        int st;

        memset(res, 0, sizeof *res);
        res->fault_time = -1.0;
        if (!((moves[i].duration + cfg->hold) / T < 1e8)) {
            *refused = i;
            return -4;
        }
        st = emtraj_move_plan(mv, &rig.ctrl, measured, moves[i].end, moves[i].duration, profile);
        if (plan_log)
            print_plan(plan_log, i, mv, st, start, &moves[i]);
        if (st == EMTRAJ_MOVE_OK)
            st = emtraj_move_go(mv, &rig.ctrl, measured);
        if (st != EMTRAJ_MOVE_OK) {
            *refused = i;
            return -4;
        }
        emtraj_energy_init(&meter);
        n_ticks = (uint32_t)floor((moves[i].duration + cfg->hold) / T + 0.5);
        for (k = 0; k <= n_ticks; k++) {
            const double t = (double)g * T;
            const double pos = emtraj_plant_encoder_pos(&rig.plant);
            emtraj_ref_t r;
            double out, err, err_true, applied;

            if (k == n_ticks && !last)
                break; /* this tick is the next move's tick 0 */
            if (emtraj_traj_eval(emtraj_move_current(mv), emtraj_ctrl_ref_time(&rig.ctrl), &r) < 0)
                r.pos = (emtraj_real)NAN; /* the controller faults on a bad clock or table */
            out = emtraj_sim_rig_control(&rig, &r);
            if (emtraj_ctrl_state(&rig.ctrl) == EMTRAJ_STATE_FAULT) {
                if (res->fault_time < 0.0)
                    res->fault_time = t;
                if (total->fault_time < 0.0)
                    total->fault_time = t;
            }
            err = (double)r.pos - pos;
            err_true = (double)r.pos - rig.plant.theta;
            emtraj_sim_account(res, &mine, err, err_true, out, rig.ctrl.saturated);
            emtraj_sim_account(total, &all, err, err_true, out, rig.ctrl.saturated);
            if (log)
                emtraj_sim_rig_log(log, &rig, t, &r, pos, g ? (pos - pos_prev) / T : 0.0, out);
            pos_prev = pos;
            g++;
            if (k == n_ticks)
                break;
            applied = emtraj_sim_rig_advance(&rig, out, emtraj_ctrl_energy_window(&rig.ctrl), &meter);
            if (fabs(applied) > res->peak_voltage)
                res->peak_voltage = fabs(applied);
            if (fabs(applied) > total->peak_voltage)
                total->peak_voltage = fabs(applied);
        }
        res->e_regen = (double)emtraj_energy_regen(&meter);
        res->e_no_regen = (double)emtraj_energy_no_regen(&meter);
        res->time = (double)emtraj_energy_time(&meter);
        res->e_true_regen = rig.plant.e_true_regen - e0_regen;
        res->e_true_no_regen = rig.plant.e_true_no_regen - e0_no_regen;
        res->final_state = emtraj_ctrl_state(&rig.ctrl);
        res->fault = emtraj_ctrl_fault(&rig.ctrl);
        emtraj_sim_finish(res, &mine);
        total->e_regen += res->e_regen;
        total->e_no_regen += res->e_no_regen;
        total->time += res->time;
    }
    total->e_true_regen = rig.plant.e_true_regen;
    total->e_true_no_regen = rig.plant.e_true_no_regen;
    total->final_state = emtraj_ctrl_state(&rig.ctrl);
    total->fault = emtraj_ctrl_fault(&rig.ctrl);
    emtraj_sim_finish(total, &all);
    return 0;
}

int emtraj_sim_moves_main(emtraj_sim_config_t *cfg, const emtraj_sim_cli_opts_t *opts, emtraj_move_t *mv,
                          double end_default)
{
    static emtraj_sim_move_t moves[EMTRAJ_SIM_MAX_MOVES];
    static emtraj_sim_result_t per_move[EMTRAJ_SIM_MAX_MOVES];
    emtraj_sim_result_t total;
    uint32_t n = 1, refused = 0, i;
    unsigned long long r;
    emtraj_move_t init;

    if (!isnan(opts->plan_tau_a))
        mv->options.tau_a = opts->plan_tau_a; /* the trapezoid's ratio, [baseline] tau_a */
    init = *mv; /* each run starts from the same firmware state */

    if (opts->moves) {
        if (emtraj_sim_parse_moves(opts->moves, moves, EMTRAJ_SIM_MAX_MOVES, &n) != 0)
            return 2;
    } else {
        moves[0].end = end_default;
        moves[0].duration = cfg->duration;
    }
    if (!opts->quiet)
        emtraj_sim_cli_print_header(stdout, "run,seed,move,");
    for (r = 0; r < opts->runs; r++) {
        FILE *log = NULL, *plan_log = NULL;
        int rc;
        if (r == 0 && opts->log_path && !(log = fopen(opts->log_path, "w"))) {
            fprintf(stderr, "emtraj_sim: error: cannot write %s: %s\n", opts->log_path, strerror(errno));
            return 2;
        }
        if (r == 0 && opts->plan_log_path && !(plan_log = fopen(opts->plan_log_path, "w"))) {
            fprintf(stderr, "emtraj_sim: error: cannot write %s: %s\n", opts->plan_log_path, strerror(errno));
            if (log)
                fclose(log);
            return 2;
        }
        *mv = init;
        rc = emtraj_sim_run_moves(cfg, mv, opts->plan_profile, moves, n, (uint64_t)(opts->seed + r), log, plan_log,
                                  per_move, &total, &refused);
        if ((log && fclose(log) != 0) || (plan_log && fclose(plan_log) != 0)) {
            fprintf(stderr, "emtraj_sim: error: cannot write the logs\n");
            return 2;
        }
        if (rc == -4) {
            fprintf(stderr, "emtraj_sim: error: move %u (to %g rad in %g s) refused: %s\n", (unsigned)refused + 1u,
                    moves[refused].end, moves[refused].duration, mv->reason);
            return 2;
        }
        if (rc != 0) {
            emtraj_sim_cli_config_error(cfg, rc);
            return 2;
        }
        if (opts->quiet)
            continue;
        for (i = 0; i < n; i++) {
            printf("%llu,%llu,%u,", r, opts->seed + r, (unsigned)i);
            emtraj_sim_cli_print_row(stdout, &per_move[i]);
        }
        printf("%llu,%llu,all,", r, opts->seed + r);
        emtraj_sim_cli_print_row(stdout, &total);
    }
    return 0;
}
