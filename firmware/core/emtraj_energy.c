/* emtraj_energy.c - see emtraj_energy.h. */
#include "emtraj_energy.h"

static void ksum_add(emtraj_ksum_t *s, emtraj_real x)
{
    const emtraj_real y = x - s->comp;
    const emtraj_real t = s->sum + y;
    s->comp = (t - s->sum) - y;
    s->sum = t;
}

void emtraj_energy_init(emtraj_energy_t *m)
{
    m->regen.sum = m->regen.comp = EMTRAJ_R(0.0);
    m->no_regen.sum = m->no_regen.comp = EMTRAJ_R(0.0);
    m->time.sum = m->time.comp = EMTRAJ_R(0.0);
    m->peak_power = EMTRAJ_R(0.0);
    m->samples = 0u;
}

/* 1 if adding x to s keeps the sum and its compensation finite */
static int ksum_fits(const emtraj_ksum_t *s, emtraj_real x)
{
    const emtraj_real t = s->sum + (x - s->comp);
    return EMTRAJ_ISFINITE(x) && EMTRAJ_ISFINITE(t) && EMTRAJ_ISFINITE(t - s->sum);
}

int emtraj_energy_add(emtraj_energy_t *m, emtraj_real v, emtraj_real i, emtraj_real dt)
{
    emtraj_real p, e;
    if (!EMTRAJ_ISFINITE(v) || !EMTRAJ_ISFINITE(i) || !EMTRAJ_ISFINITE(dt) || dt < EMTRAJ_R(0.0))
        return -1;
    p = v * i;
    e = p * dt;
    /* check every sum before changing any: a refused sample leaves them all as they were */
    if (!EMTRAJ_ISFINITE(p) || !ksum_fits(&m->regen, e) || !ksum_fits(&m->time, dt)
        || (p > EMTRAJ_R(0.0) && !ksum_fits(&m->no_regen, e)))
        return -1;
    ksum_add(&m->regen, e);
    if (p > EMTRAJ_R(0.0))
        ksum_add(&m->no_regen, e);
    ksum_add(&m->time, dt);
    if (p > m->peak_power)
        m->peak_power = p;
    m->samples++;
    return 0;
}

emtraj_real emtraj_energy_regen(const emtraj_energy_t *m) { return m->regen.sum; }
emtraj_real emtraj_energy_no_regen(const emtraj_energy_t *m) { return m->no_regen.sum; }
emtraj_real emtraj_energy_time(const emtraj_energy_t *m) { return m->time.sum; }
