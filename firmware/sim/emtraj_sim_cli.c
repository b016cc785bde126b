/* emtraj_sim_cli.c - command line of the native simulator; see emtraj_sim_cli.h. */
#include "emtraj_sim_cli.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

enum { K_REAL, K_DOUBLE, K_U32 };

typedef struct {
    const char *name;
    int kind;
    size_t offset; /* into emtraj_sim_config_t */
    const char *help;
} option_t;

#define OFF(field) offsetof(emtraj_sim_config_t, field)
static const option_t OPTIONS[] = {
    {"period", K_REAL, OFF(ctrl.period), "s, control tick"},
    {"kp", K_REAL, OFF(ctrl.kp), "V/rad"},
    {"ki", K_REAL, OFF(ctrl.ki), "V/(rad s)"},
    {"kd", K_REAL, OFF(ctrl.kd), "V s/rad"},
    {"derivative_cutoff", K_REAL, OFF(ctrl.derivative_cutoff), "Hz"},
    {"integral_limit", K_REAL, OFF(ctrl.integral_limit), "V"},
    {"output_delay", K_REAL, OFF(ctrl.output_delay), "s"},
    {"inertia", K_REAL, OFF(ctrl.inertia), "I, kg m^2 (feed-forward model)"},
    {"viscous_friction", K_REAL, OFF(ctrl.viscous_friction), "F, N m s/rad"},
    {"constant_torque", K_REAL, OFF(ctrl.constant_torque), "C, N m"},
    {"gravity_torque", K_REAL, OFF(ctrl.gravity_torque), "G, N m"},
    {"resistance", K_REAL, OFF(ctrl.resistance), "Ra, ohm"},
    {"torque_constant", K_REAL, OFF(ctrl.torque_constant), "kt, N m/A"},
    {"drive_gain", K_REAL, OFF(ctrl.drive_gain), "Gv"},
    {"reference_limit", K_REAL, OFF(ctrl.reference_limit), "V"},
    {"supply_voltage", K_REAL, OFF(ctrl.supply_voltage), "V"},
    {"following_error_limit", K_REAL, OFF(ctrl.following_error_limit), "rad"},
    {"max_encoder_step", K_REAL, OFF(ctrl.max_encoder_step), "rad per tick"},
    {"stop_deceleration", K_REAL, OFF(ctrl.stop_deceleration), "rad/s^2, ramp of a controlled stop"},
    {"coulomb_deadband", K_REAL, OFF(ctrl.coulomb_deadband), "rad/s, linear zone of the Coulomb feed-forward"},
    {"plant_inertia", K_DOUBLE, OFF(plant.inertia), "kg m^2 (nan: the model's)"},
    {"plant_viscous_friction", K_DOUBLE, OFF(plant.viscous_friction), "N m s/rad"},
    {"plant_coulomb_torque", K_DOUBLE, OFF(plant.coulomb_torque), "N m (nan: C - G)"},
    {"plant_gravity_torque", K_DOUBLE, OFF(plant.gravity_torque), "N m"},
    {"plant_resistance", K_DOUBLE, OFF(plant.resistance), "ohm"},
    {"plant_torque_constant", K_DOUBLE, OFF(plant.torque_constant), "N m/A"},
    {"plant_drive_gain", K_DOUBLE, OFF(plant.drive_gain), "Gv of the real drive"},
    {"inductance", K_DOUBLE, OFF(plant.inductance), "La, H"},
    {"reference_lsb", K_DOUBLE, OFF(plant.reference_lsb), "V, DAC resolution of the drive reference (0: ideal)"},
    {"voltage_noise", K_DOUBLE, OFF(plant.voltage_noise), "V"},
    {"current_noise", K_DOUBLE, OFF(plant.current_noise), "A"},
    {"counts_per_rev", K_U32, OFF(plant.counts_per_rev), "encoder counts per revolution"},
    {"substeps", K_U32, OFF(substeps), "plant sub-steps per tick"},
    {"start_pos", K_DOUBLE, OFF(start_pos), "rad"},
    {"duration", K_DOUBLE, OFF(duration), "s, tf"},
    {"hold", K_DOUBLE, OFF(hold), "s simulated after tf"},
};
#define N_OPTIONS (sizeof OPTIONS / sizeof OPTIONS[0])

void emtraj_sim_cli_defaults(emtraj_sim_config_t *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    emtraj_ctrl_default_config(&cfg->ctrl);
    cfg->ctrl.drive_gain = EMTRAJ_R(2.4);
    cfg->plant.inertia = NAN;
    cfg->plant.viscous_friction = NAN;
    cfg->plant.coulomb_torque = NAN;
    cfg->plant.gravity_torque = NAN;
    cfg->plant.resistance = NAN;
    cfg->plant.torque_constant = NAN;
    cfg->plant.drive_gain = NAN;
    cfg->plant.inductance = 1e-3;
    cfg->plant.voltage_noise = 0.02;
    cfg->plant.current_noise = 2e-4;
    cfg->plant.counts_per_rev = 4096u;
    cfg->substeps = 10u;
    cfg->hold = 0.1;
}

static double get(const emtraj_sim_config_t *cfg, const option_t *o)
{
    const char *base = (const char *)cfg + o->offset;
    switch (o->kind) {
    case K_REAL: return (double)*(const emtraj_real *)(const void *)base;
    case K_DOUBLE: return *(const double *)(const void *)base;
    default: return (double)*(const uint32_t *)(const void *)base;
    }
}

static int set(emtraj_sim_config_t *cfg, const option_t *o, const char *text)
{
    char *end = NULL;
    char *base = (char *)cfg + o->offset;
    double x;
    errno = 0;
    x = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE)
        return -1;
    switch (o->kind) {
    case K_REAL: *(emtraj_real *)(void *)base = (emtraj_real)x; break;
    case K_DOUBLE: *(double *)(void *)base = x; break;
    default:
        if (!(x >= 1.0 && x <= 4294967295.0) || x != floor(x))
            return -1;
        *(uint32_t *)(void *)base = (uint32_t)x;
    }
    return 0;
}

static void usage(FILE *f, const emtraj_sim_config_t *cfg)
{
    size_t k;
    fprintf(f, "usage: emtraj_sim [--NAME VALUE ...] [--runs N] [--seed S] [--log FILE] [--quiet]\n"
               "                  [--on-target [--moves END:DURATION,...] [--plan_profile 0-3] [--plan_tau_a X]\n"
               "                   [--plan_log FILE]]\n");
    for (k = 0; k < N_OPTIONS; k++)
        fprintf(f, "  --%-24s %-14.9g %s\n", OPTIONS[k].name, get(cfg, &OPTIONS[k]), OPTIONS[k].help);
}

static int parse_u64(const char *text, unsigned long long *out)
{
    char *end = NULL;
    errno = 0;
    if (text[0] == '-')
        return -1;
    *out = strtoull(text, &end, 0);
    return (end == text || *end != '\0' || errno == ERANGE) ? -1 : 0;
}

static void resolve_plant(emtraj_sim_config_t *cfg)
{
    emtraj_plant_params_t *p = &cfg->plant;
    const emtraj_ctrl_config_t *c = &cfg->ctrl;
    if (isnan(p->inertia)) p->inertia = (double)c->inertia;
    if (isnan(p->viscous_friction)) p->viscous_friction = (double)c->viscous_friction;
    if (isnan(p->gravity_torque)) p->gravity_torque = (double)c->gravity_torque;
    if (isnan(p->coulomb_torque)) p->coulomb_torque = (double)c->constant_torque - (double)c->gravity_torque;
    if (isnan(p->resistance)) p->resistance = (double)c->resistance;
    if (isnan(p->torque_constant)) p->torque_constant = (double)c->torque_constant;
    if (isnan(p->drive_gain)) p->drive_gain = (double)c->drive_gain;
    p->supply_voltage = (double)c->supply_voltage;
}

int emtraj_sim_cli_parse(int argc, char **argv, emtraj_sim_config_t *cfg, emtraj_sim_cli_opts_t *opts)
{
    int i;
    memset(opts, 0, sizeof *opts);
    opts->runs = 1;
    opts->seed = 1;
    opts->plan_tau_a = NAN;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        size_t k;
        int found = 0;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout, cfg);
            return 0;
        }
        if (!strcmp(a, "--quiet")) {
            opts->quiet = 1;
            continue;
        }
        if (!strcmp(a, "--on-target")) {
            opts->on_target = 1;
            continue;
        }
        if (strncmp(a, "--", 2) != 0 || i + 1 >= argc) {
            fprintf(stderr, "emtraj_sim: error: unexpected argument '%s' (try --help)\n", a);
            return 2;
        }
        if (!strcmp(a, "--runs")) {
            if (parse_u64(argv[++i], &opts->runs) || opts->runs < 1 || opts->runs > 1000000) {
                fprintf(stderr, "emtraj_sim: error: --runs must be an integer in [1, 1e6], not '%s'\n", argv[i]);
                return 2;
            }
            continue;
        }
        if (!strcmp(a, "--seed")) {
            if (parse_u64(argv[++i], &opts->seed)) {
                fprintf(stderr, "emtraj_sim: error: --seed must be a non-negative integer, not '%s'\n", argv[i]);
                return 2;
            }
            continue;
        }
        if (!strcmp(a, "--log")) {
            opts->log_path = argv[++i];
            continue;
        }
        if (!strcmp(a, "--moves")) {
            opts->moves = argv[++i];
            continue;
        }
        if (!strcmp(a, "--plan_log")) {
            opts->plan_log_path = argv[++i];
            continue;
        }
        if (!strcmp(a, "--plan_tau_a")) {
            char *end = NULL;
            opts->plan_tau_a = strtod(argv[++i], &end);
            if (end == argv[i] || *end != '\0' || !(opts->plan_tau_a > 0.0 && opts->plan_tau_a <= 0.5)) {
                fprintf(stderr, "emtraj_sim: error: --plan_tau_a must be in (0, 0.5], not '%s'\n", argv[i]);
                return 2;
            }
            continue;
        }
        if (!strcmp(a, "--plan_profile")) {
            unsigned long long p;
            if (parse_u64(argv[++i], &p) || p > 3u) {
                fprintf(stderr, "emtraj_sim: error: --plan_profile must be 0-3, not '%s'\n", argv[i]);
                return 2;
            }
            opts->plan_profile = (int)p;
            continue;
        }
        for (k = 0; k < N_OPTIONS; k++) {
            if (!strcmp(a + 2, OPTIONS[k].name)) {
                found = 1;
                if (set(cfg, &OPTIONS[k], argv[i + 1])) {
                    fprintf(stderr, "emtraj_sim: error: --%s needs a number, not '%s'\n", OPTIONS[k].name,
                            argv[i + 1]);
                    return 2;
                }
                i++;
                break;
            }
        }
        if (!found) {
            fprintf(stderr, "emtraj_sim: error: unknown option '%s' (try --help)\n", a);
            return 2;
        }
    }
    if ((opts->moves || opts->plan_log_path) && !opts->on_target) {
        fprintf(stderr, "emtraj_sim: error: --moves and --plan_log plan on the target: add --on-target\n");
        return 2;
    }
    resolve_plant(cfg);
    return -1;
}

void emtraj_sim_cli_print_header(FILE *f, const char *first_columns)
{
    fprintf(f, "%se_regen,e_no_regen,e_true_regen,e_true_no_regen,rms_err,max_err,rms_err_true,"
               "max_err_true,final_err,peak_drive_ref,peak_voltage,saturated_ticks,ticks,final_state,fault,"
               "fault_time\n", first_columns);
}

void emtraj_sim_cli_config_error(const emtraj_sim_config_t *cfg, int rc)
{
    fprintf(stderr, "emtraj_sim: error: invalid %s configuration (code %d)\n",
            rc == -1 ? "controller" : (rc == -2 ? "plant" : "run"),
            rc == -1 ? emtraj_ctrl_check_config(&cfg->ctrl) : rc);
}

void emtraj_sim_cli_print_row(FILE *f, const emtraj_sim_result_t *res)
{
    fprintf(f, "%.12g,%.12g,%.12g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%u,%u,%s,%s,%.9g\n", res->e_regen,
            res->e_no_regen, res->e_true_regen, res->e_true_no_regen, res->rms_err, res->max_err, res->rms_err_true,
            res->max_err_true, res->final_err, res->peak_drive_ref, res->peak_voltage,
            (unsigned)res->saturated_ticks, (unsigned)res->ticks, emtraj_state_name(res->final_state),
            emtraj_fault_name(res->fault), res->fault_time);
}

int emtraj_sim_cli_main(int argc, char **argv, emtraj_sim_config_t *cfg, emtraj_sim_ref_fn ref, void *ctx)
{
    emtraj_sim_cli_opts_t o;
    unsigned long long r;
    int rc = emtraj_sim_cli_parse(argc, argv, cfg, &o);
    if (rc >= 0)
        return rc;
    if (o.on_target) {
        fprintf(stderr, "emtraj_sim: error: this simulator runs a generated move: --on-target needs the build "
                        "with the planner (emtraj sim --on-target)\n");
        return 2;
    }
    if (!o.quiet)
        emtraj_sim_cli_print_header(stdout, "run,seed,");
    for (r = 0; r < o.runs; r++) {
        emtraj_sim_result_t res;
        FILE *log = NULL;
        if (r == 0 && o.log_path) {
            log = fopen(o.log_path, "w");
            if (!log) {
                fprintf(stderr, "emtraj_sim: error: cannot write %s: %s\n", o.log_path, strerror(errno));
                return 2;
            }
        }
        rc = emtraj_sim_run(cfg, ref, ctx, (uint64_t)(o.seed + r), log, &res);
        if (log && fclose(log) != 0) {
            fprintf(stderr, "emtraj_sim: error: cannot write %s\n", o.log_path);
            return 2;
        }
        if (rc != 0) {
            emtraj_sim_cli_config_error(cfg, rc);
            return 2;
        }
        if (!o.quiet) {
            printf("%llu,%llu,", r, o.seed + r);
            emtraj_sim_cli_print_row(stdout, &res);
        }
    }
    return 0;
}
