/*
 * test_ctrl.c - cmocka tests of firmware/core/emtraj_ctrl: feed-forward
 * exactness on the nominal plant, anti-windup, every fault cause and its
 * latch, the hold after tf, the state machine, the drive-enable rule of every
 * state, the controlled stop (on the plant, and at rest), the count-based
 * error far from the origin, the Coulomb deadband and the energy window.
 *
 * Stated bounds (lab flywheel model, the septic test move 0 -> 100 rad in
 * 2 s, peak 109 rad/s, 1 kHz, 10 exact plant sub-steps per tick, no noise,
 * zero feedback gains):
 *   La = 0:      feed-forward alone tracks the true position within 1e-4 rad
 *                (about 1/15 of an encoder count at 4096 counts/rev);
 *   La = 1 mH:   within 1e-3 rad (the current lags the voltage by La/Ra = 19 us).
 * Both hold in the float build too.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "emtraj_ctrl.h"
#include "emtraj_sim.h"
#include "test_support.h"

#define FF_BOUND_LA0 1e-4
#ifdef EMTRAJ_FLOAT
#define BIG EMTRAJ_R(1e30)
#else
#define BIG 1e300
#endif
#define FF_BOUND_LA1MH 1e-3

static emtraj_ref_t rest_at(emtraj_real pos)
{
    emtraj_ref_t r;
    r.pos = pos;
    r.vel = r.acc = r.jerk = EMTRAJ_R(0.0);
    return r;
}

static void simple_config(emtraj_ctrl_config_t *c)
{
    lab_ctrl_config(c);
    c->kp = EMTRAJ_R(1.0);
    c->ki = EMTRAJ_R(0.0);
    c->kd = EMTRAJ_R(0.0);
    c->following_error_limit = EMTRAJ_R(0.5);
    c->max_encoder_step = EMTRAJ_R(0.1);
}

static void init_ok(emtraj_ctrl_t *c, const emtraj_ctrl_config_t *cfg)
{
    assert_int_equal(emtraj_ctrl_init(c, cfg), 0);
    assert_int_equal(emtraj_ctrl_state(c), EMTRAJ_STATE_IDLE);
}

/* ---- state machine ------------------------------------------------------ */

static void test_state_machine(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    int k;
    (void)state;
    simple_config(&cfg);
    init_ok(&c, &cfg);
    /* idle: output 0 whatever the error, start refused */
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.3)) == EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_start(&c), -1);
    /* arm: invalid durations refused */
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(-1.0)), -1);
    assert_int_equal(emtraj_ctrl_arm(&c, (emtraj_real)NAN), -1);
    assert_int_equal(emtraj_ctrl_arm(&c, (emtraj_real)INFINITY), -1);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(0.010)), 0);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_ARMED);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(0.010)), -1); /* not idle */
    assert_true(emtraj_ctrl_ref_time(&c) == EMTRAJ_R(0.0));
    /* armed holds: servo on, the clock does not run */
    for (k = 0; k < 5; k++) {
        emtraj_real out = emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.01));
        assert_true(out > EMTRAJ_R(0.0)); /* kp e / Gv */
        assert_true(emtraj_ctrl_ref_time(&c) == EMTRAJ_R(0.0));
    }
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_ARMED);
    assert_int_equal(emtraj_ctrl_start(&c), 0);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
    assert_int_equal(emtraj_ctrl_start(&c), -1); /* not armed */
    /* 10 ms at 1 ms: ticks 0..9 move, then hold */
    for (k = 0; k < 10; k++) {
        assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
        assert_close((double)emtraj_ctrl_ref_time(&c), 1e-3 * k, 1e-6);
        emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    }
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_HOLDING);
    assert_true(emtraj_ctrl_ref_time(&c) == EMTRAJ_R(0.010));
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_HOLDING);
    /* stop: servo off */
    emtraj_ctrl_stop(&c);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.2)) == EMTRAJ_R(0.0));
    /* a zero-length move goes straight to holding */
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(0.0)), 0);
    assert_int_equal(emtraj_ctrl_start(&c), 0);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_HOLDING);
    /* stop from armed */
    emtraj_ctrl_stop(&c);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(1.0)), 0);
    emtraj_ctrl_stop(&c);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_string_equal(emtraj_state_name(EMTRAJ_STATE_HOLDING), "holding");
    assert_string_equal(emtraj_fault_name(EMTRAJ_FAULT_ENCODER_JUMP), "encoder_jump");
}

static void test_duration_ticks_rounding(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    (void)state;
    simple_config(&cfg);
    init_ok(&c, &cfg);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(2.3)), 0);
    assert_int_equal(c.duration_ticks, 2300u);
    emtraj_ctrl_stop(&c);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(2.3005)), 0);
    assert_int_equal(c.duration_ticks, 2301u);
}

static void test_bad_config(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    simple_config(&cfg);
    cfg.period = EMTRAJ_R(0.0);
    assert_true(emtraj_ctrl_init(&c, &cfg) < 0);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_fault(&c), EMTRAJ_FAULT_CONFIG);
    emtraj_ctrl_reset(&c); /* a config fault survives reset */
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(1.0)), -1);
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.1)) == EMTRAJ_R(0.0));
    simple_config(&cfg);
    cfg.kp = (emtraj_real)NAN;
    assert_true(emtraj_ctrl_check_config(&cfg) < 0);
    simple_config(&cfg);
    cfg.resistance = EMTRAJ_R(-1.0);
    assert_true(emtraj_ctrl_check_config(&cfg) < 0);
    simple_config(&cfg);
    cfg.supply_voltage = (emtraj_real)INFINITY;
    assert_true(emtraj_ctrl_check_config(&cfg) < 0);
    simple_config(&cfg);
    cfg.max_encoder_step = EMTRAJ_R(0.0);
    assert_true(emtraj_ctrl_check_config(&cfg) < 0);
    simple_config(&cfg);
    assert_int_equal(emtraj_ctrl_check_config(&cfg), 0);
}

/* ---- feed-forward ------------------------------------------------------- */

static void test_feedforward_formula(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r;
    double T = 1e-3, h = 0.5e-3, v, a, expect;
    (void)state;
    lab_ctrl_config(&cfg);
    cfg.gravity_torque = EMTRAJ_R(2.0e-5); /* C = 7.03e-5: Coulomb 5.03e-5 + gravity 2e-5 */
    init_ok(&c, &cfg);
    r.pos = EMTRAJ_R(1.0);
    r.vel = EMTRAJ_R(50.0);
    r.acc = EMTRAJ_R(200.0);
    r.jerk = EMTRAJ_R(-4000.0);
    a = 200.0 - 4000.0 * h;
    v = 50.0 + 200.0 * h - 4000.0 * T * T / 6.0;
    expect = LAB_RA / LAB_KT * (LAB_I * a + LAB_F * v + 5.03e-5 + 2.0e-5) + LAB_KT * v;
    assert_close((double)emtraj_ctrl_feedforward(&c, &r), expect, 1e-5 * fabs(expect));
    /* negative motion: Coulomb reverses, gravity does not */
    r.vel = EMTRAJ_R(-50.0);
    r.acc = EMTRAJ_R(0.0);
    r.jerk = EMTRAJ_R(0.0);
    expect = LAB_RA / LAB_KT * (LAB_F * -50.0 - 5.03e-5 + 2.0e-5) + LAB_KT * -50.0;
    assert_close((double)emtraj_ctrl_feedforward(&c, &r), expect, 1e-5 * fabs(expect));
    /* at rest: gravity only */
    r = rest_at(EMTRAJ_R(0.0));
    expect = LAB_RA / LAB_KT * 2.0e-5;
    assert_close((double)emtraj_ctrl_feedforward(&c, &r), expect, 1e-5 * fabs(expect));
    /* an output delay d shifts the averaging window to [t + d, t + d + T] */
    emtraj_ctrl_default_config(&cfg);
    cfg.resistance = EMTRAJ_R(1.0);
    cfg.torque_constant = EMTRAJ_R(1.0);
    cfg.output_delay = EMTRAJ_R(1e-3);
    init_ok(&c, &cfg);
    r.vel = EMTRAJ_R(0.0);
    r.acc = EMTRAJ_R(1.0);
    r.jerk = EMTRAJ_R(0.0);
    /* u = kt v_bar (I = F = C = 0), v_bar = a (d + T/2) */
    assert_close((double)emtraj_ctrl_feedforward(&c, &r), 1.5e-3, 1e-9);
}

static void run_poly(double inductance, emtraj_sim_result_t *res)
{
    emtraj_sim_config_t sc;
    poly_traj_t tr = {0.0, 100.0, 2.0};
    lab_ctrl_config(&sc.ctrl);
    lab_plant_params(&sc.plant, inductance, 1e-4);
    sc.ctrl.following_error_limit = EMTRAJ_R(0.5);
    sc.substeps = 10u;
    sc.start_pos = 0.0;
    sc.duration = tr.tf;
    sc.hold = 0.0;
    assert_int_equal(emtraj_sim_run(&sc, poly_ref, &tr, 7u, NULL, res), 0);
}

static void test_feedforward_tracks_nominal_plant(void **state)
{
    emtraj_sim_result_t res;
    (void)state;
    run_poly(0.0, &res);
    print_message("feed-forward only, La = 0:    max |ref - theta| = %.3g rad (bound %.0e)\n", res.max_err_true,
                  FF_BOUND_LA0);
    assert_int_equal(res.fault, EMTRAJ_FAULT_NONE);
    assert_true(res.max_err_true < FF_BOUND_LA0);
    assert_true(res.peak_drive_ref < 10.0 && res.saturated_ticks == 0u);
    run_poly(1e-3, &res);
    print_message("feed-forward only, La = 1 mH: max |ref - theta| = %.3g rad (bound %.0e)\n", res.max_err_true,
                  FF_BOUND_LA1MH);
    assert_true(res.max_err_true < FF_BOUND_LA1MH);
}

/* The interval-mean feed-forward is the exact zero-order-hold inverse of the
 * La = 0 plant, at any T / tau_m (emtraj_ctrl.h, "Feed-forward"): on a fast
 * axis (the 400 W servo, tau_m = 0.125 ms) at T = 1 ms = 8 tau_m, with no
 * Coulomb friction and zero gains, a constant-acceleration reference settles
 * within a few ticks into the periodic regime, where each tick's mean current
 * (the plant's charge / T) is the planned mean current (I a + F v_bar) / kt and
 * the position error stops changing (the mean velocity is the planned one). */
static void test_feedforward_exact_over_a_hold(void **state)
{
    const double I = 3e-5, F = 1e-4, Ra = 1.5, kt = 0.6, T = 1e-3, acc = 300.0;
    const unsigned sub = 100u;
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_plant_params_t pp;
    emtraj_plant_t pl;
    double err_20 = 0.0, worst_i = 0.0;
    unsigned k, s;
    (void)state;
    emtraj_ctrl_default_config(&cfg);
    cfg.period = (emtraj_real)T;
    cfg.inertia = (emtraj_real)I;
    cfg.viscous_friction = (emtraj_real)F;
    cfg.resistance = (emtraj_real)Ra;
    cfg.torque_constant = (emtraj_real)kt;
    cfg.supply_voltage = EMTRAJ_R(100.0);
    cfg.following_error_limit = EMTRAJ_R(10.0);
    cfg.max_encoder_step = EMTRAJ_R(10.0);
    init_ok(&c, &cfg);
    lab_plant_params(&pp, 0.0, T / sub);
    pp.inertia = I;
    pp.viscous_friction = F;
    pp.coulomb_torque = 0.0;
    pp.resistance = Ra;
    pp.torque_constant = kt;
    pp.drive_gain = 1.0;
    pp.supply_voltage = 100.0;
    assert_int_equal(emtraj_plant_init(&pl, &pp, 0.0, 1u), 0);
    for (k = 0; k < 60u; k++) {
        const double t = k * T, v_bar = acc * (t + 0.5 * T);
        emtraj_ref_t r;
        double charge = 0.0, i_bar, i_plan;
        r.pos = (emtraj_real)(0.5 * acc * t * t);
        r.vel = (emtraj_real)(acc * t);
        r.acc = (emtraj_real)acc;
        r.jerk = EMTRAJ_R(0.0);
        c.state = EMTRAJ_STATE_MOVING; /* the feed-forward alone: applied straight to the drive */
        emtraj_plant_set_reference(&pl, (double)emtraj_ctrl_feedforward(&c, &r));
        for (s = 0; s < sub; s++) {
            emtraj_plant_step(&pl);
            charge += pl.current_mean * pp.dt;
        }
        i_bar = charge / T;
        i_plan = (I * acc + F * v_bar) / kt;
        if (k >= 20u && fabs(i_bar / i_plan - 1.0) > worst_i)
            worst_i = fabs(i_bar / i_plan - 1.0);
        if (k == 20u)
            err_20 = 0.5 * acc * (t + T) * (t + T) - pl.theta;
        if (k == 59u) {
            const double err_60 = 0.5 * acc * (t + T) * (t + T) - pl.theta;
            print_message("ZOH feed-forward at T = 8 tau_m: mean current off by %.2g (relative), position error "
                          "%.3g rad at tick 21 and %.3g rad at tick 60\n", worst_i, err_20, err_60);
#ifdef EMTRAJ_FLOAT
            assert_true(worst_i < 1e-4);
            assert_close(err_60, err_20, 2e-5);
#else
            assert_true(worst_i < 1e-9);
            assert_close(err_60, err_20, 1e-10);
#endif
        }
    }
}

/* ---- anti-windup -------------------------------------------------------- */

static void test_anti_windup_conditional_integration(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    emtraj_real out;
    int k;
    (void)state;
    emtraj_ctrl_default_config(&cfg);
    cfg.kp = EMTRAJ_R(10.0);
    cfg.ki = EMTRAJ_R(1000.0);
    cfg.integral_limit = EMTRAJ_R(5.0);
    cfg.reference_limit = EMTRAJ_R(1.0);
    cfg.following_error_limit = EMTRAJ_R(10.0);
    init_ok(&c, &cfg);
    assert_int_equal(emtraj_ctrl_arm(&c, EMTRAJ_R(10.0)), 0);
    assert_int_equal(emtraj_ctrl_start(&c), 0);
    /* e = 0.5 rad: kp e = 5 V > 1 V: saturated from the first tick for 1 s */
    for (k = 0; k < 1000; k++) {
        out = emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.5));
        assert_true(out == EMTRAJ_R(1.0));
        assert_true(c.saturated);
    }
    /* the integrator did not wind up (a plain one would hold 1000 * 0.5 * 1 = 500 V) */
    assert_true(EMTRAJ_FABS(c.integral) < EMTRAJ_R(1e-6));
    /* error reverses: out of saturation on the very next tick */
    out = emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.02));
    assert_true(out < EMTRAJ_R(0.0) && out > EMTRAJ_R(-1.0));
    /* saturated low with e < 0: the integrator stays frozen */
    r.pos = EMTRAJ_R(0.0);
    for (k = 0; k < 5; k++)
        out = emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.5));
    assert_true(EMTRAJ_FABS(c.integral + EMTRAJ_R(0.02)) < EMTRAJ_R(1e-6)); /* only the unsaturated tick's */
}

static void test_anti_windup_clamp(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    int k;
    (void)state;
    emtraj_ctrl_default_config(&cfg);
    cfg.ki = EMTRAJ_R(1000.0);
    cfg.integral_limit = EMTRAJ_R(0.5);
    cfg.reference_limit = EMTRAJ_R(10.0);
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_start(&c);
    for (k = 0; k < 500; k++)
        emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.1));
    assert_true(c.integral == EMTRAJ_R(0.5));
    assert_false(c.saturated);
    for (k = 0; k < 500; k++)
        emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.1));
    assert_true(c.integral == EMTRAJ_R(-0.5));
}

/* A closed-loop check: a move the drive cannot follow (reference limit 0.5 V,
 * i.e. 1.2 V at the motor) saturates for most of the move; with the integrator
 * clamped and frozen the overshoot after the reference stops is bounded. */
static void test_anti_windup_closed_loop(void **state)
{
    emtraj_sim_config_t sc;
    emtraj_sim_result_t res;
    poly_traj_t tr = {0.0, 20.0, 1.0};
    (void)state;
    lab_ctrl_config(&sc.ctrl);
    sc.ctrl.kp = EMTRAJ_R(6.4);
    sc.ctrl.ki = EMTRAJ_R(67.0);
    sc.ctrl.kd = EMTRAJ_R(0.15);
    sc.ctrl.derivative_cutoff = EMTRAJ_R(50.0);
    sc.ctrl.reference_limit = EMTRAJ_R(0.5);
    sc.ctrl.following_error_limit = EMTRAJ_R(100.0);
    lab_plant_params(&sc.plant, 1e-3, 1e-4);
    sc.substeps = 10u;
    sc.start_pos = 0.0;
    sc.duration = tr.tf;
    sc.hold = 3.0;
    assert_int_equal(emtraj_sim_run(&sc, poly_ref, &tr, 3u, NULL, &res), 0);
    print_message("saturated move: %u saturated ticks, final error %.3g rad\n", (unsigned)res.saturated_ticks,
                  res.final_err);
    assert_true(res.saturated_ticks > 300u);
    assert_true(res.peak_drive_ref <= 0.5 + 1e-6);
    assert_true(fabs(res.final_err) < 0.01); /* settled at the end 3 s later */
    assert_int_equal(res.fault, EMTRAJ_FAULT_NONE);
}

static void test_output_saturates_at_supply(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    emtraj_ctrl_default_config(&cfg);
    cfg.kp = EMTRAJ_R(1000.0);
    cfg.drive_gain = EMTRAJ_R(4.0);
    cfg.supply_voltage = EMTRAJ_R(24.0); /* 24 / 4 = 6 V < 10 V */
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.1)) == EMTRAJ_R(6.0));
    assert_true(c.u_motor == EMTRAJ_R(24.0));
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.1)) == EMTRAJ_R(-6.0));
    cfg.drive_gain = EMTRAJ_R(1.0); /* 24 V > 10 V: the reference range binds */
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.1)) == EMTRAJ_R(10.0));
}

static void test_derivative_no_kick(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    emtraj_ctrl_default_config(&cfg);
    cfg.kd = EMTRAJ_R(1.0);
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    /* a constant error: the derivative term is 0 from the first tick on */
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.3)) == EMTRAJ_R(0.0));
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.3)) == EMTRAJ_R(0.0));
    /* a change of 1e-3 rad in a tick: raw 1 rad/s, filtered by alpha */
    assert_close((double)emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.299)), (double)c.d_alpha * 1.0, 1e-4);
}

/* ---- faults ------------------------------------------------------------- */

static void expect_latched(emtraj_ctrl_t *c, emtraj_fault_t why)
{
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    int k;
    assert_int_equal(emtraj_ctrl_state(c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_fault(c), why);
    assert_true(c->drive_ref == EMTRAJ_R(0.0));
    assert_false(emtraj_ctrl_drive_enabled(c)); /* a fault inhibits the drive */
    /* good inputs do not clear it */
    for (k = 0; k < 10; k++)
        assert_true(emtraj_ctrl_step(c, &r, EMTRAJ_R(-0.2)) == EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_state(c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_arm(c, EMTRAJ_R(1.0)), -1);
    assert_int_equal(emtraj_ctrl_start(c), -1);
    emtraj_ctrl_stop(c); /* stop does not clear a fault either */
    assert_int_equal(emtraj_ctrl_state(c), EMTRAJ_STATE_FAULT);
    assert_true(emtraj_ctrl_ref_time(c) == EMTRAJ_R(0.0));
    emtraj_ctrl_reset(c);
    assert_int_equal(emtraj_ctrl_state(c), EMTRAJ_STATE_IDLE);
    assert_int_equal(emtraj_ctrl_fault(c), EMTRAJ_FAULT_NONE);
    assert_true(c->integral == EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_arm(c, EMTRAJ_R(1.0)), 0);
}

static void arm_and_start(emtraj_ctrl_t *c, const emtraj_ctrl_config_t *cfg)
{
    init_ok(c, cfg);
    assert_int_equal(emtraj_ctrl_arm(c, EMTRAJ_R(1.0)), 0);
    assert_int_equal(emtraj_ctrl_start(c), 0);
}

static void test_fault_following_error(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    emtraj_real p = EMTRAJ_R(0.0);
    int k;
    (void)state;
    simple_config(&cfg);
    cfg.max_encoder_step = EMTRAJ_R(1.0);
    arm_and_start(&c, &cfg);
    /* drift away by 0.04 rad per tick: trips once |e| > 0.5 */
    for (k = 0; k < 20 && emtraj_ctrl_state(&c) != EMTRAJ_STATE_FAULT; k++) {
        p = (emtraj_real)(0.04 * k);
        emtraj_ctrl_step(&c, &r, p);
    }
    assert_int_equal(k, 14); /* e = -0.52 at the 14th step (k = 13) */
    expect_latched(&c, EMTRAJ_FAULT_FOLLOWING);
    /* in ARMED too */
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.6));
    expect_latched(&c, EMTRAJ_FAULT_FOLLOWING);
}

static void test_fault_nonfinite(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    simple_config(&cfg);
    arm_and_start(&c, &cfg);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    assert_true(emtraj_ctrl_step(&c, &r, (emtraj_real)NAN) == EMTRAJ_R(0.0));
    expect_latched(&c, EMTRAJ_FAULT_NONFINITE);
    arm_and_start(&c, &cfg);
    r.acc = (emtraj_real)INFINITY;
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    expect_latched(&c, EMTRAJ_FAULT_NONFINITE);
    arm_and_start(&c, &cfg);
    r = rest_at(EMTRAJ_R(0.0));
    r.jerk = (emtraj_real)NAN;
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    expect_latched(&c, EMTRAJ_FAULT_NONFINITE);
    /* a finite input whose output overflows */
    simple_config(&cfg);
    cfg.kp = BIG;
    cfg.ki = EMTRAJ_R(0.0);
    cfg.following_error_limit = BIG;
    cfg.drive_gain = EMTRAJ_R(1.0) / BIG;
    arm_and_start(&c, &cfg);
    r = rest_at(EMTRAJ_R(0.0));
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.4));
    expect_latched(&c, EMTRAJ_FAULT_NONFINITE);
}

static void test_fault_encoder_jump(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    simple_config(&cfg); /* max step 0.1 rad, following error 0.5 rad */
    arm_and_start(&c, &cfg);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.09)); /* possible */
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.3)); /* 0.21 rad in a tick: impossible, within the following error */
    expect_latched(&c, EMTRAJ_FAULT_ENCODER_JUMP);
    /* in HOLDING too */
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(0.0));
    emtraj_ctrl_start(&c);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_HOLDING);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(-0.2));
    expect_latched(&c, EMTRAJ_FAULT_ENCODER_JUMP);
}

/* ---- hold after tf ------------------------------------------------------ */

static void test_hold_after_tf(void **state)
{
    emtraj_sim_config_t sc;
    emtraj_sim_result_t res;
    poly_traj_t tr = {1.0, 50.0, 1.0};
    emtraj_ctrl_t c;
    emtraj_ref_t r;
    (void)state;
    lab_ctrl_config(&sc.ctrl);
    sc.ctrl.kp = EMTRAJ_R(6.4);
    sc.ctrl.ki = EMTRAJ_R(67.0);
    sc.ctrl.kd = EMTRAJ_R(0.15);
    sc.ctrl.derivative_cutoff = EMTRAJ_R(50.0);
    lab_plant_params(&sc.plant, 1e-3, 1e-4);
    sc.substeps = 10u;
    sc.start_pos = 1.0;
    sc.duration = tr.tf;
    sc.hold = 2.0;
    assert_int_equal(emtraj_sim_run(&sc, poly_ref, &tr, 11u, NULL, &res), 0);
    assert_int_equal(res.final_state, EMTRAJ_STATE_HOLDING);
    /* 2 s after tf the axis sits at the end within 2 encoder counts */
    print_message("hold: final error %.3g rad (count %.3g rad)\n", res.final_err, 6.283185307179586 / 4096.0);
    assert_true(fabs(res.final_err) < 2.0 * 6.283185307179586 / 4096.0);
    /* while holding the feed-forward sees a reference at rest, whatever jerk the caller passes */
    init_ok(&c, &sc.ctrl);
    emtraj_ctrl_arm(&c, EMTRAJ_R(0.0));
    emtraj_ctrl_start(&c);
    r = rest_at(EMTRAJ_R(51.0));
    r.jerk = EMTRAJ_R(8000.0);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(51.0));
    assert_true(c.u_ff == EMTRAJ_R(0.0));
    assert_true(emtraj_ctrl_ref_time(&c) == EMTRAJ_R(0.0)); /* tf = 0 */
}

/* ---- drive enable: only the states that servo ----------------------------- */

static void test_drive_enabled_only_while_servoing(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    simple_config(&cfg);
    init_ok(&c, &cfg);
    /* IDLE inhibits, and outputs 0 whatever the error */
    assert_false(emtraj_ctrl_drive_enabled(&c));
    assert_true(emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.3)) == EMTRAJ_R(0.0));
    assert_false(emtraj_ctrl_drive_enabled(&c));
    emtraj_ctrl_arm(&c, EMTRAJ_R(0.005));
    assert_true(emtraj_ctrl_drive_enabled(&c)); /* ARMED */
    emtraj_ctrl_start(&c);
    assert_true(emtraj_ctrl_drive_enabled(&c)); /* MOVING */
    while (emtraj_ctrl_state(&c) == EMTRAJ_STATE_MOVING)
        emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_HOLDING);
    assert_true(emtraj_ctrl_drive_enabled(&c));
    /* stop: IDLE at once, drive off, output 0 */
    emtraj_ctrl_stop(&c);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_false(emtraj_ctrl_drive_enabled(&c));
    assert_true(c.drive_ref == EMTRAJ_R(0.0));
    /* STOPPING servos (drive on) */
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_start(&c);
    r.vel = EMTRAJ_R(1.0);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_HOST_LOST), 1);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_STOPPING);
    assert_true(emtraj_ctrl_drive_enabled(&c));
    /* stop from STOPPING: IDLE at once */
    emtraj_ctrl_stop(&c);
    assert_false(emtraj_ctrl_drive_enabled(&c));
    /* FAULT inhibits; reset goes to IDLE, which inhibits */
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_trip(&c, EMTRAJ_FAULT_DRIVE);
    assert_false(emtraj_ctrl_drive_enabled(&c));
    emtraj_ctrl_reset(&c);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_false(emtraj_ctrl_drive_enabled(&c));
    /* a config fault at init (the boot state of a bad build) inhibits */
    cfg.period = EMTRAJ_R(0.0);
    assert_true(emtraj_ctrl_init(&c, &cfg) != 0);
    assert_false(emtraj_ctrl_drive_enabled(&c));
    assert_string_equal(emtraj_state_name(EMTRAJ_STATE_STOPPING), "stopping");
    assert_string_equal(emtraj_fault_name(EMTRAJ_FAULT_DRIVE), "drive_fault");
    assert_string_equal(emtraj_fault_name(EMTRAJ_FAULT_HOST_LOST), "host_lost");
    assert_string_equal(emtraj_fault_name(EMTRAJ_FAULT_HOST_STALLED), "host_stalled");
    assert_string_equal(emtraj_fault_name(EMTRAJ_FAULT_LOOP_STALL), "loop_stall");
    assert_string_equal(emtraj_fault_name(EMTRAJ_FAULT_TICK_STALL), "tick_stall");
}

/* ---- controlled stop ------------------------------------------------------ */

/* The lab axis under the default-like loop, the septic move 0 -> 100 rad in 2 s; at t = 1 s
 * (109 rad/s) the host is lost: the controller ramps to rest at stop_deceleration, the
 * real rotor follows, and only then the fault latches and the drive goes off. */
static void test_abort_ramps_to_rest_then_latches(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_plant_t pl;
    emtraj_plant_params_t pp;
    poly_traj_t tr = {0.0, 100.0, 2.0};
    emtraj_ref_t r;
    double v0 = 0.0, t_abort = 0.0, t_fault = -1.0, max_err = 0.0;
    int k, s, ticks_enabled_after = 0;
    (void)state;
    lab_ctrl_config(&cfg);
    cfg.kp = EMTRAJ_R(2.31);
    cfg.ki = EMTRAJ_R(14.5);
    cfg.kd = EMTRAJ_R(0.07);
    cfg.derivative_cutoff = EMTRAJ_R(15.0);
    cfg.stop_deceleration = EMTRAJ_R(350.0);
    lab_plant_params(&pp, 1e-3, 1e-4);
    assert_int_equal(emtraj_plant_init(&pl, &pp, 0.0, 5u), 0);
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, (emtraj_real)tr.tf);
    emtraj_ctrl_start(&c);
    for (k = 0; k < 4000; k++) {
        const double t = 1e-3 * k;
        double out;
        if (k == 1000) {
            v0 = (double)c.ref_vel;
            t_abort = t;
            assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_HOST_LOST), 1);
            assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_LOOP_STALL), 1); /* the first reason stays */
        }
        poly_ref(&tr, emtraj_ctrl_ref_time(&c), &r);
        out = (double)emtraj_ctrl_step_counts(&c, &r, (int32_t)emtraj_plant_encoder_counts(&pl));
        if (emtraj_ctrl_state(&c) == EMTRAJ_STATE_STOPPING && fabs((double)c.error) > max_err)
            max_err = fabs((double)c.error);
        if (emtraj_ctrl_state(&c) == EMTRAJ_STATE_FAULT && t_fault < 0.0) {
            t_fault = t;
            /* the rotor is at rest when the drive goes off */
            print_message("controlled stop: from %.1f rad/s in %.3f s (v0/a %.3f s), rotor at %.3g rad/s, max error "
                          "%.3g rad\n", v0, t_fault - t_abort, v0 / 350.0, pl.omega, max_err);
            assert_true(fabs(pl.omega) < 1.0);
        }
        if (t_fault >= 0.0 && emtraj_ctrl_drive_enabled(&c))
            ticks_enabled_after++;
        emtraj_plant_set_reference(&pl, out);
        for (s = 0; s < 10; s++)
            emtraj_plant_step(&pl);
    }
    assert_true(v0 > 100.0);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_fault(&c), EMTRAJ_FAULT_HOST_LOST);
    assert_int_equal(ticks_enabled_after, 0);
    /* the ramp takes v0 / a (one tick of slack), and the rotor tracked it */
    assert_close(t_fault - t_abort, v0 / 350.0, 2e-3);
    assert_true(max_err < 0.05);
}

static void test_abort_at_rest_latches_at_once(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    (void)state;
    simple_config(&cfg);
    init_ok(&c, &cfg);
    /* IDLE: nothing to stop, not a fault (the host may close the port while idle) */
    assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_HOST_LOST), 0);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    /* ARMED: at rest already */
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_HOST_STALLED), 1);
    expect_latched(&c, EMTRAJ_FAULT_HOST_STALLED);
    /* HOLDING */
    emtraj_ctrl_reset(&c);
    emtraj_ctrl_arm(&c, EMTRAJ_R(0.0));
    emtraj_ctrl_start(&c);
    emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
    assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_LOOP_STALL), 1);
    expect_latched(&c, EMTRAJ_FAULT_LOOP_STALL);
    /* FAULT: the first cause stays, for abort and trip alike */
    emtraj_ctrl_reset(&c);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_trip(&c, EMTRAJ_FAULT_DRIVE);
    assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_HOST_LOST), 0);
    emtraj_ctrl_trip(&c, EMTRAJ_FAULT_TICK_STALL);
    expect_latched(&c, EMTRAJ_FAULT_DRIVE);
    /* MOVING before its first tick: nothing moves yet, latch at once */
    emtraj_ctrl_reset(&c);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1.0));
    emtraj_ctrl_start(&c);
    assert_int_equal(emtraj_ctrl_abort(&c, EMTRAJ_FAULT_HOST_LOST), 1);
    expect_latched(&c, EMTRAJ_FAULT_HOST_LOST);
}

/* ---- integer counts ------------------------------------------------------- */

static void test_step_counts_error_in_double(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r;
    const double q = 6.283185307179586 / 4096.0;
    const int32_t n = 1404000; /* 2154 rad from the origin */
    double e_exact, pos_d;
    emtraj_real pos_f, e_old;
    (void)state;
    simple_config(&cfg);
    cfg.encoder_rad_per_count = q;
    cfg.encoder_origin = 0.0;
    cfg.max_encoder_step = EMTRAJ_R(0.01); /* about 6.5 counts */
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(10.0));
    emtraj_ctrl_start(&c);
    /* a reference 0.3 count ahead of count n, rounded to the build's precision */
    pos_d = (double)n * q;
    r = rest_at((emtraj_real)(pos_d + 0.3 * q));
    e_exact = (double)r.pos - pos_d;
    emtraj_ctrl_step_counts(&c, &r, n);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
    /* the error is exact to a thousandth of a count, in float as in double */
    assert_close((double)c.error, e_exact, 1e-3 * q);
    pos_f = (emtraj_real)pos_d; /* the old way: the position itself in emtraj_real */
    e_old = r.pos - pos_f;
    print_message("2154 rad: error from counts %.3g counts off, from a %s position %.3g counts off\n",
                  fabs((double)c.error - e_exact) / q, EMTRAJ_PRECISION_TEXT, fabs((double)e_old - e_exact) / q);
    /* jumps are whole counts: 6 counts possible, 7 not */
    emtraj_ctrl_step_counts(&c, &r, n + 6);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
    emtraj_ctrl_step_counts(&c, &r, n + 13);
    expect_latched(&c, EMTRAJ_FAULT_ENCODER_JUMP);
    /* a count far beyond int32 differences does not wrap */
    emtraj_ctrl_start(&c);
    r = rest_at(EMTRAJ_R(0.0));
    cfg.max_encoder_step = EMTRAJ_R(0.1);
    cfg.following_error_limit = EMTRAJ_R(1e9);
    init_ok(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(10.0));
    emtraj_ctrl_start(&c);
    emtraj_ctrl_step_counts(&c, &r, INT32_MAX);
    emtraj_ctrl_step_counts(&c, &r, INT32_MIN);
    expect_latched(&c, EMTRAJ_FAULT_ENCODER_JUMP);
    /* a bad encoder scale is a config error */
    cfg.encoder_rad_per_count = 0.0;
    assert_int_equal(emtraj_ctrl_init(&c, &cfg), -11);
}

/* ---- Coulomb deadband ----------------------------------------------------- */

static void test_coulomb_deadband(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t up = rest_at(EMTRAJ_R(0.0)), down = rest_at(EMTRAJ_R(0.0));
    const double full = LAB_RA / LAB_KT * LAB_C; /* V, Ra Cc / kt: 73 mV */
    double jump;
    (void)state;
    lab_ctrl_config(&cfg);
    init_ok(&c, &cfg);
    /* a reference hovering around rest, +-1e-6 rad/s: the Coulomb term barely moves */
    up.vel = EMTRAJ_R(1e-6);
    down.vel = EMTRAJ_R(-1e-6);
    jump = (double)(emtraj_ctrl_feedforward(&c, &up) - emtraj_ctrl_feedforward(&c, &down));
    print_message("Coulomb feed-forward across +-1e-6 rad/s: %.3g mV (plain sgn: %.3g mV)\n", 1e3 * jump,
                  2e3 * full);
    assert_true(fabs(jump) < 0.05 * full);
    /* beyond the band: the full term, with its sign */
    up.vel = EMTRAJ_R(0.01);
    down.vel = EMTRAJ_R(-0.01);
    jump = (double)(emtraj_ctrl_feedforward(&c, &up) - emtraj_ctrl_feedforward(&c, &down));
    assert_close(jump, 2.0 * full + 2.0 * 0.01 * (LAB_RA * LAB_F / LAB_KT + LAB_KT), 1e-5);
    /* at rest: no friction feed-forward */
    up.vel = EMTRAJ_R(0.0);
    assert_true(EMTRAJ_FABS(emtraj_ctrl_feedforward(&c, &up)) < EMTRAJ_R(1e-9));
    /* band 0: the plain sgn flips by 2 Ra Cc / kt */
    cfg.coulomb_deadband = EMTRAJ_R(0.0);
    init_ok(&c, &cfg);
    up.vel = EMTRAJ_R(1e-6);
    down.vel = EMTRAJ_R(-1e-6);
    jump = (double)(emtraj_ctrl_feedforward(&c, &up) - emtraj_ctrl_feedforward(&c, &down));
    assert_close(jump, 2.0 * full, 1e-4);
    cfg.coulomb_deadband = EMTRAJ_R(-1.0);
    assert_int_equal(emtraj_ctrl_init(&c, &cfg), -10);
}

/* ---- energy window -------------------------------------------------------- */

static void test_energy_window(void **state)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ref_t r = rest_at(EMTRAJ_R(0.0));
    int k, open = 0, first = -1, last = -1;
    (void)state;
    simple_config(&cfg);
    cfg.energy_hold = EMTRAJ_R(0.005);
    init_ok(&c, &cfg);
    assert_false(emtraj_ctrl_energy_window(&c));
    emtraj_ctrl_arm(&c, EMTRAJ_R(0.010));
    /* the armed wait is outside the window */
    for (k = 0; k < 50; k++) {
        emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
        assert_false(emtraj_ctrl_energy_window(&c));
    }
    emtraj_ctrl_start(&c);
    assert_false(emtraj_ctrl_energy_window(&c)); /* tick 0: no interval has ended yet */
    for (k = 1; k <= 40; k++) {
        emtraj_ctrl_step(&c, &r, EMTRAJ_R(0.0));
        if (emtraj_ctrl_energy_window(&c)) { /* the interval [t_k-1, t_k] */
            open++;
            if (first < 0)
                first = k;
            last = k;
        }
    }
    /* [0, tf + hold] = 15 intervals of 1 ms, then closed while the axis holds on */
    assert_int_equal(open, 15);
    assert_int_equal(first, 1);
    assert_int_equal(last, 15);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_HOLDING);
    cfg.energy_hold = (emtraj_real)NAN;
    assert_int_equal(emtraj_ctrl_init(&c, &cfg), -10);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_state_machine),
        cmocka_unit_test(test_duration_ticks_rounding),
        cmocka_unit_test(test_bad_config),
        cmocka_unit_test(test_feedforward_formula),
        cmocka_unit_test(test_feedforward_exact_over_a_hold),
        cmocka_unit_test(test_feedforward_tracks_nominal_plant),
        cmocka_unit_test(test_anti_windup_conditional_integration),
        cmocka_unit_test(test_anti_windup_clamp),
        cmocka_unit_test(test_anti_windup_closed_loop),
        cmocka_unit_test(test_output_saturates_at_supply),
        cmocka_unit_test(test_derivative_no_kick),
        cmocka_unit_test(test_fault_following_error),
        cmocka_unit_test(test_fault_nonfinite),
        cmocka_unit_test(test_fault_encoder_jump),
        cmocka_unit_test(test_hold_after_tf),
        cmocka_unit_test(test_drive_enabled_only_while_servoing),
        cmocka_unit_test(test_abort_ramps_to_rest_then_latches),
        cmocka_unit_test(test_abort_at_rest_latches_at_once),
        cmocka_unit_test(test_step_counts_error_in_double),
        cmocka_unit_test(test_coulomb_deadband),
        cmocka_unit_test(test_energy_window),
    };
    return cmocka_run_group_tests_name("emtraj_ctrl", tests, NULL, NULL);
}
