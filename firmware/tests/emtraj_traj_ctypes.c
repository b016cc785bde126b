/*
 * emtraj_traj_ctypes.c - the trajectory evaluator as a shared library for the Python tests
 * (tests/firmware/test_c_eval.py) and the benchmark (benchmarks/bench_eval.py), via ctypes.
 *
 * Built by `make -C firmware lib GEN=dir PREC=double|float`: core/emtraj_traj.c with
 * the generated trajectory of GEN (the same C that the firmware runs).
 */
#define _POSIX_C_SOURCE 199309L

#include <stddef.h>
#include <stdlib.h>
#include <time.h>

#include "emtraj_trajectory.h"

int emtraj_test_real_bytes(void)
{
    return (int)sizeof(emtraj_real);
}

int emtraj_test_mode(void)
{
    return (int)emtraj_trajectory.mode;
}

int emtraj_test_schema(void)
{
    return (int)emtraj_trajectory.schema;
}

/* out[5 i + 0..4] = pos, vel, acc, jerk, volt at t[i]; status[i] = the return value. */
void emtraj_test_eval(const double *t, size_t n, double *out, int *status)
{
    size_t i;
    for (i = 0; i < n; i++) {
        emtraj_ref_t r;
        emtraj_real volt;
        status[i] = emtraj_traj_eval_ff(&emtraj_trajectory, (emtraj_real)t[i], &r, &volt);
        out[5 * i + 0] = (double)r.pos;
        out[5 * i + 1] = (double)r.vel;
        out[5 * i + 2] = (double)r.acc;
        out[5 * i + 3] = (double)r.jerk;
        out[5 * i + 4] = (double)volt;
    }
}

/* Mean wall time of one emtraj_traj_eval call, ns, over reps passes through t[0..n). */
double emtraj_test_bench(const double *t, size_t n, size_t reps)
{
    struct timespec a, b;
    volatile emtraj_real sink = 0;
    emtraj_real *tt = malloc(n * sizeof *tt);
    size_t i, r;
    double ns;
    if (tt == NULL || n == 0 || reps == 0) {
        free(tt);
        return -1.0;
    }
    for (i = 0; i < n; i++) {
        tt[i] = (emtraj_real)t[i];
    }
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (r = 0; r < reps; r++) {
        for (i = 0; i < n; i++) {
            emtraj_ref_t ref;
            (void)emtraj_traj_eval(&emtraj_trajectory, tt[i], &ref);
            sink = sink + ref.pos;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    free(tt);
    (void)sink;
    ns = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
    return ns / ((double)n * (double)reps);
}
