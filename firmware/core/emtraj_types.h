/*
 * emtraj_types.h - scalar type and reference sample shared by all of firmware/core.
 *
 * Portable C99, no Arduino headers.
 *
 * The precision of emtraj_real is decided here and nowhere else:
 *   EMTRAJ_FLOAT defined              float (the Cortex-M7 single-precision fast path);
 *   EMTRAJ_DOUBLE defined             double;
 *   neither, building for a Teensy 4  float: __IMXRT1062__ is defined by every Teensy 4
 *   (__IMXRT1062__)                   build recipe (Teensyduino, arduino-cli, PlatformIO),
 *                                     so the sketch and firmware/core agree without a -D
 *                                     flag (arduino-cli's Teensy recipes drop
 *                                     build.extra_flags);
 *   neither, any other target         double (the native tests and tools).
 * Both defined is an error.  This header defines EMTRAJ_FLOAT when it picks float, so
 * `#ifdef EMTRAJ_FLOAT` after including it always tells the precision.
 *
 * Precision lock: a translation unit built in one precision cannot be linked with core
 * objects built in the other.  EMTRAJ_PRECISION_NAME(f) appends the precision to a
 * function's symbol (f_f32 or f_f64); emtraj_ctrl.h, emtraj_energy.h and
 * emtraj_safety.h rename their init functions with it, so a sketch in float against a
 * controller in double stops at link time with "undefined reference to
 * emtraj_ctrl_init_f32" instead of passing structs of the wrong layout.
 */
#ifndef EMTRAJ_TYPES_H
#define EMTRAJ_TYPES_H

#include <math.h>
#include <stdint.h>

#if defined(EMTRAJ_FLOAT) && defined(EMTRAJ_DOUBLE)
#error "define EMTRAJ_FLOAT or EMTRAJ_DOUBLE, not both"
#endif
#if !defined(EMTRAJ_FLOAT) && !defined(EMTRAJ_DOUBLE) && defined(__IMXRT1062__)
#define EMTRAJ_FLOAT
#endif

#ifdef EMTRAJ_FLOAT
typedef float emtraj_real;
#define EMTRAJ_R(x) (x##f)          /* literal of the build's precision */
#define EMTRAJ_SQRT sqrtf
#define EMTRAJ_FABS fabsf
#define EMTRAJ_COSH coshf
#define EMTRAJ_SINH sinhf
#define EMTRAJ_ISFINITE(x) isfinite(x)
#define EMTRAJ_PRECISION_SUFFIX _f32
#define EMTRAJ_PRECISION_TEXT "float"
#else
typedef double emtraj_real;
#define EMTRAJ_R(x) (x)
#define EMTRAJ_SQRT sqrt
#define EMTRAJ_FABS fabs
#define EMTRAJ_COSH cosh
#define EMTRAJ_SINH sinh
#define EMTRAJ_ISFINITE(x) isfinite(x)
#define EMTRAJ_PRECISION_SUFFIX _f64
#define EMTRAJ_PRECISION_TEXT "double"
#endif

#define EMTRAJ_PASTE_(a, b) a##b
#define EMTRAJ_PASTE(a, b) EMTRAJ_PASTE_(a, b)
#define EMTRAJ_PRECISION_NAME(f) EMTRAJ_PASTE(f, EMTRAJ_PRECISION_SUFFIX)

/* One reference sample of the trajectory. */
typedef struct {
    emtraj_real pos;   /* rad */
    emtraj_real vel;   /* rad/s */
    emtraj_real acc;   /* rad/s^2 */
    emtraj_real jerk;  /* rad/s^3 */
} emtraj_ref_t;

#endif /* EMTRAJ_TYPES_H */
