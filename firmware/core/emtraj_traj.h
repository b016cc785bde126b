/*
 * emtraj_traj.h - evaluate a generated trajectory at any time (portable C99, no malloc).
 *
 * API (the controller calls this every tick)
 * -------------------------------------------
 *   #include "emtraj_trajectory.h"      // generated: defines `emtraj_trajectory` (static
 *                                        // const tables, EMTRAJ_TABLE_ATTR: include it in
 *                                        // one .c file)
 *
 *   emtraj_ref_t ref;
 *   int st = emtraj_traj_eval(&emtraj_trajectory, t, &ref);          // pos, vel, acc, jerk
 *   emtraj_real volt_ff;
 *   st = emtraj_traj_eval_ff(&emtraj_trajectory, t, &ref, &volt_ff); // ... and the
 *                                                                      // feed-forward voltage
 *
 * t is the time since the start of the move, in s.  The result is defined for
 * every t, including NaN and +-inf, and is never NaN:
 *
 *   t < 0 (and t = -inf)   the start state (pos = move start, vel = acc = jerk = 0),
 *                          status EMTRAJ_EVAL_BEFORE;
 *   0 <= t <= tf           the trajectory, status EMTRAJ_EVAL_MOVING; at an arc
 *                          boundary t = t0[i] the arc that starts there is used
 *                          (like Trajectory.sample in Python);
 *   t > tf (and t = +inf)  the end state (pos = move end, the rest 0),
 *                          status EMTRAJ_EVAL_DONE;
 *   t NaN                  the start state, status EMTRAJ_EVAL_BAD_TIME: a NaN clock
 *                          is a bug, so the caller should fault (the output is the
 *                          state the axis holds before the move, never NaN);
 *   tr or out NULL, or a   out (when not NULL) is zeroed, status EMTRAJ_EVAL_BAD_TRAJ.
 *   tr of another schema
 *
 * The feed-forward voltage is the model's v_a = Ra/kt (I acc + F vel + C) + kt vel
 * (La neglected, C with the sign of this move's direction) while moving, and the
 * holding voltage Ra G/kt (gravity only: Coulomb friction is static) before and
 * after the move.  In coeffs mode it is computed from vel and acc; in lut mode it is
 * interpolated from the table's samples.
 *
 * Cost per call: coeffs mode is a binary search over the arcs (log2 n) and one arc
 * evaluation (cosh, and sinh for arcs with k != 0); lut mode is O(1) (an index, two
 * cubic Hermite and two linear interpolations).  No state is kept between calls:
 * the evaluator is re-entrant and may be called from an interrupt.
 *
 * Precision: emtraj_types.h decides it (float with -DEMTRAJ_FLOAT and on every Teensy 4
 * build, else double).  Float error bounds are derived in docs/codegen.md.
 *
 * Modes (chosen by `emtraj gen --mode`, see docs/codegen.md):
 *   coeffs  a table of arcs, each stored by its midpoint state in the centred
 *           cosh/sinh basis (stable in float32; emtraj/arcs.py, emtraj/symbolic.py);
 *   lut     samples of pos, vel, acc and the feed-forward voltage every period;
 *           cubic Hermite on pos (slopes vel) and on vel (slopes acc), linear on
 *           acc and voltage, jerk = the slope of the linear acc.
 *
 * Schema: the generated files define EMTRAJ_GEN_SCHEMA_VERSION; including this
 * header checks it against EMTRAJ_SCHEMA_VERSION and stops the build with #error
 * when gen/ was made by an incompatible generator (run `emtraj gen` again).
 */
#ifndef EMTRAJ_TRAJ_H
#define EMTRAJ_TRAJ_H

#include <stdint.h>

#include "emtraj_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Marks the generated static tables, which a translation unit may include without using. */
#if defined(__GNUC__) || defined(__clang__)
#define EMTRAJ_MAYBE_UNUSED __attribute__((unused))
#else
#define EMTRAJ_MAYBE_UNUSED
#endif

/*
 * Where the generated tables (the arc table, the LUT samples) are placed.
 *
 * On a Teensy 4.x (i.MX RT1062: Teensyduino and PlatformIO define __IMXRT1062__) the core's
 * linker script (teensy4/imxrt1062_t41.ld) puts .rodata, that is every plain `static const`,
 * into DTCM: RAM1, the 512 KiB FlexRAM that DTCM shares with the code in ITCM, copied from
 * flash at boot.  A long LUT then no longer fits (the lab axis' 30.5 s identification
 * excitation at 1 ms is 488,560 B in float).  The section ".progmem" is the one the core's PROGMEM attribute names
 * (teensy4/avr/pgmspace.h); the linker script keeps it in the program flash (.text.progmem,
 * 7936 KiB on a 4.1), read in place.  That flash is mapped through the FlexSPI and is
 * cacheable (the core's MPU setup), so reads go through the Cortex-M7's 32 KiB data cache:
 * the evaluator reads one arc (after a binary search of the start times) or two adjacent
 * samples per tick, and a miss costs a cache-line fill from the flash, far below the 1 ms
 * tick.  (The core's FLASHMEM, ".flashmem", is meant for code run from flash; DMAMEM is
 * uninitialised RAM2, which cannot hold a constant table.)
 * Elsewhere, the host and targets whose linker keeps .rodata in flash, it is empty.  Define
 * EMTRAJ_TABLE_ATTR before this header to place the tables yourself.
 */
#ifndef EMTRAJ_TABLE_ATTR
#if defined(__IMXRT1062__) && (defined(__GNUC__) || defined(__clang__))
#define EMTRAJ_TABLE_ATTR __attribute__((section(".progmem")))
#else
#define EMTRAJ_TABLE_ATTR
#endif
#endif

/* The layout of emtraj_traj_t below; bump with every change of it or of its meaning. */
#define EMTRAJ_SCHEMA_VERSION 1

/* emtraj_traj_t.mode */
#define EMTRAJ_MODE_COEFFS 1
#define EMTRAJ_MODE_LUT 2

/* Return values of emtraj_traj_eval / emtraj_traj_eval_ff. */
#define EMTRAJ_EVAL_MOVING 0      /* 0 <= t <= tf */
#define EMTRAJ_EVAL_BEFORE 1      /* t < 0: start state */
#define EMTRAJ_EVAL_DONE 2        /* t > tf: end state */
#define EMTRAJ_EVAL_BAD_TIME (-1) /* t is NaN: start state */
#define EMTRAJ_EVAL_BAD_TRAJ (-2) /* NULL or wrong schema: zeros */

/* One arc, stored by its midpoint state (centred basis: emtraj/arcs.py). */
typedef struct {
    emtraj_real t0;       /* s, start time */
    emtraj_real tmid;     /* s, midpoint t0 + duration/2: the origin of the local time s */
    emtraj_real duration; /* s */
    emtraj_real k;        /* 1/s, rate: a'' = k^2 a (0 for polynomial arcs) */
    emtraj_real p;        /* rad, position at the midpoint */
    emtraj_real v;        /* rad/s */
    emtraj_real a;        /* rad/s^2 */
    emtraj_real j;        /* rad/s^3 */
    uint8_t kind;         /* EMTRAJ_ARC_* of the generated header (informative) */
} emtraj_arc_t;

/* One lookup-table sample. */
typedef struct {
    emtraj_real pos;  /* rad */
    emtraj_real vel;  /* rad/s */
    emtraj_real acc;  /* rad/s^2 */
    emtraj_real volt; /* V, feed-forward motor voltage */
} emtraj_lut_sample_t;

typedef struct {
    uint16_t schema;       /* EMTRAJ_SCHEMA_VERSION of the generator */
    uint8_t mode;          /* EMTRAJ_MODE_COEFFS or EMTRAJ_MODE_LUT */
    emtraj_real duration;  /* s, tf */
    emtraj_ref_t start;    /* held for t < 0 (and NaN) */
    emtraj_ref_t end;      /* held for t > tf */
    /* feed-forward voltage while moving: ff_vel vel + ff_acc acc + ff_const */
    emtraj_real ff_vel;    /* V s/rad: Ra F/kt + kt */
    emtraj_real ff_acc;    /* V s^2/rad: Ra I/kt */
    emtraj_real ff_const;  /* V: Ra C/kt, C with the sign of the move */
    emtraj_real ff_hold;   /* V: Ra G/kt, before and after the move */
    /* coeffs mode */
    uint32_t n_arcs;
    const emtraj_arc_t *arcs; /* sorted by t0; arcs[0].t0 = 0 */
    /* lut mode: sample i at t = i period (i < n_samples - 1); the last at tf */
    uint32_t n_samples;        /* >= 2 */
    emtraj_real period;        /* s */
    emtraj_real inv_period;    /* 1/s */
    emtraj_real last_width;    /* s, tf - (n_samples - 2) period, in (0, period] */
    const emtraj_lut_sample_t *samples;
} emtraj_traj_t;

/* The functions carry the precision in their symbol (emtraj_types.h): a table generated and
 * compiled in one precision cannot reach an evaluator compiled in the other, whose
 * emtraj_traj_t has another layout; the link stops at "undefined reference to
 * emtraj_traj_eval_f32" instead. */
#define emtraj_traj_eval EMTRAJ_PRECISION_NAME(emtraj_traj_eval)
#define emtraj_traj_eval_ff EMTRAJ_PRECISION_NAME(emtraj_traj_eval_ff)
#define emtraj_traj_valid EMTRAJ_PRECISION_NAME(emtraj_traj_valid)

/* pos, vel, acc, jerk at t (s since the start of the move); see the top of this file. */
int emtraj_traj_eval(const emtraj_traj_t *tr, emtraj_real t, emtraj_ref_t *out);

/* As emtraj_traj_eval, and the feed-forward voltage in *volt_ff (V; may be NULL). */
int emtraj_traj_eval_ff(const emtraj_traj_t *tr, emtraj_real t, emtraj_ref_t *out,
                        emtraj_real *volt_ff);

/* 1 when tr is usable (not NULL, this schema, a known mode, a non-empty table). */
int emtraj_traj_valid(const emtraj_traj_t *tr);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_TRAJ_H */

/* Outside the include guard on purpose: checked by every inclusion, whatever the order. */
#if defined(EMTRAJ_GEN_SCHEMA_VERSION) && (EMTRAJ_GEN_SCHEMA_VERSION != EMTRAJ_SCHEMA_VERSION)
#error "emtraj: the generated headers (gen/) have a different schema version than firmware/core: run `emtraj gen AXIS.toml --out gen`"
#endif
