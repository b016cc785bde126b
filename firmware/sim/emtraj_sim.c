/* emtraj_sim.c - closed-loop runner; see emtraj_sim.h. */
#include "emtraj_sim.h"

#include <math.h>
#include <string.h>

static const char LOG_HEADER[] =
    "t,ref_pos,ref_vel,ref_acc,pos,vel,voltage,current,power,state,drive_ref,pos_true,vel_true,current_true\n";

const char *emtraj_sim_log_header(void) { return LOG_HEADER; }

int emtraj_sim_run(const emtraj_sim_config_t *cfg, emtraj_sim_ref_fn ref_fn, void *ctx, uint64_t seed,
                   FILE *log, emtraj_sim_result_t *res)
{
    emtraj_ctrl_t ctrl;
    emtraj_energy_t meter;
    emtraj_plant_t plant;
    emtraj_plant_params_t pp;
    emtraj_ctrl_config_t cc;
    const double T = (double)cfg->ctrl.period;
    double v_meas = 0.0, i_meas = 0.0, pos_prev = 0.0, sum2 = 0.0, sum2_true = 0.0;
    uint32_t n_ticks, k, s;

    memset(res, 0, sizeof *res);
    res->fault_time = -1.0;
    if (cfg->substeps < 1u || !isfinite(cfg->duration) || cfg->duration < 0.0 || !isfinite(cfg->hold)
        || cfg->hold < 0.0 || !isfinite(cfg->start_pos) || !((cfg->duration + cfg->hold) / T < 1e8))
        return -3;
    pp = cfg->plant;
    pp.dt = T / (double)cfg->substeps;
    /* the controller reads the plant's encoder counts, as on the Teensy, and meters the
     * window [0, tf + hold] */
    cc = cfg->ctrl;
    cc.energy_hold = (emtraj_real)cfg->hold;
    cc.encoder_origin = cfg->start_pos;
    if (pp.counts_per_rev > 0u)
        cc.encoder_rad_per_count = 6.283185307179586 / (double)pp.counts_per_rev;
    if (emtraj_ctrl_init(&ctrl, &cc) != 0)
        return -1;
    if (emtraj_plant_init(&plant, &pp, cfg->start_pos, seed) != 0)
        return -2;
    emtraj_energy_init(&meter);
    if (emtraj_ctrl_arm(&ctrl, (emtraj_real)cfg->duration) != 0 || emtraj_ctrl_start(&ctrl) != 0)
        return -3;

    n_ticks = (uint32_t)floor((cfg->duration + cfg->hold) / T + 0.5);
    emtraj_plant_measure(&plant, &v_meas, &i_meas);
    if (log)
        fputs(LOG_HEADER, log);
    for (k = 0; k <= n_ticks; k++) {
        const double t = (double)k * T;
        const double pos = emtraj_plant_encoder_pos(&plant);
        const int64_t count = emtraj_plant_encoder_counts(&plant);
        emtraj_ref_t r;
        double out, err, err_true;
        emtraj_state_t st;
        int metering;

        ref_fn(ctx, emtraj_ctrl_ref_time(&ctrl), &r);
        if (count > INT32_MAX || count < INT32_MIN)
            out = (double)emtraj_ctrl_step(&ctrl, &r, (emtraj_real)NAN); /* beyond a 32-bit decoder: fault */
        else
            out = (double)emtraj_ctrl_step_counts(&ctrl, &r, (int32_t)count);
        st = emtraj_ctrl_state(&ctrl);
        if (st == EMTRAJ_STATE_FAULT && res->fault_time < 0.0)
            res->fault_time = t;

        err = (double)r.pos - pos;
        err_true = (double)r.pos - plant.theta;
        sum2 += err * err;
        sum2_true += err_true * err_true;
        if (fabs(err) > res->max_err)
            res->max_err = fabs(err);
        if (fabs(err_true) > res->max_err_true)
            res->max_err_true = fabs(err_true);
        res->final_err = err_true;
        if (fabs(out) > res->peak_drive_ref)
            res->peak_drive_ref = fabs(out);
        if (ctrl.saturated)
            res->saturated_ticks++;
        if (log)
            fprintf(log, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%.9g,%.9g,%.9g,%.9g\n", t,
                    (double)r.pos, (double)r.vel, (double)r.acc, pos, k ? (pos - pos_prev) / T : 0.0, v_meas,
                    i_meas, v_meas * i_meas, (int)st, out, plant.theta, plant.omega, plant.current);
        pos_prev = pos;
        res->ticks++;
        if (k == n_ticks)
            break;

        metering = emtraj_ctrl_energy_window(&ctrl); /* the interval [t_k, t_k+1] */
        emtraj_plant_set_reference(&plant, out);
        if (fabs(plant.voltage) > res->peak_voltage)
            res->peak_voltage = fabs(plant.voltage);
        for (s = 0; s < cfg->substeps; s++) {
            emtraj_plant_step(&plant);
            emtraj_plant_measure(&plant, &v_meas, &i_meas);
            if (metering)
                emtraj_energy_add(&meter, (emtraj_real)v_meas, (emtraj_real)i_meas, (emtraj_real)pp.dt);
        }
    }
    res->e_regen = (double)emtraj_energy_regen(&meter);
    res->e_no_regen = (double)emtraj_energy_no_regen(&meter);
    res->time = (double)emtraj_energy_time(&meter);
    res->e_true_regen = plant.e_true_regen;
    res->e_true_no_regen = plant.e_true_no_regen;
    res->rms_err = sqrt(sum2 / (double)res->ticks);
    res->rms_err_true = sqrt(sum2_true / (double)res->ticks);
    res->final_state = emtraj_ctrl_state(&ctrl);
    res->fault = emtraj_ctrl_fault(&ctrl);
    return 0;
}
