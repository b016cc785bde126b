/*
 * emtraj_plan_energy.c - the exact energies of move-frame arcs (the C twin of
 * host/emtraj/trajectory.py: Arc.regen_energy, poly_positive_energy and Trajectory.energy).
 *
 * With regeneration: the integral of P (Eq. 4) over an arc in closed form.  About the
 * midpoint the odd terms vanish, and the even basis products integrate to arc_integrals'
 * six terms (the q and r series below |k h| < 1, first omitted terms < 1e-17 relative).  An
 * arc with k h > EP_ENERGY_MAX_KH (or a scaled one) is summed over pieces of k d <= 600:
 * the integrals hold cosh(2 k h), which overflows past k h = 355.
 *
 * Without regeneration: the integral of max(P, 0).  P = tau w with the torque
 * tau = I a + F v + C (Eq. 3) and w = v + (Ra/kt^2) tau = v_a/kt.
 *
 *   k = 0 (polynomial arcs): tau and w are quadratics in s, their real roots cut the arc
 *   into pieces of one sign, and each positive piece is integrated with the quartic's
 *   antiderivative (poly_positive_energy).
 *
 *   k > 0: on an arc a'' = k^2 a, so every linear function of (v, a) is
 *   f(s) = f0 + f1 S1(s) + f2 C2(s) with f0, f1, f2 its value and first two derivatives at
 *   the midpoint (no cancellation: a = a_c + j_c S1 + k^2 a_c C2, v = v_c + a_c S1 + j_c C2):
 *       tau: f0 = I a_c + F v_c + C, f1 = I j_c + F a_c, f2 = I k^2 a_c + F j_c;
 *       w:   (v_c, a_c, j_c) + (Ra/kt^2) (tau's).
 *   With z = e^{k s}, z f is a quadratic in z (the form a = A z + B/z, v = v0 + (A z -
 *   B/z)/k with A, B = (a_c +- j_c/k)/2, v0 = v_c - j_c/k^2), so f has at most two real
 *   roots and all of them are its roots in closed form: P cannot change sign anywhere
 *   else, however narrow a dip.  The quadratic is solved in sigma = (z - 1)/kappa
 *   (substituting z = 1 + kappa sigma, with S1 = (z - 1/z)/(2 kappa) and
 *   C2 = (z - 1)^2/(2 kappa^2 z)), for kappa = +k (the roots with s >= 0) and kappa = -k
 *   (s <= 0):
 *       2 z f = (f2 + kappa f1) sigma^2 + 2 (f1 + kappa f0) sigma + 2 f0,
 *       s = log1p(kappa sigma)/kappa,
 *   which holds the roots to rounding both when k h is small (z near 1: the z form would
 *   lose eps/(k h) of h, and its coefficient v0 cancels) and when it is large (z near 0 on
 *   the other side).  Each root inside the arc is polished by Newton's method on the stable
 *   evaluation (Arc.state) to a few ulp of s.  Rounding can merge two roots only when
 *   they are within about 4 sqrt(eps) |sigma| of each other, where f stays within eps of
 *   its scale: the energy it moves is below eps^1.5 of the arc's.
 *
 *   The roots cut the arc into pieces of one sign, and P at a piece's middle gives its sign.
 *   A plan's reported energy (emtraj_plan_energies, ep_arc_positive_energy_closed) integrates
 *   each positive piece in closed form: on it max(P, 0) = P, whose integral is the regenerative
 *   closed form above over the piece taken as an arc of its own, centred at its middle (an arc
 *   without a root is one piece, its regenerative energy).  The dissipative search's cost
 *   (ep_arc_positive_energy) keeps the Python reference's quadrature, so that its minimisers
 *   walk the Python's path: each positive piece, cut further at trajectory.py's grid of
 *   sub-intervals of k length <= 1/2, by 16-point Gauss-Legendre, each node from the state at
 *   the piece's middle in the centred basis (the node values of the basis are shared by all
 *   whole sub-intervals).  P is a combination of e^{+-k s}, e^{+-2 k s} and 1, which the rule
 *   integrates there to about 1e-30 relative.  Both are exact to rounding (~1e-14 relative)
 *   and agree to 2.4e-15 relative on the energies of the bench problems' plans.  Stiff
 *   (scaled) arcs and arcs of k d > 40 are taken piece by piece (k d <= 40), each from the
 *   state at its own midpoint, so nothing overflows.
 *
 *   Coast (tau = 0) and short (v_a = 0) arcs have P = 0 exactly: 0.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "emtraj_plan_internal.h"
#include "emtraj_plan_basis.h"

/* Series of q(x) = (3 + shc(2x) - 4 shc(x))/x^4 = sum_{n>=2} (4^n - 4)/(2n+1)! x^(2n-4) and
 * r(x) = (1 + shc(2x) - 2 shc(x))/x^2 = sum_{n>=1} (4^n - 2)/(2n+1)! x^(2n-2), used for
 * |x| < 1 (printed to 17 digits from arcs.Q4_SERIES and arcs.R2_SERIES). */
static const double Q4_SERIES[14] = {
    0.1,                    0.011904761904761904,   0.0006944444444444445,
    2.5553150553150554e-05, 6.571360738027404e-07,  1.252605419272086e-08,
    1.8424041679177067e-10, 2.154957323550102e-12,  2.05236379567223e-14,
    1.6224266146676277e-16, 1.081618516745786e-18,  6.1630695735287436e-21,
    3.035994999526818e-23,  1.30580431546525e-25,
};
static const double R2_SERIES[14] = {
    0.3333333333333333,     0.11666666666666667,    0.012301587301587301,
    0.0006999559082892416,  2.5603254769921436e-05, 6.574572546794769e-07,
    1.2527583625467223e-08, 1.8424603970627936e-10, 2.1549737648205952e-12,
    2.052367710260443e-14,  1.622427388301662e-16,  1.0816186456847918e-18,
    6.163069757202541e-21,  3.0359950221467433e-23,
};

/* 16-point Gauss-Legendre nodes and weights on [-1, 1]: numpy.polynomial.legendre.leggauss(16)
 * printed with repr (17 significant digits, the shortest that round-trips). */
static const double GL_NODES[16] = {
    -0.9894009349916499, -0.9445750230732326,  -0.8656312023878318, -0.755404408355003,
    -0.6178762444026438, -0.45801677765722737, -0.2816035507792589, -0.09501250983763744,
    0.09501250983763744, 0.2816035507792589,   0.45801677765722737, 0.6178762444026438,
    0.755404408355003,   0.8656312023878318,   0.9445750230732326,  0.9894009349916499,
};
static const double GL_WEIGHTS[16] = {
    0.027152459411754176, 0.062253523938647456, 0.0951585116824926,  0.12462897125553407,
    0.1495959888165767,   0.16915651939500265,  0.18260341504492364, 0.18945061045506864,
    0.18945061045506864,  0.18260341504492364,  0.16915651939500265, 0.1495959888165767,
    0.12462897125553407,  0.0951585116824926,   0.062253523938647456, 0.027152459411754176,
};

#define GL_MAX_KL 0.5         /* k length of one quadrature sub-interval (dimensionless) */
#define ROOT_PIECE_KD 40.0    /* k d of the pieces whose roots are found at once */
/* Newton steps that polish a closed-form root (quadratic convergence from a root good to a
 * few ulp, except near a double root, where a step is kept only if it reduces |f|). */
#define NEWTON_STEPS 4

/* x^n for a small integer n >= 2 with the bits of the libm's pow(x, n), mostly without it.
 * The product is formed in double-double (fma keeps each step's rounding error; the pair
 * hi + lo is x^n to ~1e-30 relative), so hi is x^n correctly rounded.  The libm's pow (glibc
 * since 2.28 and newlib: both the ARM optimized-routines pow) is not correctly rounded (in
 * glibc pow(x, 2) differs from x * x about once in 1,200) but it is within 0.54 ulp of x^n,
 * so wherever x^n lies within 0.46 ulp of hi, hi is the only double pow can return.  hi is
 * taken when |lo| < 0.4 ulp(hi) (about four calls in five), pow itself otherwise, and where
 * hi is a power of two (its spacing differs on the two sides), tiny (the fma's error term
 * would underflow) or not finite. */
#define POW_INT_MIN_EXPONENT 200u /* biased exponent of hi above which no error term underflows */

static double pow_int(double x, int n)
{
    double hi = x, lo = 0.0, ulp;
    uint64_t bits, biased;
    int i;
    for (i = 1; i < n; ++i) {
        const double p = hi * x, err = fma(hi, x, -p), t = err + lo * x;
        hi = p + t;
        lo = t - (hi - p);
    }
    memcpy(&bits, &hi, sizeof bits);
    biased = bits >> 52; /* the sign bit too: a negative hi takes pow */
    if (biased <= POW_INT_MIN_EXPONENT || biased >= 0x7ffu || (bits & 0xfffffffffffffu) == 0)
        return pow(x, (double)n);
    bits = (biased - 52u) << 52; /* ulp(hi) = 2^(e - 52) */
    memcpy(&ulp, &bits, sizeof ulp);
    return fabs(lo) < 0.4 * ulp ? hi : pow(x, (double)n);
}

static double series(const double *c, int n, double x2)
{
    double acc = 0.0;
    int i;
    for (i = n - 1; i >= 0; --i)
        acc = acc * x2 + c[i];
    return acc;
}

/* arcs.arc_integrals: over s in [-h, h], the integrals of cosh(ks), cosh^2, S1^2, C2, C2^2
 * and cosh C2 (the even basis products), without cancellation. */
static void arc_integrals(double k, double h, double I[6])
{
    /* sinh x and sinh 2x formed once each, for shc and sh3 of x and of 2x (ep_shc's and ep_sh3's
     * bits: sh3_given_sinh reads the same sinh they form), and h^3 once */
    const double x = k * h, two_x = 2.0 * x;
    const double sinh1 = basis_sinh(x), sinh2 = basis_sinh(two_x);
    const double shc1 = x != 0.0 ? sinh1 / x : 1.0, shc2 = two_x != 0.0 ? sinh2 / two_x : 1.0;
    const double h3 = pow_int(h, 3);
    /* the series at x = 0 (a polynomial arc): their constant terms, which Horner's sums of
     * positive terms are there, exactly */
    const double sh3_2 = x == 0.0 ? SH3_SERIES[0] : sh3_given_sinh(two_x, sinh2);
    const double sh3_1 = x == 0.0 ? SH3_SERIES[0] : sh3_given_sinh(x, sinh1);
    double q, r;
    I[0] = 2.0 * h * shc1;
    I[1] = h * (1.0 + shc2);
    I[2] = 4.0 * h3 * sh3_2;
    I[3] = 2.0 * h3 * sh3_1;
    if (x == 0.0) {
        q = Q4_SERIES[0];
        r = R2_SERIES[0];
    } else if (fabs(x) < 1.0) {
        const double x2 = x * x;
        q = series(Q4_SERIES, 14, x2);
        r = series(R2_SERIES, 14, x2);
    } else {
        q = (3.0 + shc2 - 4.0 * shc1) / pow_int(x, 4);
        r = (1.0 + shc2 - 2.0 * shc1) / (x * x);
    }
    I[4] = pow_int(h, 5) * q;
    I[5] = h3 * r;
}

/* The closed form of Arc.regen_energy for one plain arc (k h <= EP_ENERGY_MAX_KH); mirrored
 * (or NULL) gets that of its mirror image (ep_mirror_arc: a -> -a, the rest equal), whose
 * integrals of v a and of a are these negated exactly, so that the sum, in the same order,
 * is the one regen_closed_form of the mirrored arc forms, to the bit. */
static double regen_closed_form_pair(const ep_arc_t *arc, const ep_coef_t *c, double *mirrored)
{
    const double h = 0.5 * arc->duration;
    const double vc = arc->v, ac = arc->a, jc = arc->j;
    double I[6], int_a2, int_v2, int_va, int_v, int_a, t_a2, t_v2, t_va, t_v, t_a, t_1;
    arc_integrals(arc->k, h, I);
    int_a2 = ac * ac * I[1] + jc * jc * I[2];
    int_v2 = vc * vc * 2.0 * h + ac * ac * I[2] + jc * jc * I[4] + 2.0 * vc * jc * I[3];
    int_va = vc * ac * I[0] + ac * jc * (I[2] + I[5]);
    int_v = 2.0 * vc * h + jc * I[3];
    int_a = ac * I[0];
    t_a2 = c->R * int_a2;
    t_v2 = c->Q * int_v2;
    t_va = c->alpha * int_va;
    t_v = c->beta * int_v;
    t_a = c->gamma * int_a;
    t_1 = c->delta * 2.0 * h;
    if (mirrored != NULL)
        *mirrored = t_a2 + t_v2 - t_va + t_v - t_a + t_1;
    return t_a2 + t_v2 + t_va + t_v + t_a + t_1;
}

static double regen_closed_form(const ep_arc_t *arc, const ep_coef_t *c)
{
    return regen_closed_form_pair(arc, c, NULL);
}

double ep_arc_regen_energy(const ep_arc_t *arc, const ep_coef_t *c)
{
    const double h = 0.5 * arc->duration;
    double total = 0.0;
    size_t n, i;
    if (!(arc->k * h > EP_ENERGY_MAX_KH) && arc->scale == 0.0)
        return regen_closed_form(arc, c);
    n = ep_span_count(arc->k, arc->duration, 0.0);
    for (i = 0; i < n; ++i) {
        const ep_arc_t piece = ep_span_piece(arc, arc->kind, 0.0, -h, arc->duration, n, i);
        total += regen_closed_form(&piece, c);
    }
    return total;
}

double ep_arc_regen_energy_pair(const ep_arc_t *arc, const ep_coef_t *c, double *mirrored)
{
    if (!(arc->k * 0.5 * arc->duration > EP_ENERGY_MAX_KH) && arc->scale == 0.0)
        return regen_closed_form_pair(arc, c, mirrored);
    {
        const ep_arc_t mirror = ep_mirror_arc(arc, 0.0, 0.0); /* t0 and p: not in the energy */
        *mirrored = ep_arc_regen_energy(&mirror, c);
    }
    return ep_arc_regen_energy(arc, c);
}

/* ---- without regeneration ------------------------------------------------------------------- */

/* The antiderivative of p[0] + p[1] x + ... + p[4] x^4 that is 0 at 0 (Horner). */
static double quartic_antiderivative(const double p[5], double x)
{
    return x * (p[0] + x * (p[1] / 2.0 + x * (p[2] / 3.0 + x * (p[3] / 4.0 + x * p[4] / 5.0))));
}

/* trajectory.poly_positive_energy: max(P, 0) over s in [-h, h] of a k = 0 arc. */
static double poly_positive_energy(const emtraj_plan_motor_t *m, double vc, double ac,
                                   double jc, double h)
{
    const double kr = m->resistance / (m->torque_constant * m->torque_constant);
    const double t0 = m->inertia * ac + m->viscous_friction * vc + m->constant_torque;
    const double t1 = m->inertia * jc + m->viscous_friction * ac;
    const double t2 = 0.5 * m->viscous_friction * jc;
    const double w0 = vc + kr * t0, w1 = ac + kr * t1, w2 = 0.5 * jc + kr * t2;
    double p[5], cuts[6], roots[2], total = 0.0;
    int nc = 0, nr, i, j;
    p[0] = t0 * w0;
    p[1] = t0 * w1 + t1 * w0;
    p[2] = t0 * w2 + t1 * w1 + t2 * w0;
    p[3] = t1 * w2 + t2 * w1;
    p[4] = t2 * w2;
    if (p[0] == 0.0 && p[1] == 0.0 && p[2] == 0.0 && p[3] == 0.0 && p[4] == 0.0)
        return 0.0;
    cuts[nc++] = -h;
    cuts[nc++] = h;
    nr = ep_real_quadratic_roots(t2, t1, t0, roots);
    for (i = 0; i < nr; ++i)
        if (-h < roots[i] && roots[i] < h)
            cuts[nc++] = roots[i];
    nr = ep_real_quadratic_roots(w2, w1, w0, roots);
    for (i = 0; i < nr; ++i)
        if (-h < roots[i] && roots[i] < h)
            cuts[nc++] = roots[i];
    for (i = 1; i < nc; ++i) { /* insertion sort of at most 6 */
        const double x = cuts[i];
        for (j = i - 1; j >= 0 && cuts[j] > x; --j)
            cuts[j + 1] = cuts[j];
        cuts[j + 1] = x;
    }
    for (i = 0; i + 1 < nc; ++i) {
        const double lo = cuts[i], hi = cuts[i + 1], x = 0.5 * (lo + hi);
        const double pw = (((p[4] * x + p[3]) * x + p[2]) * x + p[1]) * x + p[0];
        if (hi > lo && pw > 0.0)
            total += quartic_antiderivative(p, hi) - quartic_antiderivative(p, lo);
    }
    return total;
}

/* The motor in the form the k > 0 integrand uses. */
typedef struct {
    double I, F, C; /* kg m^2, N m s/rad, N m (move frame) */
    double kr;      /* Ra/kt^2, ohm/(N m/A)^2 */
} power_law_t;

static power_law_t power_law(const emtraj_plan_motor_t *m)
{
    power_law_t pl;
    pl.I = m->inertia;
    pl.F = m->viscous_friction;
    pl.C = m->constant_torque;
    pl.kr = m->resistance / (m->torque_constant * m->torque_constant);
    return pl;
}

/* Factor `which` of P (0: tau, N m; 1: w = v + kr tau, rad/s) and its derivative at s. */
static void factor_at(const ep_arc_t *arc, const power_law_t *pl, int which, double s,
                      double *f, double *df)
{
    double st[4], tau, dtau;
    basis_arc_state(arc, s, st, 0); /* v, a, j: no position (their bits either way) */
    tau = pl->I * st[2] + pl->F * st[1] + pl->C;
    dtau = pl->I * st[3] + pl->F * st[2];
    if (which == 0) {
        *f = tau;
        *df = dtau;
    } else {
        *f = st[1] + pl->kr * tau;
        *df = st[2] + pl->kr * dtau;
    }
}

/* Newton's method on the stable evaluation from the closed-form root s: a step is kept only
 * when it reduces |f| and stays in [-h, h], so a polished root is never worse than s. */
static double polish_root(const ep_arc_t *arc, const power_law_t *pl, int which, double s,
                          double h)
{
    double f, df;
    int i;
    factor_at(arc, pl, which, s, &f, &df);
    for (i = 0; i < NEWTON_STEPS && f != 0.0 && df != 0.0; ++i) {
        const double s_new = s - f / df;
        double f_new, df_new;
        if (!(s_new >= -h && s_new <= h) || s_new == s)
            break;
        factor_at(arc, pl, which, s_new, &f_new, &df_new);
        if (!(fabs(f_new) < fabs(f)))
            break;
        s = s_new;
        f = f_new;
        df = df_new;
    }
    return s;
}

/* The roots in (-h, h) of f(s) = f0 + f1 S1(s) + f2 C2(s) on a plain arc of rate k > 0
 * (file header), written to out: at most two, and a root at the midpoint may come from
 * both sides (a duplicate cut is harmless), so at most four. */
static int factor_roots(double k, double h, double f0, double f1, double f2, double out[4])
{
    int n = 0, side;
    for (side = 0; side < 2; ++side) {
        const double kappa = side == 0 ? k : -k;
        double c2 = f2 + kappa * f1, c1 = 2.0 * (f1 + kappa * f0), c0 = 2.0 * f0;
        const double big = fmax(fabs(c2), fmax(fabs(c1), fabs(c0)));
        double sig[2];
        int nr, i;
        if (!(big > 0.0) || isinf(big))
            continue;
        c2 /= big; /* scaled so that the discriminant cannot overflow */
        c1 /= big;
        c0 /= big;
        nr = ep_real_quadratic_roots(c2, c1, c0, sig);
        for (i = 0; i < nr; ++i) {
            /* kappa sigma >= 0: the root lies on this side of the midpoint (s kappa >= 0) */
            const double ks = kappa * sig[i];
            double s;
            if (!(ks >= 0.0))
                continue;
            s = log1p(ks) / kappa;
            if (-h < s && s < h)
                out[n++] = s;
        }
    }
    return n;
}

/* Upper bounds of S1(h) and C2(h), s and s^2, on a plain arc of rate k > 0: S1(h) = h shc(x)
 * with x = k h, shc(x) <= shc(1) < SHC_1_BOUND for x <= 1 and shc(x) < e^x/(2x) beyond; and
 * C2(h) = S1(h) tanh(x/2)/k <= S1(h) min(h/2, 1/k) (tanh y <= min(y, 1)). */
#define SHC_1_BOUND 1.1753 /* > shc(1) = sinh(1) = 1.17520... (dimensionless) */
/* A factor is taken to have one sign when |f0| exceeds its other terms' bound by this
 * (relative): then f stays 1 % of f0 away from 0 on the whole arc, and its closed-form roots,
 * whatever their rounding, lie outside it too (factor_roots would find none). */
#define ONE_SIGN_MARGIN 1.01

static void basis_bounds(double k, double h, double *S1_max, double *C2_max)
{
    const double x = k * h;
    *S1_max = h * (x <= 1.0 ? SHC_1_BOUND : exp(x) / (2.0 * x));
    *C2_max = *S1_max * fmin(0.5 * h, 1.0 / k);
}

/* f = f0 + f1 S1(s) + f2 C2(s) (file header) has no root on [-h, h]: |S1(s)| <= S1(h) and
 * 0 <= C2(s) <= C2(h) bound the terms that vary (a NaN never passes). */
static int one_sign(double f0, double f1, double f2, double S1_max, double C2_max)
{
    return fabs(f0) > ONE_SIGN_MARGIN * (fabs(f1) * S1_max + fabs(f2) * C2_max);
}

/* The basis (cosh, S1, C2) at the 16 nodes of a piece of half-length `half`: the nodes are
 * symmetric, so nodes 15 - i have the same cosh and C2 and the opposite S1. */
typedef struct {
    double half; /* s */
    double ch[8], S1[8], C2[8];
} gl_basis_t;

static void gl_basis(double k, double half, gl_basis_t *b)
{
    int i;
    b->half = half;
    for (i = 0; i < 8; ++i) {
        double bs[4];
        ep_basis(k, half * GL_NODES[15 - i], 0.0, bs);
        b->ch[i] = bs[0];
        b->S1[i] = bs[1];
        b->C2[i] = bs[2];
    }
}

/* max(P, 0) over [lo, hi] when P > 0 at its middle (the piece has one sign): 16-point
 * Gauss-Legendre, each node evaluated from the piece's own midpoint state in the centred
 * basis (b: the nodes' basis for this half-length, or NULL to compute it). */
static double gl_piece(const ep_arc_t *arc, const power_law_t *pl, double lo, double hi,
                       const gl_basis_t *b)
{
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    gl_basis_t own;
    double st[4], tau, acc = 0.0;
    int i;
    if (!(hi > lo))
        return 0.0;
    basis_arc_state(arc, mid, st, 0); /* v, a, j: no position (their bits either way) */
    tau = pl->I * st[2] + pl->F * st[1] + pl->C;
    if (!(tau * (st[1] + pl->kr * tau) > 0.0))
        return 0.0;
    if (b == NULL) {
        gl_basis(arc->k, half, &own);
        b = &own;
    }
    for (i = 0; i < 8; ++i) { /* nodes 15 - i (u = +...) and i (u = -...) */
        const double vs = st[1] + st[3] * b->C2[i], as = st[2] * b->ch[i];
        const double dv = st[2] * b->S1[i], da = st[3] * b->S1[i];
        const double vp = vs + dv, ap = as + da, vm = vs - dv, am = as - da;
        const double tp = pl->I * ap + pl->F * vp + pl->C, tm = pl->I * am + pl->F * vm + pl->C;
        acc += GL_WEIGHTS[15 - i] * (tp * (vp + pl->kr * tp)) + GL_WEIGHTS[i] * (tm * (vm + pl->kr * tm));
    }
    return half * acc;
}

/* The integral of max(P, 0) over [lo, hi] of a plain arc of rate k > 0 on which P has one
 * sign: 0 where P <= 0 at the piece's middle, else the integral of P itself in closed form
 * (regen_closed_form) over the piece taken as an arc of its own, centred at its middle. */
static double closed_piece(const ep_arc_t *arc, const power_law_t *pl, const ep_coef_t *c,
                           double lo, double hi)
{
    ep_arc_t piece = *arc;
    double st[4], tau;
    if (!(hi > lo))
        return 0.0;
    basis_arc_state(arc, 0.5 * (lo + hi), st, 0); /* v, a, j: the energy reads no position */
    tau = pl->I * st[2] + pl->F * st[1] + pl->C;
    if (!(tau * (st[1] + pl->kr * tau) > 0.0))
        return 0.0;
    piece.duration = hi - lo;
    piece.p = arc->p; /* not read by the energy */
    piece.v = st[1];
    piece.a = st[2];
    piece.j = st[3];
    return regen_closed_form(&piece, c);
}

/* The integral of max(P, 0) over one plain arc of rate k > 0 and k d <= ROOT_PIECE_KD.  The
 * roots of P's two factors cut it into pieces of one sign; c NULL integrates each positive
 * piece by Gauss-Legendre on trajectory.py's grid (the Python reference's quadrature), else
 * in closed form (closed_piece: no grid, and an arc without a root is one piece, whose
 * integral is `whole`, the arc's regen_closed_form, when the caller has it, else NAN). */
static double positive_piece(const ep_arc_t *arc, const power_law_t *pl, const ep_coef_t *c,
                             double whole)
{
    const double h = 0.5 * arc->duration, k = arc->k;
    const double t0 = pl->I * arc->a + pl->F * arc->v + pl->C;
    const double t1 = pl->I * arc->j + pl->F * arc->a;
    const double t2 = pl->I * k * k * arc->a + pl->F * arc->j;
    const double w0 = arc->v + pl->kr * t0, w1 = arc->a + pl->kr * t1, w2 = arc->j + pl->kr * t2;
    double roots[8], tmp[4], total = 0.0, step, S1_max, C2_max;
    gl_basis_t grid_basis;
    int nr = 0, n, i, j, r = 0;
    size_t ngrid, g;
    /* the roots of each factor in closed form, unless a bound shows it has none */
    basis_bounds(k, h, &S1_max, &C2_max);
    n = one_sign(t0, t1, t2, S1_max, C2_max) ? 0 : factor_roots(k, h, t0, t1, t2, tmp);
    for (i = 0; i < n; ++i)
        roots[nr++] = polish_root(arc, pl, 0, tmp[i], h);
    n = one_sign(w0, w1, w2, S1_max, C2_max) ? 0 : factor_roots(k, h, w0, w1, w2, tmp);
    for (i = 0; i < n; ++i)
        roots[nr++] = polish_root(arc, pl, 1, tmp[i], h);
    if (c != NULL && nr == 0) { /* one sign over the whole arc: its sign at the midpoint */
        if (!(t0 * w0 > 0.0))
            return 0.0;
        return isnan(whole) ? regen_closed_form(arc, c) : whole;
    }
    for (i = 1; i < nr; ++i) { /* insertion sort of at most 8 */
        const double x = roots[i];
        for (j = i - 1; j >= 0 && roots[j] > x; --j)
            roots[j + 1] = roots[j];
        roots[j + 1] = x;
    }
    if (c != NULL) {
        double lo = -h;
        for (i = 0; i < nr; ++i) {
            total += closed_piece(arc, pl, c, lo, roots[i]);
            lo = roots[i] > lo ? roots[i] : lo;
        }
        return total + closed_piece(arc, pl, c, lo, h);
    }
    /* the quadrature grid of trajectory.py (numpy.linspace(-h, h, n + 1)), merged with the
     * roots: every consecutive pair of cuts is one piece */
    ngrid = ep_span_count(k, arc->duration, GL_MAX_KL);
    step = (h - -h) / (double)ngrid;
    gl_basis(k, 0.5 * step, &grid_basis); /* once for every whole grid sub-interval */
    for (g = 0; g < ngrid; ++g) {
        const double glo = (double)g * step + -h;
        const double ghi = g + 1 == ngrid ? h : (double)(g + 1) * step + -h;
        double lo = glo;
        while (r < nr && roots[r] <= glo)
            ++r;
        if (!(r < nr && roots[r] < ghi)) { /* no root inside: a whole sub-interval */
            total += gl_piece(arc, pl, glo, ghi, &grid_basis);
            continue;
        }
        for (;;) {
            const double hi = (r < nr && roots[r] < ghi) ? roots[r] : ghi;
            total += gl_piece(arc, pl, lo, hi, NULL);
            if (hi == ghi)
                break;
            lo = hi;
            ++r;
        }
    }
    return total;
}

/* max(P, 0) over one move-frame arc (c: positive_piece's closed form, or NULL; regen: the
 * arc's ep_arc_regen_energy, or NAN). */
static double positive_energy(const ep_arc_t *arc, const emtraj_plan_motor_t *m_frame,
                              const ep_coef_t *c, double regen)
{
    power_law_t pl;
    double total = 0.0;
    size_t n, i;
    if (arc->kind == EMTRAJ_PLAN_ARC_COAST || arc->kind == EMTRAJ_PLAN_ARC_SHORT)
        return 0.0; /* zero torque or zero voltage: P = 0 exactly (checked in ep_violations) */
    if (arc->k == 0.0)
        return poly_positive_energy(m_frame, arc->v, arc->a, arc->j, 0.5 * arc->duration);
    pl = power_law(m_frame);
    if (arc->scale == 0.0 && !(arc->k * arc->duration > ROOT_PIECE_KD))
        return positive_piece(arc, &pl, c, regen); /* k h <= 20: regen is its closed form */
    n = ep_span_count(arc->k, arc->duration, ROOT_PIECE_KD);
    for (i = 0; i < n; ++i) {
        const ep_arc_t piece = ep_span_piece(arc, arc->kind, 0.0, -0.5 * arc->duration,
                                             arc->duration, n, i);
        total += positive_piece(&piece, &pl, c, (double)NAN);
    }
    return total;
}

double ep_arc_positive_energy(const ep_arc_t *arc, const emtraj_plan_motor_t *m_frame)
{
    return positive_energy(arc, m_frame, NULL, (double)NAN);
}

double ep_arc_positive_energy_closed(const ep_arc_t *arc, const emtraj_plan_motor_t *m_frame,
                                     const ep_coef_t *c, double regen)
{
    return positive_energy(arc, m_frame, c, regen);
}

double ep_energy_regen(const ep_arc_t *arcs, size_t n, const emtraj_plan_motor_t *m_frame)
{
    ep_coef_t c;
    double total = 0.0;
    size_t i;
    ep_coefficients(m_frame, &c);
    for (i = 0; i < n; ++i)
        total += ep_arc_regen_energy(&arcs[i], &c);
    return total;
}

double ep_energy_no_regen(const ep_arc_t *arcs, size_t n, const emtraj_plan_motor_t *m_frame)
{
    double total = 0.0;
    size_t i;
    for (i = 0; i < n; ++i)
        total += ep_arc_positive_energy(&arcs[i], m_frame);
    return total;
}
