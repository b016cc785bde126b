/*
 * test_plan_hybr.c - cmocka tests of the members' numerics (firmware/plan/emtraj_plan_hybr.c):
 * Powell's hybrid method (ep_hybr) and Powell's bounded direction-set method (ep_powell) on
 * the test systems of firmware/tests/hybr_ctypes.c (linked in: the same functions that
 * tests/firmware/test_cplan_hybr.py hands to scipy).  Roots and minima are asserted against their
 * known values, the evaluation counts against scipy's (scipy 1.17 reports 2 more for hybr:
 * its shape check and its wrapper's first call, both at x0), and the status codes, the
 * ftol early exit, the budget, the box and the argument checks on their own.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "emtraj_plan_dissip.h"

void hyt_eval(int sys, const double *x, double *f);
int hyt_solve(int sys, int n, double *x, double xtol, int maxfev, const double *ftol, double *fx,
              double *trace, int cap, int *nfev);
double hyt_minimise(int fn, int n, double *x, const double *lo, const double *hi, double xtol,
                    double ftol, int maxfev, double *trace, int cap, int *nfev);

#define CAP 4000 /* evaluations traced */

#define assert_close(a, b, tol) assert_close_((a), (b), (tol), #a, __FILE__, __LINE__)
static void assert_close_(double a, double b, double tol, const char *what, const char *file,
                          int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %.3g\n", what, a, b, tol);
        _fail(file, line);
    }
}

static double trace[CAP * 3];

/* ---- Powell's hybrid method ------------------------------------------------------------ */

typedef struct {
    int sys, n;
    double x0[3];
    double xtol;
    int maxfev;
    int status, nfev;   /* expected: ep_hybr's status, and scipy's nfev - 2 */
    double root[3];     /* expected x */
    double tol;         /* on x */
} hybr_case_t;

static void run_hybr_case(const hybr_case_t *c)
{
    double x[3], fx[3];
    int i, nfev = -1, status;
    for (i = 0; i < c->n; ++i)
        x[i] = c->x0[i];
    status = hyt_solve(c->sys, c->n, x, c->xtol, c->maxfev, NULL, fx, trace, CAP, &nfev);
    print_message("system %d: status %d, %d evaluations\n", c->sys, status, nfev);
    assert_int_equal(status, c->status);
    assert_int_equal(nfev, c->nfev);
    for (i = 0; i < c->n; ++i)
        assert_close(x[i], c->root[i], c->tol);
}

static void test_hybr_classic_roots(void **state)
{
    static const hybr_case_t cases[] = {
        /* Rosenbrock, from (-1.2, 1) */
        {0, 2, {-1.2, 1.0, 0}, 1e-13, 100, 0, 26, {1.0, 1.0, 0}, 1e-15},
        /* Powell's badly scaled function, scipy's default xtol and budget */
        {1, 2, {0.0, 1.0, 0}, 1.49012e-08, 600, 0, 177,
         {1.098159327798e-05, 9.106146739867, 0}, 1e-8},
        /* the helical valley, from (-1, 0, 0) */
        {3, 3, {-1.0, 0.0, 0.0}, 1e-13, 100, 0, 22, {1.0, 0.0, 0.0}, 1e-15},
        /* one unknown; the second from x0 = 0 (the absolute difference step) */
        {4, 1, {1.0, 0, 0}, 1e-13, 100, 0, 21, {2.0945514815423265, 0, 0}, 4.5e-16},
        {5, 1, {0.0, 0, 0}, 1e-13, 100, 0, 9, {0.7390851332151607, 0, 0}, 1.2e-16},
        /* three unknowns: the root (1, 2, 3) of sum, product and squares */
        {6, 3, {0.5, 2.5, 3.2}, 1e-13, 100, 0, 15, {1.0, 2.0, 3.0}, 2e-15},
        /* Broyden's tridiagonal function */
        {10, 3, {-1.0, -1.0, -1.0}, 1e-13, 100, 0, 22,
         {-0.5267728494436549, -0.56764890907647, -0.4103122228685842}, 1e-15},
        /* a domain: the first steps land where the wrapper answers 1e3 */
        {8, 2, {4.0, 1.0, 0}, 1e-13, 100, 0, 30, {0.09, 0.09, 0}, 1e-16},
    };
    size_t k;
    (void)state;
    for (k = 0; k < sizeof cases / sizeof cases[0]; ++k)
        run_hybr_case(&cases[k]);
}

static void test_hybr_no_progress(void **state)
{
    static const hybr_case_t cases[] = {
        /* Freudenstein-Roth from (0.5, -2) and (15, -2): the local minimum of |f| near
         * (11.41, -0.897), no root there */
        {2, 2, {0.5, -2.0, 0}, 1e-13, 100, 2, 34, {11.412708238997336, -0.8967944470469356, 0},
         1e-13},
        {2, 2, {15.0, -2.0, 0}, 1e-13, 100, 2, 30, {11.411738356402191, -0.8968269546832165, 0},
         1e-13},
        /* x1^2 + 1 has no zero: the iteration stalls at x1 = 0 */
        {7, 2, {1.0, 1.0, 0}, 1e-13, 100, 2, 16, {0.0, 0.0, 0}, 1e-15},
    };
    double x[2] = {1.0, 3.0}, fx[2];
    size_t k;
    int nfev = -1, status;
    (void)state;
    for (k = 0; k < sizeof cases / sizeof cases[0]; ++k)
        run_hybr_case(&cases[k]);
    /* a NaN beyond x1 = 1.45 fails every step there; x never moves.  Of hybrd's 15
     * evaluations fewer are made: the new Jacobian at x0, its first two trial points and the
     * NaN trial points met again to the bit are read back (which NaN an operation on two
     * passes on is the compiler's choice of operand order, so how many repeat varies) */
    status = hyt_solve(9, 2, x, 1e-13, 100, NULL, fx, trace, CAP, &nfev);
    print_message("system 9: status %d, %d evaluations\n", status, nfev);
    assert_int_equal(status, 2);
    assert_in_range(nfev, 3, 15 - 4);
    assert_true(x[0] == 1.0 && x[1] == 3.0);
}

static void test_hybr_budget(void **state)
{
    static const hybr_case_t cases[] = {
        /* the budget is checked after a step: a Jacobian before it may pass it by up to n */
        {0, 2, {-1.2, 1.0, 0}, 1e-13, 12, 1, 12, {0.4262405371620297, 0.21093598890693843, 0},
         0.0},
        {3, 3, {-1.0, 0.0, 0.0}, 1e-13, 12, 1, 15,
         {1.0085856689963928, 0.04427912452940358, 2.7584977635441987e-09}, 0.0},
        {1, 2, {0.0, 1.0, 0}, 1e-13, 100, 1, 100, {1.2179497744096927e-05, 8.210741951985295, 0},
         0.0},
    };
    size_t k;
    (void)state;
    for (k = 0; k < sizeof cases / sizeof cases[0]; ++k)
        run_hybr_case(&cases[k]);
}

/* dissip._hybr's early exit: the first evaluated point within ftol is the answer */
static int within(const double *f, const double *ftol, int n)
{
    int i;
    for (i = 0; i < n; ++i)
        if (!(fabs(f[i]) <= ftol[i]))
            return 0;
    return 1;
}

static void test_hybr_ftol_early_exit(void **state)
{
    static const double ftol2[2] = {1e-13, 1e-13}, ftol3[3] = {1e-13, 1e-13, 1e-15};
    static const struct {
        int sys, n;
        double x0[3];
        int nfev, nfev_full; /* with ftol (dissip._hybr's count), without */
    } cases[] = {
        {0, 2, {-1.2, 1.0, 0}, 26, 26},      {3, 3, {-1.0, 0.0, 0.0}, 22, 22},
        {6, 3, {0.5, 2.5, 3.2}, 14, 15},     {10, 3, {-1.0, -1.0, -1.0}, 15, 22},
        {8, 2, {4.0, 1.0, 0}, 28, 30},       {4, 1, {1.0, 0, 0}, 15, 21},
    };
    size_t k;
    (void)state;
    for (k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        const double *ftol = cases[k].n == 2 ? ftol2 : ftol3;
        double x[3], fx[3], f[3];
        int i, j, nfev = -1, n = cases[k].n;
        for (i = 0; i < n; ++i)
            x[i] = cases[k].x0[i];
        assert_int_equal(hyt_solve(cases[k].sys, n, x, 1e-13, 100, ftol, fx, trace, CAP, &nfev),
                         0);
        assert_int_equal(nfev, cases[k].nfev);
        assert_true(nfev <= cases[k].nfev_full);
        assert_true(within(fx, ftol, n));
        /* the point returned is the last one evaluated, and no earlier one met ftol */
        for (i = 0; i < n; ++i)
            assert_true(x[i] == trace[(nfev - 1) * n + i]);
        for (j = 0; j < nfev - 1; ++j) {
            hyt_eval(cases[k].sys, &trace[j * n], f);
            assert_false(within(f, ftol, n));
        }
    }
}

static void test_hybr_nonfinite_start(void **state)
{
    double x[2] = {2.0, 0.0}, fx[2];
    int nfev = -1;
    (void)state;
    assert_int_equal(hyt_solve(9, 2, x, 1e-13, 100, NULL, fx, trace, CAP, &nfev), 3);
    assert_int_equal(nfev, 1);
    assert_true(x[0] == 2.0 && x[1] == 0.0);
    assert_true(isnan(fx[0]));
}

static void test_hybr_bad_arguments(void **state)
{
    double x[4] = {1.0, 1.0, 1.0, 1.0}, fx[4];
    int nfev = -1;
    (void)state;
    assert_int_equal(hyt_solve(0, 0, x, 1e-13, 100, NULL, fx, NULL, 0, &nfev), -1);
    assert_int_equal(hyt_solve(0, 4, x, 1e-13, 100, NULL, fx, NULL, 0, &nfev), -1);
    assert_int_equal(hyt_solve(0, 2, x, 1e-13, 0, NULL, fx, NULL, 0, &nfev), -1);
    assert_int_equal(hyt_solve(0, 2, x, -1.0, 100, NULL, fx, NULL, 0, &nfev), -1);
    assert_int_equal(hyt_solve(0, 2, x, (double)NAN, 100, NULL, fx, NULL, 0, &nfev), -1);
    assert_int_equal(nfev, 0);
    /* fx may be NULL */
    assert_int_equal(hyt_solve(0, 2, x, 1e-13, 100, NULL, NULL, NULL, 0, &nfev), 0);
    assert_close(x[0], 1.0, 1e-15);
}

/* ---- Powell's direction-set method -------------------------------------------------------- */

typedef struct {
    int fn, n;
    double x0[3], lo[3], hi[3];
    int maxfev;
    int nfev;        /* scipy's */
    double f;        /* scipy's result */
    double xmin[3];  /* the minimum */
    double tol;      /* on x */
} powell_case_t;

static const powell_case_t powell_cases[] = {
    /* a tilted quadratic, minimum (1, -0.5) */
    {0, 2, {2.5, 2.0, 0}, {-3, -3, 0}, {3, 3, 0}, 400, 45, 0.0, {1.0, -0.5, 0}, 1e-15},
    /* Rosenbrock in the box [-2, 2] x [-1, 3] */
    {1, 2, {-1.2, 1.0, 0}, {-2, -1, 0}, {2, 3, 0}, 400, 42, 1.4294136084148542e-14,
     {1.0, 1.0, 0}, 3e-7},
    /* the minimum beyond the box: on the bound x1 = 2 */
    {2, 2, {0.5, 0.5, 0}, {0, -2, 0}, {2, 2, 0}, 400, 299, 1.875, {2.0, 0.75, 0}, 1e-12},
    /* three variables */
    {5, 3, {0.0, 0.0, 0.0}, {-3, -3, -3}, {3, 3, 3}, 400, 104, 1.0, {0.5, -1.0, 2.0}, 4e-9},
    /* the planner's kind of penalty outside the unit disc (growing away from the origin):
     * the coordinate searches stall on the disc's edge at (1, 0.001), as scipy's do, above
     * the constrained optimum (0.707, 0.707) */
    {3, 2, {0.0, 0.0, 0}, {-2, -2, 0}, {2, 2, 0}, 400, 120, 0.9977818606051768,
     {0.9999993840906927, 0.0011096853984430576, 0}, 1e-15},
    /* +inf beyond x1 + x2 = 1.2: stalls at the corner (1, 0.2), as scipy */
    {4, 2, {0.0, 0.0, 0}, {-2, -2, 0}, {2, 2, 0}, 400, 83, 0.6400006086096987,
     {0.9999999999999998, 0.19999961961902876, 0}, 1e-15},
};

static void test_powell_minima(void **state)
{
    size_t k;
    (void)state;
    for (k = 0; k < sizeof powell_cases / sizeof powell_cases[0]; ++k) {
        const powell_case_t *c = &powell_cases[k];
        double x[3];
        int i, j, nfev = -1;
        double f;
        for (i = 0; i < c->n; ++i)
            x[i] = c->x0[i];
        f = hyt_minimise(c->fn, c->n, x, c->lo, c->hi, 1e-6, 1e-8, c->maxfev, trace, CAP, &nfev);
        print_message("function %d: f %.17g, %d evaluations\n", c->fn, f, nfev);
        assert_int_equal(nfev, c->nfev);
        assert_true(f == c->f);
        for (i = 0; i < c->n; ++i)
            assert_close(x[i], c->xmin[i], c->tol);
        /* every evaluation inside the box */
        for (j = 0; j < nfev; ++j)
            for (i = 0; i < c->n; ++i)
                assert_true(trace[j * c->n + i] >= c->lo[i] && trace[j * c->n + i] <= c->hi[i]);
    }
}

static void test_powell_budget(void **state)
{
    size_t k;
    (void)state;
    /* an evaluation asked for beyond maxfev ends the search: never more than maxfev */
    for (k = 0; k < sizeof powell_cases / sizeof powell_cases[0]; ++k) {
        const powell_case_t *c = &powell_cases[k];
        int budget;
        for (budget = 1; budget <= 60; budget += 7) {
            double x[3];
            int i, nfev = -1;
            double f;
            for (i = 0; i < c->n; ++i)
                x[i] = c->x0[i];
            f = hyt_minimise(c->fn, c->n, x, c->lo, c->hi, 1e-6, 1e-8, budget, trace, CAP,
                             &nfev);
            assert_true(nfev <= budget && nfev <= c->nfev);
            assert_true(isfinite(f));
        }
    }
    /* scipy's default budget, 1000 n: the same run as with 400 here */
    {
        const powell_case_t *c = &powell_cases[2];
        double x[2] = {c->x0[0], c->x0[1]};
        int nfev = -1;
        double f = hyt_minimise(c->fn, 2, x, c->lo, c->hi, 1e-6, 1e-8, 0, trace, CAP, &nfev);
        assert_int_equal(nfev, c->nfev);
        assert_true(f == c->f);
    }
}

static void test_powell_bad_arguments(void **state)
{
    double x[4] = {0.0, 0.0, 0.0, 0.0}, lo[4] = {-1, -1, -1, -1}, hi[4] = {1, 1, 1, 1};
    int nfev = -1;
    (void)state;
    assert_true(isnan(hyt_minimise(0, 4, x, lo, hi, 1e-6, 1e-8, 400, NULL, 0, &nfev)));
    assert_true(isnan(hyt_minimise(0, 0, x, lo, hi, 1e-6, 1e-8, 400, NULL, 0, &nfev)));
    hi[1] = (double)INFINITY;
    assert_true(isnan(hyt_minimise(0, 2, x, lo, hi, 1e-6, 1e-8, 400, NULL, 0, &nfev)));
    assert_int_equal(nfev, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hybr_classic_roots),
        cmocka_unit_test(test_hybr_no_progress),
        cmocka_unit_test(test_hybr_budget),
        cmocka_unit_test(test_hybr_ftol_early_exit),
        cmocka_unit_test(test_hybr_nonfinite_start),
        cmocka_unit_test(test_hybr_bad_arguments),
        cmocka_unit_test(test_powell_minima),
        cmocka_unit_test(test_powell_budget),
        cmocka_unit_test(test_powell_bad_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
