"""Machine cycles (emtraj.rig.cycle): the least-energy split of the cycle time, checked against a
brute-force search over the moves' durations; the holding energy with gravity; the report's
savings; bad cycle files (one line, exit 2); `emtraj gen` and `emtraj sim` of a cycle.

About 12 s in all; the closed-loop run of the cycle is most of it (the simulator's build is
cached)."""
from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest

from emtraj.axis.config import tomllib
from emtraj.rig.cycle import (allocate, cycle_from_dict, cycle_trajectory, hold_power, load_cycle, move_energies,
                              planned_cycle)
from emtraj.planners.duration import least_energy_duration

from conftest import EXAMPLES, cli

PICK = EXAMPLES / "pick_place_cycle.toml"
HOIST = EXAMPLES / "hoist_cycle.toml"


def brute_force(cycle, regenerative, n=36):
    """The least cycle energy over a grid of every move's duration (t_i from t_min to the most the
    others leave, idle time = the rest, held at P_hold), by exhaustive search."""
    planner, energies = move_energies(cycle, regenerative)
    p_hold = hold_power(cycle.axis, planner, regenerative)
    moves = cycle.moves
    t_avail = cycle.cycle_time - cycle.dwell_time
    tmins = [energies[m.distance].tmin for m in moves]
    grids, tables = [], []
    for m, tm in zip(moves, tmins):
        hi = t_avail - (sum(tmins) - tm)
        g = tm + (hi - tm) * np.linspace(0.0, 1.0, n + 1)[1:] ** 3  # denser near t_min
        grids.append(g)
        tables.append(np.array([energies[m.distance](t) for t in g]))
    best = (np.inf, None)
    for idx in itertools.product(range(n), repeat=len(moves)):
        ts = [grids[i][k] for i, k in enumerate(idx)]
        idle = t_avail - sum(ts)
        if idle < -1e-12:
            continue
        e = sum(tables[i][k] for i, k in enumerate(idx)) + p_hold * (cycle.dwell_time + max(idle, 0.0))
        if e < best[0]:
            best = (e, ts)
    return best


@pytest.mark.parametrize("path,regen", [(HOIST, True), (HOIST, False), (PICK, True), (PICK, False)])
def test_allocation_beats_brute_force(path, regen):
    cycle = load_cycle(path)
    alloc = allocate(cycle, regen)
    e_brute, ts_brute = brute_force(cycle, regen, n=40 if len(cycle.moves) == 2 else 16)
    assert alloc.total <= e_brute * (1.0 + 1e-9), (alloc.total, e_brute, ts_brute)
    # the durations add up, each move is above its t_min
    moves_t = [t for s, t in zip(cycle.steps, alloc.durations) if s.kind == "move"]
    assert sum(moves_t) + alloc.idle + cycle.dwell_time == pytest.approx(cycle.cycle_time, rel=1e-12)
    assert all(t > tm for s, t, tm in zip(cycle.steps, alloc.durations, alloc.tmins) if s.kind == "move")


@pytest.mark.parametrize("path,regen", [(HOIST, True), (PICK, False), (PICK, True)])
def test_equal_marginal_energy(path, regen):
    """The optimality condition on the exact plans: dE_i/dt_i (central differences) is the same
    for every move, the multiplier mu."""
    cycle = load_cycle(path)
    alloc = allocate(cycle, regen)
    _, energies = move_energies(cycle, regen)
    slopes = []
    for s, t in zip(cycle.steps, alloc.durations):
        if s.kind == "move":
            h = 1e-4 * t
            e = energies[s.distance]
            slopes.append((e(t + h) - e(t - h)) / (2 * h))
    scale = max(abs(x) for x in slopes)
    assert max(slopes) - min(slopes) <= 2e-3 * scale, slopes
    assert alloc.mu == pytest.approx(np.mean(slopes), rel=5e-3)


def test_idle_time_when_the_cycle_is_long():
    """Without gravity holding is free: with time to spare every move takes its own least-energy
    duration (emtraj.planners.duration) and the rest of the cycle is idle, mu = P_hold = 0."""
    data = tomllib.loads(PICK.read_text())
    data["cycle"]["cycle_time"] = 60.0
    cycle = cycle_from_dict(data)
    alloc = allocate(cycle, False)
    assert alloc.mu == 0.0 and alloc.idle > 10.0
    for s, t in zip(cycle.steps, alloc.durations):
        if s.kind == "move":
            own = least_energy_duration(cycle.axis.motor, cycle.axis.limits, s.start, s.end, False)
            assert t == pytest.approx(own.duration, rel=2e-3)
    # equal durations (19.7 s each) and t_min + equal slack are dearer
    assert alloc.saving(alloc.equal) > 0.0 and alloc.saving(alloc.slack) > 0.0


def test_hoist_holding_energy():
    cycle = load_cycle(HOIST)
    alloc = allocate(cycle)
    m = cycle.axis.motor
    p_hold = m.resistance * (m.gravity_torque / m.torque_constant) ** 2
    assert alloc.hold_power == pytest.approx(p_hold, rel=1e-12)
    assert p_hold == pytest.approx(0.0803506, rel=1e-5)
    for s, t, e in zip(cycle.steps, alloc.durations, alloc.energies):
        if s.kind == "dwell":
            assert t == s.dwell and e == pytest.approx(p_hold * s.dwell, rel=1e-12)
    # lowering slowly costs less than holding still (mu < P_hold): the moves use all the time
    assert alloc.idle == 0.0 and alloc.mu < p_hold


def test_report_and_savings(capsys):
    rc, out, _ = cli(capsys, "cycle", PICK)
    assert rc == 0
    assert re.search(r"vs equal durations \(2\.3333 s each\): 64\.2\d+ mJ -> saving 15\.3\d %", out)
    assert re.search(r"vs t_min \+ equal slack .* saving 1\.3\d %", out)
    rc, out, _ = cli(capsys, "cycle", PICK, "--json")
    rep = json.loads(out)
    assert rep["energy_J"] == pytest.approx(54.4435e-3, rel=1e-4)
    assert [s["kind"] for s in rep["steps"]] == ["move", "dwell"] * 3
    moves = [s for s in rep["steps"] if s["kind"] == "move"]
    assert [round(s["duration_s"], 2) for s in moves] == [3.08, 1.27, 2.66]
    assert rep["energy_J"] == pytest.approx(sum(s["energy_J"] for s in rep["steps"]), rel=1e-12)


BAD = [
    ('dwell = 0.4                 # s', 'dwell = -0.4', "[cycle.step 2] dwell must be zero or positive"),
    ("cycle_time = 8.0", "cycle_time = 5.0", "is not above the dwells (1 s) plus the moves' t_min"),
    ("[cycle]", "[move]\nstart = 0.0\nend = 1.0\nduration = 1.0\n[cycle]", "drop the [move] section"),
    ("cycle_time = 8.0", "", "missing key 'cycle_time' in [cycle]"),
    ('name = "carry"', 'name = "carry"\ndwell = 1.0', "needs exactly one of 'to' (a move) and 'dwell'"),
    ('name = "carry"', 'speed = 3.0', "unknown key 'speed' in [[cycle.step]] 1"),
    ("to = 180.0", "to = 230.0", "where the axis already is: use a dwell"),
    ("cycle_time = 8.0", "cycle_time = nan", "[cycle] cycle_time must be finite"),
]


@pytest.mark.parametrize("old,new,message", BAD)
@pytest.mark.parametrize("command", ["cycle", "gen", "sim"])
def test_bad_cycle_file(tmp_path, capsys, old, new, message, command):
    text = PICK.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    out_dir = tmp_path / "out"
    extra = [] if command == "cycle" else ["--out", out_dir]
    rc, out, err = cli(capsys, command, path, *extra)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and message in err, err
    assert not out_dir.exists() or not any(out_dir.iterdir())


@pytest.mark.parametrize("command", ["plan", "sweep", "verify"])
def test_one_move_commands_name_the_cycle_commands(capsys, command):
    rc, out, err = cli(capsys, command, PICK)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert "this is a cycle file" in err and "`emtraj cycle` plans it" in err


def test_gen_one_table_for_the_cycle(tmp_path, capsys):
    rc, out, err = cli(capsys, "gen", PICK, "--out", tmp_path)
    assert rc == 0, err
    header = (tmp_path / "emtraj_trajectory.h").read_text()
    cycle = load_cycle(PICK)
    alloc = allocate(cycle)
    traj = cycle_trajectory(alloc)
    n = int(re.search(r"#define EMTRAJ_TRAJ_N_ARCS (\d+)", header).group(1))
    assert n == len(traj.arcs)
    assert header.count("EMTRAJ_ARC_HOLD}") == 3  # the three dwells
    assert "EMTRAJ_TRAJ_DURATION EMTRAJ_R(8.0)" in header
    e_hat = float(re.search(r"EMTRAJ_TRAJ_ENERGY_NO_REGEN_J EMTRAJ_R\(([^)]+)\)", header).group(1))
    assert e_hat == pytest.approx(alloc.total, rel=1e-12)
    # the arcs tile [0, cycle_time] and join continuously; each step ends at rest where it should
    assert traj.arcs[0].t0 == 0.0 and traj.arcs[-1].t1 == pytest.approx(8.0, rel=1e-14)
    for a, b in zip(traj.arcs, traj.arcs[1:]):
        assert b.t0 == pytest.approx(a.t1, abs=1e-12)
        ea, sb = a.end_state(), b.start_state()
        assert np.allclose(ea[:3], sb[:3], rtol=1e-9, atol=1e-7)
    t = 0.0
    for s, dur in zip(cycle.steps, alloc.durations):
        t += dur
        smp = traj.sample(np.array([t - 1e-12]))
        assert smp.pos[0] == pytest.approx(s.end, abs=1e-6) and abs(smp.vel[0]) < 1e-6


def test_sim_cycle_per_step(tmp_path, capsys):
    rc, out, err = cli(capsys, "sim", PICK, "--runs", "2", "--out", tmp_path, "--no-plot", "--json")
    assert rc == 0, err
    rep = json.loads(out)
    steps = rep["steps"]
    assert [s["step"] for s in steps] == [1, 2, 3, 4, 5, 6, None]
    for s in steps:
        p, m = s["predicted"]["energy_regen_J"], s["measured_run0"]["energy_regen_J"]
        assert abs(m - p) <= 0.01 * max(abs(p), 1e-3), s  # E per step, within 1 % (or 10 uJ)
    c = rep["cycle"]
    assert c["measured"]["energy_regen_J"] == pytest.approx(c["predicted"]["energy_regen_J"], rel=5e-3)
    assert c["measured"]["energy_no_regen_J"] == pytest.approx(c["predicted"]["energy_no_regen_J"], rel=3e-2)
    assert rep["faults"] == []


def test_without_limits():
    """t_min = 0: the energies climb by orders of magnitude towards short durations (1e8 J at
    1e-4 of the cycle), and the allocation still meets the equal marginal energy."""
    data = tomllib.loads(PICK.read_text())
    del data["limits"]
    cycle = cycle_from_dict(data)
    alloc = allocate(cycle, False)
    _, energies = move_energies(cycle, False)
    slopes = []
    for s, t in zip(cycle.steps, alloc.durations):
        if s.kind == "move":
            h, e = 1e-4 * t, energies[s.distance]
            slopes.append((e(t + h) - e(t - h)) / (2 * h))
    assert max(slopes) - min(slopes) <= 2e-3 * max(abs(x) for x in slopes), slopes
    assert alloc.idle == 0.0 and not alloc.notes
    assert alloc.total <= brute_force(cycle, False, n=16)[0] * (1 + 1e-9)


def test_gen_lut_feed_forward_per_move():
    """A cycle's lookup table carries each move's own feed-forward voltage (Coulomb friction
    signed for its direction) and the holding voltage Ra G/kt on the dwells."""
    from emtraj import codegen
    from emtraj.codegen.symbolic import ff_coefficients, hold_voltage
    axis, traj = planned_cycle(HOIST)
    lut = codegen.lut.lut_samples(traj, 1e-3)
    m = axis.motor
    lift, unload, lower = traj.segments[0], traj.segments[1], traj.segments[2]
    i_dwell = int((unload.t0 + 0.5 * unload.duration) / 1e-3)
    assert lut.volt[i_dwell] == pytest.approx(hold_voltage(m), rel=1e-12)
    assert hold_voltage(m) == pytest.approx(m.resistance * m.gravity_torque / m.torque_constant, rel=1e-12)
    for seg, direction in ((lift, 1), (lower, -1)):
        i = int((seg.t0 + 0.5 * seg.duration) / 1e-3)
        ff = ff_coefficients(m, direction)
        expected = ff["ff_const"] + ff["ff_vel"] * lut.vel[i] + ff["ff_acc"] * lut.acc[i]
        assert lut.volt[i] == pytest.approx(expected, rel=1e-12)
