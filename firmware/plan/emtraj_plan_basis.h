/*
 * emtraj_plan_basis.h - the arc basis and an arc's state (the C twin of arcs.py's shc, chc,
 * sh3, basis, Arc.state and decay_state) and the constant-jerk chain's end, as static inline
 * functions: they are the innermost loop of every member build, and a caller in another file
 * that sees their bodies can inline them (EP_FLATTEN).  emtraj_plan_arcs.c exports them as
 * ep_sinh, ep_sinh_cosh, ep_shc, ep_chc, ep_sh3, ep_basis, ep_arc_state, ep_arc_motion,
 * ep_decay_state and ep_chain_end (emtraj_plan_internal.h), the same functions.
 */
#ifndef EMTRAJ_PLAN_BASIS_H
#define EMTRAJ_PLAN_BASIS_H

#include <math.h>

#include "emtraj_plan_internal.h"

/* Taylor coefficients of sh3(x) = sum x^(2n)/(2n+3)!, n = 0..8 (printed to 17 digits from
 * arcs.SH3_SERIES = 1/factorial(2n+3)). */
static const double SH3_SERIES[9] = {
    0.16666666666666666,    0.008333333333333333,   0.0001984126984126984,
    2.7557319223985893e-06, 2.505210838544172e-08,  1.6059043836821613e-10,
    7.647163731819816e-13,  2.8114572543455206e-15, 8.22063524662433e-18,
};
#define SH3_SERIES_RADIUS 1.0 /* the series is used for |x| < 1 (dimensionless) */

/* sinh and cosh as fdlibm computes them below |x| = 22 (the e_sinh.c and e_cosh.c of glibc and
 * newlib: the same operations on the same expm1 and exp, hence the same bits as the libm's own
 * sinh and cosh; firmware/tests checks this bit for bit), so that an arc's sinh x and cosh x
 * share one expm1(|x|) where both use it (|x| < ln(2)/2), without the libm wrappers' checks.
 * Elsewhere (|x| >= 22, inf, NaN) the libm's own. */
#define SC_LIBM_FROM 22.0           /* fdlibm: sinh = cosh = e^|x|/2 from here */
#define SC_COSH_BY_EXPM1 0x1.62e43p-2 /* fdlibm: cosh by expm1 below this (about ln(2)/2) */
#define SC_SINH_TINY 0x1p-28        /* fdlibm: sinh x = x below this */
#define SC_COSH_TINY 0x1p-55        /* fdlibm: cosh x = 1 below this */

/* fdlibm's sinh x from t = expm1(|x|), |x| in [2^-28, 22). */
static inline double sinh_from_expm1(double x, double t)
{
    const double h = copysign(0.5, x); /* x != 0 here */
    if (fabs(x) < 1.0)
        return h * (2.0 * t - t * t / (t + 1.0));
    return h * (t + t / (t + 1.0));
}

static inline double basis_sinh(double x)
{
    const double ax = fabs(x);
    if (!(ax < SC_LIBM_FROM))
        return sinh(x);
    if (ax < SC_SINH_TINY)
        return x;
    return sinh_from_expm1(x, expm1(ax));
}

static inline void basis_sinh_cosh(double x, double *sh, double *ch)
{
    const double ax = fabs(x);
    if (!(ax < SC_LIBM_FROM)) {
        *sh = sinh(x);
        *ch = cosh(x);
    } else if (ax < SC_COSH_TINY) {
        *sh = x;
        *ch = 1.0;
    } else if (ax < SC_COSH_BY_EXPM1) {
        const double t = expm1(ax), w = 1.0 + t;
        *ch = 1.0 + (t * t) / (w + w);
        *sh = ax < SC_SINH_TINY ? x : sinh_from_expm1(x, t);
    } else {
        const double e = exp(ax);
        *ch = 0.5 * e + 0.5 / e;
        *sh = sinh_from_expm1(x, expm1(ax));
    }
}

static inline double basis_shc(double x)
{
    return x != 0.0 ? basis_sinh(x) / x : 1.0;
}

static inline double basis_chc(double x)
{
    const double h = basis_shc(0.5 * x);
    return 0.5 * h * h;
}

/* sh3 of x; sinh_x = sinh(x) is read only for |x| >= SH3_SERIES_RADIUS, so that a caller that
 * has it already does not compute it twice (the same value: the result is unchanged). */
static inline double sh3_given_sinh(double x, double sinh_x)
{
    if (-SH3_SERIES_RADIUS < x && x < SH3_SERIES_RADIUS) {
        const double x2 = x * x;
        double acc = SH3_SERIES[8];
        int i;
        for (i = 7; i >= 0; --i)
            acc = acc * x2 + SH3_SERIES[i];
        return acc;
    }
    return (sinh_x - x) / (x * x * x);
}

static inline double basis_sh3(double x)
{
    return sh3_given_sinh(x, -SH3_SERIES_RADIUS < x && x < SH3_SERIES_RADIUS ? 0.0 : basis_sinh(x));
}

static inline void basis_form(double k, double s, double E, double out[4])
{
    const double x = k * s;
    double ep, em, ch, sh, e;
    if (E == 0.0) { /* ep_shc, ep_chc and ep_sh3 with sinh x formed once */
        double sx, cx;
        basis_sinh_cosh(x, &sx, &cx);
        out[0] = cx;
        out[1] = s * (x != 0.0 ? sx / x : 1.0);
        out[2] = s * s * basis_chc(x);
        out[3] = s * s * s * sh3_given_sinh(x, sx);
        return;
    }
    /* E > 0 only for k h > EP_SCALE_FROM_KH (so k > 0): the e^{-E} terms that cosh x - 1 and
     * sinh x - x subtract are negligible wherever the result is not. */
    ep = exp(fabs(x) - E);
    em = exp(-fabs(x) - E);
    ch = 0.5 * (ep + em);
    sh = copysign(0.5 * (ep - em), x);
    e = exp(-E);
    out[0] = ch;
    out[1] = sh / k;
    out[2] = (ch - e) / (k * k);
    out[3] = (sh - x * e) / (k * k * k);
}

/* Arc.state at s; with_position 0 leaves out[0] alone and skips S3, the only term of the
 * basis that v, a and j do not read (the same bits in out[1..3] either way). */
static inline void basis_arc_state(const ep_arc_t *arc, double s, double out[4], int with_position)
{
    double ch, S1, C2, S3 = 0.0;
    if (arc->scale == 0.0) { /* the plain basis inline, as Arc.state */
        const double x = arc->k * s, xh = 0.5 * x;
        double sx; /* sinh x, formed once for S1 and S3, with cosh x */
        basis_sinh_cosh(x, &sx, &ch);
        if (xh != 0.0) {
            const double h = basis_sinh(xh) / xh;
            S1 = s * (sx / x);
            C2 = s * s * (0.5 * h * h);
        } else {
            sx = 0.0;
            S1 = s;
            C2 = s * s * 0.5;
        }
        if (with_position)
            S3 = s * s * s * sh3_given_sinh(x, sx);
    } else {
        double b[4];
        basis_form(arc->k, s, arc->scale, b);
        ch = b[0];
        S1 = b[1];
        C2 = b[2];
        S3 = b[3];
    }
    if (with_position)
        out[0] = arc->p + arc->v * s + arc->a * C2 + arc->j * S3;
    out[1] = arc->v + arc->a * S1 + arc->j * C2;
    out[2] = arc->a * ch + arc->j * S1;
    out[3] = arc->j * ch + arc->a * arc->k * arc->k * S1;
}

/* a = a0 e^{-x}, v = v0 + a0 s E1, p = p0 + v0 s + a0 s^2 E2 with E1 = (1 - e^{-x})/x and
 * E2 = (x - 1 + e^{-x})/x^2 by expm1 (series below x = 1e-4): from the start in the centred
 * basis, a0 cosh x and -a0 sinh x would cancel down to a0 e^{-x}. */
static inline void basis_decay_state(double k, double p, double v, double a, double s, double out[4])
{
    const double x = k * s;
    double e1, e2, ae;
    if (x < 1e-4) {
        e1 = 1.0 - x / 2.0 + x * x / 6.0;
        e2 = 0.5 - x / 6.0 + x * x / 24.0;
    } else {
        const double em = -expm1(-x); /* 1 - e^{-x} */
        e1 = em / x;
        e2 = (x - em) / (x * x);
    }
    ae = a * exp(-x);
    out[0] = p + v * s + a * s * s * e2;
    out[1] = v + a * s * e1;
    out[2] = ae;
    out[3] = -k * ae;
}

static inline void basis_chain_end(const ep_seg_t *segs, size_t n, double p, double v, double a,
                                    double out[3])
{
    size_t i;
    for (i = 0; i < n; ++i) {
        const double d = segs[i].duration, j = segs[i].jerk;
        if (!isnan(segs[i].a_jump))
            a = segs[i].a_jump;
        p += d * (v + d * (0.5 * a + d * j / 6.0));
        v += d * (a + 0.5 * d * j);
        a += d * j;
    }
    out[0] = p;
    out[1] = v;
    out[2] = a;
}

#endif /* EMTRAJ_PLAN_BASIS_H */
