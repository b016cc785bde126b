/*
 * sim_table.c - test harness: the closed loop of emtraj_sim_cli against a
 * reference read from a CSV table (t,pos,vel,acc,jerk at the control period,
 * as `emtraj plan --csv FILE --dt 0.001` writes it).  It lets the tests run
 * planned profiles through firmware/core and the plant without the generated
 * trajectory headers.  The table must be sampled at exactly the controller
 * period: the tick k reads row k (t = k T), past the end the last row.
 *
 *   sim_table TABLE.csv [emtraj_sim options]
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "emtraj_sim_cli.h"

typedef struct {
    double *rows; /* n x 5 */
    size_t n;
    double dt;
} table_t;

static void table_ref(void *ctx, emtraj_real t, emtraj_ref_t *out)
{
    const table_t *tb = (const table_t *)ctx;
    double x = (double)t / tb->dt + 0.5;
    size_t k = (x <= 0.0) ? 0 : (size_t)x;
    const double *row;
    if (k >= tb->n)
        k = tb->n - 1;
    row = tb->rows + 5 * k;
    out->pos = (emtraj_real)row[1];
    out->vel = (emtraj_real)row[2];
    out->acc = (emtraj_real)row[3];
    out->jerk = (emtraj_real)row[4];
}

static int load(const char *path, table_t *tb)
{
    FILE *f = fopen(path, "r");
    char line[512];
    size_t cap = 0;
    if (!f)
        return -1;
    tb->rows = NULL;
    tb->n = 0;
    if (!fgets(line, sizeof line, f)) {
        fclose(f);
        return -1;
    }
    while (fgets(line, sizeof line, f)) {
        double r[5];
        if (sscanf(line, "%lf,%lf,%lf,%lf,%lf", &r[0], &r[1], &r[2], &r[3], &r[4]) != 5)
            continue;
        if (tb->n == cap) {
            double *grown;
            cap = cap ? 2 * cap : 4096;
            grown = (double *)realloc(tb->rows, cap * 5 * sizeof(double));
            if (!grown) {
                fclose(f);
                return -1;
            }
            tb->rows = grown;
        }
        memcpy(tb->rows + 5 * tb->n, r, sizeof r);
        tb->n++;
    }
    fclose(f);
    if (tb->n < 2)
        return -1;
    tb->dt = tb->rows[5] - tb->rows[0];
    return tb->dt > 0.0 ? 0 : -1;
}

int main(int argc, char **argv)
{
    emtraj_sim_config_t cfg;
    table_t tb;
    int rc;
    if (argc < 2 || load(argv[1], &tb) != 0) {
        fprintf(stderr, "usage: sim_table TABLE.csv [options] (t,pos,vel,acc,jerk with a header)\n");
        return 2;
    }
    emtraj_sim_cli_defaults(&cfg);
    cfg.start_pos = tb.rows[1];
    cfg.duration = tb.rows[5 * (tb.n - 1)];
    cfg.ctrl.period = (emtraj_real)tb.dt;
    argv[1] = argv[0];
    rc = emtraj_sim_cli_main(argc - 1, argv + 1, &cfg, table_ref, &tb);
    free(tb.rows);
    return rc;
}
