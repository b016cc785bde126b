/*
 * emtraj_traj.c - trajectory evaluator (coeffs and lut modes); API in emtraj_traj.h.
 *
 * Portable C99: no malloc, no Arduino headers, no static state.  The arc
 * formulas, the feed-forward voltage and the interpolation formulas are not
 * written by hand: they are printed from emtraj/symbolic.py (sympy, one source
 * with the Python evaluator) into the block between the BEGIN/END markers,
 * in float32 and in double.  Refresh it with `python -m emtraj.codegen.symbolic --write`.
 */
#include "emtraj_traj.h"

#include <math.h>
#include <stddef.h>

/* BEGIN emtraj.codegen.symbolic: printed by `python -m emtraj.codegen.symbolic --write`; do not edit. */
#ifdef EMTRAJ_FLOAT
static emtraj_real emtraj_shc(emtraj_real x)
{
    if (x == 0) {
        return 1;
    }
    return sinhf(x)/x;
}
static emtraj_real emtraj_chc(emtraj_real x)
{
    const emtraj_real h = emtraj_shc((1.0F/2.0F)*x);
    return (1.0F/2.0F)*(h*h);
}
static emtraj_real emtraj_sh3(emtraj_real x)
{
    if (fabsf(x) < 1) {
        const emtraj_real y = (x*x);
        return 1.0F/6.0F + y*(1.0F/120.0F + y*(1.0F/5040.0F + y*(1.0F/362880.0F + y*(1.0F/39916800.0F + y*(1.0F/6227020800.0F + y*(1.0F/1307674368000.0F + y*(1.0F/355687428096000.0F + (1.0F/121645100408832000.0F)*y)))))));
    }
    return (sinhf(x) - x)/(x*x*x);
}
static void emtraj_arc_state(const emtraj_arc_t *arc, emtraj_real s, emtraj_ref_t *out)
{
    const emtraj_real k = arc->k, p = arc->p, v = arc->v, a = arc->a, j = arc->j;
    const emtraj_real x = k*s;
    const emtraj_real S1 = s*emtraj_shc(x);
    const emtraj_real C2 = (s*s)*emtraj_chc(x);
    const emtraj_real S3 = (s*s*s)*emtraj_sh3(x);
    const emtraj_real CH = coshf(x);
    out->pos = p + s*v + C2*a + S3*j;
    out->vel = v + S1*a + C2*j;
    out->acc = CH*a + S1*j;
    out->jerk = CH*j + S1*a*(k*k);
}
static emtraj_real emtraj_ff_affine(emtraj_real ff_vel, emtraj_real ff_acc, emtraj_real ff_const, emtraj_real vel, emtraj_real acc)
{
    return ff_const + ff_vel*vel + acc*ff_acc;
}
static emtraj_real emtraj_hermite(emtraj_real y0, emtraj_real dy, emtraj_real m0, emtraj_real m1, emtraj_real th)
{
    return y0 + th*(m0 + th*(-m1 - 2*m0 + 3*dy + th*(m0 + m1 - 2*dy)));
}
static emtraj_real emtraj_lerp(emtraj_real y0, emtraj_real dy, emtraj_real th)
{
    return y0 + dy*th;
}
#else /* double */
static emtraj_real emtraj_shc(emtraj_real x)
{
    if (x == 0) {
        return 1;
    }
    return sinh(x)/x;
}
static emtraj_real emtraj_chc(emtraj_real x)
{
    const emtraj_real h = emtraj_shc((1.0/2.0)*x);
    return (1.0/2.0)*(h*h);
}
static emtraj_real emtraj_sh3(emtraj_real x)
{
    if (fabs(x) < 1) {
        const emtraj_real y = (x*x);
        return 1.0/6.0 + y*(1.0/120.0 + y*(1.0/5040.0 + y*(1.0/362880.0 + y*(1.0/39916800.0 + y*(1.0/6227020800.0 + y*(1.0/1307674368000.0 + y*(1.0/355687428096000.0 + (1.0/121645100408832000.0)*y)))))));
    }
    return (sinh(x) - x)/(x*x*x);
}
static void emtraj_arc_state(const emtraj_arc_t *arc, emtraj_real s, emtraj_ref_t *out)
{
    const emtraj_real k = arc->k, p = arc->p, v = arc->v, a = arc->a, j = arc->j;
    const emtraj_real x = k*s;
    const emtraj_real S1 = s*emtraj_shc(x);
    const emtraj_real C2 = (s*s)*emtraj_chc(x);
    const emtraj_real S3 = (s*s*s)*emtraj_sh3(x);
    const emtraj_real CH = cosh(x);
    out->pos = p + s*v + C2*a + S3*j;
    out->vel = v + S1*a + C2*j;
    out->acc = CH*a + S1*j;
    out->jerk = CH*j + S1*a*(k*k);
}
static emtraj_real emtraj_ff_affine(emtraj_real ff_vel, emtraj_real ff_acc, emtraj_real ff_const, emtraj_real vel, emtraj_real acc)
{
    return ff_const + ff_vel*vel + acc*ff_acc;
}
static emtraj_real emtraj_hermite(emtraj_real y0, emtraj_real dy, emtraj_real m0, emtraj_real m1, emtraj_real th)
{
    return y0 + th*(m0 + th*(-m1 - 2*m0 + 3*dy + th*(m0 + m1 - 2*dy)));
}
static emtraj_real emtraj_lerp(emtraj_real y0, emtraj_real dy, emtraj_real th)
{
    return y0 + dy*th;
}
#endif /* EMTRAJ_FLOAT */
/* END emtraj.codegen.symbolic */

static void emtraj_zero(emtraj_ref_t *out)
{
    out->pos = 0;
    out->vel = 0;
    out->acc = 0;
    out->jerk = 0;
}

int emtraj_traj_valid(const emtraj_traj_t *tr)
{
    if (tr == NULL || tr->schema != EMTRAJ_SCHEMA_VERSION) {
        return 0;
    }
    if (tr->mode == EMTRAJ_MODE_COEFFS) {
        return tr->n_arcs == 0 || tr->arcs != NULL;
    }
    if (tr->mode == EMTRAJ_MODE_LUT) {
        return tr->n_samples >= 2 && tr->samples != NULL && tr->period > 0 && tr->last_width > 0;
    }
    return 0;
}

/* Index of the last arc with t0 <= t (arcs[0].t0 = 0 <= t). */
static uint32_t emtraj_find_arc(const emtraj_traj_t *tr, emtraj_real t)
{
    uint32_t lo = 0, hi = tr->n_arcs - 1;
    while (lo < hi) {
        const uint32_t mid = lo + (hi - lo + 1) / 2;
        if (tr->arcs[mid].t0 <= t) {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    return lo;
}

static emtraj_real emtraj_eval_coeffs(const emtraj_traj_t *tr, emtraj_real t, emtraj_ref_t *out)
{
    const emtraj_arc_t *arc;
    if (tr->n_arcs == 0) {
        *out = tr->start;
        return tr->ff_hold;
    }
    arc = &tr->arcs[emtraj_find_arc(tr, t)];
    emtraj_arc_state(arc, t - arc->tmid, out);
    return emtraj_ff_affine(tr->ff_vel, tr->ff_acc, tr->ff_const, out->vel, out->acc);
}

static emtraj_real emtraj_eval_lut(const emtraj_traj_t *tr, emtraj_real t, emtraj_ref_t *out)
{
    const uint32_t last = tr->n_samples - 2; /* index of the last interval */
    const emtraj_real u = t * tr->inv_period;
    uint32_t i = 0;
    emtraj_real w, th, dacc;
    const emtraj_lut_sample_t *s0, *s1;
    if (u >= (emtraj_real)last) {
        i = last;
    } else if (u > 0) {
        i = (uint32_t)u;
    }
    w = (i == last) ? tr->last_width : tr->period;
    th = (t - (emtraj_real)i * tr->period) / w;
    s0 = &tr->samples[i];
    s1 = &tr->samples[i + 1];
    dacc = s1->acc - s0->acc;
    out->pos = emtraj_hermite(s0->pos, s1->pos - s0->pos, w * s0->vel, w * s1->vel, th);
    out->vel = emtraj_hermite(s0->vel, s1->vel - s0->vel, w * s0->acc, w * s1->acc, th);
    out->acc = emtraj_lerp(s0->acc, dacc, th);
    out->jerk = dacc / w;
    return emtraj_lerp(s0->volt, s1->volt - s0->volt, th);
}

int emtraj_traj_eval_ff(const emtraj_traj_t *tr, emtraj_real t, emtraj_ref_t *out,
                        emtraj_real *volt_ff)
{
    emtraj_real volt;
    int status;
    if (out == NULL) {
        if (volt_ff != NULL) {
            *volt_ff = 0;
        }
        return EMTRAJ_EVAL_BAD_TRAJ;
    }
    if (!emtraj_traj_valid(tr)) {
        emtraj_zero(out);
        volt = 0;
        status = EMTRAJ_EVAL_BAD_TRAJ;
    } else if (t != t) { /* NaN */
        *out = tr->start;
        volt = tr->ff_hold;
        status = EMTRAJ_EVAL_BAD_TIME;
    } else if (t < 0) {
        *out = tr->start;
        volt = tr->ff_hold;
        status = EMTRAJ_EVAL_BEFORE;
    } else if (t > tr->duration) {
        *out = tr->end;
        volt = tr->ff_hold;
        status = EMTRAJ_EVAL_DONE;
    } else {
        volt = (tr->mode == EMTRAJ_MODE_LUT) ? emtraj_eval_lut(tr, t, out)
                                             : emtraj_eval_coeffs(tr, t, out);
        status = EMTRAJ_EVAL_MOVING;
    }
    if (volt_ff != NULL) {
        *volt_ff = volt;
    }
    return status;
}

int emtraj_traj_eval(const emtraj_traj_t *tr, emtraj_real t, emtraj_ref_t *out)
{
    return emtraj_traj_eval_ff(tr, t, out, NULL);
}
