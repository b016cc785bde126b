/*
 * test_safety.c - cmocka tests of firmware/core/emtraj_safety, the supervisor:
 * each rule of emtraj_safety.h acting on a real emtraj_ctrl_t, as the Teensy
 * sketch drives them (the tick calls emtraj_safety_tick() before the step, the
 * loop calls emtraj_safety_loop() once per pass).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "emtraj_ctrl.h"
#include "emtraj_safety.h"
#include "test_support.h"

typedef struct {
    emtraj_ctrl_t c;
    emtraj_safety_t s;
    emtraj_ref_t ref; /* constant velocity: the rotor "follows" it exactly */
    double t;         /* s, time of the reference */
} rig_t;

static void rig_init(rig_t *g)
{
    emtraj_ctrl_config_t cfg;
    emtraj_safety_config_t sc;
    lab_ctrl_config(&cfg);
    cfg.kp = EMTRAJ_R(1.0);
    cfg.stop_deceleration = EMTRAJ_R(100.0);
    assert_int_equal(emtraj_ctrl_init(&g->c, &cfg), 0);
    emtraj_safety_default_config(&sc);
    assert_int_equal(emtraj_safety_init(&g->s, &sc), 0);
    g->ref.pos = g->ref.acc = g->ref.jerk = EMTRAJ_R(0.0);
    g->ref.vel = EMTRAJ_R(10.0);
    g->t = 0.0;
}

/* One tick as the sketch runs it: supervisor, then the step; the position is the
 * reference's (or the controller's own ramp while stopping) */
static emtraj_fault_t rig_tick(rig_t *g, int drive_fault)
{
    emtraj_fault_t f = emtraj_safety_tick(&g->s, &g->c, drive_fault);
    emtraj_real pos = g->ref.pos;
    if (emtraj_ctrl_state(&g->c) == EMTRAJ_STATE_STOPPING)
        pos = g->c.ref_pos;
    emtraj_ctrl_step(&g->c, &g->ref, pos);
    g->t += 1e-3;
    g->ref.pos = (emtraj_real)(10.0 * g->t);
    return f;
}

static void rig_move(rig_t *g)
{
    emtraj_safety_loop(&g->s, 1, 1, 1);
    assert_int_equal(emtraj_ctrl_arm(&g->c, EMTRAJ_R(10.0)), 0);
    assert_int_equal(emtraj_ctrl_start(&g->c), 0);
}

/* run ticks with a healthy loop pass before each, until the state leaves STOPPING */
static int rig_until_rest(rig_t *g, int max_ticks)
{
    int k;
    for (k = 0; k < max_ticks && emtraj_ctrl_state(&g->c) == EMTRAJ_STATE_STOPPING; k++)
        rig_tick(g, 0);
    return k;
}

static void test_idle_inhibits_and_is_not_supervised(void **state)
{
    rig_t g;
    int k;
    (void)state;
    rig_init(&g);
    /* IDLE: no loop pass, no host, the drive's fault output asserted: nothing latches,
     * the drive stays off (closing the terminal while idle is not a fault) */
    for (k = 0; k < 1000; k++) {
        assert_int_equal(rig_tick(&g, 1), EMTRAJ_FAULT_NONE);
        assert_false(emtraj_ctrl_drive_enabled(&g.c));
    }
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_IDLE);
    /* FAULT: the same */
    emtraj_ctrl_trip(&g.c, EMTRAJ_FAULT_FOLLOWING);
    for (k = 0; k < 10; k++)
        assert_int_equal(rig_tick(&g, 1), EMTRAJ_FAULT_NONE);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_FOLLOWING);
}

static void test_healthy_move_runs(void **state)
{
    rig_t g;
    int k;
    (void)state;
    rig_init(&g);
    rig_move(&g);
    /* a loop pass every 50 ticks, the host taking a row every 200: well inside the timeouts */
    for (k = 0; k < 3000; k++) {
        if (k % 50 == 0)
            emtraj_safety_loop(&g.s, 1, 1, k % 200 == 0);
        assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_NONE);
    }
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_MOVING);
    assert_true(emtraj_ctrl_drive_enabled(&g.c));
}

static void test_drive_fault_debounced_and_latched(void **state)
{
    rig_t g;
    int k;
    (void)state;
    rig_init(&g);
    rig_move(&g);
    /* while the drive settles after enabling (20 ticks) its fault output is not read */
    for (k = 0; k < 20; k++) {
        emtraj_safety_loop(&g.s, 1, 0, 1);
        assert_int_equal(rig_tick(&g, 1), EMTRAJ_FAULT_NONE);
    }
    /* glitches of 1 and 2 ticks are filtered */
    for (k = 0; k < 30; k++) {
        emtraj_safety_loop(&g.s, 1, 0, 1);
        assert_int_equal(rig_tick(&g, k % 3 != 2), EMTRAJ_FAULT_NONE);
    }
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_MOVING);
    /* 3 ticks in a row: drive off at once (no ramp: the drive is not driving any more) */
    emtraj_safety_loop(&g.s, 1, 0, 1);
    rig_tick(&g, 0);
    assert_int_equal(rig_tick(&g, 1), EMTRAJ_FAULT_NONE);
    assert_int_equal(rig_tick(&g, 1), EMTRAJ_FAULT_NONE);
    assert_int_equal(rig_tick(&g, 1), EMTRAJ_FAULT_DRIVE);
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_DRIVE);
    assert_false(emtraj_ctrl_drive_enabled(&g.c));
    assert_true(g.c.drive_ref == EMTRAJ_R(0.0));
    /* latched after the input clears, until reset */
    for (k = 0; k < 10; k++)
        rig_tick(&g, 0);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_DRIVE);
    emtraj_ctrl_reset(&g.c);
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_IDLE);
    /* a drive in fault when armed trips once the settle time is over */
    rig_move(&g);
    for (k = 0; k < 40 && emtraj_ctrl_state(&g.c) != EMTRAJ_STATE_FAULT; k++) {
        emtraj_safety_loop(&g.s, 1, 0, 1);
        rig_tick(&g, 1);
    }
    assert_int_equal(k, 23);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_DRIVE);
}

static void test_loop_stall_stops_the_move(void **state)
{
    rig_t g;
    int k, ramp;
    (void)state;
    rig_init(&g);
    rig_move(&g);
    /* loop() stops (stuck in a write, a lock-up): 100 ticks later the tick stops the move */
    for (k = 0; k < 100; k++)
        assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_NONE);
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_MOVING);
    assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_LOOP_STALL);
    /* a controlled ramp from 10 rad/s at 100 rad/s^2, servoed (drive on), then latched */
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_STOPPING);
    assert_true(emtraj_ctrl_drive_enabled(&g.c));
    ramp = rig_until_rest(&g, 1000);
    assert_true(ramp >= 98 && ramp <= 101);
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_FAULT);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_LOOP_STALL);
    assert_false(emtraj_ctrl_drive_enabled(&g.c));
}

static void test_usb_loss_stops_the_move(void **state)
{
    rig_t g;
    int k;
    (void)state;
    rig_init(&g);
    rig_move(&g);
    for (k = 0; k < 10; k++) {
        emtraj_safety_loop(&g.s, 1, 1, 1);
        rig_tick(&g, 0);
    }
    /* DTR drops (port closed, cable pulled): the next tick stops the move */
    emtraj_safety_loop(&g.s, 0, 1, 1);
    assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_HOST_LOST);
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_STOPPING);
    /* the ramp goes on even if the host comes back: the stop is not undone */
    emtraj_safety_loop(&g.s, 1, 1, 1);
    rig_until_rest(&g, 1000);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_HOST_LOST);
    /* while armed (at rest): latched at once */
    emtraj_ctrl_reset(&g.c);
    emtraj_safety_loop(&g.s, 1, 0, 1);
    assert_int_equal(emtraj_ctrl_arm(&g.c, EMTRAJ_R(1.0)), 0);
    rig_tick(&g, 0);
    emtraj_safety_loop(&g.s, 0, 0, 1);
    assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_HOST_LOST);
    assert_int_equal(emtraj_ctrl_state(&g.c), EMTRAJ_STATE_FAULT);
    assert_false(emtraj_ctrl_drive_enabled(&g.c));
}

static void test_host_that_stops_reading_stops_the_move(void **state)
{
    rig_t g;
    int k;
    (void)state;
    rig_init(&g);
    rig_move(&g);
    /* loop() keeps running, but the host takes no row: 250 ticks later, stop */
    for (k = 0; k < 250; k++) {
        emtraj_safety_loop(&g.s, 1, 1, 0);
        assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_NONE);
    }
    emtraj_safety_loop(&g.s, 1, 1, 0);
    assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_HOST_STALLED);
    rig_until_rest(&g, 1000);
    assert_int_equal(emtraj_ctrl_fault(&g.c), EMTRAJ_FAULT_HOST_STALLED);
    /* not streaming (the stream ended; the axis holds): a silent host is no fault */
    emtraj_ctrl_reset(&g.c);
    rig_move(&g);
    for (k = 0; k < 1000; k++) {
        emtraj_safety_loop(&g.s, 1, 0, 0);
        assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_NONE);
    }
    /* streaming again: the stall clock starts when streaming does, not before */
    for (k = 0; k < 250; k++) {
        emtraj_safety_loop(&g.s, 1, 1, 0);
        assert_int_equal(rig_tick(&g, 0), EMTRAJ_FAULT_NONE);
    }
}

/* the watchdog-style check of loop() on the tick: a counter that stands still */
static void test_tick_stall_seen_by_loop(void **state)
{
    rig_t g;
    uint32_t us;
    int k;
    (void)state;
    rig_init(&g);
    /* the first look only records; the tick runs every 1000 us */
    us = UINT32_MAX - 20000u; /* across the wrap of the microsecond clock */
    for (k = 0; k < 40; k++) {
        assert_false(emtraj_safety_tick_stalled(&g.s, us));
        rig_tick(&g, 0);
        us += 1000u;
    }
    /* the tick stops: 4.9 ms is tolerated, 5 ms is a stall */
    assert_false(emtraj_safety_tick_stalled(&g.s, us));
    assert_false(emtraj_safety_tick_stalled(&g.s, us + 4900u));
    assert_true(emtraj_safety_tick_stalled(&g.s, us + 5000u));
    /* what loop() then does: trip the controller (it inhibits; the hardware watchdog resets) */
    rig_move(&g);
    emtraj_ctrl_trip(&g.c, EMTRAJ_FAULT_TICK_STALL);
    assert_false(emtraj_ctrl_drive_enabled(&g.c));
    /* the tick resumes: no stall */
    rig_tick(&g, 0);
    assert_false(emtraj_safety_tick_stalled(&g.s, us + 6000u));
}

static void test_bad_config_falls_back_to_defaults(void **state)
{
    emtraj_safety_config_t sc;
    emtraj_safety_t s;
    (void)state;
    emtraj_safety_default_config(&sc);
    sc.loop_timeout_ticks = 0u;
    assert_int_equal(emtraj_safety_init(&s, &sc), -1);
    assert_int_equal(s.cfg.loop_timeout_ticks, 100u);
    assert_int_equal(s.cfg.host_timeout_ticks, 250u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_idle_inhibits_and_is_not_supervised),
        cmocka_unit_test(test_healthy_move_runs),
        cmocka_unit_test(test_drive_fault_debounced_and_latched),
        cmocka_unit_test(test_loop_stall_stops_the_move),
        cmocka_unit_test(test_usb_loss_stops_the_move),
        cmocka_unit_test(test_host_that_stops_reading_stops_the_move),
        cmocka_unit_test(test_tick_stall_seen_by_loop),
        cmocka_unit_test(test_bad_config_falls_back_to_defaults),
    };
    return cmocka_run_group_tests_name("emtraj_safety", tests, NULL, NULL);
}
