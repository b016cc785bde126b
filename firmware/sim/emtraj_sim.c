/* emtraj_sim.c - closed-loop runner; see emtraj_sim.h. */
#include "emtraj_sim.h"

#include <math.h>
#include <string.h>

static const char LOG_HEADER[] =
    "t,ref_pos,ref_vel,ref_acc,pos,vel,voltage,current,power,state,drive_ref,pos_true,vel_true,current_true\n";

const char *emtraj_sim_log_header(void) { return LOG_HEADER; }

int emtraj_sim_rig_init(emtraj_sim_rig_t *rig, const emtraj_sim_config_t *cfg, uint64_t seed)
{
    emtraj_plant_params_t pp;
    emtraj_ctrl_config_t cc;

    if (cfg->substeps < 1u || !isfinite(cfg->hold) || cfg->hold < 0.0 || !isfinite(cfg->start_pos))
        return -3;
    pp = cfg->plant;
    pp.dt = (double)cfg->ctrl.period / (double)cfg->substeps;
    /* the controller reads the plant's encoder counts, as on the Teensy, and meters the
     * window [0, tf + hold] */
    cc = cfg->ctrl;
    cc.energy_hold = (emtraj_real)cfg->hold;
    cc.encoder_origin = cfg->start_pos;
    if (pp.counts_per_rev > 0u)
        cc.encoder_rad_per_count = 6.283185307179586 / (double)pp.counts_per_rev;
    if (emtraj_ctrl_init(&rig->ctrl, &cc) != 0)
        return -1;
    if (emtraj_plant_init(&rig->plant, &pp, cfg->start_pos, seed) != 0)
        return -2;
    rig->dt = pp.dt;
    rig->substeps = cfg->substeps;
    emtraj_plant_measure(&rig->plant, &rig->v_meas, &rig->i_meas);
    return 0;
}

double emtraj_sim_rig_control(emtraj_sim_rig_t *rig, const emtraj_ref_t *r)
{
    const int64_t count = emtraj_plant_encoder_counts(&rig->plant);
    if (count > INT32_MAX || count < INT32_MIN)
        return (double)emtraj_ctrl_step(&rig->ctrl, r, (emtraj_real)NAN); /* beyond a 32-bit decoder: fault */
    return (double)emtraj_ctrl_step_counts(&rig->ctrl, r, (int32_t)count);
}

void emtraj_sim_rig_log(FILE *log, const emtraj_sim_rig_t *rig, double t, const emtraj_ref_t *r, double pos,
                        double vel, double out)
{
    const emtraj_plant_t *pl = &rig->plant;
    fprintf(log, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%.9g,%.9g,%.9g,%.9g\n", t, (double)r->pos,
            (double)r->vel, (double)r->acc, pos, vel, rig->v_meas, rig->i_meas, rig->v_meas * rig->i_meas,
            (int)emtraj_ctrl_state(&rig->ctrl), out, pl->theta, pl->omega, pl->current);
}

double emtraj_sim_rig_advance(emtraj_sim_rig_t *rig, double out, int metering, emtraj_energy_t *meter)
{
    uint32_t s;
    double applied;
    emtraj_plant_set_reference(&rig->plant, out);
    applied = rig->plant.voltage;
    for (s = 0; s < rig->substeps; s++) {
        emtraj_plant_step(&rig->plant);
        emtraj_plant_measure(&rig->plant, &rig->v_meas, &rig->i_meas);
        if (metering)
            emtraj_energy_add(meter, (emtraj_real)rig->v_meas, (emtraj_real)rig->i_meas, (emtraj_real)rig->dt);
    }
    return applied;
}

void emtraj_sim_account(emtraj_sim_result_t *res, emtraj_sim_sums_t *s, double err, double err_true, double out,
                        int saturated)
{
    s->sum2 += err * err;
    s->sum2_true += err_true * err_true;
    if (fabs(err) > res->max_err)
        res->max_err = fabs(err);
    if (fabs(err_true) > res->max_err_true)
        res->max_err_true = fabs(err_true);
    res->final_err = err_true;
    if (fabs(out) > res->peak_drive_ref)
        res->peak_drive_ref = fabs(out);
    if (saturated)
        res->saturated_ticks++;
    res->ticks++;
}

void emtraj_sim_finish(emtraj_sim_result_t *res, const emtraj_sim_sums_t *s)
{
    if (res->ticks) {
        res->rms_err = sqrt(s->sum2 / (double)res->ticks);
        res->rms_err_true = sqrt(s->sum2_true / (double)res->ticks);
    }
}

int emtraj_sim_run(const emtraj_sim_config_t *cfg, emtraj_sim_ref_fn ref_fn, void *ctx, uint64_t seed,
                   FILE *log, emtraj_sim_result_t *res)
{
    emtraj_sim_rig_t rig;
    emtraj_energy_t meter;
    emtraj_sim_sums_t sums = {0.0, 0.0};
    const double T = (double)cfg->ctrl.period;
    double pos_prev = 0.0;
    uint32_t n_ticks, k;
    int rc;

    memset(res, 0, sizeof *res);
    res->fault_time = -1.0;
    if (!isfinite(cfg->duration) || cfg->duration < 0.0 || !((cfg->duration + cfg->hold) / T < 1e8))
        return -3;
    if ((rc = emtraj_sim_rig_init(&rig, cfg, seed)) != 0)
        return rc;
    emtraj_energy_init(&meter);
    if (emtraj_ctrl_arm(&rig.ctrl, (emtraj_real)cfg->duration) != 0 || emtraj_ctrl_start(&rig.ctrl) != 0)
        return -3;
    n_ticks = (uint32_t)floor((cfg->duration + cfg->hold) / T + 0.5);
    if (log)
        fputs(LOG_HEADER, log);
    for (k = 0; k <= n_ticks; k++) {
        const double t = (double)k * T;
        const double pos = emtraj_plant_encoder_pos(&rig.plant);
        emtraj_ref_t r;
        double out, applied;
        int metering;

        ref_fn(ctx, emtraj_ctrl_ref_time(&rig.ctrl), &r);
        out = emtraj_sim_rig_control(&rig, &r);
        if (emtraj_ctrl_state(&rig.ctrl) == EMTRAJ_STATE_FAULT && res->fault_time < 0.0)
            res->fault_time = t;
        emtraj_sim_account(res, &sums, (double)r.pos - pos, (double)r.pos - rig.plant.theta, out,
                           rig.ctrl.saturated);
        if (log)
            emtraj_sim_rig_log(log, &rig, t, &r, pos, k ? (pos - pos_prev) / T : 0.0, out);
        pos_prev = pos;
        if (k == n_ticks)
            break;

        metering = emtraj_ctrl_energy_window(&rig.ctrl); /* the interval [t_k, t_k+1] */
        applied = emtraj_sim_rig_advance(&rig, out, metering, &meter);
        if (fabs(applied) > res->peak_voltage)
            res->peak_voltage = fabs(applied);
    }
    res->e_regen = (double)emtraj_energy_regen(&meter);
    res->e_no_regen = (double)emtraj_energy_no_regen(&meter);
    res->time = (double)emtraj_energy_time(&meter);
    res->e_true_regen = rig.plant.e_true_regen;
    res->e_true_no_regen = rig.plant.e_true_no_regen;
    emtraj_sim_finish(res, &sums);
    res->final_state = emtraj_ctrl_state(&rig.ctrl);
    res->fault = emtraj_ctrl_fault(&rig.ctrl);
    return 0;
}
