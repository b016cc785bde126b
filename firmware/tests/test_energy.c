/*
 * test_energy.c - cmocka tests of firmware/core/emtraj_energy: the integrals
 * of v i (E, with regeneration) and of max(v i, 0) (E-hat, without).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "emtraj_energy.h"
#include "test_support.h"

static void test_constant_power(void **state)
{
    emtraj_energy_t m;
    int k;
    (void)state;
    emtraj_energy_init(&m);
    assert_true(emtraj_energy_regen(&m) == EMTRAJ_R(0.0));
    for (k = 0; k < 10000; k++) /* 2 V, 0.5 A for 1 s at 10 kHz */
        assert_int_equal(emtraj_energy_add(&m, EMTRAJ_R(2.0), EMTRAJ_R(0.5), EMTRAJ_R(1e-4)), 0);
    assert_close(emtraj_energy_regen(&m), 1.0, 1e-6);
    assert_close(emtraj_energy_no_regen(&m), 1.0, 1e-6);
    assert_close(emtraj_energy_time(&m), 1.0, 1e-6);
    assert_close(m.peak_power, 1.0, 1e-7);
    assert_int_equal(m.samples, 10000u);
}

static void test_negative_power_is_not_counted_without_regeneration(void **state)
{
    emtraj_energy_t m;
    int k;
    (void)state;
    emtraj_energy_init(&m);
    for (k = 0; k < 1000; k++) {
        emtraj_energy_add(&m, EMTRAJ_R(3.0), EMTRAJ_R(1.0), EMTRAJ_R(1e-3));  /* +3 W, motoring */
        emtraj_energy_add(&m, EMTRAJ_R(3.0), EMTRAJ_R(-1.0), EMTRAJ_R(1e-3)); /* -3 W, braking */
        emtraj_energy_add(&m, EMTRAJ_R(-2.0), EMTRAJ_R(-1.0), EMTRAJ_R(1e-3)); /* +2 W, motoring backwards */
    }
    assert_close(emtraj_energy_regen(&m), 2.0, 1e-5);    /* (3 - 3 + 2) W x 1 s */
    assert_close(emtraj_energy_no_regen(&m), 5.0, 1e-5); /* (3 + 2) W x 1 s */
}

static void test_sine_power(void **state)
{
    /* P = sin(2 pi t) over one period: integral 0, positive part 1/pi */
    emtraj_energy_t m;
    const int n = 100000;
    int k;
    (void)state;
    emtraj_energy_init(&m);
    for (k = 1; k <= n; k++) {
        double t = (k - 0.5) / n;
        emtraj_energy_add(&m, (emtraj_real)sin(6.283185307179586 * t), EMTRAJ_R(1.0), (emtraj_real)(1.0 / n));
    }
    assert_close(emtraj_energy_regen(&m), 0.0, 1e-6);
    assert_close(emtraj_energy_no_regen(&m), 1.0 / 3.141592653589793, 1e-6);
}

static void test_compensated_sum(void **state)
{
    /* 1e6 samples of 1e-7 J each: a naive float sum drifts by ~1e-2 relative */
    emtraj_energy_t m;
    int k;
    (void)state;
    emtraj_energy_init(&m);
    for (k = 0; k < 1000000; k++)
        emtraj_energy_add(&m, EMTRAJ_R(0.1), EMTRAJ_R(0.01), EMTRAJ_R(1e-4));
    assert_close(emtraj_energy_regen(&m), 0.1, 1e-6);
    assert_close(emtraj_energy_time(&m), 100.0, 1e-3);
}

static void test_bad_samples_are_ignored(void **state)
{
    emtraj_energy_t m;
    (void)state;
    emtraj_energy_init(&m);
    assert_int_equal(emtraj_energy_add(&m, (emtraj_real)NAN, EMTRAJ_R(1.0), EMTRAJ_R(1e-3)), -1);
    assert_int_equal(emtraj_energy_add(&m, EMTRAJ_R(1.0), (emtraj_real)INFINITY, EMTRAJ_R(1e-3)), -1);
    assert_int_equal(emtraj_energy_add(&m, EMTRAJ_R(1.0), EMTRAJ_R(1.0), EMTRAJ_R(-1e-3)), -1);
    assert_int_equal(emtraj_energy_add(&m, EMTRAJ_R(1.0), EMTRAJ_R(1.0), (emtraj_real)NAN), -1);
    assert_int_equal(m.samples, 0u);
    assert_true(emtraj_energy_regen(&m) == EMTRAJ_R(0.0));
    assert_true(emtraj_energy_no_regen(&m) == EMTRAJ_R(0.0));
}

/* An overflowing p dt (or sum) must not poison the compensated sums with inf - inf = NaN:
 * the sample is refused and every sum stays as it was. */
static void test_overflow_cannot_poison_the_sums(void **state)
{
#ifdef EMTRAJ_FLOAT
    const emtraj_real huge = EMTRAJ_R(1e19), sum_dt = EMTRAJ_R(2.0); /* huge^2 sum_dt: 2e38, twice is inf */
#else
    const emtraj_real huge = EMTRAJ_R(1e154), sum_dt = EMTRAJ_R(1.0); /* 1e308, twice is inf */
#endif
    emtraj_energy_t m;
    int k;
    (void)state;
    emtraj_energy_init(&m);
    for (k = 0; k < 10; k++)
        assert_int_equal(emtraj_energy_add(&m, EMTRAJ_R(2.0), EMTRAJ_R(0.5), EMTRAJ_R(0.1)), 0);
    /* v i finite, v i dt not (dt 1e4 s: a runaway clock) */
    assert_int_equal(emtraj_energy_add(&m, huge, huge, EMTRAJ_R(1e4)), -1);
    /* v i itself overflows */
    assert_int_equal(emtraj_energy_add(&m, huge * EMTRAJ_R(1e10), huge, EMTRAJ_R(1e-3)), -1);
    /* a finite term whose sum would overflow */
    assert_int_equal(emtraj_energy_add(&m, huge, huge, sum_dt), 0);
    assert_int_equal(emtraj_energy_add(&m, huge, huge, sum_dt), -1);
    assert_int_equal(m.samples, 11u);
    assert_true(EMTRAJ_ISFINITE(emtraj_energy_regen(&m)) && EMTRAJ_ISFINITE(emtraj_energy_no_regen(&m)));
    assert_true(EMTRAJ_ISFINITE(m.regen.comp) && EMTRAJ_ISFINITE(m.no_regen.comp));
    assert_close(emtraj_energy_time(&m), 1.0 + (double)sum_dt, 1e-5);
    /* and the meter goes on counting normal samples */
    emtraj_energy_init(&m);
    assert_int_equal(emtraj_energy_add(&m, huge, huge, EMTRAJ_R(1e4)), -1);
    assert_int_equal(emtraj_energy_add(&m, EMTRAJ_R(2.0), EMTRAJ_R(0.5), EMTRAJ_R(0.1)), 0);
    assert_close(emtraj_energy_regen(&m), 0.1, 1e-7);
    assert_close(emtraj_energy_time(&m), 0.1, 1e-7);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_constant_power),
        cmocka_unit_test(test_negative_power_is_not_counted_without_regeneration),
        cmocka_unit_test(test_sine_power),
        cmocka_unit_test(test_compensated_sum),
        cmocka_unit_test(test_bad_samples_are_ignored),
        cmocka_unit_test(test_overflow_cannot_poison_the_sums),
    };
    return cmocka_run_group_tests_name("emtraj_energy", tests, NULL, NULL);
}
