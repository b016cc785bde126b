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

int emtraj_energy_add(emtraj_energy_t *m, emtraj_real v, emtraj_real i, emtraj_real dt)
{
    emtraj_real p;
    if (!EMTRAJ_ISFINITE(v) || !EMTRAJ_ISFINITE(i) || !EMTRAJ_ISFINITE(dt) || dt < EMTRAJ_R(0.0))
        return -1;
    p = v * i;
    if (!EMTRAJ_ISFINITE(p))
        return -1;
    ksum_add(&m->regen, p * dt);
    if (p > EMTRAJ_R(0.0))
        ksum_add(&m->no_regen, p * dt);
    ksum_add(&m->time, dt);
    if (p > m->peak_power)
        m->peak_power = p;
    m->samples++;
    return 0;
}

emtraj_real emtraj_energy_regen(const emtraj_energy_t *m) { return m->regen.sum; }
emtraj_real emtraj_energy_no_regen(const emtraj_energy_t *m) { return m->no_regen.sum; }
emtraj_real emtraj_energy_time(const emtraj_energy_t *m) { return m->time.sum; }
