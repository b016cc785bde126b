/*
 * test_plant.c - cmocka tests of the simulated plant (firmware/sim/emtraj_plant):
 * the exact discretisation against closed forms, stiction without chatter,
 * drive saturation, encoder quantisation, seeded noise, and the closed-loop
 * runner's determinism.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "emtraj_plant.h"
#include "emtraj_sim.h"
#include "test_support.h"

static void test_expm(void **state)
{
    /* exp([[0, w], [-w, 0]]) is a rotation; exp(diag) is diag(exp) */
    double a[4] = {0.0, 2.0, -2.0, 0.0}, e[4];
    double d[9] = {-30.0, 0, 0, 0, 1.5, 0, 0, 0, 0}, ed[9];
    (void)state;
    emtraj_expm(2, a, e);
    assert_close(e[0], cos(2.0), 1e-14);
    assert_close(e[1], sin(2.0), 1e-14);
    assert_close(e[2], -sin(2.0), 1e-14);
    assert_close(e[3], cos(2.0), 1e-14);
    emtraj_expm(3, d, ed);
    assert_close(ed[0] / exp(-30.0), 1.0, 1e-12);
    assert_close(ed[4], exp(1.5), 1e-13);
    assert_close(ed[8], 1.0, 0.0);
    assert_close(ed[1], 0.0, 0.0);
}

static void test_rng(void **state)
{
    emtraj_rng_t a, b;
    double s = 0.0, s2 = 0.0;
    const int n = 200000;
    int k;
    (void)state;
    emtraj_rng_seed(&a, 42u);
    emtraj_rng_seed(&b, 42u);
    for (k = 0; k < 1000; k++)
        assert_true(emtraj_rng_next(&a) == emtraj_rng_next(&b));
    emtraj_rng_seed(&b, 43u);
    assert_true(emtraj_rng_next(&a) != emtraj_rng_next(&b));
    for (k = 0; k < n; k++) {
        double g = emtraj_rng_gauss(&a);
        s += g;
        s2 += g * g;
    }
    assert_close(s / n, 0.0, 0.01);
    assert_close(sqrt(s2 / n), 1.0, 0.01);
    for (k = 0; k < 1000; k++) {
        double u = emtraj_rng_uniform(&a);
        assert_true(u >= 0.0 && u < 1.0);
    }
}

/* La = 0, no Coulomb: constant voltage from rest gives
 * w(t) = w_ss (1 - exp(-t / tau_m)), w_ss = kt v / (kt^2 + Ra F), tau_m = Ra I / (kt^2 + Ra F)
 * and the energy integral of v i = v (v - kt w) / Ra in closed form. */
static void test_step_response_closed_form(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    const double v = 5.0, den = LAB_KT * LAB_KT + LAB_RA * LAB_F;
    const double w_ss = LAB_KT * v / den, tau = LAB_RA * LAB_I / den;
    double t, w, th, e;
    int k;
    (void)state;
    lab_plant_params(&p, 0.0, 1e-4);
    p.coulomb_torque = 0.0;
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 1u), 0);
    emtraj_plant_set_reference(&pl, v / p.drive_gain);
    for (k = 0; k < 5000; k++)
        emtraj_plant_step(&pl);
    t = 0.5;
    w = w_ss * (1.0 - exp(-t / tau));
    th = w_ss * (t - tau * (1.0 - exp(-t / tau)));
    e = v / LAB_RA * (v * t - LAB_KT * th);
    assert_close(pl.omega, w, 1e-9 * w_ss);
    assert_close(pl.theta, th, 1e-9 * w_ss);
    assert_close(pl.current, (v - LAB_KT * w) / LAB_RA, 1e-12);
    assert_close(pl.e_true_regen, e, 1e-9 * e);
    assert_close(pl.e_true_no_regen, e, 1e-9 * e);
    assert_close(pl.time, t, 1e-12);
}

/* With La the same steady state; the current settles with La / Ra. */
static void test_inductance_steady_state(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    const double v = 5.0, den = LAB_KT * LAB_KT + LAB_RA * LAB_F;
    const double w_ss = (LAB_KT * v - LAB_RA * LAB_C) / den;
    int k;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 1u), 0);
    emtraj_plant_set_reference(&pl, v / p.drive_gain);
    emtraj_plant_step(&pl); /* 100 us = 5.4 La/Ra: the current has nearly reached v / Ra */
    assert_close(pl.current, v / LAB_RA, 0.02 * v / LAB_RA);
    for (k = 0; k < 20000; k++)
        emtraj_plant_step(&pl);
    assert_close(pl.omega, w_ss, 1e-6 * w_ss);
    assert_close(pl.current, (v - LAB_KT * w_ss) / LAB_RA, 1e-9);
}

/* Below the Coulomb torque the rotor stays stuck: w exactly 0, theta frozen. */
static void test_stiction_holds(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    const double v = 0.9 * LAB_C / LAB_KT * LAB_RA; /* 90 % of the breakaway voltage */
    int k;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    assert_int_equal(emtraj_plant_init(&pl, &p, 3.0, 5u), 0);
    emtraj_plant_set_reference(&pl, v / p.drive_gain);
    for (k = 0; k < 10000; k++) {
        emtraj_plant_step(&pl);
        assert_true(pl.omega == 0.0 && pl.theta == 3.0 && pl.stuck);
    }
    assert_close(pl.current, v / LAB_RA, 1e-12);
    /* above it the rotor breaks away in the direction of the torque */
    emtraj_plant_set_reference(&pl, -1.2 * LAB_C / LAB_KT * LAB_RA / p.drive_gain);
    for (k = 0; k < 100; k++)
        emtraj_plant_step(&pl);
    assert_false(pl.stuck);
    assert_true(pl.omega < 0.0 && pl.theta < 3.0);
}

/* Coasting to rest at 0 V: the rotor stops and stays stopped (no chatter). */
static void test_stops_without_chatter(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    double theta_stop = 0.0;
    int k, stopped_at = -1, flips = 0, was_stuck = 0;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 5u), 0);
    emtraj_plant_set_reference(&pl, 2.0);
    for (k = 0; k < 5000; k++)
        emtraj_plant_step(&pl);
    assert_true(pl.omega > 50.0);
    emtraj_plant_set_reference(&pl, 0.0); /* short the motor: back-EMF braking + friction */
    for (k = 0; k < 50000; k++) {
        emtraj_plant_step(&pl);
        if (pl.stuck != was_stuck)
            flips++;
        was_stuck = pl.stuck;
        if (pl.stuck && stopped_at < 0) {
            stopped_at = k;
            theta_stop = pl.theta;
        }
    }
    assert_true(stopped_at > 0);
    assert_int_equal(flips, 1);
    assert_true(pl.omega == 0.0 && pl.theta == theta_stop);
    assert_true(fabs(pl.current) < 1e-12);
}

static void test_gravity_back_drives(void **state)
{
    /* gravity larger than Coulomb: at 0 V the axis falls (negative direction) */
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    int k;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    p.gravity_torque = 2.0 * LAB_C;
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 5u), 0);
    for (k = 0; k < 1000; k++)
        emtraj_plant_step(&pl);
    assert_true(pl.omega < 0.0);
    /* held exactly by the gravity voltage: stays put */
    lab_plant_params(&p, 0.0, 1e-4);
    p.gravity_torque = 2.0 * LAB_C;
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 5u), 0);
    emtraj_plant_set_reference(&pl, 2.0 * LAB_C / LAB_KT * LAB_RA / p.drive_gain);
    for (k = 0; k < 1000; k++)
        emtraj_plant_step(&pl);
    assert_true(pl.stuck && pl.theta == 0.0);
}

static void test_drive_saturation(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 1u), 0);
    assert_close(emtraj_plant_set_reference(&pl, 20.0), 24.0, 0.0);
    assert_close(emtraj_plant_set_reference(&pl, -20.0), -24.0, 0.0);
    assert_close(emtraj_plant_set_reference(&pl, 5.0), 12.0, 1e-12);
    assert_close(emtraj_plant_set_reference(&pl, NAN), 0.0, 0.0);
}

static void test_encoder_quantisation(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    const double q = 6.283185307179586 / 4096.0;
    int k;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    assert_int_equal(emtraj_plant_init(&pl, &p, 10.0, 9u), 0);
    assert_int_equal(emtraj_plant_encoder_counts(&pl), 0);
    assert_close(emtraj_plant_encoder_pos(&pl), 10.0, 0.0);
    for (k = -5000; k <= 5000; k++) {
        double pos;
        pl.theta = 10.0 + k * 1.37e-4;
        pos = emtraj_plant_encoder_pos(&pl);
        assert_true(fabs(pos - pl.theta) < q);
        /* on the count grid */
        assert_close((pos - 10.0) / q, floor((pos - 10.0) / q + 0.5), 1e-6);
    }
}

static void test_measurement_noise(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t a, b;
    double sv = 0.0, sv2 = 0.0, si2 = 0.0;
    const int n = 100000;
    int k;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    p.voltage_noise = 0.02;
    p.current_noise = 2e-4;
    assert_int_equal(emtraj_plant_init(&a, &p, 0.0, 77u), 0);
    assert_int_equal(emtraj_plant_init(&b, &p, 0.0, 77u), 0);
    for (k = 0; k < n; k++) {
        double va, ia, vb, ib;
        emtraj_plant_measure(&a, &va, &ia);
        emtraj_plant_measure(&b, &vb, &ib);
        assert_true(va == vb && ia == ib); /* same seed, same noise */
        sv += va;
        sv2 += va * va;
        si2 += ia * ia;
    }
    assert_close(sv / n, 0.0, 0.001);
    assert_close(sqrt(sv2 / n), 0.02, 0.0005);
    assert_close(sqrt(si2 / n), 2e-4, 5e-6);
}

/* La = 0 on a fast axis (the 400 W servo: tau_m = 0.125 ms): each tick's voltage
 * step makes a current spike that decays within a sub-step or two.  The meter
 * samples the sub-step's mean current, so the metered E (v i_meas h summed) is
 * the exact integral at any number of sub-steps, and the plant's true E-hat
 * (split at the exact zero crossing of the exponential current) is too. */
static void run_steps(unsigned substeps, double *e_meter, double *e_true, double *ehat_true)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    const double T = 1e-3;
    unsigned k, s;
    lab_plant_params(&p, 0.0, T / substeps);
    p.inertia = 3e-5;
    p.viscous_friction = 1e-4;
    p.coulomb_torque = 0.02;
    p.resistance = 1.5;
    p.torque_constant = 0.6;
    p.drive_gain = 1.0;
    p.supply_voltage = 100.0;
    assert_int_equal(emtraj_plant_init(&pl, &p, 0.0, 3u), 0);
    *e_meter = 0.0;
    for (k = 0; k < 200u; k++) {
        /* a ramp up and down in 1 ms steps: accelerating, then braking (negative power) */
        const double v = (k < 100u) ? 0.5 * k : 0.5 * (200u - k) - 10.0;
        emtraj_plant_set_reference(&pl, v);
        for (s = 0; s < substeps; s++) {
            double vm, im;
            emtraj_plant_step(&pl);
            emtraj_plant_measure(&pl, &vm, &im);
            *e_meter += vm * im * p.dt;
        }
    }
    *e_true = pl.e_true_regen;
    *ehat_true = pl.e_true_no_regen;
}

static void test_meter_independent_of_substeps_at_la0(void **state)
{
    double m10, t10, h10, m1000, t1000, h1000;
    (void)state;
    run_steps(10u, &m10, &t10, &h10);
    run_steps(1000u, &m1000, &t1000, &h1000);
    print_message("La = 0, 400 W servo: E metered %.9g / %.9g J (10 / 1000 sub-steps), true E-hat %.9g / %.9g J\n",
                  m10, m1000, h10, h1000);
    assert_true(h10 > t10 + 1e-3); /* the braking half is negative: E-hat counts more than E */
    assert_close(m10, t10, 1e-12 * fabs(t10));
    assert_close(m1000, t1000, 1e-10 * fabs(t1000));
    assert_close(m10, m1000, 1e-9 * fabs(m1000));
    assert_close(h10, h1000, 1e-9 * fabs(h1000));
}

static void test_bad_params(void **state)
{
    emtraj_plant_params_t p;
    emtraj_plant_t pl;
    (void)state;
    lab_plant_params(&p, 1e-3, 1e-4);
    p.inertia = 0.0;
    assert_true(emtraj_plant_init(&pl, &p, 0.0, 1u) < 0);
    lab_plant_params(&p, -1.0, 1e-4);
    assert_true(emtraj_plant_check(&p) < 0);
    lab_plant_params(&p, 1e-3, 0.0);
    assert_true(emtraj_plant_check(&p) < 0);
    lab_plant_params(&p, 1e-3, 1e-4);
    p.counts_per_rev = 0u;
    assert_true(emtraj_plant_check(&p) < 0);
    lab_plant_params(&p, 1e-3, 1e-4);
    assert_true(emtraj_plant_init(&pl, &p, NAN, 1u) < 0);
}

/* The closed-loop runner: the same seed gives the same log, byte for byte. */
static char *run_log(uint64_t seed, size_t *len, emtraj_sim_result_t *res)
{
    emtraj_sim_config_t sc;
    poly_traj_t tr = {0.0, 30.0, 0.5};
    char *buf = NULL;
    FILE *f = tmpfile();
    long n;
    assert_non_null(f);
    lab_ctrl_config(&sc.ctrl);
    sc.ctrl.kp = EMTRAJ_R(6.4);
    sc.ctrl.ki = EMTRAJ_R(67.0);
    sc.ctrl.kd = EMTRAJ_R(0.15);
    sc.ctrl.derivative_cutoff = EMTRAJ_R(50.0);
    lab_plant_params(&sc.plant, 1e-3, 1e-4);
    sc.plant.voltage_noise = 0.02;
    sc.plant.current_noise = 2e-4;
    sc.substeps = 10u;
    sc.start_pos = 0.0;
    sc.duration = tr.tf;
    sc.hold = 0.05;
    assert_int_equal(emtraj_sim_run(&sc, poly_ref, &tr, seed, f, res), 0);
    n = ftell(f);
    assert_true(n > 0);
    rewind(f);
    buf = (char *)malloc((size_t)n);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *len = (size_t)n;
    return buf;
}

static void test_sim_deterministic(void **state)
{
    size_t la, lb, lc;
    emtraj_sim_result_t ra, rb, rc;
    char *a = run_log(5u, &la, &ra), *b = run_log(5u, &lb, &rb), *c = run_log(6u, &lc, &rc);
    (void)state;
    assert_int_equal(la, lb);
    assert_memory_equal(a, b, la);
    assert_true(ra.e_regen == rb.e_regen && ra.e_no_regen == rb.e_no_regen);
    assert_true(la != lc || memcmp(a, c, la) != 0);
    assert_true(ra.e_regen != rc.e_regen);
    assert_int_equal(strncmp(a, emtraj_sim_log_header(), strlen(emtraj_sim_log_header())), 0);
    assert_int_equal(ra.ticks, 551u); /* 0 .. (0.5 + 0.05) / 1 ms */
    /* the meter agrees with the plant's exact integral within the noise */
    assert_close(ra.e_regen, ra.e_true_regen, 0.002 * ra.e_true_regen);
    free(a);
    free(b);
    free(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_expm),
        cmocka_unit_test(test_rng),
        cmocka_unit_test(test_step_response_closed_form),
        cmocka_unit_test(test_inductance_steady_state),
        cmocka_unit_test(test_stiction_holds),
        cmocka_unit_test(test_stops_without_chatter),
        cmocka_unit_test(test_gravity_back_drives),
        cmocka_unit_test(test_drive_saturation),
        cmocka_unit_test(test_encoder_quantisation),
        cmocka_unit_test(test_measurement_noise),
        cmocka_unit_test(test_meter_independent_of_substeps_at_la0),
        cmocka_unit_test(test_bad_params),
        cmocka_unit_test(test_sim_deterministic),
    };
    return cmocka_run_group_tests_name("emtraj_plant", tests, NULL, NULL);
}
