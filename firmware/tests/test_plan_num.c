/*
 * test_plan_num.c - cmocka tests of the planner's numerics (firmware/plan/emtraj_plan_num.c):
 * Brent's root finder and Brent's bounded minimiser on functions with known answers, their
 * tolerances, their failure codes, and the minimiser's iterates against values that
 * scipy.optimize.minimize_scalar(method="bounded") returns for the same functions (the
 * planner relies on the two following the same path).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "emtraj_plan_internal.h"

#define assert_close(a, b, tol) assert_close_((a), (b), (tol), #a, __FILE__, __LINE__)
static void assert_close_(double a, double b, double tol, const char *what, const char *file,
                          int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %.3g\n", what, a, b, tol);
        _fail(file, line);
    }
}

/* A test function with an evaluation counter. */
typedef struct {
    int calls;
    double shift; /* a parameter of some functions */
} counter_t;

static double wallis(double x, void *ctx) /* x^3 - 2x - 5: root 2.0945514815423265 */
{
    ((counter_t *)ctx)->calls++;
    return x * x * x - 2.0 * x - 5.0;
}

static double cosine(double x, void *ctx)
{
    ((counter_t *)ctx)->calls++;
    return cos(x);
}

static double exp_minus_2(double x, void *ctx) /* root ln 2 */
{
    ((counter_t *)ctx)->calls++;
    return exp(x) - 2.0;
}

static double ninth_power(double x, void *ctx) /* (x - shift)^9: interpolation is poor */
{
    double y = x - ((counter_t *)ctx)->shift;
    double y3 = y * y * y;
    ((counter_t *)ctx)->calls++;
    return y3 * y3 * y3;
}

static double nan_right(double x, void *ctx) /* finite left of 0.5, NaN right of it */
{
    ((counter_t *)ctx)->calls++;
    return x < 0.5 ? x - 0.9 : (double)NAN;
}

static double plus_one(double x, void *ctx)
{
    ((counter_t *)ctx)->calls++;
    return x * x + 1.0;
}

static double linear(double x, void *ctx)
{
    ((counter_t *)ctx)->calls++;
    return x - ((counter_t *)ctx)->shift;
}

static void test_root_polynomial(void **state)
{
    counter_t c = {0, 0.0};
    double r;
    (void)state;
    assert_int_equal(ep_brent_root(wallis, &c, 2.0, 3.0, 1e-30, 8.9e-16, 200, &r), 0);
    assert_close(r, 2.0945514815423265, 2e-15);
    assert_true(c.calls < 15);
}

static void test_root_cos_exp(void **state)
{
    counter_t c = {0, 0.0};
    double r;
    (void)state;
    assert_int_equal(ep_brent_root(cosine, &c, 0.0, 2.0, 1e-30, 8.9e-16, 200, &r), 0);
    assert_close(r, 1.5707963267948966, 4e-16);
    c.calls = 0;
    assert_int_equal(ep_brent_root(exp_minus_2, &c, -3.0, 5.0, 1e-30, 8.9e-16, 200, &r), 0);
    assert_close(r, 0.6931471805599453, 2e-16);
    /* the bracket may be given either way round */
    assert_int_equal(ep_brent_root(exp_minus_2, &c, 5.0, -3.0, 1e-30, 8.9e-16, 200, &r), 0);
    assert_close(r, 0.6931471805599453, 2e-16);
}

static void test_root_tolerance_honoured(void **state)
{
    counter_t loose = {0, 0.0}, tight = {0, 0.0};
    double r, xtol;
    (void)state;
    for (xtol = 1e-2; xtol >= 1e-12; xtol *= 1e-2) {
        loose.calls = 0;
        assert_int_equal(ep_brent_root(cosine, &loose, 0.0, 2.0, xtol, 8.9e-16, 200, &r), 0);
        assert_true(fabs(r - 1.5707963267948966) <= xtol + 8.9e-16 * fabs(r));
    }
    /* relative tolerance alone, far from 0 (the root 0 is outside the bracket first) */
    assert_int_equal(ep_brent_root(linear, &tight, 1e6, 3e6, 1e-300, 1e-9, 200, &r), -1);
    tight.shift = 2.123456789e6;
    assert_int_equal(ep_brent_root(linear, &tight, 1e6, 3e6, 1e-300, 1e-9, 200, &r), 0);
    assert_true(fabs(r - tight.shift) <= 1e-9 * fabs(r));
    /* a looser tolerance costs fewer evaluations than a tight one */
    loose.calls = tight.calls = 0;
    tight.shift = loose.shift = 0.3;
    assert_int_equal(ep_brent_root(ninth_power, &loose, 0.0, 1.0, 1e-3, 8.9e-16, 200, &r), 0);
    assert_true(fabs(r - 0.3) <= 1e-3);
    assert_int_equal(ep_brent_root(ninth_power, &tight, 0.0, 1.0, 1e-30, 8.9e-16, 500, &r), 0);
    assert_true(loose.calls < tight.calls);
}

static void test_root_bad_interpolation_still_converges(void **state)
{
    /* (x - 0.3)^9: the interpolants are nearly useless (scipy's brentq gives up after its
     * default 100 iterations here); the bisection fallback still closes the bracket (149
     * evaluations; Brent bounds the count by about the square of bisection's 55) */
    counter_t c = {0, 0.3};
    double r;
    (void)state;
    assert_int_equal(ep_brent_root(ninth_power, &c, 0.0, 1.0, 1e-30, 8.9e-16, 400, &r), 0);
    assert_close(r, 0.3, 1e-15);
    assert_true(c.calls < 400);
}

static void test_root_no_sign_change(void **state)
{
    counter_t c = {0, 0.0};
    double r = 0.0;
    (void)state;
    assert_int_equal(ep_brent_root(plus_one, &c, -1.0, 1.0, 1e-30, 8.9e-16, 200, &r), -1);
    assert_true(isnan(r));
    /* both ends negative, a pair of roots inside: still no bracket */
    assert_int_equal(ep_brent_root(cosine, &c, 1.0, 5.5, 1e-30, 8.9e-16, 200, &r), -1);
}

static void test_root_at_an_end(void **state)
{
    counter_t c = {0, 0.0};
    double r;
    (void)state;
    assert_int_equal(ep_brent_root(linear, &c, 0.0, 1.0, 1e-30, 8.9e-16, 200, &r), 0);
    assert_true(r == 0.0);
    c.shift = 1.0;
    assert_int_equal(ep_brent_root(linear, &c, 0.0, 1.0, 1e-30, 8.9e-16, 200, &r), 0);
    assert_true(r == 1.0);
}

static void test_root_maxiter(void **state)
{
    counter_t c = {0, 0.0};
    double r;
    (void)state;
    assert_int_equal(ep_brent_root(cosine, &c, 0.0, 2.0, 1e-30, 8.9e-16, 2, &r), -2);
    assert_int_equal(c.calls, 4); /* the two ends and maxiter steps */
    assert_true(r > 0.0 && r < 2.0); /* the last iterate */
}

static void test_root_nan(void **state)
{
    counter_t c = {0, 0.0};
    double r;
    (void)state;
    /* NaN at an end */
    assert_int_equal(ep_brent_root(nan_right, &c, 0.0, 1.0, 1e-30, 8.9e-16, 200, &r), -1);
    /* NaN met inside the bracket: the root of x - 0.9 lies in the NaN region */
    assert_int_equal(ep_brent_root(nan_right, &c, 0.0, 0.49, 1e-30, 8.9e-16, 200, &r), -1);
}

/* ---- minimiser ------------------------------------------------------------------------- */

static double wavy(double x, void *ctx) /* (x - 0.3)^2 + sin 3x */
{
    ((counter_t *)ctx)->calls++;
    return (x - 0.3) * (x - 0.3) + sin(3.0 * x);
}

static double exp_2x(double x, void *ctx) /* e^x - 2x: minimum at ln 2 */
{
    ((counter_t *)ctx)->calls++;
    return exp(x) - 2.0 * x;
}

static double square(double x, void *ctx)
{
    double y = x - ((counter_t *)ctx)->shift;
    ((counter_t *)ctx)->calls++;
    return y * y;
}

static double quartic(double x, void *ctx) /* (x - 1)^4: a flat minimum */
{
    double y = (x - 1.0) * (x - 1.0);
    ((counter_t *)ctx)->calls++;
    return y * y;
}

static double nan_hole(double x, void *ctx) /* (x - 2)^2, NaN on (2.6, 3) */
{
    ((counter_t *)ctx)->calls++;
    return x > 2.6 && x < 3.0 ? (double)NAN : (x - 2.0) * (x - 2.0);
}

static void test_min_polynomial(void **state)
{
    counter_t c = {0, 2.0};
    double fm, x;
    (void)state;
    x = ep_brent_min(square, &c, 0.0, 5.0, 1e-10, 500, &fm);
    /* the tolerance: xatol plus sqrt(eps) |x|; a parabola is fitted exactly */
    assert_close(x, 2.0, 1e-10 + 1.5e-8 * 2.0);
    assert_close(fm, 0.0, 1e-15);
    assert_true(c.calls < 15);
}

static void test_min_cos(void **state)
{
    counter_t c = {0, 0.0};
    double fm, x = ep_brent_min(cosine, &c, 3.0, 4.0, 1e-10, 500, &fm);
    (void)state;
    assert_close(x, 3.141592653589793, 1e-10 + 1.5e-8 * 3.2);
    assert_close(fm, -1.0, 1e-15);
}

static void test_min_same_iterates_as_scipy(void **state)
{
    /* scipy 1.17 minimize_scalar(f, bounds=(0, 2), method="bounded",
     * options={"xatol": 1e-10}): x, fun and nfev below.  The same path gives the same
     * bits (the arithmetic is the same, sin and exp are the same libm). */
    counter_t c = {0, 0.0};
    double fm, x = ep_brent_min(wavy, &c, 0.0, 2.0, 1e-10, 500, &fm);
    (void)state;
    assert_true(x == 1.3211833004892144);
    assert_true(fm == 0.310335628756809);
    assert_int_equal(c.calls, 12);
    c.calls = 0;
    x = ep_brent_min(exp_2x, &c, 0.0, 2.0, 1e-10, 500, &fm);
    assert_true(x == 0.6931471700377043);
    assert_true(fm == 0.6137056388801094);
    assert_int_equal(c.calls, 13);
    assert_close(x, 0.6931471805599453, 1e-10 + 1.5e-8 * 0.7);
}

static void test_min_flat(void **state)
{
    /* (x - 1)^4 is flat to third order: f resolves x only to about eps^(1/4) */
    counter_t c = {0, 0.0};
    double fm, x = ep_brent_min(quartic, &c, 0.0, 3.0, 1e-10, 500, &fm);
    (void)state;
    assert_true(x == 0.9999999998361176); /* scipy: the same point, 26 evaluations */
    assert_int_equal(c.calls, 26);
    assert_close(x, 1.0, 1e-4);
    assert_true(fm < 1e-16);
}

static void test_min_at_a_bound(void **state)
{
    /* f = x on [1, 2]: the minimiser closes in on the bound, never evaluating beyond it */
    counter_t c = {0, 0.0};
    double fm, x = ep_brent_min(linear, &c, 1.0, 2.0, 1e-6, 500, &fm);
    (void)state;
    assert_true(x > 1.0);
    assert_close(x, 1.0, 1e-6);
    assert_true(x == 1.0000005215121541); /* scipy: the same point, 30 evaluations */
    assert_int_equal(c.calls, 30);
    assert_true(fm == x);
    /* and at the upper bound */
    c.calls = 0;
    c.shift = 10.0;
    x = ep_brent_min(square, &c, -1.0, 1.0, 1e-8, 500, &fm);
    assert_true(x < 1.0);
    assert_close(x, 1.0, 1e-7);
}

static void test_min_maxiter(void **state)
{
    counter_t c = {0, 0.0};
    double fm, x = ep_brent_min(cosine, &c, 2.0, 4.5, 1e-10, 5, &fm);
    (void)state;
    assert_int_equal(c.calls, 5);
    assert_true(x >= 2.0 && x <= 4.5);
    assert_true(fm == cos(x)); /* the best point met */
}

static void test_min_nan_region(void **state)
{
    /* a NaN never wins: the minimiser ends at the finite minimum */
    counter_t c = {0, 0.0};
    double fm, x = ep_brent_min(nan_hole, &c, 0.0, 5.0, 1e-10, 500, &fm);
    (void)state;
    assert_close(x, 2.0, 1e-7);
    assert_false(isnan(fm));
}

static void test_min_degenerate_interval(void **state)
{
    counter_t c = {0, 0.5};
    double fm, x = ep_brent_min(square, &c, 0.25, 0.25, 1e-10, 500, &fm);
    (void)state;
    assert_true(x == 0.25);
    assert_int_equal(c.calls, 1);
    assert_true(fm == 0.0625);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_root_polynomial),
        cmocka_unit_test(test_root_cos_exp),
        cmocka_unit_test(test_root_tolerance_honoured),
        cmocka_unit_test(test_root_bad_interpolation_still_converges),
        cmocka_unit_test(test_root_no_sign_change),
        cmocka_unit_test(test_root_at_an_end),
        cmocka_unit_test(test_root_maxiter),
        cmocka_unit_test(test_root_nan),
        cmocka_unit_test(test_min_polynomial),
        cmocka_unit_test(test_min_cos),
        cmocka_unit_test(test_min_same_iterates_as_scipy),
        cmocka_unit_test(test_min_flat),
        cmocka_unit_test(test_min_at_a_bound),
        cmocka_unit_test(test_min_maxiter),
        cmocka_unit_test(test_min_nan_region),
        cmocka_unit_test(test_min_degenerate_interval),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
