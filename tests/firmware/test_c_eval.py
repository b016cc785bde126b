"""The C trajectory evaluator (firmware/core/emtraj_traj.c) equals the Python one.

For every structure the planners produce, the generated headers are compiled
natively (`make -C firmware lib`, the same -Wall -Wextra -Werror
-Wdouble-promotion flags as the firmware) into a shared library called through
ctypes, and evaluated at >= 10,000 random times:

* double: within 1e-9 relative (position to the move, the rest to their peaks);
* float: within the derived first-order bound emtraj.codegen.bounds.float32_error_bound
  at every sample (docs/codegen.md), and the resulting relative bounds are
  reported (terminal summary);
* lut mode: C equals the Python reference interpolation (double 1e-9, float
  within float32_lut_bound), and the interpolation error against the analytic
  trajectory stays within the a-priori bound lut_error_bound on every interval.

Also here: the cmocka edge-case tests (native, float, ASan/UBSan), the
schema #error, and the Cortex-M7 cross build with its size budget.
"""
from __future__ import annotations

import copy
import ctypes
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

from emtraj import codegen
import emtraj.codegen.bounds  # noqa: F401 (codegen.bounds below)
from emtraj.planners.axisfile import axis_from_dict
from emtraj.errors import PlannerError
from emtraj.planners import plan

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"
EXAMPLES = ROOT / "examples"
N_RANDOM = 10_000
DOUBLE_REL = 1e-9

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="gcc and make are needed for the C tests")


def _load(name):
    path = EXAMPLES / name
    return tomllib.loads(path.read_text()), path.read_bytes()


def _variant(base, **changes):
    d = copy.deepcopy(base)
    for key, val in changes.items():
        sec, k = key.split("__")
        if val is None:
            d.get(sec, {}).pop(k, None)
        else:
            d.setdefault(sec, {})[k] = val
    return d


LAB, _ = _load("lab_flywheel.toml")
NUM200, _ = _load("numerical_200ms.toml")
NUM185, _ = _load("numerical_185ms.toml")
NO_LIMITS = dict(limits__velocity=None, limits__acceleration=None, limits__jerk=None)

# name: (axis dict, regenerative, profile); dissipative cases are skipped while that planner fails
STRUCTURES = {
    "lab_regen": (LAB, True, "optimal"),
    "lab_dissip": (LAB, False, "optimal"),
    "num200_regen": (NUM200, True, "optimal"),
    "num185_regen": (NUM185, True, "optimal"),
    "num200_dissip": (NUM200, False, "optimal"),
    "num185_dissip": (NUM185, False, "optimal"),
    "lab_F0_regen": (_variant(LAB, motor__viscous_friction=0.0), True, "optimal"),
    "lab_negative_regen": (_variant(LAB, move__start=230.0, move__end=0.0), True, "optimal"),
    "lab_negative_dissip": (_variant(LAB, move__start=230.0, move__end=0.0), False, "optimal"),
    "lab_hoist_negative_regen": (_variant(LAB, motor__gravity_torque=3e-5, move__start=10.0,
                                          move__end=-220.0), True, "optimal"),
    "num_no_jerk_regen": (_variant(NUM200, limits__jerk=None), True, "optimal"),
    "lab_unconstrained_regen": (_variant(LAB, **NO_LIMITS), True, "optimal"),
    "num_unconstrained_regen": (_variant(NUM200, **NO_LIMITS), True, "optimal"),
    "lab_trapezoid": (LAB, None, "trapezoid"),
    "num_trapezoid": (NUM185, None, "trapezoid"),
    "lab_double_s": (LAB, None, "double-s"),
    "num_double_s": (NUM200, None, "double-s"),
    "hold": (_variant(LAB, move__end=0.0), True, "optimal"),
}
# lut mode in the default run for these; every structure with -m slow
LUT_DEFAULT = ("lab_regen", "lab_dissip", "num185_regen", "lab_trapezoid", "num_unconstrained_regen")


class CTraj:
    """A compiled trajectory: eval(t) -> (status, pos, vel, acc, jerk, volt)."""

    def __init__(self, lib_path: Path):
        self.lib = ctypes.CDLL(str(lib_path))
        dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        ip = np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")
        self.lib.emtraj_test_eval.argtypes = [dp, ctypes.c_size_t, dp, ip]
        self.lib.emtraj_test_eval.restype = None
        self.real_bytes = self.lib.emtraj_test_real_bytes()

    def eval(self, t):
        t = np.ascontiguousarray(t, dtype=np.float64)
        out = np.zeros((len(t), 5))
        st = np.zeros(len(t), dtype=np.int32)
        self.lib.emtraj_test_eval(t, len(t), out, st)
        return st, out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4]


def make(*targets, check=True, **variables):
    cmd = ["make", "-s", "-C", str(FIRMWARE), *targets] + [f"{k}={v}" for k, v in variables.items()]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if check and res.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed:\n{res.stdout}\n{res.stderr}")
    return res


class Case:
    def __init__(self, name, axis, traj, note):
        self.name, self.axis, self.traj, self.note = name, axis, traj, note
        self.scales = codegen.bounds.error_scales(traj)
        self.libs = {}


def _plan_case(name):
    data, regen, profile = STRUCTURES[name]
    axis = axis_from_dict(data, tomllib_dump(data), EXAMPLES / f"{name}.toml")
    try:
        traj = plan(axis, regen, profile)
    except PlannerError as exc:
        return None, f"{name}: the planner failed ({exc})"
    return Case(name, axis, traj, ""), ""


def tomllib_dump(data) -> bytes:
    return repr(sorted((k, sorted(v.items())) for k, v in data.items())).encode()


@pytest.fixture(scope="session")
def build_root(tmp_path_factory):
    return tmp_path_factory.mktemp("c_eval")


_CASES: dict = {}
_REPORT: list[str] = []


def _build(build_root: Path, case: Case, mode: str, prec: str) -> Path:
    gen = build_root / case.name / mode / "gen"
    files = codegen.render(case.axis, case.traj, mode)
    codegen.write(gen, files)
    lib = build_root / case.name / mode / f"lib_{prec}.so"
    make("lib", PREC=prec, GEN=gen, LIB=lib, BUILD=build_root / "build")
    return lib


def get_case(build_root, name, modes=("coeffs",)) -> Case:
    if name not in _CASES:
        _CASES[name] = _plan_case(name)
    case, why = _CASES[name]
    if case is None:
        pytest.skip(why)
    todo = [(m, p) for m in modes for p in ("double", "float") if (m, p) not in case.libs]
    if todo:
        with ThreadPoolExecutor(max_workers=4) as ex:
            paths = list(ex.map(lambda mp: _build(build_root, case, *mp), todo))
        for mp, path in zip(todo, paths):
            case.libs[mp] = CTraj(path)
    return case


@pytest.fixture(scope="module", autouse=True)
def _summary(request):
    yield
    tr = request.config.pluginmanager.get_plugin("terminalreporter")
    cap = request.config.pluginmanager.get_plugin("capturemanager")
    if _REPORT and tr is not None and cap is not None:
        with cap.global_and_fixture_disabled():
            tr.write_line("")
            tr.write_line("C evaluator vs Python: max |error| / scale [/ derived bound / scale]; "
                          "scale = the move for pos, the peak for the rest")
            for line in _REPORT:
                tr.write_line("  " + line)
        _REPORT.clear()


def _random_times(traj, n, rng, margin=0.05):
    tf = traj.duration
    t = rng.uniform(-margin * tf, (1 + margin) * tf, n)
    extra = [0.0, tf, -1e-9, tf * (1 + 1e-12), np.inf, -np.inf] + [a.t0 for a in traj.arcs] + [a.t_mid for a in traj.arcs]
    return np.concatenate([t, extra])


def _python(traj, t):
    s = traj.sample(t)
    ff = codegen.lut.ff_coefficients(traj)
    volt = ff["ff_const"] + ff["ff_vel"] * s.vel + ff["ff_acc"] * s.acc
    held = ~((t >= 0.0) & (t <= traj.duration))
    volt = np.where(held, codegen.lut.hold_voltage(traj), volt)
    return s.pos, s.vel, s.acc, s.jerk, volt


Q = ("pos", "vel", "acc", "jerk", "volt")
ALL = list(STRUCTURES)


# -- coeffs mode --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ALL)
def test_double_equals_python(build_root, name):
    case = get_case(build_root, name)
    c = case.libs[("coeffs", "double")]
    assert c.real_bytes == 8
    rng = np.random.default_rng(1234)
    t = _random_times(case.traj, N_RANDOM, rng)
    st, *cq = c.eval(t)
    py = _python(case.traj, t)
    worst = {}
    for q, cv, pv in zip(Q, cq, py):
        err = np.abs(cv - pv) / case.scales[q]
        worst[q] = float(err.max())
        assert worst[q] <= DOUBLE_REL, f"{name} {q}: double C differs by {worst[q]:.3g} relative"
    tf = case.traj.duration
    expect = np.where(t < 0, 1, np.where(t > tf, 2, 0))
    assert np.array_equal(st, expect)
    _REPORT.append(f"{name:26s} coeffs double  " + "  ".join(f"{q} {worst[q]:.1e}" for q in Q))


def _float_times(traj, n, rng):
    """float32-representable times in [0, tf], none within 8 ulp of an arc boundary."""
    tf = traj.duration
    t = rng.uniform(0.0, tf, int(n * 1.05) + 16).astype(np.float32).astype(np.float64)
    t = np.concatenate([t, [0.0], np.float32([a.t_mid for a in traj.arcs]).astype(np.float64)])
    t = t[(t >= 0.0) & (t <= np.float32(tf))]
    keep = np.ones(len(t), bool)
    for a in traj.arcs[1:]:
        keep &= np.abs(t - a.t0) > 8 * np.spacing(np.float32(a.t0))
    t = t[keep]
    assert len(t) >= n
    return t


@pytest.mark.parametrize("name", ALL)
def test_float_within_derived_bound(build_root, name):
    case = get_case(build_root, name)
    c = case.libs[("coeffs", "float")]
    assert c.real_bytes == 4
    rng = np.random.default_rng(4321)
    t = _float_times(case.traj, N_RANDOM, rng)
    st, *cq = c.eval(t)
    assert np.all(st == 0)
    py = _python(case.traj, t)
    bound = codegen.bounds.float32_error_bound(case.traj, t)
    parts = []
    for q, cv, pv in zip(Q, cq, py):
        err = np.abs(cv - pv)
        ratio = err / np.maximum(bound[q], 1e-300)
        bad = np.flatnonzero(err > bound[q])
        assert bad.size == 0, (f"{name} {q}: float error {err[bad[0]]:.3g} exceeds the derived bound "
                               f"{bound[q][bad[0]]:.3g} at t = {t[bad[0]]!r}")
        parts.append(f"{q} {err.max() / case.scales[q]:.1e}/{bound[q].max() / case.scales[q]:.1e}")
        assert ratio.max() <= 1.0
    # the stated global bounds (docs/codegen.md): relative to the move and the peaks
    rel = {q: float(bound[q].max() / case.scales[q]) for q in Q}
    assert rel["pos"] <= 2e-6 and rel["vel"] <= 1e-5 and rel["acc"] <= 2e-5, rel
    # outside [0, tf] the held states are exact (up to the float rounding of start/end)
    st, pos, vel, acc, jerk, _ = c.eval(np.array([-1.0, np.nan, 2 * case.traj.duration + 1.0]))
    assert list(st) == [1, -1, 2]
    assert pos[0] == np.float32(case.traj.move.start) and pos[1] == pos[0]
    assert pos[2] == np.float32(case.traj.move.end)
    assert not np.any(vel) and not np.any(acc) and not np.any(jerk)
    _REPORT.append(f"{name:26s} coeffs float   " + "  ".join(parts))


def test_nan_time_holds_start_in_python_and_c(build_root):
    case = get_case(build_root, "lab_regen")
    for prec in ("double", "float"):
        st, pos, vel, acc, jerk, volt = case.libs[("coeffs", prec)].eval(np.array([np.nan]))
        assert st[0] == -1 and pos[0] == case.traj.move.start and vel[0] == acc[0] == jerk[0] == 0.0
        assert np.isfinite(volt[0])


# -- lut mode -------------------------------------------------------------------------------
def _lut_params():
    return [n if n in LUT_DEFAULT else pytest.param(n, marks=pytest.mark.slow) for n in ALL]


@pytest.mark.parametrize("name", _lut_params())
def test_lut_equals_python_and_bounded(build_root, name):
    case = get_case(build_root, name, modes=("lut",))
    period = case.axis.sections["controller"]["period"]
    lut = codegen.lut.lut_samples(case.traj, period)
    rng = np.random.default_rng(99)
    # C double == Python reference interpolation
    t = _random_times(case.traj, N_RANDOM, rng)
    st, *cq = case.libs[("lut", "double")].eval(t)
    ref = codegen.lut.lut_eval(lut, t)
    for q, cv, pv in zip(Q, cq, ref):
        err = float(np.max(np.abs(cv - pv)) / case.scales[q])
        assert err <= DOUBLE_REL, f"{name} lut {q}: double C differs from the reference by {err:.3g}"
    # C float within the derived rounding bound of the interpolation
    tf32 = _float_times(case.traj, N_RANDOM, rng)
    st, *cq = case.libs[("lut", "float")].eval(tf32)
    assert np.all(st == 0)
    ref = codegen.lut.lut_eval(lut, tf32)
    fb = codegen.bounds.float32_lut_bound(lut, tf32)
    for q, cv, pv in zip(Q, cq, ref):
        err = np.abs(cv - pv)
        bad = np.flatnonzero(err > fb[q])
        assert bad.size == 0, f"{name} lut float {q}: {err[bad[0]]:.3g} > bound {fb[q][bad[0]]:.3g}"
    # interpolation error against the analytic trajectory, interval by interval
    per = 16
    th = (np.arange(per) + 0.5) / per
    tt = (lut.t[:-1, None] + np.diff(lut.t)[:, None] * th[None, :]).ravel()
    tt = np.concatenate([tt, lut.t])
    exact = _python(case.traj, tt)
    interp = codegen.lut.lut_eval(lut, tt)
    bound = codegen.lut.lut_error_bound(case.traj, lut)
    idx = np.clip(np.searchsorted(lut.t, tt, side="right") - 1, 0, lut.n - 2)
    parts = []
    for q, e, i in zip(("pos", "vel", "acc", "volt"), (0, 1, 2, 4), (0, 1, 2, 4)):
        err = np.abs(interp[i] - exact[e])
        b = bound[q][idx] + 1e-12 * case.scales[q]
        bad = np.flatnonzero(err > b)
        assert bad.size == 0, (f"{name} lut {q}: interpolation error {err[bad[0]]:.3g} > bound {b[bad[0]]:.3g} "
                               f"at t = {tt[bad[0]]!r}")
        parts.append(f"{q} {err.max() / case.scales[q]:.1e}/{bound[q].max() / case.scales[q]:.1e}")
    _REPORT.append(f"{name:26s} lut interp.    " + "  ".join(parts))


# -- cmocka, sanitizers, schema, cross build -----------------------------------------------
def test_cmocka_native_double_and_float(build_root):
    res = make("test", BUILD=build_root / "cmocka")
    out = res.stdout + res.stderr
    assert out.count("[  PASSED  ] 11 test(s).") == 2, out
    assert "emtraj_real is double" in out and "emtraj_real is float" in out


def test_cmocka_under_asan_ubsan(build_root):
    res = make("test-asan", BUILD=build_root / "cmocka-asan")
    assert (res.stdout + res.stderr).count("[  PASSED  ] 11 test(s).") == 2, res.stdout + res.stderr
    assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr


def test_cmocka_with_a_lut_trajectory(build_root):
    case = get_case(build_root, "lab_regen", modes=("lut",))
    gen = build_root / case.name / "lut" / "gen"
    res = make("test", BUILD=build_root / "cmocka-lut", GEN=gen)
    assert (res.stdout + res.stderr).count("[  PASSED  ] 11 test(s).") == 2, res.stdout + res.stderr


def _compile_only(gen_dir: Path, tmp: Path, float_build=False):
    src = tmp / "use.c"
    src.write_text('#include "emtraj_params.h"\n#include "emtraj_trajectory.h"\n'
                   "int use(emtraj_real t, emtraj_ref_t *r) { return emtraj_traj_eval(&emtraj_trajectory, t, r); }\n")
    cmd = ["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-fsyntax-only",
           f"-I{FIRMWARE / 'core'}", f"-I{gen_dir}", str(src)] + (["-DEMTRAJ_FLOAT"] if float_build else [])
    return subprocess.run(cmd, capture_output=True, text=True)


def test_wrong_schema_version_fails_to_compile(tmp_path, lab_axis):
    traj, note = codegen.plan_for_gen(lab_axis)
    good, bad = tmp_path / "good", tmp_path / "bad"
    codegen.write(good, codegen.render(lab_axis, traj, note=note))
    codegen.write(bad, codegen.render(lab_axis, traj, note=note, schema_version=codegen.SCHEMA_VERSION + 1))
    for fb in (False, True):
        assert _compile_only(good, tmp_path, fb).returncode == 0
        res = _compile_only(bad, tmp_path, fb)
        assert res.returncode != 0
        assert "#error" in res.stderr and "schema version" in res.stderr
    # one stale file is enough
    shutil.copy(bad / "emtraj_params.h", good / "emtraj_params.h")
    assert _compile_only(good, tmp_path).returncode != 0


def test_schema_versions_agree():
    text = (FIRMWARE / "core" / "emtraj_traj.h").read_text()
    m = re.search(r"#define EMTRAJ_SCHEMA_VERSION (\d+)", text)
    assert m and int(m.group(1)) == codegen.SCHEMA_VERSION


ARM_BUDGET = 16 * 1024


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="gcc-arm-none-eabi is not installed")
def test_cortex_m7_cross_build_and_size(build_root):
    res = make("arm", BUILD=build_root / "arm")
    sizes = {}
    for line in res.stdout.splitlines():
        f = line.split()
        if len(f) == 6 and f[0].isdigit():
            sizes[Path(f[5]).name] = tuple(int(x) for x in f[:3])
    core = sizes["emtraj_traj_float.o"]
    assert core[0] + core[1] <= ARM_BUDGET
    linked = sizes["traj_float.elf"][0] + sizes["traj_float.elf"][1]
    base = sizes["baseline_float.elf"][0] + sizes["baseline_float.elf"][1]
    # core + the lab table + the libm functions it pulls in
    assert linked - base <= ARM_BUDGET, sizes
    assert sizes["emtraj_traj_float.o"][2] == 0  # no RAM: no static state
    _REPORT.append(f"Cortex-M7 float: core .text {core[0]} B .data {core[1]} .bss {core[2]}; "
                   f"linked core + table + libm {linked - base} B of flash")
