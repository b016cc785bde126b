/*
 * emtraj_types.h - scalar type and reference sample shared by all of firmware/core.
 *
 * Portable C99, no Arduino headers.  Define EMTRAJ_FLOAT (e.g. -DEMTRAJ_FLOAT)
 * to build everything in single precision (Cortex-M7 FPU fast path); the
 * default is double.
 */
#ifndef EMTRAJ_TYPES_H
#define EMTRAJ_TYPES_H

#include <math.h>
#include <stdint.h>

#ifdef EMTRAJ_FLOAT
typedef float emtraj_real;
#define EMTRAJ_R(x) (x##f)          /* literal of the build's precision */
#define EMTRAJ_SQRT sqrtf
#define EMTRAJ_FABS fabsf
#define EMTRAJ_COSH coshf
#define EMTRAJ_SINH sinhf
#define EMTRAJ_ISFINITE(x) isfinite(x)
#else
typedef double emtraj_real;
#define EMTRAJ_R(x) (x)
#define EMTRAJ_SQRT sqrt
#define EMTRAJ_FABS fabs
#define EMTRAJ_COSH cosh
#define EMTRAJ_SINH sinh
#define EMTRAJ_ISFINITE(x) isfinite(x)
#endif

/* One reference sample of the trajectory. */
typedef struct {
    emtraj_real pos;   /* rad */
    emtraj_real vel;   /* rad/s */
    emtraj_real acc;   /* rad/s^2 */
    emtraj_real jerk;  /* rad/s^3 */
} emtraj_ref_t;

#endif /* EMTRAJ_TYPES_H */
