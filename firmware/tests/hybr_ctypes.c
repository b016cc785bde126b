/*
 * hybr_ctypes.c - test systems and thin wrappers around ep_hybr and ep_powell
 * (firmware/plan/emtraj_plan_hybr.c) for tests/firmware/test_cplan_hybr.py, which runs scipy's hybr
 * and Powell on the same functions (through hyt_eval and hyt_value) and compares the
 * points each side evaluates.  Built only into the test library (`make -C firmware/plan
 * hybr-lib`), so that the engine's library carries no test API.
 *
 * The systems (hyt_eval: n residuals of n unknowns):
 *   0 Rosenbrock             10 (x2 - x1^2), 1 - x1                   root (1, 1)
 *   1 Powell, badly scaled   1e4 x1 x2 - 1, e^-x1 + e^-x2 - 1.0001     root (1.098e-5, 9.106)
 *   2 Freudenstein-Roth      -13 + x1 + ((5 - x2) x2 - 2) x2,
 *                            -29 + x1 + ((x2 + 1) x2 - 14) x2         root (5, 4), and a
 *                                                                     local minimum of |f|
 *   3 helical valley         10 (x3 - 10 theta), 10 (r - 1), x3        root (1, 0, 0)
 *   4 Wallis' cubic          x^3 - 2 x - 5                             root 2.0945514815423265
 *   5 cos x - x                                                        root 0.7390851332151607
 *   6 sum, product and squares of three unknowns = 6, 6, 14            roots: (1, 2, 3) permuted
 *   7 no root                x1^2 + 1, x1 + x2
 *   8 a member's domain      sqrt(x1) - 0.3, x2 - x1 for x1 > 0, else 1e3 each (as the
 *                            planner's wrapper answers an infeasible member)  root (0.09, 0.09)
 *   9 a NaN region           x1^2 - 2, x2 - x1 / 2; NaN for x1 > 1.45  root (sqrt 2, sqrt 2 / 2)
 *  10 Broyden tridiagonal    (3 - 2 x_i) x_i - x_{i-1} - 2 x_{i+1} + 1 (n = 3)
 *  11 a singular Jacobian    x1 - 1, 2 (x1 - 1) (x2 absent: a zero column, zero pivots)
 * and hyt_eval_poly: quadratic systems with given coefficients (random ones in the test).
 * The functions (hyt_value: one value of n variables, for the bounded Powell search):
 *   0 a tilted quadratic, 1 Rosenbrock, 2 a minimum beyond the box (on a bound),
 *   3 a penalty outside the unit disc growing with the distance to the origin (as the
 *     planner's search penalises an infeasible member), 4 +inf outside x1 + x2 <= 1.2,
 *   5 a quadratic of three variables.
 */
#include <math.h>
#include <stddef.h>

#include "emtraj_plan_dissip.h"

void hyt_eval(int sys, const double *x, double *f);
void hyt_eval_poly(int n, const double *coef, const double *x, double *f);
int hyt_solve_poly(int n, const double *coef, double *x, double xtol, int maxfev, double *fx,
                   double *trace, int cap, int *nfev);
int hyt_solve(int sys, int n, double *x, double xtol, int maxfev, const double *ftol, double *fx,
              double *trace, int cap, int *nfev);
double hyt_value(int fn, const double *x);
double hyt_minimise(int fn, int n, double *x, const double *lo, const double *hi, double xtol,
                    double ftol, int maxfev, double *trace, int cap, int *nfev);

void hyt_eval(int sys, const double *x, double *f)
{
    const double two_pi = 6.283185307179586; /* 2 pi */
    switch (sys) {
    case 0:
        f[0] = 10.0 * (x[1] - x[0] * x[0]);
        f[1] = 1.0 - x[0];
        break;
    case 1:
        f[0] = 1e4 * x[0] * x[1] - 1.0;
        f[1] = exp(-x[0]) + exp(-x[1]) - 1.0001;
        break;
    case 2:
        f[0] = -13.0 + x[0] + ((5.0 - x[1]) * x[1] - 2.0) * x[1];
        f[1] = -29.0 + x[0] + ((x[1] + 1.0) * x[1] - 14.0) * x[1];
        break;
    case 3: {
        double theta = atan(x[1] / x[0]) / two_pi;
        if (x[0] < 0.0)
            theta += 0.5;
        f[0] = 10.0 * (x[2] - 10.0 * theta);
        f[1] = 10.0 * (sqrt(x[0] * x[0] + x[1] * x[1]) - 1.0);
        f[2] = x[2];
        break;
    }
    case 4:
        f[0] = x[0] * x[0] * x[0] - 2.0 * x[0] - 5.0;
        break;
    case 5:
        f[0] = cos(x[0]) - x[0];
        break;
    case 6:
        f[0] = x[0] + x[1] + x[2] - 6.0;
        f[1] = x[0] * x[1] * x[2] - 6.0;
        f[2] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 14.0;
        break;
    case 7:
        f[0] = x[0] * x[0] + 1.0;
        f[1] = x[0] + x[1];
        break;
    case 8:
        if (x[0] > 0.0) {
            f[0] = sqrt(x[0]) - 0.3;
            f[1] = x[1] - x[0];
        } else {
            f[0] = f[1] = 1e3;
        }
        break;
    case 9:
        if (x[0] > 1.45) {
            f[0] = f[1] = (double)NAN;
        } else {
            f[0] = x[0] * x[0] - 2.0;
            f[1] = x[1] - 0.5 * x[0];
        }
        break;
    case 10:
        f[0] = (3.0 - 2.0 * x[0]) * x[0] - 2.0 * x[1] + 1.0;
        f[1] = (3.0 - 2.0 * x[1]) * x[1] - x[0] - 2.0 * x[2] + 1.0;
        f[2] = (3.0 - 2.0 * x[2]) * x[2] - x[1] + 1.0;
        break;
    case 11:
        f[0] = x[0] - 1.0;
        f[1] = 2.0 * (x[0] - 1.0);
        break;
    default:
        f[0] = (double)NAN;
    }
}

/* f_i = c_i + sum_j b_ij x_j + sum_{j <= k} a_ijk x_j x_k, the coefficients of each f_i in
 * that order (1 + n + n (n + 1) / 2 of them), summed in that order. */
void hyt_eval_poly(int n, const double *coef, const double *x, double *f)
{
    int i, j, k;
    for (i = 0; i < n; ++i) {
        double sum = *coef++;
        for (j = 0; j < n; ++j)
            sum += *coef++ * x[j];
        for (j = 0; j < n; ++j)
            for (k = j; k < n; ++k)
                sum += *coef++ * x[j] * x[k];
        f[i] = sum;
    }
}

typedef struct {
    int sys, n, nfev, cap;
    double *trace; /* every evaluated point, n values each (up to cap points) */
} hyt_ctx_t;

static void record(hyt_ctx_t *c, const double *x)
{
    int i;
    if (c->trace != NULL && c->nfev < c->cap)
        for (i = 0; i < c->n; ++i)
            c->trace[c->nfev * c->n + i] = x[i];
    c->nfev++;
}

static void system_fn(const double *x, double *fx, void *ctx)
{
    hyt_ctx_t *c = ctx;
    record(c, x);
    hyt_eval(c->sys, x, fx);
}

int hyt_solve(int sys, int n, double *x, double xtol, int maxfev, const double *ftol, double *fx,
              double *trace, int cap, int *nfev)
{
    hyt_ctx_t c;
    int status;
    c.sys = sys;
    c.n = n;
    c.nfev = 0;
    c.cap = cap;
    c.trace = trace;
    status = ep_hybr(system_fn, &c, n, x, xtol, maxfev, ftol, fx);
    *nfev = c.nfev;
    return status;
}

typedef struct {
    hyt_ctx_t base;
    const double *coef;
} hyt_poly_ctx_t;

static void poly_fn(const double *x, double *fx, void *ctx)
{
    hyt_poly_ctx_t *c = ctx;
    record(&c->base, x);
    hyt_eval_poly(c->base.n, c->coef, x, fx);
}

int hyt_solve_poly(int n, const double *coef, double *x, double xtol, int maxfev, double *fx,
                   double *trace, int cap, int *nfev)
{
    hyt_poly_ctx_t c;
    int status;
    c.base.sys = -1;
    c.base.n = n;
    c.base.nfev = 0;
    c.base.cap = cap;
    c.base.trace = trace;
    c.coef = coef;
    status = ep_hybr(poly_fn, &c, n, x, xtol, maxfev, NULL, fx);
    *nfev = c.base.nfev;
    return status;
}

double hyt_value(int fn, const double *x)
{
    double r2, big = 10.0; /* the penalty's scale (the planner's: 10 times the anchor's) */
    switch (fn) {
    case 0: {
        double a = x[0] - 1.0, b = x[1] + 0.5;
        return a * a + 4.0 * b * b + 1.5 * a * b;
    }
    case 1: {
        double a = x[1] - x[0] * x[0], b = 1.0 - x[0];
        return 100.0 * a * a + b * b;
    }
    case 2: {
        double a = x[0] - 3.0, b = x[1] - 1.0;
        return a * a + 2.0 * b * b + 0.5 * x[0] * x[1];
    }
    case 3:
        r2 = x[0] * x[0] + x[1] * x[1];
        if (r2 <= 1.0) {
            double a = x[0] - 1.0, b = x[1] - 1.0;
            return a * a + b * b;
        }
        return big * (1.0 + sqrt(r2));
    case 4:
        if (x[0] + x[1] <= 1.2) {
            double a = x[0] - 1.0, b = x[1] - 1.0;
            return a * a + b * b;
        }
        return (double)INFINITY;
    case 5: {
        double a = x[0] - 0.5, b = x[1] + 1.0, c = x[2] - 2.0;
        return a * a + 3.0 * b * b + 0.5 * c * c + a * b - 0.4 * b * c + 1.0;
    }
    default:
        return (double)NAN;
    }
}

static double value_fn(const double *x, void *ctx)
{
    hyt_ctx_t *c = ctx;
    record(c, x);
    return hyt_value(c->sys, x);
}

double hyt_minimise(int fn, int n, double *x, const double *lo, const double *hi, double xtol,
                    double ftol, int maxfev, double *trace, int cap, int *nfev)
{
    hyt_ctx_t c;
    double f;
    c.sys = fn;
    c.n = n;
    c.nfev = 0;
    c.cap = cap;
    c.trace = trace;
    f = ep_powell(value_fn, &c, n, x, lo, hi, xtol, ftol, maxfev);
    *nfev = c.nfev;
    return f;
}
