"""The dissipative planner on the paper's cases, against the referee (the tests marked
`needs_casadi`; the others run without casadi)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import LAB_LIMITS, LAB_MOTOR, NUMERICAL_LIMITS, NUMERICAL_MOTOR
from emtraj.planners.baselines import plan_double_s
from emtraj.planners.dissipative import plan_dissipative
from emtraj.errors import EmtrajError
from emtraj.axis.model import Motor
from emtraj.motion.profile import MAX_LAMBDA_TF
from emtraj.verify.randomcases import random_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.axis.limits import Limits, Move
from emtraj.verify.referee import solve_referee
from support import needs_casadi, sampled_check

NO_V = Limits(math.inf, 1e4, 1.5e6)
CASES = {
    # name: (motor, limits, move, expected structure)
    "numerical 0.20 s": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.20),
                         ["jerk_up", "accel", "optimal", "coast", "jerk_down", "decel", "jerk_up"]),
    "numerical 0.185 s": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.185),
                          ["jerk_up", "accel", "optimal", "cruise", "optimal", "coast", "jerk_down",
                           "decel", "jerk_up"]),
    "lab, velocity limit": (LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3),
                            ["jerk_up", "accel", "optimal", "cruise", "optimal", "coast", "jerk_down",
                             "decel", "jerk_up"]),
    "lab, no velocity limit": (LAB_MOTOR, Limits(math.inf, 350.0, 8000.0), Move(0.0, 230.0, 2.3),
                               ["jerk_up", "accel", "optimal", "coast", "jerk_down", "decel", "jerk_up"]),
    # the stop meets the short-circuit bound tangentially (-jlim, -alim, +jlim), rides it,
    # and ends on a second optimal arc: the referee's structure too (within 3e-7)
    "lab, shorter move (t* < t1)": (LAB_MOTOR, LAB_LIMITS, Move(0.0, 150.0, 2.3),
                                    ["jerk_up", "optimal", "coast", "jerk_down", "decel", "jerk_up",
                                     "short", "optimal", "jerk_up"]),
}


@needs_casadi
@pytest.mark.parametrize("name", sorted(CASES))
def test_paper_cases_against_referee(name):
    motor, limits, move, structure = CASES[name]
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert tr.structure == structure
    regen = plan_regenerative(motor, limits, move)
    assert tr.energy(False) < regen.energy(False)  # the regenerative profile has negative power here
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert tr.energy(False) <= ref.energy_J * 1.002, (tr.energy(False), ref.energy_J)
    # and not implausibly below the referee's feasible profile (its discretisation error is ~1e-5)
    assert tr.energy(False) >= ref.energy_J * (1 - 2e-3)


def test_coast_is_zero_torque_and_power():
    tr = plan_dissipative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.2))
    coast = [a for a in tr.arcs if a.kind == "coast"]
    assert coast
    t = np.linspace(coast[0].t0, coast[-1].t1, 201)
    s = tr.sample(t)
    tau = NUMERICAL_MOTOR.torque(s.vel, s.acc)
    assert np.max(np.abs(tau)) <= 1e-9 * 0.9
    assert np.max(np.abs(tr.power(t))) <= 1e-9 * 300.0


def test_negative_move_mirrors_with_coulomb():
    up = plan_dissipative(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3))
    down = plan_dissipative(LAB_MOTOR, LAB_LIMITS, Move(230.0, 0.0, 2.3))
    assert down.energy(False) == pytest.approx(up.energy(False), rel=1e-7)
    assert down.structure == up.structure


def test_no_negative_power_returns_the_regenerative_optimum():
    # high friction, slow move: the torque never reverses
    motor = Motor(2.08e-6, 3e-5, 2e-3, 53.9, 5.18e-2)
    mv = Move(0.0, 50.0, 2.0)
    regen = plan_regenerative(motor, LAB_LIMITS, mv)
    assert regen.energy(False) == pytest.approx(regen.energy(True), rel=1e-14)
    tr = plan_dissipative(motor, LAB_LIMITS, mv)
    assert tr.structure == regen.structure
    assert "regenerative optimum" in tr.case


@needs_casadi
def test_narrow_negative_power_dip_is_not_the_regenerative_optimum():
    """The regenerative optimum has P < 0 on 0.4 ms of a 92 ms move (down to -1.9 mW, peak 18 W):
    the dissipative planner must see it (it said "no negative power" when the roots of P were
    bracketed by sampling) and beat that profile, as the referee does (at N = 600 the referee
    is 9e-9 below the regenerative profile and 2e-9 above the planner)."""
    from support import DIP_LIMITS, DIP_MOTOR, DIP_MOVE
    regen = plan_regenerative(DIP_MOTOR, DIP_LIMITS, DIP_MOVE)
    assert regen.energy(False) > regen.energy(True) * (1.0 + 1e-6)
    tr = plan_dissipative(DIP_MOTOR, DIP_LIMITS, DIP_MOVE)
    sampled_check(tr)
    assert "no negative power" not in tr.case
    assert tr.structure == ["jerk_up", "accel", "optimal", "coast", "jerk_down", "short", "optimal",
                            "decel", "jerk_up"]
    assert tr.energy(False) < regen.energy(False) * (1.0 - 1e-8)
    ref = solve_referee(DIP_MOTOR, DIP_LIMITS, DIP_MOVE, regenerative=False)
    assert tr.energy(False) <= ref.energy_J


# F = 0 and no jerk limit: the stop steps to -alim, and plugs at its end unless it rides the
# zero-voltage bound onto a second arc (0.12 % cheaper, the referee's profile)
NO_JERK_F0 = (Motor(6.740015863112551e-05, 0.0, 0.0037326099914025885, 0.17379033370039737,
                    0.11030827397015765),
              Limits(117.94611747356298, 886.1640584943333, math.inf),
              Move(-13.587823940242039, -11.635214619950622, 0.24911077548549324))


@needs_casadi
def test_no_jerk_limit_coast_then_zero_voltage_stop_against_referee():
    motor, limits, move = NO_JERK_F0
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert tr.structure == ["optimal", "coast", "decel", "short", "optimal"]
    assert tr.meta.family == "arc/short"
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert tr.energy(False) <= ref.energy_J * (1.0 + 1e-6), (tr.energy(False), ref.energy_J)


@needs_casadi
@pytest.mark.parametrize("seed", [492, 1505, 88])
def test_no_jerk_limit_short_family_against_referee(seed):
    """Without a jerk limit the short family is solved however little the stop costs: these
    were 0.02-0.24 % above the referee with the stop at -alim to the end."""
    from emtraj.verify.randomcases import bench_problem
    p = bench_problem(seed)
    assert math.isinf(p.limits.jerk)
    tr = plan_dissipative(p.motor, p.limits, p.move)
    sampled_check(tr)
    assert tr.meta.family.endswith("/short")
    ref = solve_referee(p.motor, p.limits, p.move, regenerative=False)
    assert tr.energy(False) <= ref.energy_J * (1.0 + 1e-6), (tr.energy(False), ref.energy_J)


@needs_casadi
def test_without_jerk_and_acceleration_limits():
    """No jerk or acceleration limit (the acceleration steps at both ends): the arc, the
    coast, zero-voltage braking and a second arc -- the referee's optimum (it was a flagged
    fallback to the regenerative profile, 1.7 % above)."""
    mv = Move(0.0, 44.0, 0.3)
    tr = plan_dissipative(NUMERICAL_MOTOR, Limits(), mv)
    sampled_check(tr)
    assert tr.structure == ["optimal", "coast", "short", "optimal"] and not tr.meta.is_fallback
    ref = solve_referee(NUMERICAL_MOTOR, Limits(), mv, regenerative=False)
    assert ref.energy_J * (1 - 2e-3) <= tr.energy(False) <= ref.energy_J * 1.002
    assert tr.energy(False) < plan_regenerative(NUMERICAL_MOTOR, Limits(), mv).energy(False) * 0.99


@needs_casadi
def test_zero_voltage_braking_and_second_arc_against_referee():
    """A small, high-resistance motor: braking to the stop would plug the motor (v_a < 0,
    P > 0), so the optimum brakes for free on the zero-voltage arc and ends on a second
    optimal arc -- a structure the paper does not name.  The paper's structure is 12 %
    above the referee here."""
    motor = Motor(8.981494488522644e-08, 3.474485957475563e-11, 0.0, 57.55673230206001,
                  0.00782224796464765)
    limits = Limits(370.3333130313372, 750.3723808050535, 45412.89289360555)
    move = Move(85.50334017446525, 204.12414300117536, 1.4841226686700775)
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert "short" in tr.structure and tr.structure.count("optimal") == 2
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert ref.energy_J * (1 - 2e-3) <= tr.energy(False) <= ref.energy_J * 1.002
    short = [a for a in tr.arcs if a.kind == "short"]
    t = np.linspace(short[0].t0, short[-1].t1, 101)
    s = tr.sample(t)
    assert np.max(np.abs(motor.voltage(s.vel, s.acc))) <= 1e-9 * 1.0


# Structures found on the seeded random set (randomcases.random_problem(seed)), each with the
# case that produces it: (motor, limits, move, expected structure, the family that wins).
BEYOND_THE_PAPER = {
    # seed 9: near t_min on a fast axis the braked entry's arc shrinks to nothing: +jlim, then
    # -jlim straight to zero torque, the coast, the braking piece (was 20 % above the referee)
    "ramp to zero torque (seed 9)": (
        Motor(0.0017734168919791337, 0.0005365830854553878, 0.0011495631181423274, 0.736683897713069,
              1.9756125449158772),
        Limits(math.inf, math.inf, 1441.8233830410843), Move(48.14969657514973, 84.84044019888793, 1.7911192870003574),
        ["jerk_up", "jerk_down", "coast", "jerk_down", "jerk_up"], "ramp/brake"),
    # seed 79: a low-friction axis, 1 t_min: a fast arc, a coast over 96 % of the move, and
    # the stop meets the short-circuit bound tangentially (was 35 % above the referee)
    "fast arc, long coast, tangent short entry (seed 79)": (
        Motor(0.002681894599958456, 6.281983040614566e-08, 0.00010177814384093351, 0.031009004013852325,
              0.11291945242672193),
        Limits(114.0136753372084, math.inf, 32880.829234733406),
        Move(-45.06236607790994, -251.1267208300564, 16.922385370221985),
        ["jerk_up", "optimal", "coast", "jerk_down", "jerk_up", "short", "optimal", "jerk_up"], "arc/short"),
    # randomcases.bench_problem(68): a stiff axis (lambda tf = 69) near t_min with the velocity
    # limit, lowering a load against friction (C - 2G > 0): up to vlim as fast as the limits
    # allow, cruise, -jlim to zero torque, coast, brake (was a fallback 3.4 % above the referee)
    "ramp to vlim, cruise, ramp to zero torque (bench problem 68)": (
        Motor(5.2876180121038756e-06, 3.3840374440349465e-06, 0.0022969595410067896, 0.1453876496444575,
              0.13988248640944875, 0.00037596469809595003),
        Limits(255.55641609083125, 39873.148207468876, 2443512.4535917286),
        Move(83.94773061377259, -48.88805321440455, 0.5414546774497735),
        ["jerk_up", "jerk_down", "cruise", "jerk_down", "coast", "jerk_down", "jerk_up"], "ramp-cruise/brake"),
    # seed 147: a stiff axis (lambda tf = 154) with a long move: +jlim, -jlim into the optimal
    # arc (the braked entry), whose long middle is nearly a cruise (cut into two pieces, one
    # arc in `structure`), the coast, the braking piece; the arc is built about its a = 0
    # (was the ramp member, 3.8 % above the referee)
    "braked entry on a stiff axis (seed 147)": (
        Motor(0.049889887378582215, 0.004725872719360375, 0.0014141803278938955, 0.0011196250511933345,
              0.28798297048493876, 0.0008207546926286833),
        Limits(30.594108601220125, math.inf, 314.21427987328593),
        Move(83.71448623885223, 146.35138984461224, 12.985492049581074),
        ["jerk_up", "jerk_down", "optimal", "coast", "jerk_down", "jerk_up"], "braked/brake"),
    # seed 130: the same structure at lambda tf = 35 (was a regenerative fallback 15 % above)
    "braked entry, lambda tf = 35 (seed 130)": (
        Motor(5.061473971947089e-07, 1.5325846209982318e-08, 0.0014198762340205825, 0.08223385942827417,
              0.04808308766329922, 0.000590959423294628),
        Limits(math.inf, 13245.14805553297, 147868.30156514968),
        Move(-91.30499106493501, -225.0232747466148, 0.8457457742033087),
        ["jerk_up", "jerk_down", "optimal", "coast", "jerk_down", "jerk_up"], "braked/brake"),
    # randomcases.bench_problem(909): a hoist lowering whose free fall (316 rad/s^2) is too slow
    # for the move: the motor drives at alim first, then -jlim to zero torque, the free fall to
    # vlim, a generating cruise, the braking piece (was a regenerative fallback 264 % above)
    "driven start, free fall to vlim (bench problem 909)": (
        Motor(4.735078478638417e-05, 1.283322737960854e-07, 0.017597475199518594, 0.09174813590755246,
              0.7460850958138818, 0.01630208680068474),
        Limits(423.6069218600723, 1075.834736819701, 11890.629241024946),
        Move(-18.936532249994144, -1025.2501084350652, 2.999395434029852),
        ["jerk_up", "accel", "jerk_down", "coast", "jerk_down", "cruise", "jerk_down", "decel", "jerk_up"],
        "driven-rise/brake"),
    # randomcases.bench_problem(1057): the same structure, found from the braking time of the
    # quickest stop from vlim (was a regenerative fallback 2.0 % above the referee)
    "driven start, free fall to vlim (bench problem 1057)": (
        Motor(4.810039165195148e-07, 2.1327005686564907e-10, 5.9453239863066226e-05, 76.46200499252413,
              0.10968201126182556, 5.405097913216612e-05),
        Limits(267.6466365779469, 1762.4555009973133, 513212.371984483),
        Move(-87.47119221197389, -387.7747421295396, 1.2775616103051617),
        ["jerk_up", "accel", "jerk_down", "coast", "jerk_down", "cruise", "jerk_down", "decel", "jerk_up"],
        "driven-rise/brake"),
    # randomcases.bench_problem(798): a driven start whose way down to zero torque is an
    # optimal arc, not a -jlim ramp; then the free fall to vlim, the cruise, the braking piece
    # (was a regenerative fallback 5.3 % above the referee)
    "driven start, an arc down to the free fall (bench problem 798)": (
        Motor(1.2934478175502658e-07, 5.076244720275622e-11, 1.6771760837213062e-05, 10.445340392305152,
              0.007367497779861044, 9.710705490820757e-06),
        Limits(20.621712567853063, 334.20673346994846, 76614.13846301632),
        Move(69.02727620941141, 62.531156057867406, 0.3834208601776964),
        ["jerk_up", "accel", "optimal", "coast", "jerk_down", "cruise", "jerk_down", "decel", "jerk_up"],
        "driven-arc-rise/brake"),
    # randomcases.bench_problem(671): lambda tf = 946 and lambda alim/jlim = 23, so the optimal
    # arc cannot turn the jerk ramps' corners: the double-S's acceleration to a free cruise
    # speed, the cruise, -jlim to zero torque, the coast, the braking piece (was the braked
    # entry with no coast, 1.8 % above the referee)
    "free cruise speed, a ramp to the coast (bench problem 671)": (
        Motor(3.0115262195992117e-06, 8.222733057017373e-06, 0.013491263413323474, 0.13170348372581112,
              0.3090764950807061),
        Limits(math.inf, 11079.517219984677, 391115.35530095047),
        Move(56.09962173227177, -1468.9643491334339, 1.1667926083942177),
        ["jerk_up", "accel", "jerk_down", "cruise", "jerk_down", "coast", "jerk_down", "decel", "jerk_up"],
        "ramp-cruise/brake"),
    # randomcases.bench_problem(575): a velocity limit alone (lambda tf = 171, a high-resistance
    # motor): an arc up to vlim, the cruise, a coast over 79 % of the move, and a stop within
    # 1e-4 tf on the zero-voltage bound (the shorted motor's time constant is 37 us).  The
    # cruise family's first guess starts its arc above lambda vlim (`CRUISE_ENTRY`) and its
    # second arc over 1/mu2 (was the "arc/short" member, 5.6 % above the referee)
    "cruise, long coast, instant stop, vlim alone (bench problem 575)": (
        Motor(1.2671816196016757e-09, 2.592502564515874e-10, 0.0,
              68.46593106528996, 0.04842991955096136),
        Limits(184.2405483925046, math.inf, math.inf),
        Move(-73.77688054908099, 292.28091703293285, 2.293118298488073),
        ["optimal", "cruise", "coast", "short", "optimal"], "cruise/short"),
    # randomcases.bench_problem(1073): vlim and alim, no jerk limit, gravity and C > 0 (lambda
    # tf = 1.9): an arc up to vlim, the cruise, a step onto the coast (over 53 % of the move),
    # -alim, and (no jerk limit: the "short" family is always solved) the zero-voltage ride and
    # a second arc, 5.5e-6 below -alim to the end.  The cruise family splits: the member with
    # no coast, its first anchor, is not continued to the long coasts, so each coast length of
    # the starts anchors it (was the "arc/brake" member just touching vlim, 2.1 % above the
    # referee)
    "cruise, step onto a long coast, no jerk limit (bench problem 1073)": (
        Motor(3.320274886067805e-07, 3.795501835834603e-09, 9.490844124420302e-05,
              47.586502993627676, 0.027681263484813295, 3.376044000056508e-05),
        Limits(149.90961598771798, 454.227563308849, math.inf),
        Move(-67.86797981366553, -334.65486949029594, 2.6080482730641164),
        ["optimal", "cruise", "coast", "decel", "short", "optimal"], "cruise/short"),
    # randomcases.bench_problem(345): a stiff axis (lambda tf = 84, C/I = 455 rad/s^2) with all
    # three limits: the braked entry, an arc whose jerk would reach lambda C/I = 4.5e4 rad/s^3
    # at the switch, so it leaves where its jerk is -jlim on a -jlim ramp to zero torque
    # (`jerk_limited_exit`), a coast over 38 % of the move, and a stop on +jlim alone (was the
    # "braked/brake" member with no coast, 3.9 % above the referee)
    "jerk-limited exit onto the coast (bench problem 345)": (
        Motor(3.854795387298882e-05, 2.57066347308618e-07, 0.01753964111501662, 0.015471669914951882,
              0.932776276651453),
        Limits(250.18167765795715, 535.7665605072374, 16725.770950334812),
        Move(39.59151588850611, -39.41799917140892, 0.8484903852905458),
        ["jerk_up", "accel", "jerk_down", "optimal", "jerk_down", "coast", "jerk_down", "jerk_up"],
        "braked/brake"),
    # randomcases.bench_problem(852): vlim and jlim, no acceleration limit: the arc to vlim
    # needs a* > lambda (vlim - v*), and the regenerative start is below that, so the cruise
    # family's first guess is the start with a* = CRUISE_ENTRY lambda (vlim - v*)
    # (`families.cruise_start`; was the "arc/brake" member just below vlim, 1.8 % above the referee)
    "cruise from a jerk-limited start (bench problem 852)": (
        Motor(0.00013611339241504384, 2.3999810880659695e-05, 0.0, 0.015267812836820339,
              0.03043619882913473),
        Limits(22.92790183245622, math.inf, 20888.367291419272),
        Move(-9.721203847542384, -61.506574221521916, 2.6504310867538963),
        ["jerk_up", "optimal", "cruise", "optimal", "coast", "jerk_down", "jerk_up", "optimal", "jerk_up"],
        "cruise/short"),
    # randomcases.bench_problem(1542): vlim and alim, no jerk limit: alim up to vlim, the
    # cruise, a step onto the coast, -alim (the step-cruise member's build had 0 x inf jerk
    # in its zero-length ramps, and never fitted: was "arc/brake", 1.3 % above the referee)
    "alim to vlim, cruise, step onto the coast (bench problem 1542)": (
        Motor(0.0003695414495664385, 3.584718002576392e-05, 0.0, 0.028385720898801432,
              0.13301611565987548),
        Limits(421.6941671176639, 1093.712302350968, math.inf),
        Move(-3.487743238763528, 866.0360223675436, 2.487975284796017),
        ["accel", "cruise", "coast", "decel"], "step-cruise/brake"),
    # randomcases.bench_problem(94): a 30-ohm motor with almost no friction (lambda tf = 0.03):
    # the cruise, a coast, the zero-voltage ride, and a second arc that reaches -alim.  Where
    # lambda T2 < 1e-3 the second arc's -alim is found on a Taylor form, which left it 5e-8
    # alim past the limit until polished on the exact arc (was "cruise/arc2", 0.54 % above)
    "cruise, zero-voltage ride, second arc to -alim (bench problem 94)": (
        Motor(5.082301779091881e-08, 6.788365618452171e-12, 2.4019238146192882e-05, 30.046003046216978,
              0.008407453841849093),
        Limits(109.05098822240116, 9018.184419865971, 2515336.3294038414),
        Move(-65.60042888128297, -21.11648158661373, 0.42601717649592563),
        ["jerk_up", "accel", "optimal", "cruise", "optimal", "coast", "jerk_down", "short", "optimal", "decel",
         "jerk_up"], "cruise/short"),
    # randomcases.bench_problem(1144): a 15 s move (lambda tf = 20): the arc over 94 % of it, a
    # coast, and a stop of 5e-4 tf.  No family anchors at any coast length (the braking piece
    # after one takes far too much speed), so one of a given braking time anchors it
    # (`RESCUE_T_B`; was a fallback to the regenerative profile, 0.47 % above the referee)
    "long arc anchored by its braking time (bench problem 1144)": (
        Motor(0.00022450153659165254, 1.003145800602357e-06, 0.0003759663804734671, 2.2683156011623233,
              0.45004725062478973),
        Limits(101.90928358366156, 212.4500393313473, 1280.8209788093275),
        Move(27.303480389360217, -10.64204829067176, 15.067291829443635),
        ["jerk_up", "optimal", "coast", "jerk_down", "jerk_up"], "arc/brake"),
    # randomcases.bench_problem(1576): jlim alone, near t_min, high friction (lambda tf = 11):
    # +jlim, -jlim until friction brings the torque to zero at a = -0.44 a_peak, a coast of
    # 0.01 tf, the braking piece over 0.38 tf.  The double-S's braking time (0.495 tf) is too
    # far for the root finder; the guess with the braking piece over the time left after the
    # ramp to zero torque is not (`ramps.ramp_no_coast_guess`; was "braked/brake", 0.47 % above)
    "ramp to zero torque well below a = 0 (bench problem 1576)": (
        Motor(0.01694553627993024, 0.10329655703458342, 0.0018014228047607697, 0.025892458749147654,
              0.2884647606768346),
        Limits(math.inf, math.inf, 154885.92495149278),
        Move(-53.73463616137963, 105.76803476846226, 0.32167566991594093),
        ["jerk_up", "jerk_down", "coast", "jerk_down", "jerk_up"], "ramp/brake"),
    # randomcases.bench_problem(1825): alim alone, friction F/I = 1/s at 1,200 rad/s: alim, a
    # step to -alim, held (the torque still positive) until friction alone brakes at alim
    # (v_c = (I alim - C)/F = 1,128 rad/s), the coast, -alim.  The step straight onto the
    # coast broke alim there (was "arc/brake", 0.35 % above the referee)
    "-alim held until the coast brakes within alim (bench problem 1825)": (
        Motor(1.1052868538367426e-05, 1.1125282273847116e-05, 0.00018833173018336402, 0.05225295406742625,
              0.06946597811130349),
        Limits(math.inf, 1152.8509282469483, math.inf),
        Move(-24.5989136784154, -1314.926681070395, 2.1164057785623447),
        ["accel", "decel", "coast", "decel"], "step/brake"),
    # randomcases.bench_problem(1471): F = 0 and C = 0 with vlim: the arc up to vlim, where the
    # torque is zero already, so the cruise is a coast itself and no second arc can leave it
    # (the switch was refused, "no positive torque"); the cruise family had no member and the
    # arc family coasted just below vlim (was 0.25 % above the referee)
    "cruise at zero torque, F = C = 0 (bench problem 1471)": (
        Motor(0.010299666870978743, 0.0, 0.0, 0.021746604731626533, 0.15626066711405256),
        Limits(251.40631184122222, 39132.299329809306, 476252.4812157705),
        Move(52.75821861082278, -387.292716463521, 1.7970824459975587),
        ["jerk_up", "optimal", "cruise", "coast", "jerk_down", "jerk_up"], "cruise/brake"),
    # randomcases.bench_problem(1479): a hoist lowering with weak gravity (C - 2G < 0) and no
    # jerk limit: alim, a step onto the coast (which gains speed for free), -alim; the arc
    # would only add copper loss (was a double-S fallback 26 % above the referee)
    "step onto the coast, no jerk limit (bench problem 1479)": (
        Motor(0.0002931095078180997, 1.66803413052775e-07, 0.028081817177666543, 0.015563805865160037,
              0.7332876747171828, 0.016841755763037213),
        Limits(595.7653832819055, 16813.86515293674, math.inf),
        Move(8.754617335599079, -1413.7918767341446, 4.0877731387502445),
        ["accel", "coast", "decel"], "step/brake"),
}


@needs_casadi
@pytest.mark.parametrize("name", sorted(BEYOND_THE_PAPER))
def test_structures_beyond_the_paper_against_referee(name):
    motor, limits, move, structure, family = BEYOND_THE_PAPER[name]
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert tr.structure == structure and tr.meta.family == family
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert ref.energy_J * (1 - 2e-3) <= tr.energy(False) <= ref.energy_J * 1.002, (tr.energy(False), ref.energy_J)


# A hoist lowering its load (C - 2G < 0 in the move frame): (motor, limits, move, structure).
HOIST_LOWERING = {
    # random_problem(26): F = 0, a jerk limit; the stop enters the bound tangentially
    "jerk limit (seed 26)": (
        Motor(1.4695719867883908e-06, 0.0, 0.0029144215291124825, 17.23071951061605, 0.1564308989181076,
              0.0016155563875169517),
        Limits(math.inf, 749.7088156224903, 18108.153386640402),
        Move(-32.569864704539555, -38.702816215438105, 1.8230257283804807),
        ["jerk_up", "coast", "jerk_down", "cruise", "jerk_down", "jerk_up", "short", "optimal", "jerk_up"]),
    # random_problem(100): no jerk limit; steps onto the coast and onto the bound
    "no jerk limit (seed 100)": (
        Motor(0.0018897618224181715, 2.1194587493269247e-05, 0.012216950314662503, 0.6200218543424679,
              0.4823372407605268, 0.011990679941208915),
        Limits(52.677550924393344, 1910.7413877644717, math.inf),
        Move(-1.1676442743380875, -21.732782745108967, 4.157433298600524),
        ["coast", "cruise", "short", "optimal"]),
    # randomcases.bench_problem(352): no jerk or acceleration limit (vlim inactive); was a
    # regenerative fallback 21 % above the referee
    "no jerk or acceleration limit (bench problem 352)": (
        Motor(6.431261197211952e-08, 3.874681269095525e-08, 1.0947886255444702e-05, 183.65780920501538,
              0.015906769373876188, 7.414933572997803e-06),
        Limits(57.79317861891639, math.inf, math.inf),
        Move(74.41635923989412, -36.322413170976844, 14.17985078904361),
        ["coast", "cruise", "short", "optimal"]),
    # bench_problem(1776): the free fall (13,800 rad/s^2) is faster than alim, so the motor
    # holds alim (braking the fall), then runs straight into the braking (no cruise), and the
    # stop leaves the bound before v0: the ride is an unknown.  Was a fallback 3.9 % above
    "free fall faster than alim, no cruise (bench problem 1776)": (
        Motor(1.4047918522651018e-09, 4.016860688086467e-13, 2.4063437182314804e-05, 26.77194656033575,
              0.0017123947600930093, 2.1742188052544636e-05),
        Limits(math.inf, 4250.8957383046545, 366615.15271114704),
        Move(47.953371353020344, -72.22151755980751, 0.36863985893056717),
        ["jerk_up", "accel", "jerk_down", "decel", "short", "optimal", "decel", "jerk_up"]),
    # bench_problem(605): the same, with a plateau at -alim after the bound (was 1.9 % above)
    "free fall faster than alim, a stop at -alim (bench problem 605)": (
        Motor(5.118102257549471e-09, 1.4387196065176359e-11, 0.00013123423799535225, 21.146913218147493,
              0.005099030667826683, 6.815820131248003e-05),
        Limits(math.inf, 204.39378362784237, 48655.72973389194),
        Move(24.326674191622175, -2.1882241217357787, 0.7551554963944757),
        ["jerk_up", "accel", "jerk_down", "decel", "jerk_up", "short", "optimal", "decel", "jerk_up"]),
    # bench_problem(1370): no jerk limit, the rise ends at vlim (which fixes its length), the
    # ride is an unknown (was a double-S fallback 6.3 % above)
    "rise to vlim, no jerk limit (bench problem 1370)": (
        Motor(9.819170587183106e-09, 9.926949833696778e-12, 3.704194348227684e-05, 89.5978911433146,
              0.018075106537723682, 3.479500264889249e-05),
        Limits(42.752491139594035, 2909.9754362513595, math.inf),
        Move(41.5545946056412, 35.21773573449646, 0.16328245696397561),
        ["accel", "cruise", "decel", "short", "optimal", "decel"]),
}


@needs_casadi
@pytest.mark.parametrize("name", sorted(HOIST_LOWERING))
def test_gravity_doing_the_work_rise_cruise_zero_voltage_stop(name):
    """Gravity does the work: +jlim to zero torque (a step without jlim), the free fall
    (coast), down to a = 0, a cruise that generates, free braking down to the short-circuit
    bound, the ride on it to the speed v0 at which the shorted motor holds the load, and the
    last stop (an optimal arc) that plugs: the only cost besides the start.  Seed 26 was a
    fallback 183 % above the referee, then the quickest stop 3.2 % above it; seed 100 was a
    fallback 320 times the referee's energy, bench problem 352 (no jerk or acceleration limit) a
    fallback 21 % above it.  They now come out at or a little below the referee
    (0.03-0.04 %: its grid of 300 intervals is coarse against the ~10 ms stop that holds all
    the cost), and the energy is checked against dense sampling.  When the free fall is
    faster than alim the motor holds alim instead, and when no cruise absorbs the time (none,
    or one pinned at vlim) the ride on the bound is an unknown ("no cruise", "at vlim")."""
    motor, limits, move, structure = HOIST_LOWERING[name]
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert (tr.meta.family or "").startswith("rise/short") and not tr.meta.is_fallback
    assert tr.structure == structure
    d = move.direction
    m = motor.in_move_frame(d)
    t = np.linspace(0.0, move.duration, 2_000_001)
    s = tr.sample(t)
    dense = np.trapezoid(np.maximum(m.power(d * s.vel, d * s.acc), 0.0), t)
    assert tr.energy(False) == pytest.approx(dense, rel=1e-6)
    # the saving on the baselines: large where the free fall does the work, a few per cent
    # where the motor has to hold alim against it (bench problems 1776, 605, 1370)
    held = "alim" in name or "vlim" in name
    if math.isfinite(limits.jerk) or math.isfinite(limits.acceleration):
        assert tr.energy(False) < (0.985 if held else 0.8) * plan_double_s(motor, limits, move).energy(False)
    assert tr.energy(False) < (0.985 if held else 0.9) * plan_regenerative(motor, limits, move).energy(False)
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert ref.energy_J * (1 - 1e-3) <= tr.energy(False) <= ref.energy_J * 1.002, (tr.energy(False), ref.energy_J)


def test_cruise_arc_that_cannot_level_off_at_vlim_is_not_built():
    """randomcases.bench_problem(124) (found by `emtraj bench`): for some starts the cruise
    prefix's first arc cannot reach vlim with a = 0 (tanh(lambda h/2) would exceed 1); it
    used to be built anyway from a clipped h, with a 3 rad/s velocity jump that the final
    check refused (a PlannerError).  Such members are now infeasible."""
    motor = Motor(0.0011691877860414688, 0.00018998355781888845, 0.009151244358222252, 0.012821646821488501,
                  1.4643433056846868)
    limits = Limits(61.638631409663866, 256.8149777521954, 122325.5929437488)
    move = Move(-89.58395381317345, -136.32660834942908, 1.0006527088765647)
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert not tr.meta.is_fallback
    assert tr.energy(False) < plan_regenerative(motor, limits, move).energy(False)


# -- the seeded random set (200 cases, the referee on a subset) ----------------------------------
RANDOM_SEEDS = range(200)
REFEREE_EVERY = 10  # the default run referees one seed in 10; `-m slow` referees the others


def _refereed_by_default(seed):  # every 10th seed of each chunk of test_random_cases_against_referee
    return (seed // 4) % REFEREE_EVERY == 0


def _random_case(seed):
    """random_problem(seed) planned without regeneration and checked: boundary conditions and
    limits on samples, and never above the regenerative profile's energy without
    regeneration.  None outside the supported range (lambda tf > MAX_LAMBDA_TF, a clear error)."""
    p = random_problem(seed)
    if p.motor.coefficients.lam * p.move.duration > MAX_LAMBDA_TF:
        return None
    tr = plan_dissipative(p.motor, p.limits, p.move)
    sampled_check(tr)
    e_regen = plan_regenerative(p.motor, p.limits, p.move).energy(False)
    assert tr.energy(False) <= e_regen * (1 + 1e-9), seed
    return p, tr


def _against_referee(seed, p, tr):
    """At most 0.5 % above the referee's dissipative optimum, and not implausibly below its
    feasible profile (0.2 %: its grid is coarse where a short stop holds all the cost)."""
    try:
        ref = solve_referee(p.motor, p.limits, p.move, regenerative=False)
    except EmtrajError:  # the referee did not converge: no verdict on the planner
        return False
    e = tr.energy(False)
    assert ref.energy_J * (1 - 2e-3) <= e <= ref.energy_J * 1.005, (seed, e, ref.energy_J)
    return True


@pytest.mark.parametrize("chunk", range(4))
def test_random_cases(chunk):
    planned = sum(_random_case(seed) is not None for seed in RANDOM_SEEDS[chunk::4])
    assert planned >= 45


@needs_casadi
@pytest.mark.parametrize("chunk", range(4))
def test_random_cases_against_referee(chunk):
    refereed = 0
    for seed in RANDOM_SEEDS[chunk::4]:
        if _refereed_by_default(seed):
            case = _random_case(seed)
            if case is not None:
                refereed += _against_referee(seed, *case)
    assert refereed >= 4


@needs_casadi
@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(4))
def test_random_cases_against_referee_all(chunk):
    refereed = 0
    for seed in RANDOM_SEEDS[chunk::4]:
        if _refereed_by_default(seed):
            continue  # in the default run
        case = _random_case(seed)
        if case is not None:
            refereed += _against_referee(seed, *case)
    assert refereed >= 40


@pytest.mark.parametrize("example, evaluations", [("numerical_200ms", 680), ("numerical_185ms", 1946)])
def test_eq48_search_spends_little_past_the_family_end(example, evaluations, monkeypatch):
    """Eq. 48's one-length search past the family's end: a length beyond the first one found
    unsolved costs the penalty without a solve, and beyond the solved members the cold guess
    waits for the last halving.  On the paper's cases that takes the member solves' residual
    evaluations from 4,339 and 2,512 down to 3,543 and these 1,946 (the same members, the same
    energies: the parity tests), so a change that loses either measure fails here.  At 0.20 s
    the cruise families are not solved (the cheapest member so far peaks 5.6 % below vlim; only
    a ramp to vlim, dearer, reached it), which takes the count to 680."""
    from pathlib import Path

    from emtraj.planners import dissipative as dissip
    from emtraj.planners.axisfile import load_axis
    from emtraj.planners.dissipative import families, members

    axis = load_axis(Path(__file__).resolve().parents[2] / "examples" / f"{example}.toml")
    count = [0]
    hybr = families.hybr

    def counting_hybr(F, z0, maxfev):
        def counted(z):
            count[0] += 1
            return F(z)
        return hybr(counted, z0, maxfev)

    for module in (families, members):  # the family and the other member solves
        monkeypatch.setattr(module, "hybr", counting_hybr)
    tr = dissip.plan_dissipative(axis.motor, axis.limits, axis.move)
    assert tr.meta.family == ("arc/brake" if example == "numerical_200ms" else "cruise/brake")
    assert count[0] <= evaluations
    assert count[0] >= 0.9 * evaluations  # the count is deterministic; a large drop is news too


# Bench problems whose cruise/brake search solves many members, or probes many braking times
# with none (the paper's 0.185 s move among them).
BRAKE_PAST_REST_SEEDS = [33, 303, 335, 193, 338, 267, 37, 330, 296, 84, 263, 223, 206, 164, 66]


def test_braking_times_ruled_out_have_no_cruise_member(monkeypatch):
    """DissipSolver.brakes_past_rest is a necessary condition for a cruise/brake member: with the
    skip disabled, every member solved over T_b keeps vlim + dv(0, T_b) >= 0 (no margin), and
    the condition does rule out some of the probed braking times."""
    from emtraj.planners.dissipative import families, pieces
    from emtraj.axis.limits import Limits, Move
    from emtraj.verify.randomcases import bench_problem

    solved, probed = [], []
    solve_member = families.Family.solve_member

    def recording(self, params, guess, maxfev=None):
        result = solve_member(self, params, guess, maxfev)
        if self.prefix == "cruise" and self.suffix == "brake" and not self.by_sigma:
            solved.append((self.s, params[0]))
        return result

    def probing(self, params, guess, maxfev=None):
        if self.prefix == "cruise" and self.suffix == "brake" and not self.by_sigma:
            probed.append((self.s, params[0]))
        return recording(self, params, guess, maxfev)

    monkeypatch.setattr(pieces, "BRAKE_SKIP_TOL", math.inf)
    monkeypatch.setattr(families.Family, "solve_member", probing)
    problems = [(Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27), Limits(100 * math.pi, 1e4, 1.5e6), Move(0.0, 44.0, 0.185))]
    problems += [(p.motor, p.limits, p.move) for p in map(bench_problem, BRAKE_PAST_REST_SEEDS)]
    for motor, limits, move in problems:
        plan_dissipative(motor, limits, move)
    monkeypatch.setattr(pieces, "BRAKE_SKIP_TOL", 0.0)
    assert len(solved) > 200
    assert not any(s.brakes_past_rest(T_b) for s, T_b in solved)
    monkeypatch.setattr(pieces, "BRAKE_SKIP_TOL", 1e-6)
    assert sum(s.brakes_past_rest(T_b) for s, T_b in probed) > 20
