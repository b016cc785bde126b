/* emtraj_plant.c - simulated DC-motor axis; see emtraj_plant.h. */
#include "emtraj_plant.h"

#include <math.h>
#include <string.h>

/* ---- random numbers: splitmix64 -> xoshiro256** ------------------------- */

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void emtraj_rng_seed(emtraj_rng_t *r, uint64_t seed)
{
    uint64_t x = seed;
    int k;
    for (k = 0; k < 4; k++)
        r->s[k] = splitmix64(&x);
    r->have_spare = 0;
    r->spare = 0.0;
}

uint64_t emtraj_rng_next(emtraj_rng_t *r)
{
    uint64_t *s = r->s;
    const uint64_t result = rotl(s[1] * 5u, 7) * 9u;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double emtraj_rng_uniform(emtraj_rng_t *r)
{
    return (double)(emtraj_rng_next(r) >> 11) * 0x1.0p-53;
}

double emtraj_rng_gauss(emtraj_rng_t *r)
{
    double u, v, s, f;
    if (r->have_spare) {
        r->have_spare = 0;
        return r->spare;
    }
    do {
        u = 2.0 * emtraj_rng_uniform(r) - 1.0;
        v = 2.0 * emtraj_rng_uniform(r) - 1.0;
        s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    f = sqrt(-2.0 * log(s) / s);
    r->spare = v * f;
    r->have_spare = 1;
    return u * f;
}

/* ---- matrix exponential ------------------------------------------------- */

#define EXPM_MAX 8

static void matmul(int n, const double *a, const double *b, double *out)
{
    double tmp[EXPM_MAX * EXPM_MAX];
    int i, j, k;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double acc = 0.0;
            for (k = 0; k < n; k++)
                acc += a[i * n + k] * b[k * n + j];
            tmp[i * n + j] = acc;
        }
    memcpy(out, tmp, sizeof(double) * (size_t)(n * n));
}

void emtraj_expm(int n, const double *a, double *out)
{
    double scaled[EXPM_MAX * EXPM_MAX], term[EXPM_MAX * EXPM_MAX];
    double norm = 0.0, scale = 1.0;
    int i, j, k, squarings = 0;
    if (n < 1 || n > EXPM_MAX)
        return;
    for (i = 0; i < n; i++) {
        double row = 0.0;
        for (j = 0; j < n; j++)
            row += fabs(a[i * n + j]);
        if (row > norm)
            norm = row;
    }
    while (norm * scale > 0.25 && squarings < 60) {
        scale *= 0.5;
        squarings++;
    }
    for (i = 0; i < n * n; i++)
        scaled[i] = a[i] * scale;
    /* Taylor: with ||A|| <= 1/4, 20 terms leave < 1e-30 */
    for (i = 0; i < n * n; i++)
        out[i] = term[i] = (i / n == i % n) ? 1.0 : 0.0;
    for (k = 1; k <= 20; k++) {
        matmul(n, term, scaled, term);
        for (i = 0; i < n * n; i++) {
            term[i] /= (double)k;
            out[i] += term[i];
        }
    }
    for (k = 0; k < squarings; k++)
        matmul(n, out, out, out);
}

/* ---- plant -------------------------------------------------------------- */

enum { X_THETA = 0, X_OMEGA = 1, X_I = 2, X_Q = 3 };
enum { U_V = 0, U_TAU = 1 };

int emtraj_plant_check(const emtraj_plant_params_t *p)
{
#define POS(x) (isfinite(x) && (x) > 0.0)
#define NONNEG(x) (isfinite(x) && (x) >= 0.0)
    if (!POS(p->inertia) || !NONNEG(p->viscous_friction) || !NONNEG(p->coulomb_torque)
        || !isfinite(p->gravity_torque))
        return -1;
    if (!POS(p->resistance) || !POS(p->torque_constant) || !NONNEG(p->inductance))
        return -2;
    if (!POS(p->drive_gain) || !POS(p->supply_voltage))
        return -3;
    if (p->counts_per_rev == 0u)
        return -4;
    if (!NONNEG(p->voltage_noise) || !NONNEG(p->current_noise) || !NONNEG(p->reference_lsb))
        return -5;
    if (!POS(p->dt))
        return -6;
    return 0;
#undef POS
#undef NONNEG
}

/* Continuous A (N x N) and B (N x M) for a moving (stuck = 0) or stuck rotor. */
static void model(const emtraj_plant_params_t *p, int stuck, double A[EMTRAJ_PLANT_N][EMTRAJ_PLANT_N],
                  double B[EMTRAJ_PLANT_N][EMTRAJ_PLANT_M])
{
    const double I = p->inertia, F = p->viscous_friction, Ra = p->resistance, kt = p->torque_constant,
                 La = p->inductance;
    memset(A, 0, sizeof(double) * EMTRAJ_PLANT_N * EMTRAJ_PLANT_N);
    memset(B, 0, sizeof(double) * EMTRAJ_PLANT_N * EMTRAJ_PLANT_M);
    if (La > 0.0) {
        if (!stuck) {
            A[X_THETA][X_OMEGA] = 1.0;
            A[X_OMEGA][X_OMEGA] = -F / I;
            A[X_OMEGA][X_I] = kt / I;
            B[X_OMEGA][U_TAU] = -1.0 / I;
            A[X_I][X_OMEGA] = -kt / La;
        }
        A[X_I][X_I] = -Ra / La;
        B[X_I][U_V] = 1.0 / La;
        A[X_Q][X_I] = 1.0;
    } else {
        /* i = (v - kt w) / Ra is algebraic; the i row stays empty */
        if (!stuck) {
            A[X_THETA][X_OMEGA] = 1.0;
            A[X_OMEGA][X_OMEGA] = -(kt * kt / Ra + F) / I;
            B[X_OMEGA][U_V] = kt / (Ra * I);
            B[X_OMEGA][U_TAU] = -1.0 / I;
            A[X_Q][X_OMEGA] = -kt / Ra;
        }
        B[X_Q][U_V] = 1.0 / Ra;
    }
}

static void discretise(const emtraj_plant_params_t *p, int stuck, double phi[EMTRAJ_PLANT_N][EMTRAJ_PLANT_N],
                       double gam[EMTRAJ_PLANT_N][EMTRAJ_PLANT_M])
{
    enum { K = EMTRAJ_PLANT_N + EMTRAJ_PLANT_M };
    double A[EMTRAJ_PLANT_N][EMTRAJ_PLANT_N], B[EMTRAJ_PLANT_N][EMTRAJ_PLANT_M];
    double M[K * K], E[K * K];
    int i, j;
    model(p, stuck, A, B);
    memset(M, 0, sizeof M);
    for (i = 0; i < EMTRAJ_PLANT_N; i++) {
        for (j = 0; j < EMTRAJ_PLANT_N; j++)
            M[i * K + j] = A[i][j] * p->dt;
        for (j = 0; j < EMTRAJ_PLANT_M; j++)
            M[i * K + EMTRAJ_PLANT_N + j] = B[i][j] * p->dt;
    }
    emtraj_expm(K, M, E);
    for (i = 0; i < EMTRAJ_PLANT_N; i++) {
        for (j = 0; j < EMTRAJ_PLANT_N; j++)
            phi[i][j] = E[i * K + j];
        for (j = 0; j < EMTRAJ_PLANT_M; j++)
            gam[i][j] = E[i * K + EMTRAJ_PLANT_N + j];
    }
}

int emtraj_plant_init(emtraj_plant_t *pl, const emtraj_plant_params_t *p, double theta_start, uint64_t seed)
{
    int rc = emtraj_plant_check(p);
    memset(pl, 0, sizeof *pl);
    if (rc != 0)
        return rc;
    if (!isfinite(theta_start))
        return -7;
    pl->p = *p;
    discretise(p, 0, pl->phi_move, pl->gam_move);
    discretise(p, 1, pl->phi_stuck, pl->gam_stuck);
    pl->q_enc = 6.283185307179586 / (double)p->counts_per_rev;
    emtraj_rng_seed(&pl->rng, seed);
    pl->phase = emtraj_rng_uniform(&pl->rng);
    pl->theta_start = theta_start;
    pl->theta = theta_start;
    pl->omega = 0.0;
    pl->current = 0.0;
    pl->stuck = 1;
    pl->voltage = 0.0;
    return 0;
}

double emtraj_plant_set_reference(emtraj_plant_t *pl, double reference)
{
    double v;
    const double vs = pl->p.supply_voltage;
    if (!(reference == reference))
        reference = 0.0; /* a NaN reference: the drive sees 0 V */
    if (pl->p.reference_lsb > 0.0)
        reference = pl->p.reference_lsb * floor(reference / pl->p.reference_lsb + 0.5);
    v = pl->p.drive_gain * reference;
    if (v > vs)
        v = vs;
    else if (v < -vs)
        v = -vs;
    pl->voltage = v;
    if (pl->p.inductance == 0.0)
        pl->current = (v - pl->p.torque_constant * pl->omega) / pl->p.resistance;
    if (pl->time == 0.0)
        pl->current_mean = pl->current; /* no sub-step yet: the current now */
    return v;
}

static double sgn(double x) { return (x > 0.0) ? 1.0 : ((x < 0.0) ? -1.0 : 0.0); }

/* The integral of max(v i, 0) over a sub-step in which v i changes sign, from
 * i0 to pl->current; e is the sub-step's integral of v i.  At La = 0 on a
 * moving rotor the current is exactly exponential, i(t) = i_inf + (i0 - i_inf)
 * exp(-lambda t), lambda = (kt^2 / Ra + F) / I, so the crossing t0 and the
 * signed part before it are closed forms; otherwise (La > 0: second order, or
 * the rotor stuck or stopping inside the sub-step) P is taken as linear. */
static double positive_part(const emtraj_plant_t *pl, double i0, double e)
{
    const emtraj_plant_params_t *p = &pl->p;
    const double v = pl->voltage, i1 = pl->current, h = p->dt;
    const double p0 = v * i0, p1 = v * i1;
    if (p->inductance == 0.0 && !pl->stuck) {
        const double kt = p->torque_constant, lambda = (kt * kt / p->resistance + p->viscous_friction) / p->inertia;
        const double decay = exp(-lambda * h);
        const double i_inf = (i1 - i0 * decay) / (1.0 - decay);
        const double ratio = -i_inf / (i0 - i_inf); /* exp(-lambda t0), in (decay, 1) */
        if (decay < 1.0 && ratio > decay && ratio < 1.0) {
            const double t0 = -log(ratio) / lambda;
            const double before = v * (i_inf * t0 + (i0 - i_inf) * (1.0 - ratio) / lambda);
            /* the part before t0 has the sign of p0, the rest is e - before */
            return p0 > 0.0 ? before : e - before;
        }
    }
    return h * 0.5 * (p0 > p1 ? p0 * p0 : p1 * p1) / fabs(p1 - p0); /* positive part of a linear P */
}

void emtraj_plant_step(emtraj_plant_t *pl)
{
    const emtraj_plant_params_t *p = &pl->p;
    const double v = pl->voltage;
    double x[EMTRAJ_PLANT_N], xn[EMTRAJ_PLANT_N], u[EMTRAJ_PLANT_M];
    const double(*phi)[EMTRAJ_PLANT_N];
    const double(*gam)[EMTRAJ_PLANT_M];
    double dir = 0.0, i0, p0, p1, e;
    int r, c;

    if (p->inductance == 0.0)
        pl->current = (v - p->torque_constant * pl->omega) / p->resistance;
    i0 = pl->current;
    u[U_V] = v;
    u[U_TAU] = 0.0;
    if (pl->stuck) {
        const double drive = p->torque_constant * pl->current - p->gravity_torque;
        if (fabs(drive) > p->coulomb_torque) {
            pl->stuck = 0;
            dir = sgn(drive);
        }
    } else {
        dir = sgn(pl->omega);
    }
    if (pl->stuck) {
        phi = (const double(*)[EMTRAJ_PLANT_N])pl->phi_stuck;
        gam = (const double(*)[EMTRAJ_PLANT_M])pl->gam_stuck;
    } else {
        phi = (const double(*)[EMTRAJ_PLANT_N])pl->phi_move;
        gam = (const double(*)[EMTRAJ_PLANT_M])pl->gam_move;
        u[U_TAU] = p->coulomb_torque * dir + p->gravity_torque;
    }
    /* theta is advanced as an offset from its current value (keeps the
     * sub-count resolution at large angles) */
    x[X_THETA] = 0.0;
    x[X_OMEGA] = pl->omega;
    x[X_I] = pl->current;
    x[X_Q] = 0.0;
    for (r = 0; r < EMTRAJ_PLANT_N; r++) {
        double acc = 0.0;
        for (c = 0; c < EMTRAJ_PLANT_N; c++)
            acc += phi[r][c] * x[c];
        for (c = 0; c < EMTRAJ_PLANT_M; c++)
            acc += gam[r][c] * u[c];
        xn[r] = acc;
    }
    pl->theta += xn[X_THETA];
    pl->omega = xn[X_OMEGA];
    if (!pl->stuck && pl->omega * dir <= 0.0) {
        /* the velocity reached zero inside the sub-step: the rotor sticks */
        pl->omega = 0.0;
        pl->stuck = 1;
    }
    if (p->inductance > 0.0)
        pl->current = xn[X_I];
    else
        pl->current = (v - p->torque_constant * pl->omega) / p->resistance;

    /* the truth: exact integral of v i over the sub-step (v is constant) */
    pl->current_mean = xn[X_Q] / p->dt;
    e = v * xn[X_Q];
    pl->e_true_regen += e;
    p0 = v * i0;
    p1 = v * pl->current;
    if (p0 >= 0.0 && p1 >= 0.0)
        pl->e_true_no_regen += e;
    else if (p0 > 0.0 || p1 > 0.0) /* a sign change */
        pl->e_true_no_regen += positive_part(pl, i0, e);
    pl->time += p->dt;
}

int64_t emtraj_plant_encoder_counts(const emtraj_plant_t *pl)
{
    return (int64_t)floor((pl->theta - pl->theta_start) / pl->q_enc + pl->phase);
}

double emtraj_plant_encoder_pos(const emtraj_plant_t *pl)
{
    return pl->theta_start + (double)emtraj_plant_encoder_counts(pl) * pl->q_enc;
}

void emtraj_plant_measure(emtraj_plant_t *pl, double *v, double *i)
{
    *v = pl->voltage + pl->p.voltage_noise * emtraj_rng_gauss(&pl->rng);
    *i = pl->current_mean + pl->p.current_noise * emtraj_rng_gauss(&pl->rng);
}
