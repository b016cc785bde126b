/*
 * test_move.c - cmocka tests of the on-target move command (firmware/core/emtraj_move.h):
 * the plan into the fixed table equals the planner's own output, rounded to the build's
 * precision; refusals carry a reason, change nothing and latch no fault; the swap happens
 * only at rest; a sequence of moves starts each one where the last ended.
 * Built in double and in float (-DEMTRAJ_FLOAT, the Teensy's precision) by firmware/Makefile.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <string.h>

#include "emtraj_move.h"

#define assert_close(a, b, tol) assert_close_((double)(a), (double)(b), (double)(tol), #a, __FILE__, __LINE__)
static void assert_close_(double a, double b, double tol, const char *what, const char *file, int line)
{
    if (!(fabs(a - b) <= tol)) {
        print_error("%s = %.17g, expected %.17g +- %.3g\n", what, a, b, tol);
        _fail(file, line);
    }
}

#ifdef EMTRAJ_FLOAT
#define REAL_EPS ((double)FLT_EPSILON) /* the table's relative rounding */
#else
#define REAL_EPS 0.0
#endif

/* The lab flywheel (Table 3, kt = 5.18e-2) with its limits. */
static const emtraj_plan_motor_t LAB = {2.08e-6, 3.37e-7, 7.03e-5, 53.9, 5.18e-2, 0.0};
static const emtraj_plan_limits_t LAB_LIMITS = {130.0, 350.0, 8000.0};
#define RAD_PER_COUNT (6.283185307179586 / 4096.0) /* rad, 4096 counts per revolution */

/* The boot move: 0.5 s hold at 0 (a stand-in for the generated trajectory). */
static const emtraj_arc_t BOOT_ARCS[1] = {{EMTRAJ_R(0.0), EMTRAJ_R(0.25), EMTRAJ_R(0.5), EMTRAJ_R(0.0),
                                           EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), 0}};
static const emtraj_traj_t BOOT = {EMTRAJ_SCHEMA_VERSION, EMTRAJ_MODE_COEFFS, EMTRAJ_R(0.5),
                                   {EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0)},
                                   {EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0)},
                                   EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0),
                                   1u, BOOT_ARCS, 0u, EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), NULL};

static emtraj_move_t mv; /* 20 KB: not on the test's stack */

static void setup_ctrl(emtraj_ctrl_t *c)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_default_config(&cfg);
    cfg.inertia = (emtraj_real)LAB.inertia;
    cfg.viscous_friction = (emtraj_real)LAB.viscous_friction;
    cfg.constant_torque = (emtraj_real)LAB.constant_torque;
    cfg.resistance = (emtraj_real)LAB.resistance;
    cfg.torque_constant = (emtraj_real)LAB.torque_constant;
    cfg.drive_gain = EMTRAJ_R(2.4);
    cfg.encoder_rad_per_count = RAD_PER_COUNT;
    assert_int_equal(emtraj_ctrl_derive_gains(&cfg, EMTRAJ_R(3.0)), 0);
    assert_int_equal(emtraj_ctrl_init(c, &cfg), 0);
    assert_int_equal(emtraj_move_init(&mv, &LAB, &LAB_LIMITS, &BOOT, RAD_PER_COUNT), 0);
}

/* Tick the controller with a perfectly tracking axis (the measured position is the reference)
 * until it holds; returns the ticks. */
static uint32_t run_to_hold(emtraj_ctrl_t *c)
{
    uint32_t k = 0;
    while (emtraj_ctrl_state(c) == EMTRAJ_STATE_MOVING && k < 100000u) {
        emtraj_ref_t r;
        assert_true(emtraj_traj_eval(emtraj_move_current(&mv), emtraj_ctrl_ref_time(c), &r) >= 0);
        (void)emtraj_ctrl_step(c, &r, r.pos);
        k++;
    }
    assert_int_equal(emtraj_ctrl_state(c), EMTRAJ_STATE_HOLDING);
    return k;
}

/* The staged table against a direct emtraj_plan() call of the same move. */
static void assert_table_is_plan(const emtraj_plan_move_t *move, int profile)
{
    static emtraj_plan_arc_t ref[EMTRAJ_PLAN_MAX_ARCS];
    static emtraj_plan_workspace_t ws;
    emtraj_plan_result_t res;
    const emtraj_move_table_t *tb = emtraj_move_staged(&mv);
    uint32_t i;
    assert_int_equal(emtraj_plan(&LAB, &LAB_LIMITS, move, profile, NULL, &ws, ref, EMTRAJ_PLAN_MAX_ARCS, &res), 0);
    assert_non_null(tb);
    assert_int_equal(mv.result.n_arcs, res.n_arcs);
    assert_true(mv.result.energy_regen == res.energy_regen);       /* the same code, bit for bit */
    assert_true(mv.result.energy_no_regen == res.energy_no_regen);
    assert_true(mv.result.tmin == res.tmin);
    assert_string_equal(mv.result.family, res.family);
    assert_int_equal(tb->traj.n_arcs, res.n_arcs);
    for (i = 0; i < res.n_arcs; i++) {
        assert_true(mv.plan_arcs[i].t0 == ref[i].t0 && mv.plan_arcs[i].p == ref[i].p);
        assert_close(tb->arcs[i].t0, ref[i].t0, REAL_EPS * fabs(ref[i].t0));
        assert_close(tb->arcs[i].tmid, ref[i].tmid, REAL_EPS * fabs(ref[i].tmid));
        assert_close(tb->arcs[i].duration, ref[i].duration, REAL_EPS * fabs(ref[i].duration));
        assert_close(tb->arcs[i].k, ref[i].k, REAL_EPS * fabs(ref[i].k));
        assert_close(tb->arcs[i].p, ref[i].p, REAL_EPS * fabs(ref[i].p));
        assert_close(tb->arcs[i].v, ref[i].v, REAL_EPS * fabs(ref[i].v) + (double)FLT_MIN);
        assert_close(tb->arcs[i].a, ref[i].a, REAL_EPS * fabs(ref[i].a) + (double)FLT_MIN);
        assert_close(tb->arcs[i].j, ref[i].j, REAL_EPS * fabs(ref[i].j) + (double)FLT_MIN);
        assert_int_equal(tb->arcs[i].kind, ref[i].kind);
    }
    assert_close(tb->traj.duration, move->duration, REAL_EPS * move->duration);
    assert_close(tb->traj.start.pos, move->start, REAL_EPS * fabs(move->start));
    assert_close(tb->traj.end.pos, move->end, REAL_EPS * fabs(move->end));
}

static void test_plan_is_the_planner_output(void **state)
{
    emtraj_ctrl_t c;
    const emtraj_plan_move_t move = {0.0, 230.0, 2.3};
    emtraj_ref_t r;
    (void)state;
    setup_ctrl(&c);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 230.0, 2.3, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_OK);
    assert_true(emtraj_move_ready(&mv));
    assert_string_equal(mv.reason, "");
    assert_table_is_plan(&move, EMTRAJ_PROFILE_REGENERATIVE);
    /* Table 4 test 1's prediction: 30.82 mJ with regeneration */
    assert_close(mv.result.energy_regen, 30.82e-3, 0.01e-3);
    assert_close(mv.result.tmin, 2.1844093406593410, 1e-12);
    /* planning changed nothing the tick reads */
    assert_ptr_equal(emtraj_move_current(&mv), &BOOT);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    /* the staged table evaluates to the move */
    assert_int_equal(emtraj_traj_eval(&emtraj_move_staged(&mv)->traj, EMTRAJ_R(2.3), &r), EMTRAJ_EVAL_MOVING);
    assert_close(r.pos, 230.0, 1e-4 * 230.0);
    assert_close(r.vel, 0.0, 1e-3);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 230.0, 2.3, EMTRAJ_PROFILE_DISSIPATIVE), EMTRAJ_MOVE_OK);
    assert_table_is_plan(&move, EMTRAJ_PROFILE_DISSIPATIVE);
    assert_close(mv.result.energy_no_regen, 37.06e-3, 0.01e-3); /* Table 4 test 3's prediction */
}

static void test_refusals_change_nothing(void **state)
{
    emtraj_ctrl_t c;
    (void)state;
    setup_ctrl(&c);
    /* infeasible: below t_min = 2.184 s */
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 230.0, 2.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_PLAN);
    assert_int_equal(mv.plan_status, EMTRAJ_PLAN_E_INFEASIBLE);
    assert_non_null(strstr(mv.reason, "t_min"));
    assert_false(emtraj_move_ready(&mv));
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_int_equal(emtraj_ctrl_fault(&c), EMTRAJ_FAULT_NONE);
    /* bad input */
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, NAN, 2.3, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_INPUT);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 1.0, 2.3, 9), EMTRAJ_MOVE_E_INPUT);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 1.0, -1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_PLAN);
    assert_int_equal(mv.plan_status, EMTRAJ_PLAN_E_INPUT);
    /* go with nothing planned */
    assert_int_equal(emtraj_move_go(&mv, &c, 0.0), EMTRAJ_MOVE_E_NO_PLAN);
    assert_non_null(strstr(mv.reason, "plan"));
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    /* a failed plan drops the one staged before it */
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 10.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_OK);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 230.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_PLAN);
    assert_int_equal(emtraj_move_go(&mv, &c, 0.0), EMTRAJ_MOVE_E_NO_PLAN);
    assert_ptr_equal(emtraj_move_current(&mv), &BOOT);
}

static void test_table_capacity(void **state)
{
    emtraj_ctrl_t c;
    emtraj_plan_motor_t stiff = LAB;
    (void)state;
    setup_ctrl(&c);
    /* lambda = 2.4e3 /s: lambda tf = 5.6e3, the optimal arc is cut into more pieces than fit */
    stiff.viscous_friction = 8e-3;
    assert_int_equal(emtraj_move_init(&mv, &stiff, &LAB_LIMITS, &BOOT, RAD_PER_COUNT), 0);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 230.0, 2.3, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_PLAN);
    assert_int_equal(mv.plan_status, EMTRAJ_PLAN_E_CAPACITY);
    assert_true(strlen(mv.reason) > 10u);
    assert_false(emtraj_move_ready(&mv));
    assert_int_equal(emtraj_ctrl_fault(&c), EMTRAJ_FAULT_NONE);
}

static void test_busy_and_fault(void **state)
{
    emtraj_ctrl_t c;
    emtraj_ref_t r;
    (void)state;
    setup_ctrl(&c);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 20.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_OK);
    assert_int_equal(emtraj_move_go(&mv, &c, 0.0), EMTRAJ_MOVE_OK);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
    assert_ptr_equal(emtraj_move_current(&mv), &emtraj_move_staged(&mv)->traj);
    (void)emtraj_traj_eval(emtraj_move_current(&mv), emtraj_ctrl_ref_time(&c), &r);
    (void)emtraj_ctrl_step(&c, &r, r.pos);
    /* while moving: refused, the move goes on */
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 0.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_BUSY);
    assert_non_null(strstr(mv.reason, "moving"));
    assert_int_equal(emtraj_move_go(&mv, &c, 0.0), EMTRAJ_MOVE_E_BUSY);
    assert_int_equal(emtraj_move_use_default(&mv, &c), -1);
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_MOVING);
    assert_int_equal(emtraj_ctrl_fault(&c), EMTRAJ_FAULT_NONE);
    /* a latched fault: refused until reset */
    emtraj_ctrl_trip(&c, EMTRAJ_FAULT_DRIVE);
    assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, 0.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_E_FAULT);
    assert_non_null(strstr(mv.reason, "drive_fault"));
    emtraj_ctrl_reset(&c);
    assert_int_equal(emtraj_move_plan(&mv, &c, 20.0, 0.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_OK);
}

static void test_sequence_starts_where_the_last_ended(void **state)
{
    emtraj_ctrl_t c;
    const double ends[3] = {50.0, -10.0, 120.0}, durs[3] = {1.2, 1.5, 1.6};
    double here = 0.0;
    int k;
    (void)state;
    setup_ctrl(&c);
    for (k = 0; k < 3; k++) {
        const emtraj_plan_move_t move = {here, ends[k], durs[k]};
        uint32_t ticks;
        /* from HOLDING the start is the end of the last move, whatever the encoder says */
        assert_int_equal(emtraj_move_plan(&mv, &c, here + 0.3, ends[k], durs[k], EMTRAJ_PROFILE_DISSIPATIVE),
                         EMTRAJ_MOVE_OK);
        if (k == 0) { /* IDLE: the measured position was the start; plan again from 0 */
            assert_close(emtraj_move_staged(&mv)->start, 0.3, 0.0);
            assert_int_equal(emtraj_move_plan(&mv, &c, 0.0, ends[k], durs[k], EMTRAJ_PROFILE_DISSIPATIVE),
                             EMTRAJ_MOVE_OK);
        }
        assert_true(emtraj_move_staged(&mv)->start == here);
        assert_table_is_plan(&move, EMTRAJ_PROFILE_DISSIPATIVE);
        /* the table the tick reads is not the one being written */
        if (k > 0)
            assert_ptr_not_equal(&emtraj_move_staged(&mv)->traj, emtraj_move_current(&mv));
        assert_int_equal(emtraj_move_go(&mv, &c, here), EMTRAJ_MOVE_OK);
        ticks = run_to_hold(&c);
        assert_int_equal(ticks, (uint32_t)ceil(durs[k] / 1e-3 - 1e-4));
        here = ends[k];
        assert_close(emtraj_move_position(&mv, &c, 999.0), here, 0.0);
    }
    /* the generated move again */
    assert_int_equal(emtraj_move_use_default(&mv, &c), 0);
    assert_ptr_equal(emtraj_move_current(&mv), &BOOT);
}

static void test_go_refuses_a_moved_start(void **state)
{
    emtraj_ctrl_t c;
    (void)state;
    setup_ctrl(&c);
    assert_int_equal(emtraj_move_plan(&mv, &c, 1.0, 20.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_OK);
    /* IDLE: the rotor was turned by hand by 3 counts since the plan */
    assert_int_equal(emtraj_move_go(&mv, &c, 1.0 + 3.0 * RAD_PER_COUNT), EMTRAJ_MOVE_E_MOVED);
    assert_non_null(strstr(mv.reason, "plan again"));
    assert_int_equal(emtraj_ctrl_state(&c), EMTRAJ_STATE_IDLE);
    assert_false(emtraj_move_ready(&mv));
    /* within two counts it runs */
    assert_int_equal(emtraj_move_plan(&mv, &c, 1.0, 20.0, 1.0, EMTRAJ_PROFILE_REGENERATIVE), EMTRAJ_MOVE_OK);
    assert_int_equal(emtraj_move_go(&mv, &c, 1.0 + 1.5 * RAD_PER_COUNT), EMTRAJ_MOVE_OK);
}

/* Starts and ends the controller cannot servo well are refused, nothing staged: past the
 * encoder's int32 count (a wrap mid-move trips encoder_jump at speed), and in float beyond 2^23
 * counts of 0, where the float reference is coarser than one count. */
static void test_positions_beyond_the_encoder_range(void **state)
{
    emtraj_ctrl_t c;
#ifdef EMTRAJ_FLOAT
    const double edge = 8388608.0 * RAD_PER_COUNT; /* rad, 12,867.96 */
    const char *why = "float reference is coarser than one count";
#else
    const double edge = (2147483647.0 - 16777216.0) * RAD_PER_COUNT; /* rad, 3,268,495.5 */
    const char *why = "beyond the encoder's count range";
#endif
    (void)state;
    setup_ctrl(&c);
    assert_int_equal(emtraj_move_plan(&mv, &c, edge - 60.0, edge + 10.0, 1.5, EMTRAJ_PROFILE_REGENERATIVE),
                     EMTRAJ_MOVE_E_INPUT);
    assert_non_null(strstr(mv.reason, "the end is beyond"));
    assert_non_null(strstr(mv.reason, why));
    assert_false(emtraj_move_ready(&mv));
    assert_int_equal(emtraj_move_plan(&mv, &c, -edge - 10.0, -edge + 40.0, 1.5, EMTRAJ_PROFILE_REGENERATIVE),
                     EMTRAJ_MOVE_E_INPUT);
    assert_non_null(strstr(mv.reason, "the start is beyond"));
    /* inside, by a count's worth less than the edge: planned */
    assert_int_equal(emtraj_move_plan(&mv, &c, edge - 60.0, edge - 10.0, 1.5, EMTRAJ_PROFILE_REGENERATIVE),
                     EMTRAJ_MOVE_OK);
    assert_true(emtraj_move_ready(&mv));
    assert_int_equal(emtraj_ctrl_fault(&c), EMTRAJ_FAULT_NONE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plan_is_the_planner_output),
        cmocka_unit_test(test_refusals_change_nothing),
        cmocka_unit_test(test_table_capacity),
        cmocka_unit_test(test_busy_and_fault),
        cmocka_unit_test(test_sequence_starts_where_the_last_ended),
        cmocka_unit_test(test_go_refuses_a_moved_start),
        cmocka_unit_test(test_positions_beyond_the_encoder_range),
    };
    return cmocka_run_group_tests_name("emtraj_move (" EMTRAJ_PRECISION_TEXT ")", tests, NULL, NULL);
}
