/*
 * emtraj_plan_num.c - the planner's scalar numerics: Brent's root finder and Brent's bounded
 * minimiser (Brent, "Algorithms for Minimization without Derivatives", 1973, chapters 4
 * and 5; the same procedures as zeroin and fmin in Forsythe, Malcolm and Moler 1977).
 *
 * Both use only a function value per step, no derivative, and keep a bracket that shrinks
 * every few steps however badly the interpolation behaves, so they cannot diverge.
 *
 * Root (ep_brent_root)
 * --------------------
 * The bracket [b, c] holds a sign change, b the point with the smaller |f|, a the previous
 * b.  Each step tries inverse quadratic interpolation through (a, b, c) (the secant through
 * (a, b) when a = c), and falls back to bisection of [b, c] when the interpolated step
 * leaves the safe part of the bracket (2 |step| >= 3 |m| - tol, m the half width) or when
 * the steps stop shrinking fast enough (|step| >= |previous step before last| / 2).  A step
 * is never shorter than tol, so the iterates cannot stall inside the tolerance.
 *
 * Tolerance (the contract of scipy.optimize.brentq): the root is returned when the half
 * width of the bracket is below tol = (xtol + rtol |b|) / 2, i.e. the true sign change lies
 * within xtol + rtol |b| of the returned b, or when f(b) is exactly 0.  rtol must be at
 * least 4 machine epsilons (8.9e-16) for the test to be reachable in double; the
 * regenerative planner uses xtol = 1e-30 tf and rtol = 8.9e-16: machine precision on the
 * unknown.  maxiter bounds the function evaluations after the two at the ends.
 *
 * Minimum (ep_brent_min)
 * ----------------------
 * Brent's bounded minimiser with the conventions of scipy.optimize.minimize_scalar(method=
 * "bounded") (so that the C and Python planners visit the same points and, where a
 * minimum is flat, settle on the same one):
 *   - the first point is lo + g (hi - lo), g = (3 - sqrt 5)/2 = 0.381966...;
 *   - x is the best point so far, w the second best, v the previous w; a parabola through
 *     (v, w, x) proposes the step, accepted when it falls inside (a, b) and is shorter than
 *     half the step before last; otherwise a golden-section step into the larger part of
 *     the bracket;
 *   - no evaluation nearer than tol1 = sqrt(2.2e-16) |x| + xatol/3 to x (sqrt(2.2e-16) is
 *     the rounded root of the machine epsilon that scipy uses), nor nearer than 2 tol1 to
 *     a bound (the parabolic step is then replaced by tol1 towards the bracket's middle);
 *   - stop when |x - (a + b)/2| <= 2 tol1 - (b - a)/2, i.e. the bracket [a, b] is within
 *     about 4 tol1 of x: the minimiser is then known to xatol plus sqrt(eps) relative
 *     (sqrt(eps) is the floor for any minimiser on function values: f is flat to second
 *     order there); or after maxiter evaluations (scipy's default 500).
 * A NaN value never wins a comparison, so it is treated as worse than any number.
 */
#include <math.h>

#include "emtraj_plan_internal.h"

int ep_brent_root(ep_fn1 f, void *ctx, double lo, double hi, double xtol, double rtol,
                  int maxiter, double *root)
{
    double a = lo, b = hi, c, fa, fb, fc;
    double d, e; /* the last step and the one before it, in x units */
    int it;

    fa = f(a, ctx);
    fb = f(b, ctx);
    *root = (double)NAN;
    if (isnan(fa) || isnan(fb))
        return -1;
    if (fa == 0.0) {
        *root = a;
        return 0;
    }
    if (fb == 0.0) {
        *root = b;
        return 0;
    }
    if ((fa < 0.0) == (fb < 0.0))
        return -1;
    c = a;
    fc = fa;
    d = e = b - a;
    for (it = 0; it < maxiter; ++it) {
        double tol, m;
        if ((fb < 0.0) == (fc < 0.0)) {
            /* b and c on the same side: the sign change is between a and b */
            c = a;
            fc = fa;
            d = e = b - a;
        }
        if (fabs(fc) < fabs(fb)) {
            /* b, the estimate, is the end with the smaller |f| */
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        tol = 0.5 * (xtol + rtol * fabs(b));
        m = 0.5 * (c - b);
        if (fb == 0.0 || fabs(m) < tol) {
            *root = b;
            return 0;
        }
        if (fabs(e) < tol || !(fabs(fa) > fabs(fb))) {
            d = e = m; /* the steps have stopped shrinking: bisect */
        } else {
            double p, q, s = fb / fa;
            if (a == c) {
                /* secant through (a, b) */
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                /* inverse quadratic interpolation through (a, b, c) */
                double qa = fa / fc, r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if (p > 0.0)
                q = -q;
            else
                p = -p;
            /* accept (written so that a NaN step bisects) */
            if (2.0 * p < 3.0 * m * q - fabs(tol * q) && p < fabs(0.5 * e * q)) {
                e = d;
                d = p / q;
            } else {
                d = e = m;
            }
        }
        a = b;
        fa = fb;
        b += fabs(d) > tol ? d : (m > 0.0 ? tol : -tol);
        fb = f(b, ctx);
        if (isnan(fb))
            return -1;
    }
    *root = b;
    return -2;
}

double ep_brent_min(ep_fn1 f, void *ctx, double lo, double hi, double xatol, int maxiter,
                    double *fmin)
{
    const double golden = 0.5 * (3.0 - sqrt(5.0)); /* (3 - sqrt 5)/2, the golden section */
    const double sqrt_eps = sqrt(2.2e-16);           /* relative resolution of a minimiser */
    double a = lo, b = hi;                           /* the bracket */
    double x, w, v, fx, fw, fv;                      /* best, second best, previous second */
    double d = 0.0, e = 0.0;                         /* the last step, the one before */
    double xm, tol1, tol2;
    int nfev;

    x = w = v = a + golden * (b - a);
    fx = fw = fv = f(x, ctx);
    nfev = 1;
    xm = 0.5 * (a + b);
    tol1 = sqrt_eps * fabs(x) + xatol / 3.0;
    tol2 = 2.0 * tol1;
    while (fabs(x - xm) > tol2 - 0.5 * (b - a)) {
        double u, fu;
        int golden_step = 1;
        if (fabs(e) > tol1) {
            /* the parabola through (v, fv), (w, fw), (x, fx): its vertex is x + p/q */
            double r = (x - w) * (fx - fv);
            double q = (x - v) * (fx - fw);
            double p = (x - v) * q - (x - w) * r;
            double e_prev;
            q = 2.0 * (q - r);
            if (q > 0.0)
                p = -p;
            q = fabs(q);
            e_prev = e;
            e = d;
            if (fabs(p) < fabs(0.5 * q * e_prev) && p > q * (a - x) && p < q * (b - x)) {
                golden_step = 0;
                d = p / q;
                u = x + d;
                if (u - a < tol2 || b - u < tol2)
                    d = xm - x >= 0.0 ? tol1 : -tol1; /* not so near a bound */
            }
        }
        if (golden_step) {
            e = x >= xm ? a - x : b - x; /* into the larger part of the bracket */
            d = golden * e;
        }
        /* at least tol1 from x (a zero step goes up) */
        u = x + (d >= 0.0 ? 1.0 : -1.0) * (fabs(d) > tol1 ? fabs(d) : tol1);
        fu = f(u, ctx);
        ++nfev;
        if (fu <= fx) {
            if (u >= x)
                a = x;
            else
                b = x;
            v = w;
            fv = fw;
            w = x;
            fw = fx;
            x = u;
            fx = fu;
        } else {
            if (u < x)
                a = u;
            else
                b = u;
            if (fu <= fw || w == x) {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if (fu <= fv || v == x || v == w) {
                v = u;
                fv = fu;
            }
        }
        xm = 0.5 * (a + b);
        tol1 = sqrt_eps * fabs(x) + xatol / 3.0;
        tol2 = 2.0 * tol1;
        if (nfev >= maxiter)
            break;
    }
    if (fmin)
        *fmin = fx;
    return x;
}
