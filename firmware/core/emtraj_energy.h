/*
 * emtraj_energy.h - electric energy meter: the integrals of P = v i (with
 * regeneration, E) and of max(P, 0) (without, E-hat), paper Table 4.
 *
 * Portable C99, no globals.  Feed it the *measured* armature voltage and
 * current at the measurement rate (the paper's NI cRIO-9215 sampled at
 * 10 kHz; the simulator calls it once per plant sub-step).  Each sample is
 * taken as the value over the interval dt that ends at the sample (a
 * right-endpoint rectangle rule, exact for the drive's zero-order-hold
 * voltage when the current is sampled at the end of each sub-step).
 * Compensated (Kahan) sums keep a float build accurate over 1e5+ samples.
 *
 * A sample whose p dt, or whose sum, would not be finite (an overflowing v i
 * in float, a runaway dt) is refused before it touches the sums: an infinite
 * term would turn the compensation into inf - inf = NaN and poison every later
 * sum.  Which samples to feed (the window [move start, tf + hold]) is the
 * caller's: emtraj_ctrl_energy_window().
 */
#ifndef EMTRAJ_ENERGY_H
#define EMTRAJ_ENERGY_H

#include <stdint.h>

#include "emtraj_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    emtraj_real sum, comp; /* Kahan sum and its compensation */
} emtraj_ksum_t;

typedef struct {
    emtraj_ksum_t regen;    /* J, integral of v i */
    emtraj_ksum_t no_regen; /* J, integral of max(v i, 0) */
    emtraj_ksum_t time;     /* s, metered time */
    emtraj_real peak_power; /* W, max v i seen */
    uint32_t samples;
} emtraj_energy_t;

/* carries the precision in its symbol (emtraj_types.h) */
#define emtraj_energy_init EMTRAJ_PRECISION_NAME(emtraj_energy_init)
void emtraj_energy_init(emtraj_energy_t *m);

/* Add one sample: voltage v (V), current i (A) over dt (s).  A non-finite
 * input, a negative dt, or a sample that would overflow a sum is ignored and
 * returns -1 (the sums are unchanged); otherwise 0. */
int emtraj_energy_add(emtraj_energy_t *m, emtraj_real v, emtraj_real i, emtraj_real dt);

emtraj_real emtraj_energy_regen(const emtraj_energy_t *m);    /* E, J */
emtraj_real emtraj_energy_no_regen(const emtraj_energy_t *m); /* E-hat, J */
emtraj_real emtraj_energy_time(const emtraj_energy_t *m);     /* s */

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_ENERGY_H */
