/*
 * emtraj_plant.h - the simulated DC-motor axis that firmware/core drives on the host.
 *
 * Always double precision (it stands in for physics, not for the target).
 *
 *   armature   La di/dt = v - Ra i - kv w          (kv = kt)
 *   load       I  dw/dt = kt i - F w - Cc sgn(w) - G
 *   drive      v = clamp(Gv * q(reference), +-supply)  (voltage mode, ideal otherwise;
 *              q rounds to the DAC's resolution reference_lsb, when > 0)
 *   encoder    count = floor((theta - theta_start) / q + phase),  q = 2 pi / counts_per_rev
 *   meters     v_meas = v + N(0, voltage_noise^2),  i_meas = i_bar + N(0, current_noise^2),
 *              i_bar = the mean current over the last sub-step (its charge / h)
 *
 * Integration: within one sub-step h = T / substeps (10 kHz by default) the
 * input voltage and the load torque Cc sgn(w) + G are constant, and the linear
 * system [theta, w, i, q] (q = the charge, integral of i) is advanced with its
 * exact zero-order-hold discretisation exp([[A, B], [0, 0]] h), computed once
 * at init (scaling and squaring of a Taylor series).  That is exact for the
 * linear part at any La: La / Ra = 18.5 us on the lab motor, far below h, where
 * RK4 would be unstable (|lambda h| = 5.4).  La = 0 is its own case: i is then
 * algebraic, i = (v - kt w) / Ra.
 *
 * Measurement: the current meter reports the mean current over the sub-step
 * that ends at the sample (an integrating converter: the sub-step's exact
 * charge q / h), not the instantaneous current.  v is constant over a sub-step,
 * so v_meas i_meas h is then the sub-step's exact energy, and the metered E
 * does not depend on the number of sub-steps, even at La = 0, where the
 * current jumps at each tick and decays with the mechanical time constant
 * I Ra / kt^2 (0.125 ms on a 400 W servo): an instantaneous sample at the end
 * of a 0.1 ms sub-step misses most of that spike.  E-hat = the integral of
 * max(v i, 0) is rectified per sub-step, so a sub-step in which i changes sign
 * is counted by its net charge; the plant's own e_true_no_regen splits it at
 * the zero crossing of the exact current (see emtraj_plant_step).
 *
 * Friction at w ~ 0 (Karnopp-style stiction, no chatter at rest): the rotor
 * has a "stuck" flag.  While stuck, w = 0, theta is frozen and only the
 * current evolves; at the start of each sub-step the rotor breaks away only if
 * the motor torque beats the Coulomb torque, |kt i - G| > Cc, and then moves
 * with Coulomb Cc sgn(kt i - G).  A moving rotor whose velocity changes sign
 * within a sub-step is stopped (w = 0) and stuck again; the next sub-step
 * decides whether it breaks away in the other direction.  Static friction
 * equals Coulomb friction (no breakaway excess).
 *
 * Noise: xoshiro256** seeded by splitmix64 (deterministic across runs and
 * platforms), Gaussian by Marsaglia's polar method.  The same seed gives the
 * same sequence, so the same log, byte for byte.
 */
#ifndef EMTRAJ_PLANT_H
#define EMTRAJ_PLANT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint64_t s[4];
    int have_spare;
    double spare;
} emtraj_rng_t;

void emtraj_rng_seed(emtraj_rng_t *r, uint64_t seed);
uint64_t emtraj_rng_next(emtraj_rng_t *r);
double emtraj_rng_uniform(emtraj_rng_t *r);  /* [0, 1) with 53 bits */
double emtraj_rng_gauss(emtraj_rng_t *r);    /* N(0, 1) */

typedef struct {
    double inertia;          /* I, kg m^2 (> 0) */
    double viscous_friction; /* F, N m s/rad (>= 0) */
    double coulomb_torque;   /* Cc, N m (>= 0), opposes the motion */
    double gravity_torque;   /* G, N m, constant in the world frame */
    double resistance;       /* Ra, ohm (> 0) */
    double torque_constant;  /* kt = kv, N m/A (> 0) */
    double inductance;       /* La, H (>= 0) */
    double drive_gain;       /* Gv, motor V per reference V (> 0) */
    double supply_voltage;   /* V (> 0) */
    double reference_lsb;    /* V, resolution of the drive reference (the DAC); 0: ideal */
    uint32_t counts_per_rev; /* quadrature counts per revolution (> 0) */
    double voltage_noise;    /* V, std of the voltage measurement (>= 0) */
    double current_noise;    /* A, std of the current measurement (>= 0) */
    double dt;               /* s, sub-step (> 0) */
} emtraj_plant_params_t;

#define EMTRAJ_PLANT_N 4 /* states: theta, w, i, q */
#define EMTRAJ_PLANT_M 2 /* inputs: v, load torque */

typedef struct {
    emtraj_plant_params_t p;
    /* x+ = Phi x + Gam u, for a moving and for a stuck rotor */
    double phi_move[EMTRAJ_PLANT_N][EMTRAJ_PLANT_N], gam_move[EMTRAJ_PLANT_N][EMTRAJ_PLANT_M];
    double phi_stuck[EMTRAJ_PLANT_N][EMTRAJ_PLANT_N], gam_stuck[EMTRAJ_PLANT_N][EMTRAJ_PLANT_M];
    double q_enc;       /* rad per count */
    double theta_start; /* rad: encoder zero */
    double phase;       /* initial fractional count, [0, 1) */
    /* state */
    double theta, omega, current;
    double current_mean; /* A, mean current over the last sub-step (its charge / dt) */
    int stuck;
    double voltage;     /* V, applied motor voltage (after drive saturation) */
    double time;        /* s since init */
    /* the truth, for diagnostics: exact integral of v i, and of max(v i, 0) per sub-step */
    double e_true_regen, e_true_no_regen;
    emtraj_rng_t rng;
} emtraj_plant_t;

/* Check params: 0 if valid, else negative. */
int emtraj_plant_check(const emtraj_plant_params_t *p);

/* Init at rest (stuck) at theta_start, encoder reading 0 there; the initial
 * fractional count is drawn from the seed.  Returns 0 or the check's code. */
int emtraj_plant_init(emtraj_plant_t *pl, const emtraj_plant_params_t *p, double theta_start, uint64_t seed);

/* Drive reference (V) -> motor voltage, clamp(Gv q(ref), +-supply); returns it. */
double emtraj_plant_set_reference(emtraj_plant_t *pl, double reference);

/* Advance one sub-step of p.dt. */
void emtraj_plant_step(emtraj_plant_t *pl);

/* Encoder: counts, and position theta_start + counts q. */
int64_t emtraj_plant_encoder_counts(const emtraj_plant_t *pl);
double emtraj_plant_encoder_pos(const emtraj_plant_t *pl);

/* One noisy sample of the armature voltage now and of the mean current over
 * the last sub-step (the current now before the first sub-step). */
void emtraj_plant_measure(emtraj_plant_t *pl, double *v, double *i);

/* The matrix exponential used at init, exposed for tests: out = exp(a), n <= 8,
 * row-major n x n. */
void emtraj_expm(int n, const double *a, double *out);

#ifdef __cplusplus
}
#endif

#endif /* EMTRAJ_PLANT_H */
