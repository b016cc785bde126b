"""Identification (paper section 7, Eqs. 50-55) on logs of the simulated lab flywheel.

The excitation (emtraj.rig.excite) runs in the native closed loop (`emtraj sim --excite`); its log is
fitted by emtraj.rig.identify and compared with the simulated plant (Table 3).  Bounds asserted:

* default noise (0.02 V, 0.2 mA): each of I, F, C, Ra, kt within 2 %;
* 5x noise (0.1 V, 1 mA): I, Ra and kt within 1 %, C within 4 %, F within 10 % (its torque
  F w is the smallest term: 4e-5 N m at 130 rad/s against 1 mA x kt = 5e-5 N m of noise per
  sample), and every error within 4 of the reported standard errors.  A 10-seed sweep
  (docs/demo.md) found at most 0.3, 5.9, 2.2, 0.2 and 0.03 %.
"""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from emtraj.planners.axisfile import axis_from_dict, load_axis
from emtraj.errors import EmtrajError
from emtraj.rig.excite import ExcitationSpec, excitation
from emtraj.rig.identify import PARAMS, identify, read_log, write_axis
from emtraj.rig.sim import simulate

ROOT = Path(__file__).resolve().parents[2]
LAB = ROOT / "examples" / "lab_flywheel.toml"
BASE = tomllib.loads(LAB.read_text())

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")


def lab_with(noise: float = 1.0, motor: dict | None = None) -> object:
    d = {k: dict(v) for k, v in BASE.items()}
    d["plant"] = {"voltage_noise": 0.02 * noise, "current_noise": 2e-4 * noise}
    if motor:
        d["motor"].update(motor)
    return axis_from_dict(d)


def errors_pct(ident, truth) -> dict:
    return {k: 100.0 * (ident.params[k] / getattr(truth, k) - 1.0) for k in PARAMS}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("sim-cache")


@pytest.fixture(scope="module")
def logs(cache, tmp_path_factory):
    """The excitation's log at the default noise and at 5x, seed 1."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed")
    out = tmp_path_factory.mktemp("excite")
    res = {}
    for noise in (1, 5):
        axis = lab_with(noise)
        rep = simulate(axis, runs=1, seed=1, out_dir=out, plot=False, traj=excitation(axis), tag=f"x{noise}",
                       cache_dir=cache)
        assert rep["faults"] == []
        res[noise] = Path(rep["files"]["log"])
    return res


def test_excitation_stays_inside_the_limits_and_excites_every_parameter(lab_axis):
    exc = excitation(lab_axis)
    assert exc.violations(check_limits=True) == []
    pk = exc.peaks()
    assert pk["velocity"] == pytest.approx(130.0) and pk["acceleration"] == pytest.approx(350.0)
    assert pk["jerk"] == pytest.approx(8000.0)
    t = np.linspace(0.0, exc.duration, 20001)
    s = exc.sample(t)
    assert np.all(s.vel >= -1e-9)  # one direction: C is one number, as in Eq. 53
    moving = s.vel > 0.03 * 130.0
    # several velocity levels and accelerations of both signs at different speeds
    assert np.std(s.vel[moving]) > 0.25 * 130.0
    assert abs(np.corrcoef(s.acc[moving], s.vel[moving])[0, 1]) < 0.3
    assert 25.0 < exc.duration < 35.0
    both = excitation(lab_axis, ExcitationSpec(bidirectional=True))
    for key, lim in (("velocity", 130.0), ("acceleration", 350.0), ("jerk", 8000.0)):
        assert both.peaks()[key] <= lim * (1 + 1e-9)
    assert both.arcs[-1].end_state()[0] == pytest.approx(lab_axis.move.start, abs=1e-6)
    assert both.sample(np.linspace(0.0, both.duration, 20001)).vel.min() == pytest.approx(-130.0)


@needs_gcc
def test_identifies_each_parameter_within_2pct_at_default_noise(logs, lab_axis):
    ident = identify(logs[1])
    err = errors_pct(ident, lab_axis.motor)
    assert all(abs(e) < 2.0 for e in err.values()), err
    # the fits are good and the errors are small: what the report prints
    assert ident.electrical.r2 > 0.9999 and ident.mechanical.r2 > 0.998
    assert ident.electrical.rms < 0.01  # V
    for k in PARAMS:
        assert 0.0 < ident.rel_error(k) < 0.01, k
    assert not ident.bidirectional and ident.window == 51 and ident.sampling == "tick"
    # La / Ra = 18.5 us against the 1 ms tick: the sampling lag is not fitted, the half-tick form is used
    assert ident.electrical.names == ("i", "w") and ident.inductance is None
    assert ident.current_lag == pytest.approx(ident.params["torque_constant"] * 0.5e-3)
    assert "std error" in ident.report(lab_axis.motor)


@needs_gcc
def test_five_times_the_noise_degrades_gracefully(logs, lab_axis):
    ident = identify(logs[5])
    err = errors_pct(ident, lab_axis.motor)
    bound = {"inertia": 1.0, "viscous_friction": 10.0, "constant_torque": 4.0, "resistance": 1.0,
             "torque_constant": 1.0}
    for k in PARAMS:
        assert abs(err[k]) < bound[k], (k, err[k])
        truth = getattr(lab_axis.motor, k)
        assert abs(ident.params[k] - truth) < 4.0 * ident.stderr[k], (k, ident.params[k], truth, ident.stderr[k])
    # the reported errors grow with the noise (about 5x on the noise-limited parameters)
    ref = identify(logs[1])
    for k in ("viscous_friction", "constant_torque", "resistance"):
        assert 3.0 < ident.stderr[k] / ref.stderr[k] < 7.0, k


@needs_gcc
def test_the_sample_and_hold_correction_removes_the_half_tick_bias(logs, lab_axis):
    """Without moving the tick's current to the interval mean, I is low by kt^2 T / (2 Ra) (module doc)."""
    m = lab_axis.motor
    tick, mean = identify(logs[1], sampling="tick"), identify(logs[1], sampling="mean")
    expected = -m.torque_constant ** 2 * 1e-3 / (2.0 * m.resistance) / m.inertia  # -1.2 %
    assert mean.params["inertia"] / tick.params["inertia"] - 1.0 == pytest.approx(expected, rel=0.1)
    assert abs(tick.params["inertia"] / m.inertia - 1.0) < 0.002


@needs_gcc
def test_identification_does_not_depend_on_the_feed_forward_model(cache, tmp_path, lab_axis):
    """The excitation run with a model 10-20 % off (the demo's prior) identifies the plant as well."""
    from emtraj.rig.demo import model_axis, prior_motor
    truth = lab_axis.motor
    axis = model_axis(lab_axis, prior_motor(truth), truth)
    rep = simulate(axis, runs=1, seed=2, out_dir=tmp_path, plot=False, traj=excitation(axis), tag="prior",
                   cache_dir=cache)
    err = errors_pct(identify(rep["files"]["log"]), truth)
    assert all(abs(e) < 2.0 for e in err.values()), err


@needs_gcc
def test_both_directions_separate_gravity_from_coulomb(cache, tmp_path):
    """A hoist (gravity 3e-5 of C = 7.03e-5 N m): the two-way excitation fits Cc sgn(w) + G."""
    axis = lab_with(motor={"gravity_torque": 3e-5})
    exc = excitation(axis, ExcitationSpec(bidirectional=True))
    rep = simulate(axis, runs=1, seed=1, out_dir=tmp_path, plot=False, traj=exc, tag="hoist", cache_dir=cache)
    ident = identify(rep["files"]["log"])
    assert ident.bidirectional
    err = errors_pct(ident, axis.motor)
    assert all(abs(e) < 2.0 for e in err.values()), err
    assert ident.params["gravity_torque"] == pytest.approx(3e-5, rel=0.02)
    m = ident.motor()
    assert m.gravity_torque == ident.params["gravity_torque"]


# -- refusals -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def log1(logs):
    return read_log(logs[1])


def _refused(log, pattern):
    with pytest.raises(EmtrajError, match=pattern) as exc:
        identify(log)
    assert "\n" not in str(exc.value)
    return str(exc.value)


@needs_gcc
@pytest.mark.parametrize("column", ["current", "voltage"])
def test_dead_channel_is_refused(log1, column):
    d = dict(log1)
    d[column] = np.zeros_like(d[column])
    _refused(d, rf"dead channel: the log's {column} reads 0 \w+ in every row")
    d[column] = np.full_like(d[column], np.nan)  # the Teensy without its ADC front end logs nan
    _refused(d, rf"dead channel: the log's {column} is not a number in any row")


@needs_gcc
def test_dead_encoder_is_refused(log1):
    d = dict(log1)
    d["pos"] = np.full_like(d["pos"], 3.0)
    _refused(d, "the axis did not move")


@needs_gcc
def test_constant_velocity_is_refused_as_too_little_excitation(log1):
    """The longest cruise of the excitation alone (500 rows at one velocity)."""
    vel, acc = log1["ref_vel"], log1["ref_acc"]
    idx = np.flatnonzero((np.abs(acc) < 1e-9) & (vel > 1.0))
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    rows = max(runs, key=len)
    assert len(rows) >= 400
    msg = _refused({k: v[rows] for k, v in log1.items()}, "too little excitation: the velocity is nearly constant")
    assert "excitation move" in msg


@needs_gcc
def test_a_log_without_acceleration_is_refused(log1):
    """A slow ramp: the velocity varies, the current does not (beyond its noise)."""
    n = 3000
    t = np.arange(n) * 1e-3
    w = 20.0 + 10.0 * t  # 10 rad/s^2: I a is 2e-5 N m, the current changes by 0.4 mA
    m = load_axis(LAB).motor
    rng = np.random.default_rng(3)
    q = 2 * math.pi / 4096
    pos = np.floor((20.0 * t + 5.0 * t ** 2) / q) * q
    i = (m.inertia * 10.0 + m.viscous_friction * w + m.constant_torque) / m.torque_constant
    d = {"t": t, "pos": pos, "voltage": m.resistance * i + m.torque_constant * w + rng.normal(0, 0.02, n),
         "current": i + rng.normal(0, 2e-4, n)}
    _refused(d, "too little excitation")


@needs_gcc
def test_uneven_sampling_and_short_logs_are_refused(log1):
    d = {k: np.delete(v, np.s_[5000:5003]) for k, v in log1.items()}
    _refused(d, r"not sampled evenly: 0.004 s between rows at t = 4.999 s")
    _refused({k: v[:150] for k, v in log1.items()}, "150 usable rows")
    d = dict(log1)
    d["current"] = -d["current"]
    _refused(d, "non-physical electrical fit")


def test_log_format_errors(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("t,pos,vel\n0,0,0\n")
    with pytest.raises(EmtrajError, match="no column voltage, current"):
        read_log(p)
    p.write_text("# teensy reply\nt,pos,voltage,current\n0,0,abc,0\n")
    with pytest.raises(EmtrajError, match="not numbers"):
        read_log(p)
    with pytest.raises(EmtrajError, match="cannot read"):
        read_log(tmp_path / "missing.csv")


# -- the CLI ------------------------------------------------------------------------------------
def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "emtraj", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd)


def test_cli_bad_log_exit_2_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,pos,voltage,current,state\n" + "".join(f"{k * 1e-3},{k * 0.1},1.0,0.0,2\n"
                                                            for k in range(1000)))
    out = tmp_path / "axis.toml"
    r = cli("identify", bad, "--out", out)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("emtraj identify: error: dead channel")
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]
    r = cli("identify", tmp_path / "nope.csv")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot read" in r.stderr


@needs_gcc
def test_cli_writes_a_loadable_axis_atomically(logs, tmp_path, lab_axis):
    out = tmp_path / "identified.toml"
    r = cli("identify", logs[1], "--axis", LAB, "--out", out)
    assert r.returncode == 0, r.stderr
    assert "residual RMS" in r.stdout and "std error" in r.stdout and "[motor]" in r.stdout
    axis = load_axis(out)
    ident = identify(logs[1])
    for k in PARAMS:
        assert getattr(axis.motor, k) == ident.params[k]
    # everything else is the base file's, comments included
    assert axis.limits == lab_axis.limits and axis.move == lab_axis.move
    assert "# the AMC 25A8 burns braking energy" in out.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["identified.toml"]  # no temporary left
    # without a base: [motor] and the logged move, still a valid axis file
    out2 = tmp_path / "bare.toml"
    r = cli("identify", logs[1], "--out", out2, "--json")
    assert r.returncode == 0, r.stderr
    bare = load_axis(out2)
    assert bare.motor.inertia == ident.params["inertia"] and bare.move.duration > 25.0


@needs_gcc
def test_write_axis_keeps_the_base_gravity_for_a_one_way_log(logs, tmp_path):
    base = tmp_path / "hoist.toml"
    base.write_text(LAB.read_text().replace("torque_constant = 5.18e-2", "torque_constant = 5.18e-2\n"
                                            "gravity_torque = 2e-5"))
    out = tmp_path / "id.toml"
    write_axis(out, identify(logs[1]), base)
    assert load_axis(out).motor.gravity_torque == 2e-5


@needs_gcc
def test_cli_sim_excite_logs_and_identifies(cache, tmp_path, monkeypatch):
    monkeypatch.setenv("EMTRAJ_CACHE", str(cache))
    r = cli("sim", LAB, "--excite", "--out", tmp_path, "--no-plot")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "sim_excite.csv").is_file()
    assert "identification excitation" in r.stdout and "plant" in r.stdout
    assert "emtraj identify" in r.stdout
    r = cli("sim", LAB, "--excite", "--profile", "trapezoid")
    assert r.returncode == 2 and "--excite runs the identification excitation" in r.stderr


def test_hac_covariance_by_fft_equals_the_direct_sums():
    """_hac_cov forms the lagged cross-products by FFT; the Bartlett sum written out agrees."""
    from emtraj.rig.identify import _hac_cov
    rng = np.random.default_rng(3)
    for n, lag in ((3000, 50), (12, 40)):  # and a lag longer than the log
        X = rng.normal(size=(n, 4))
        u = np.convolve(rng.normal(size=n), np.ones(7), "same")  # correlated residuals
        g = X * u[:, None]
        S = g.T @ g
        for k in range(1, min(lag, n - 1) + 1):
            G = g[k:].T @ g[:-k]
            S += (1.0 - k / (lag + 1.0)) * (G + G.T)
        XtX_inv = np.linalg.pinv(X.T @ X)
        direct = XtX_inv @ S @ XtX_inv
        assert np.allclose(_hac_cov(X, u, lag), direct, rtol=1e-10, atol=1e-14 * np.abs(direct).max())
