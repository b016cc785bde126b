"""emtraj gen and emtraj.codegen.symbolic: one source for the formulas, reproducible headers, --check.

The C side (compiling the output, C == Python) is in test_c_eval.py.
"""
from __future__ import annotations

import hashlib
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from emtraj import codegen, plan
from emtraj.codegen import symbolic
from emtraj.motion.arcs import SH3_SERIES, SH3_SERIES_RADIUS, Arc
from emtraj.cli import main as cli
from emtraj.axis.config import SCHEMA
from emtraj.planners.axisfile import load_axis
from emtraj.axis.model import Motor

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
LAB = EXAMPLES / "lab_flywheel.toml"

TINY = """\
[motor]
inertia = 1e-4
viscous_friction = 2e-3
constant_torque = 0.01
resistance = 5.0
torque_constant = 0.1

[drive]
regenerative = true
gain = 3.0

[limits]
velocity = 50.0
acceleration = 400.0

[move]
start = 1.0
end = -9.0
duration = 0.5

[controller]
kp = 12.5
kd = 0.25

[encoder]
counts_per_rev = 2000
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return load_axis(path)


def _render(axis, mode="coeffs", **kw):
    traj, note = codegen.plan_for_gen(axis)
    return traj, codegen.render(axis, traj, mode, note=note, **kw)


# -- the symbolic source ----------------------------------------------------------------
def test_symbolic_identities_hold():
    done = symbolic.check()
    assert "j' = k^2 a (a'' = k^2 a)" in done and "p' = v" in done and "v' = a" in done
    assert any("k -> 0" in d for d in done) and "chc(x) = shc(x/2)^2/2" in done
    assert any("Motor.voltage" in d for d in done)


def test_c_block_in_the_evaluator_is_current():
    text = symbolic.default_c_file().read_text()
    assert symbolic.splice(text) == text, "run: python -m emtraj.codegen.symbolic --write"
    assert symbolic.main(["--check"]) == 0


def test_stale_c_block_is_detected(tmp_path):
    f = tmp_path / "x.c"
    f.write_text("a\n" + symbolic.BEGIN + "\nold\n" + symbolic.END + "\nb\n")
    assert symbolic.main(["--check", str(f)]) == 1
    assert symbolic.main(["--write", str(f)]) == 0
    assert symbolic.main(["--check", str(f)]) == 0
    assert f.read_text().startswith("a\n") and f.read_text().endswith("\nb\n")


def test_c_block_float_variant_is_single_precision():
    block = symbolic.c_block()
    single, double = block.split("#else /* double */")
    assert "sinhf(" in single and "coshf(" in single and "fabsf(" in single
    assert re.search(r"\d\.\d+(?![\dF])", single) is None  # no double literal
    assert "sinh(" in double and "sinhf" not in double and "F/" not in double


def test_sh3_series_matches_arcs():
    coeffs = [float(sym) for sym in
              reversed(__import__("sympy").Poly(symbolic.SH3_SERIES, symbolic.y).all_coeffs())]
    assert coeffs == list(SH3_SERIES)
    assert symbolic.SH3_SERIES_RADIUS == SH3_SERIES_RADIUS


@pytest.mark.parametrize("k", [0.0, 0.16201923076923078, 1.9758411510720615, 54.82153987775153, 300.0])
def test_symbolic_expressions_equal_arcs_numerically(k):
    rng = np.random.default_rng(7)
    fns = symbolic.numpy_functions()
    for _ in range(20):
        p, v, a, j = rng.normal(size=4) * [100, 100, 1e3, 1e5]
        h = (rng.uniform(0.001, 10.0 / k) if k else rng.uniform(0.001, 3.0))
        arc = Arc("optimal", 0.0, 2 * h, k, p, v, a, j)
        s = np.concatenate([rng.uniform(-h, h, 200), [0.0, -h, h, 1e-9, 0.9 / max(k, 1e-9)]])
        s = s[np.abs(s) <= h]
        want = arc.state_v(s)
        for name, w in zip(symbolic.STATE_NAMES, want):
            got = fns[name](s, k, p, v, a, j)
            scale = np.max(np.abs(w)) + 1e-300
            assert np.max(np.abs(got - w)) <= 1e-14 * scale, (name, k)


def test_feed_forward_matches_the_motor_model():
    rng = np.random.default_rng(3)
    for direction, gravity in ((1, 0.0), (-1, 0.0), (-1, 0.004), (1, 0.004)):
        m = Motor(2e-4, 1e-3, 0.01, 4.0, 0.2, gravity)
        ff = symbolic.ff_coefficients(m, direction)
        vel, acc = rng.normal(size=(2, 50)) * [[100.0], [1e3]]
        vel = direction * np.abs(vel)
        # world-frame voltage: the move-frame model mirrored back (model.py)
        fm = m.in_move_frame(direction)
        want = direction * fm.voltage(direction * vel, direction * acc)
        got = ff["ff_const"] + ff["ff_vel"] * vel + ff["ff_acc"] * acc
        assert np.allclose(got, want, rtol=1e-13, atol=1e-13)
        assert math.isclose(symbolic.hold_voltage(m), m.resistance * gravity / m.torque_constant,
                            abs_tol=1e-15)


def test_hermite_reproduces_cubics():
    herm, lerp = symbolic.lut_functions()
    th = np.linspace(0, 1, 11)
    w, t0 = 0.3, 1.7
    f = lambda t: 2 - t + 0.5 * t**2 - 0.25 * t**3  # noqa: E731
    df = lambda t: -1 + t - 0.75 * t**2  # noqa: E731
    got = herm(f(t0), f(t0 + w) - f(t0), w * df(t0), w * df(t0 + w), th)
    assert np.allclose(got, f(t0 + w * th), rtol=0, atol=1e-14)
    assert np.allclose(lerp(1.0, 2.0, th), 1.0 + 2.0 * th)


def test_peano_constants_bound_the_hermite_kernels():
    th = np.linspace(0, 1, 801)[:, None]
    sig = np.linspace(0, 1, 801)[None, :]
    herm, _ = symbolic.lut_functions()
    for n, c in codegen.lut.HERMITE_CJ.items():
        g = lambda t: np.where(t >= sig, (t - sig) ** n / math.factorial(n), 0.0)  # noqa: E731
        gp = lambda t: np.where(t >= sig, (t - sig) ** (n - 1) / math.factorial(n - 1), 0.0)  # noqa: E731
        zero, one = np.zeros_like(sig), np.ones_like(sig)
        e = np.abs(g(th) - herm(g(zero), g(one) - g(zero), gp(zero), gp(one), th))
        assert e.max() <= c and e.max() >= 0.97 * c, (n, e.max(), c)


# -- rendering ---------------------------------------------------------------------------
def test_outputs_and_banner(tiny, tmp_path):
    traj, files = _render(tiny)
    assert sorted(files) == ["emtraj_params.h", "emtraj_trajectory.h"]
    sha = hashlib.sha256((tmp_path / "tiny.toml").read_bytes()).hexdigest()
    for name, text in files.items():
        head = text[:800]
        assert "do not edit" in head and f"emtraj {codegen.__version__}" in head
        assert f"Input SHA-256:   {sha}" in head and "Input axis file: tiny.toml" in head
        assert f"Schema version:  {codegen.SCHEMA_VERSION}" in head
        guard = "EMTRAJ_GEN_" + name.split(".")[0].upper().replace("EMTRAJ_", "") + "_H"
        assert f"#ifndef {guard}\n#define {guard}\n" in text and text.rstrip().endswith(f"#endif /* {guard} */")
        assert f"#define EMTRAJ_GEN_SCHEMA_VERSION {codegen.SCHEMA_VERSION}\n" in text
        # no timestamps, no absolute paths
        assert not re.search(r"\b(19|20)\d\d-\d\d-\d\d\b|\d\d:\d\d:\d\d", text)
        assert str(tmp_path) not in text
        assert text.endswith("\n") and "\r" not in text


def test_rendering_is_reproducible(tiny, tmp_path):
    _, a = _render(tiny)
    _, b = _render(tiny)
    assert a == b
    other = tmp_path / "elsewhere"
    other.mkdir()
    shutil.copy(tmp_path / "tiny.toml", other / "tiny.toml")
    _, c = _render(load_axis(other / "tiny.toml"))
    assert c == a  # the folder of the input does not matter, its bytes do
    (other / "tiny.toml").write_text(TINY + "\n# a comment\n")
    _, d = _render(load_axis(other / "tiny.toml"))
    assert d["emtraj_params.h"] != a["emtraj_params.h"]  # the SHA-256 in the banner changed


GOLDEN_PARAMS = """\
/* [motor] */
#define EMTRAJ_MOTOR_INERTIA EMTRAJ_R(0.0001) /* I, kg m^2 */
#define EMTRAJ_MOTOR_VISCOUS_FRICTION EMTRAJ_R(0.002) /* F, N m s/rad */
#define EMTRAJ_MOTOR_CONSTANT_TORQUE EMTRAJ_R(0.01) /* C, N m (gravity + Coulomb, Eq. 3) */
#define EMTRAJ_MOTOR_RESISTANCE EMTRAJ_R(5.0) /* Ra, ohm */
#define EMTRAJ_MOTOR_TORQUE_CONSTANT EMTRAJ_R(0.1) /* kt = kv, N m/A */
"""
GOLDEN_LINES = [
    "#define EMTRAJ_DRIVE_REGENERATIVE 1 /* false: negative power is burnt in a brake resistor */",
    "#define EMTRAJ_DRIVE_GAIN EMTRAJ_R(3.0) /* Gv, V of motor voltage per V of reference */",
    "#define EMTRAJ_LIMIT_VELOCITY EMTRAJ_R(50.0) /* rad/s */",
    "#define EMTRAJ_LIMIT_HAS_VELOCITY 1",
    "#define EMTRAJ_LIMIT_JERK ((emtraj_real)INFINITY) /* rad/s^3 */",
    "#define EMTRAJ_LIMIT_HAS_JERK 0",
    "#define EMTRAJ_MOVE_START EMTRAJ_R(1.0) /* rad */",
    "#define EMTRAJ_MOVE_END EMTRAJ_R(-9.0) /* rad */",
    "#define EMTRAJ_CTRL_PERIOD EMTRAJ_R(0.001) /* s, control tick */",
    "#define EMTRAJ_CTRL_HAS_KP 1",
    "#define EMTRAJ_CTRL_HAS_KI 0",
    "#define EMTRAJ_CTRL_HAS_KD 1",
    "#define EMTRAJ_ENCODER_COUNTS_PER_REV 2000 /* quadrature counts per revolution */",
    "#define EMTRAJ_ENCODER_RAD_PER_COUNT EMTRAJ_R(0.0031415926535897933) /* rad, 2 pi / counts_per_rev */",
]
GOLDEN_TRAJ_LINES = [
    "#define EMTRAJ_TRAJ_MODE EMTRAJ_MODE_COEFFS",
    '#define EMTRAJ_TRAJ_PLANNER "regenerative"',
    "#define EMTRAJ_TRAJ_FALLBACK 0 /* 1: not the axis' own planner (see the banner) */",
    "#define EMTRAJ_TRAJ_START EMTRAJ_R(1.0) /* rad, held for t < 0 */",
    "#define EMTRAJ_TRAJ_END EMTRAJ_R(-9.0) /* rad, held for t > tf */",
    "#define EMTRAJ_TRAJ_DURATION EMTRAJ_R(0.5) /* s, tf */",
    "#define EMTRAJ_ARC_OPTIMAL 5",
    "#define EMTRAJ_ARC_OTHER 255",
    "    .schema = EMTRAJ_GEN_SCHEMA_VERSION,",
    "    .mode = EMTRAJ_TRAJ_MODE,",
    "    .start = {EMTRAJ_R(1.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0), EMTRAJ_R(0.0)},",
    "    .arcs = emtraj_trajectory_arcs,",
]


def test_golden_params_header(tiny):
    _, files = _render(tiny)
    p = files["emtraj_params.h"]
    assert GOLDEN_PARAMS in p
    for line in GOLDEN_LINES:
        assert line + "\n" in p, line
    assert "#define EMTRAJ_CTRL_KP EMTRAJ_R(12.5) /* V/rad" in p
    assert "#define EMTRAJ_CTRL_KD EMTRAJ_R(0.25) /* V s/rad" in p
    assert "\n#define EMTRAJ_CTRL_KI " not in p and "/* EMTRAJ_CTRL_KI is not defined" in p
    t = files["emtraj_trajectory.h"]
    for line in GOLDEN_TRAJ_LINES:
        assert line + "\n" in t, line


def test_params_header_has_every_schema_key(lab_axis):
    _, files = _render(lab_axis)
    p = files["emtraj_params.h"]
    for sec, prefix in codegen.PARAM_SECTIONS:
        for key, *_ in SCHEMA[sec]:
            macro = prefix + key.upper()
            assert f"#define {macro} " in p or f"/* {macro} is not defined" in p, macro
    for sec in ("controller", "encoder", "drive"):
        assert f"/* [{sec}] */" in p


def _literals(text):
    return [float(m) for m in re.findall(r"EMTRAJ_R\(([^)]*)\)", text)]


def test_arc_table_round_trips_exactly(lab_axis):
    traj, files = _render(lab_axis)
    t = files["emtraj_trajectory.h"]
    table = t[t.index("emtraj_trajectory_arcs["):t.index("};")]
    vals = _literals(table)
    want = [x for a in traj.arcs for x in (a.t0, a.t_mid, a.duration, a.k, a.p, a.v, a.a, a.j)]
    assert vals == want  # bit for bit
    assert len(re.findall(r"EMTRAJ_ARC_[A-Z_]+\}", table)) == len(traj.arcs)
    for a in traj.arcs:
        assert f"/* {traj.arcs.index(a)}: {a.kind} */" in table


def test_float_literals():
    assert codegen.c_real(0.1) == "EMTRAJ_R(0.1)"
    assert codegen.c_real(-2.0) == "EMTRAJ_R(-2.0)"
    # below float's smallest normal: 0 (the header builds in float too)
    assert codegen.c_real(1e-300) == "EMTRAJ_R(0.0)" and codegen.c_real(-2e-39) == "EMTRAJ_R(0.0)"
    assert codegen.c_real(1.2e-38) == "EMTRAJ_R(1.2e-38)"
    assert codegen.c_real(math.inf) == "((emtraj_real)INFINITY)"
    rng = np.random.default_rng(0)
    for x in rng.normal(size=1000) * 10.0 ** rng.integers(-30, 30, 1000):
        lit = codegen.float_literal(x)
        assert float(lit) == x and len(lit.lstrip("-").replace(".", "").split("e")[0].lstrip("0")) <= 17
    with pytest.raises(Exception):
        codegen.c_real(math.nan)
    assert codegen.c_string('a"b\\c?') == '"a\\"b\\\\c\\077"'


def test_lut_mode(lab_axis):
    traj, files = _render(lab_axis, "lut")
    t = files["emtraj_trajectory.h"]
    n = round(lab_axis.move.duration / 1e-3) + 1
    assert f"#define EMTRAJ_TRAJ_LUT_N_SAMPLES {n}\n" in t and "EMTRAJ_MODE_LUT" in t
    rows = t[t.index("emtraj_trajectory_samples["):t.index("};")]
    vals = np.array(_literals(rows)).reshape(-1, 4)
    lut = codegen.lut.lut_samples(traj, 1e-3)
    assert vals.shape == (n, 4)
    assert np.array_equal(vals, np.column_stack([lut.pos, lut.vel, lut.acc, lut.volt]))
    assert abs(vals[0, 0] - lab_axis.move.start) < 1e-12 and math.isclose(vals[-1, 0], lab_axis.move.end, rel_tol=1e-12)
    # the voltage column is the model's feed-forward
    smp = traj.sample(lut.t)
    d = traj.move.direction
    fm = traj.motor.in_move_frame(d)
    assert np.allclose(vals[:, 3], d * fm.voltage(d * smp.vel, d * smp.acc), rtol=1e-12, atol=1e-12)
    # other periods
    _, f2 = _render(lab_axis, "lut", lut_period=7e-3)
    assert f"EMTRAJ_TRAJ_LUT_N_SAMPLES {math.ceil(2.3 / 7e-3) + 1}\n" in f2["emtraj_trajectory.h"]


def test_lut_times():
    assert np.array_equal(codegen.lut.lut_times(1.0, 0.25), [0, 0.25, 0.5, 0.75, 1.0])
    t = codegen.lut.lut_times(0.8, 0.25)
    assert np.allclose(t, [0, 0.25, 0.5, 0.75, 0.8]) and t[-1] == 0.8
    t = codegen.lut.lut_times(2.3, 1e-3)
    assert len(t) == 2301 and t[-1] == 2.3 and t[1] == 1e-3
    assert np.array_equal(codegen.lut.lut_times(0.1, 1.0), [0.0, 0.1])


def test_strict_undefined(tmp_path):
    import jinja2
    for name in ("_banner.j2", *codegen.OUTPUTS.values()):
        shutil.copy(codegen.template_dir() / name, tmp_path / name)
    (tmp_path / "emtraj_params.h.j2").write_text("{{ no_such_variable }}\n")
    axis = load_axis(LAB)
    traj, note = codegen.plan_for_gen(axis)
    with pytest.raises(jinja2.UndefinedError):
        codegen.render(axis, traj, note=note, directory=tmp_path)


def test_template_lookup(monkeypatch, tmp_path):
    assert codegen.template_dir() == ROOT / "templates"
    monkeypatch.setenv("EMTRAJ_TEMPLATES", str(tmp_path))
    assert codegen.template_dir() == ROOT / "templates"  # incomplete override: skipped
    for name in ("_banner.j2", *codegen.OUTPUTS.values()):
        shutil.copy(ROOT / "templates" / name, tmp_path / name)
    assert codegen.template_dir() == tmp_path
    monkeypatch.setattr(codegen, "template_dirs", lambda: [tmp_path / "none"])
    with pytest.raises(codegen.EmtrajError, match="templates"):
        codegen.template_dir()


def test_unknown_kind_is_other(lab_axis):
    traj = plan(lab_axis, regenerative=True)
    traj.arcs[1] = Arc("brake_magic", *[getattr(traj.arcs[1], f) for f in
                                        ("t0", "duration", "k", "p", "v", "a", "j")])
    files = codegen.render(lab_axis, traj)
    assert "/* 1: brake_magic */" in files["emtraj_trajectory.h"]
    assert "EMTRAJ_ARC_OTHER}" in files["emtraj_trajectory.h"]


def test_fallback_when_the_dissipative_planner_fails(lab_axis, monkeypatch):
    import emtraj.codegen as cg
    import emtraj.planners as planners
    from emtraj.errors import PlannerError
    real = planners.plan

    def broken(axis, regenerative=None, profile="optimal"):
        if profile == "optimal" and not (axis.regenerative if regenerative is None else regenerative):
            raise PlannerError("not today")
        return real(axis, regenerative, profile)

    monkeypatch.setattr(planners, "plan", broken)
    traj, note = cg.plan_for_gen(lab_axis)
    assert traj.planner == "regenerative" and "not today" in note
    files = cg.render(lab_axis, traj, note=note)
    assert "#define EMTRAJ_TRAJ_FALLBACK 1" in files["emtraj_trajectory.h"]
    assert "NOTE: the dissipative planner failed (not today)" in files["emtraj_params.h"]
    with pytest.raises(PlannerError):
        cg.plan_for_gen(lab_axis, regenerative=False)  # asked for explicitly: no fallback
    with pytest.raises(PlannerError):
        cg.plan_for_gen(lab_axis, fallback=False)


# -- the command line ----------------------------------------------------------------------
def test_gen_writes_and_check(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli(["gen", str(LAB), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["emtraj_params.h", "emtraj_trajectory.h"]
    assert all((p.stat().st_mode & 0o644) == 0o644 for p in out.iterdir())
    capsys.readouterr()
    assert cli(["gen", str(LAB), "--out", str(out), "--check"]) == 0
    assert cli(["gen", str(LAB), "--out", str(out)]) == 0
    assert "unchanged" in capsys.readouterr().out
    # a stale file
    f = out / "emtraj_trajectory.h"
    f.write_text(f.read_text().replace("EMTRAJ_R(2.3)", "EMTRAJ_R(2.4)", 1))
    assert cli(["gen", str(LAB), "--out", str(out), "--check"]) == 1
    err = capsys.readouterr().err
    assert "stale" in err and "emtraj_trajectory.h" in err and "emtraj_params.h" not in err.split("stale")[1]
    # a missing file, a missing folder
    f.unlink()
    assert cli(["gen", str(LAB), "--out", str(out), "--check"]) == 1
    assert cli(["gen", str(LAB), "--out", str(tmp_path / "nowhere"), "--check"]) == 1
    assert not (tmp_path / "nowhere").exists()
    # lut mode through the command line differs from coeffs
    assert cli(["gen", str(LAB), "--out", str(out), "--mode", "lut"]) == 0
    assert "EMTRAJ_MODE_LUT" in (out / "emtraj_trajectory.h").read_text()
    assert cli(["gen", str(LAB), "--out", str(out), "--check"]) == 1


def test_committed_gen_is_current(capsys):
    """gen/ is the output for examples/lab_flywheel.toml (run: emtraj gen examples/lab_flywheel.toml --out gen)."""
    rc = cli(["gen", str(LAB), "--out", str(ROOT / "gen"), "--check"])
    assert rc == 0, capsys.readouterr().err


def test_gen_errors_are_one_line_and_write_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace("duration = 0.5", "duration = 0.001"))
    out = tmp_path / "out"
    assert cli(["gen", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("emtraj gen: error:") and "t_min" in err
    assert not out.exists()
    assert cli(["gen", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert cli(["gen", str(LAB), "--out", str(out), "--lut-period", "-1"]) == 2
    assert not out.exists()


def test_gen_profiles(tmp_path):
    for prof, planner in (("trapezoid", "trapezoid"), ("double-s", "double-s")):
        assert cli(["gen", str(LAB), "--out", str(tmp_path / prof), "--profile", prof]) == 0
        assert f'#define EMTRAJ_TRAJ_PLANNER "{planner}"' in (tmp_path / prof / "emtraj_trajectory.h").read_text()
    assert cli(["gen", str(LAB), "--out", str(tmp_path / "r"), "--regenerative"]) == 0
    assert '"regenerative"' in (tmp_path / "r" / "emtraj_trajectory.h").read_text()


def test_stiff_profile_header_builds_in_float(tmp_path):
    """bench_problem(438) (lambda tf = 1480): the pieces of its long optimal arc hold centre
    states down to ~1e-300, below float's range; the header still builds in float (gcc
    -Werror refused those literals) and its arc table matches the profile."""
    from emtraj.verify.randomcases import bench_problem
    from emtraj.planners.regenerative import plan_regenerative
    from emtraj.rig.sim import build_simulator
    p = bench_problem(438)
    traj = plan_regenerative(p.motor, p.limits, p.move)
    assert any(0.0 < abs(a.a) < codegen.FLT_MIN for a in traj.arcs)
    m, lim = p.motor, p.limits
    toml = tmp_path / "stiff.toml"
    toml.write_text(
        "[motor]\n" + "".join(f"{k} = {getattr(m, k)!r}\n" for k in
                              ("inertia", "viscous_friction", "constant_torque", "resistance", "torque_constant"))
        + "[limits]\n" + "".join(f"{k} = {getattr(lim, k)!r}\n" for k in ("velocity", "acceleration", "jerk")
                                  if math.isfinite(getattr(lim, k)))
        + f"[move]\nstart = {p.move.start!r}\nend = {p.move.end!r}\nduration = {p.move.duration!r}\n")
    axis = load_axis(toml)
    gen = tmp_path / "gen"
    gen.mkdir()
    for name, text in codegen.render(axis, traj, "coeffs").items():
        (gen / name).write_text(text)
    t = (gen / "emtraj_trajectory.h").read_text()
    vals = _literals(t[t.index("emtraj_trajectory_arcs["):t.index("};")])
    want = [x if abs(x) >= codegen.FLT_MIN else 0.0
            for a in traj.arcs for x in (a.t0, a.t_mid, a.duration, a.k, a.p, a.v, a.a, a.j)]
    assert vals == want
    assert build_simulator(gen, "float", cache_dir=tmp_path / "cache").exists()


# -- the LUT's size, and the tables in flash on a Teensy 4.x -----------------------------------
def test_gen_refuses_a_lut_over_the_flash_budget(tmp_path, capsys):
    """A LUT above codegen.lut.LUT_MAX_BYTES: one line on stderr, exit 2, nothing written."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    out = tmp_path / "out"
    assert cli(["gen", str(path), "--out", str(out), "--mode", "lut", "--lut-period", "1e-6"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("emtraj gen: error: the lookup table")
    assert "500,001 samples" in err and "4,194,304 B" in err and "--mode coeffs" in err
    assert not out.exists()
    # the period it suggests is the shortest that fits, to 3 digits
    suggested = float(re.search(r"--lut-period (\S+) or longer", err).group(1))
    n_max = codegen.lut.LUT_MAX_BYTES // codegen.lut.LUT_SAMPLE_BYTES
    assert n_max == 131072
    assert codegen.lut.check_lut_size(0.5, suggested) <= n_max
    with pytest.raises(codegen.EmtrajError, match="lookup table"):
        codegen.lut.check_lut_size(0.5, suggested * 0.995)


def test_lut_size_limit_is_inclusive(tiny, monkeypatch):
    monkeypatch.setattr(codegen.lut, "LUT_MAX_BYTES", 11 * codegen.lut.LUT_SAMPLE_BYTES)
    traj, note = codegen.plan_for_gen(tiny)
    text = codegen.render(tiny, traj, "lut", lut_period=0.05, note=note)["emtraj_trajectory.h"]
    assert "#define EMTRAJ_TRAJ_LUT_N_SAMPLES 11\n" in text  # 0, 0.05, ..., 0.5: exactly at the limit
    with pytest.raises(codegen.EmtrajError, match="12 samples"):  # ... 0.49, then tf
        codegen.render(tiny, traj, "lut", lut_period=0.049, note=note)
    codegen.render(tiny, traj, "coeffs", lut_period=0.049, note=note)  # coeffs mode has no LUT


def test_the_lab_excitation_fits_in_lut_mode(lab_axis):
    """The identification excitation (30.5 s, 1 ms) was the case that did not fit in RAM."""
    from emtraj.rig.excite import excitation
    exc = excitation(lab_axis)
    n = codegen.lut.check_lut_size(exc.duration, lab_axis.sections["controller"]["period"])
    assert n == math.floor(exc.duration / 1e-3) + 2 == 30535
    # 488,560 B in float: more than the 512 KiB of RAM1 minus the sketch's code (2 x 32 KiB of
    # ITCM) and variables (50 KB), so it must be in flash, and far below LUT_MAX_BYTES
    assert n * 16 == 488_560 and n * codegen.lut.LUT_SAMPLE_BYTES < codegen.lut.LUT_MAX_BYTES / 4


def _arm_sections(obj: Path) -> dict:
    import subprocess
    out = subprocess.run(["arm-none-eabi-readelf", "-S", "-W", str(obj)], capture_output=True, text=True,
                         check=True).stdout
    sec = {}
    for m in re.finditer(r"\]\s+(\S+)\s+\S+\s+[0-9a-f]+\s+[0-9a-f]+\s+([0-9a-f]+)", out):
        sec[m.group(1)] = sec.get(m.group(1), 0) + int(m.group(2), 16)
    return sec


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("arm-none-eabi-readelf") is None,
                    reason="gcc-arm-none-eabi is not installed")
def test_tables_go_to_flash_on_a_teensy4(tiny, tmp_path):
    """With __IMXRT1062__ (Teensy 4.x) the arc table and the LUT are in .progmem, which the
    core's linker script keeps in flash; elsewhere they stay plain .rodata."""
    import subprocess
    traj, note = codegen.plan_for_gen(tiny)
    probe = tmp_path / "probe.c"
    probe.write_text('#include "emtraj_trajectory.h"\n'
                     "const emtraj_traj_t *probe(void) { return &emtraj_trajectory; }\n")
    for mode, n_rows, row_bytes in (("coeffs", len(traj.arcs), 36), ("lut", None, 16)):
        gen = tmp_path / mode
        gen.mkdir()
        files = codegen.render(tiny, traj, mode, lut_period=0.01, note=note)
        for name, text in files.items():
            (gen / name).write_text(text)
        if n_rows is None:
            n_rows = int(re.search(r"EMTRAJ_TRAJ_LUT_N_SAMPLES (\d+)", files["emtraj_trajectory.h"]).group(1))
        table = n_rows * row_bytes  # float: 8 floats + the kind byte, padded; 4 floats
        for teensy in (True, False):
            obj = tmp_path / f"{mode}_{teensy}.o"
            subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-O2",
                            "-std=c99", "-Wall", "-Wextra", "-Werror", "-DEMTRAJ_FLOAT", "-fdata-sections",
                            *(["-D__IMXRT1062__"] if teensy else []), f"-I{ROOT / 'firmware' / 'core'}", f"-I{gen}",
                            "-c", str(probe), "-o", str(obj)], check=True)
            sec = _arm_sections(obj)
            rodata = sum(v for k, v in sec.items() if k.startswith(".rodata"))
            if teensy:
                assert sec.get(".progmem") == table, (mode, sec)
                assert rodata < table  # the emtraj_traj_t object itself
            else:
                assert ".progmem" not in sec and rodata >= table, (mode, sec)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")
@pytest.mark.parametrize("table_flags, eval_flags, links", [
    ((), (), True), (("-DEMTRAJ_FLOAT",), ("-DEMTRAJ_FLOAT",), True),
    (("-DEMTRAJ_FLOAT",), (), False), ((), ("-DEMTRAJ_FLOAT",), False)])
def test_a_table_and_an_evaluator_of_different_precisions_do_not_link(tmp_path, table_flags, eval_flags, links):
    """emtraj_traj_t's layout depends on emtraj_real: the evaluator's symbols carry the precision."""
    import subprocess
    core = ROOT / "firmware" / "core"
    main = tmp_path / "main.c"
    main.write_text('#include "emtraj_trajectory.h"\n'
                    "int main(void)\n{\n    emtraj_ref_t r;\n    emtraj_real v;\n"
                    "    return emtraj_traj_eval(&emtraj_trajectory, EMTRAJ_R(0.5), &r)\n"
                    "        + emtraj_traj_eval_ff(&emtraj_trajectory, EMTRAJ_R(0.5), &r, &v)\n"
                    "        + !emtraj_traj_valid(&emtraj_trajectory);\n}\n")
    base = ["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", f"-I{core}", f"-I{ROOT / 'gen'}", "-c"]
    subprocess.run([*base, *table_flags, str(main), "-o", str(tmp_path / "main.o")], check=True)
    subprocess.run([*base, *eval_flags, str(core / "emtraj_traj.c"), "-o", str(tmp_path / "traj.o")], check=True)
    res = subprocess.run(["gcc", "-o", str(tmp_path / "main"), str(tmp_path / "main.o"), str(tmp_path / "traj.o"),
                          "-lm"], capture_output=True, text=True)
    assert (res.returncode == 0) == links, res.stderr
    if links:
        assert subprocess.run([str(tmp_path / "main")]).returncode == 0  # moving (0) + moving (0) + valid
    else:
        suffix = "_f32" if table_flags else "_f64"
        for f in ("emtraj_traj_eval", "emtraj_traj_eval_ff", "emtraj_traj_valid"):
            assert f"undefined reference to `{f}{suffix}'" in res.stderr


# -- the regenerate hint, the LUT's minimum resolution --------------------------------------------
@pytest.mark.parametrize("extra, hint", [
    ([], "--mode coeffs"),
    (["--regenerative"], "--regenerative --mode coeffs"),
    (["--profile", "trapezoid"], "--profile trapezoid --mode coeffs"),
    (["--profile", "double-s", "--mode", "lut"], "--profile double-s --mode lut"),
    (["--mode", "lut", "--lut-period", "0.002"], "--mode lut --lut-period 0.002"),
])
def test_regenerate_hint_carries_the_flags(tmp_path, capsys, extra, hint):
    """The banner and gen --check name the options that made the file, and they make it again."""
    out = tmp_path / "out"
    assert cli(["gen", str(LAB), "--out", str(out), *extra]) == 0
    line = f" *     emtraj gen {LAB.name} --out DIR {hint}\n"
    for name in ("emtraj_params.h", "emtraj_trajectory.h"):
        assert line in (out / name).read_text()
    capsys.readouterr()
    assert cli(["gen", str(LAB), "--out", str(out), "--check", *hint.split()]) == 0  # the hint reproduces it
    (out / "emtraj_trajectory.h").write_text("stale\n")
    assert cli(["gen", str(LAB), "--out", str(out), "--check", *extra]) == 1
    assert capsys.readouterr().err.rstrip().endswith(f"--out {out} {hint}")


def test_dissipative_flag_in_the_hint_on_a_regenerative_drive(tiny):
    traj = plan(tiny, regenerative=False)
    assert codegen.gen_flags(tiny, traj, "coeffs") == ["--dissipative", "--mode", "coeffs"]
    assert codegen.gen_flags(tiny, traj, "coeffs", allow_saturation=True)[-1] == "--allow-saturation"


def test_a_coarse_lut_needs_eight_intervals(tmp_path, capsys):
    """--lut-period 5 on a 0.3 s move would be a 2-sample table (a straight line): refused."""
    path = tmp_path / "short.toml"
    path.write_text(LAB.read_text().replace("duration = 2.3 ", "duration = 0.3 ").replace("end = 230.0", "end = 5.0")
                    .replace("end = 222.6", "end = 5.0"))
    out = tmp_path / "out"
    assert cli(["gen", str(path), "--out", str(out), "--mode", "lut", "--lut-period", "5"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "gives 2 samples over this 0.3 s move: use --lut-period 0.0375 or shorter" in err[0]
    assert not out.exists()
    assert cli(["gen", str(path), "--out", str(out), "--mode", "lut", "--lut-period", "0.0375"]) == 0
    assert "#define EMTRAJ_TRAJ_LUT_N_SAMPLES 9\n" in (out / "emtraj_trajectory.h").read_text()
    codegen.lut.check_lut_period(0.3, 0.3, 1e-3 + 0.3)  # not coarser than the control period: accepted


def test_the_float_position_range_is_the_firmware_s():
    """One bound, stated in both places: the generated move and the move the firmware plans."""
    src = (Path(__file__).resolve().parents[2] / "firmware" / "core" / "emtraj_move.c").read_text()
    c_value = float(re.search(r"#define MOVE_FLOAT_COUNTS ([0-9.]+)", src).group(1))
    assert c_value == codegen.FLOAT_EXACT_COUNTS == 8388608


@pytest.mark.parametrize("start, end, refused", [(12860.0, 12867.9, False), (12869.0, 12880.0, True),
                                                 (-12870.0, -12860.0, True)])
def test_a_move_beyond_the_float_position_range_is_refused(tmp_path, capsys, start, end, refused):
    # 2^23 counts at the lab axis's 4096 counts/rev is 12,867.96 rad
    text = (Path(__file__).resolve().parents[2] / "examples" / "lab_flywheel.toml").read_text()
    text = text.replace("start = 0.0 ", f"start = {start!r} ", 1).replace("end = 222.6 ", f"end = {end!r} ", 1)
    axis = tmp_path / "axis.toml"
    axis.write_text(text)
    out = tmp_path / "out"
    rc = cli(["gen", str(axis), "--out", str(out), "--profile", "double-s"])
    err = capsys.readouterr().err.splitlines()
    if not refused:
        assert rc == 0 and out.exists()
        return
    assert rc == 2 and not out.exists()
    assert err == [f"emtraj gen: error: [move] positions must lie within 12868 rad of 0 (2^23 encoder counts, "
                   f"where the firmware's float reference resolves one count), not {max(abs(start), abs(end)):g} rad"]
