/*
 * emtraj_plan_timed.c - the host's timed call of the C planner (host only: setup.py compiles
 * this folder into the Python extension; the engine's own builds, firmware/plan/Makefile, the
 * QEMU harness and the PlatformIO library, take the .c files of firmware/plan alone, never
 * this one).
 *
 * emtraj_plan_call() runs one emtraj_plan() from a single record (the inputs, the caller's
 * buffers, and the time out), so that the ctypes binding passes one pointer instead of nine
 * arguments, and times emtraj_plan() alone with the POSIX monotonic clock: the engine's own
 * time, without the binding's conversions and libffi's call.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime, CLOCK_MONOTONIC */

#include <math.h>
#include <time.h>

#include "../emtraj_plan.h"

/* One call: emtraj_plan()'s arguments, and the time it took.  The binding
 * (host/emtraj/planners/cengine.py, CCall) mirrors this layout. */
typedef struct {
    emtraj_plan_motor_t motor;
    emtraj_plan_limits_t limits;
    emtraj_plan_move_t move;
    emtraj_plan_options_t options;
    int profile;                        /* EMTRAJ_PROFILE_* */
    uint32_t capacity;                  /* arcs the table holds */
    emtraj_plan_workspace_t *workspace; /* the caller's scratch */
    emtraj_plan_arc_t *arcs;            /* the caller's arc table */
    emtraj_plan_result_t *result;       /* the caller's result */
    double seconds;                     /* s, out: the time of emtraj_plan() alone */
} emtraj_plan_call_t;

int emtraj_plan_call(emtraj_plan_call_t *call);

int emtraj_plan_call(emtraj_plan_call_t *call)
{
    struct timespec t0, t1;
    int clock_ok, status;
    clock_ok = clock_gettime(CLOCK_MONOTONIC, &t0) == 0;
    status = emtraj_plan(&call->motor, &call->limits, &call->move, call->profile, &call->options,
                         call->workspace, call->arcs, call->capacity, call->result);
    clock_ok = clock_gettime(CLOCK_MONOTONIC, &t1) == 0 && clock_ok;
    /* the difference in whole seconds and nanoseconds first: no rounding of the clock's
     * magnitude; NAN when the clock is unavailable */
    call->seconds = clock_ok ? (double)(t1.tv_sec - t0.tv_sec)
                                   + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec)
                             : (double)NAN;
    return status;
}
