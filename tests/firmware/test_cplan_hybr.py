"""The members' numerics in C (firmware/plan/emtraj_plan_hybr.c: ep_hybr, ep_powell) against
the scipy routines the Python planner calls, through ctypes.

The test library (`make -C firmware/plan hybr-lib`) holds ep_hybr, ep_powell, Brent's
bounded minimiser they use, and the test functions of firmware/tests/hybr_ctypes.c; scipy
runs on those same C functions (hyt_eval, hyt_value), so that the two sides differ only in
the solver.  Both are the same algorithms with the same operations in the same order, so
each test asserts that the C evaluates exactly the points scipy evaluates, in the same order
(hence the same result, status and evaluation count), but for the points ep_hybr reads back
instead of evaluating them again (a new Jacobian at an x that has not moved, and the repeated
first trial steps there: each a point evaluated before, to the bit, still counted against the
budget): `read_back` checks that the C's points are scipy's with only such points left out:

- ep_hybr against scipy.optimize.root(method="hybr") on classic systems (Rosenbrock, Powell's
  badly scaled function, Freudenstein-Roth, the helical valley, Broyden's tridiagonal
  function, systems of one to three unknowns with known roots, one with no root, one whose
  domain is cut by the planner's 1e3 answer, one with a NaN region), at the planner's
  tolerance and budgets, scipy's defaults and a small budget, and from random starts.
  scipy evaluates x0 before MINPACK's first evaluation (its shape check; scipy 1.17 also its
  wrapper's first call, and counts both in nfev: the C's count is then nfev - 2).
- ep_hybr with ftol against the planner's own hybr (dissipative.search.hybr: its early exit,
  its cache and its 1e-10 acceptance): the same answer after the same number of evaluations
  of F.
- ep_powell against scipy.optimize.minimize(method="Powell", bounds=...) on 2-D and 3-D
  functions (quadratics, Rosenbrock in a box, a minimum on a bound, a penalty outside a
  region as the planner's search uses, +inf outside a region), at the planner's options
  (xtol 1e-6, ftol 1e-8, maxfev 400), scipy's defaults and small budgets, and random boxes.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize, root

from emtraj.planners.dissipative import search

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "firmware" / "plan"
LIB = PLAN / "build" / "libhybr_test.so"
CAP = 5000  # evaluations traced

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")

# ep_hybr's status for each of hybrd's (scipy's sol.status)
STATUS = {1: 0, 2: 1, 3: 2, 4: 2, 5: 2}

# (system, start): hybr_ctypes.c's systems
SYSTEMS = {
    "rosenbrock": (0, [-1.2, 1.0]),
    "powell_badly_scaled": (1, [0.0, 1.0]),
    "freudenstein_roth": (2, [0.5, -2.0]),
    "freudenstein_roth_far": (2, [15.0, -2.0]),
    "helical_valley": (3, [-1.0, 0.0, 0.0]),
    "wallis_cubic": (4, [1.0]),
    "cos_minus_x_from_0": (5, [0.0]),
    "sum_product_squares": (6, [0.5, 2.5, 3.2]),
    "no_root": (7, [1.0, 1.0]),
    "member_domain_1e3": (8, [4.0, 1.0]),
    "nan_region": (9, [1.0, 3.0]),
    "nan_region_from_the_left": (9, [0.5, 0.1]),
    "broyden_tridiagonal": (10, [-1.0, -1.0, -1.0]),
    "singular_jacobian": (11, [3.0, 2.0]),
}
# (xtol, maxfev or None: scipy's default 200 (n + 1)): the planner's cold and warm solves,
# scipy's defaults, a budget that runs out
HYBR_SETTINGS = {"planner": (search.ROOT_XTOL, search.ROOT_MAXFEV),
                 "warm": (search.ROOT_XTOL, search.ROOT_MAXFEV_WARM),
                 "scipy_default": (1.49012e-08, None), "budget_12": (search.ROOT_XTOL, 12)}

# (function, n, start, lo, hi): hybr_ctypes.c's functions
FUNCTIONS = {
    "quadratic": (0, [2.5, 2.0], [-3.0, -3.0], [3.0, 3.0]),
    "rosenbrock_box": (1, [-1.2, 1.0], [-2.0, -1.0], [2.0, 3.0]),
    "minimum_on_bound": (2, [0.5, 0.5], [0.0, -2.0], [2.0, 2.0]),
    "penalty_outside_disc": (3, [0.0, 0.0], [-2.0, -2.0], [2.0, 2.0]),
    "inf_outside_halfplane": (4, [0.0, 0.0], [-2.0, -2.0], [2.0, 2.0]),
    "quadratic_3d": (5, [0.0, 0.0, 0.0], [-3.0, -3.0, -3.0], [3.0, 3.0, 3.0]),
}
# (xtol, ftol, maxfev or None)
POWELL_SETTINGS = {"planner": (search.LENGTH_XTOL, search.PLANE_FTOL, 400),
                   "scipy_default": (1e-4, 1e-4, None), "budget_37": (1e-6, 1e-8, 37),
                   "budget_5": (1e-6, 1e-8, 5)}

D = ctypes.c_double
DP = ctypes.POINTER(D)
IP = ctypes.POINTER(ctypes.c_int)


@pytest.fixture(scope="module")
def lib():
    subprocess.run(["make", "-s", "-C", str(PLAN), "hybr-lib"], check=True)
    L = ctypes.CDLL(str(LIB))
    L.hyt_eval.argtypes = [ctypes.c_int, DP, DP]
    L.hyt_eval.restype = None
    L.hyt_solve.argtypes = [ctypes.c_int, ctypes.c_int, DP, D, ctypes.c_int, DP, DP, DP,
                            ctypes.c_int, IP]
    L.hyt_solve.restype = ctypes.c_int
    L.hyt_eval_poly.argtypes = [ctypes.c_int, DP, DP, DP]
    L.hyt_eval_poly.restype = None
    L.hyt_solve_poly.argtypes = [ctypes.c_int, DP, DP, D, ctypes.c_int, DP, DP, ctypes.c_int, IP]
    L.hyt_solve_poly.restype = ctypes.c_int
    L.hyt_value.argtypes = [ctypes.c_int, DP]
    L.hyt_value.restype = D
    L.hyt_minimise.argtypes = [ctypes.c_int, ctypes.c_int, DP, DP, DP, D, D, ctypes.c_int, DP,
                               ctypes.c_int, IP]
    L.hyt_minimise.restype = D
    return L


def _arr(values):
    return (D * len(values))(*[float(v) for v in values])


def c_hybr(lib, sys, x0, xtol, maxfev, ftol=None):
    n = len(x0)
    x, fx, trace, nfev = _arr(x0), (D * n)(), (D * (CAP * n))(), ctypes.c_int()
    status = lib.hyt_solve(sys, n, x, xtol, maxfev, _arr(ftol) if ftol else None, fx, trace,
                           CAP, ctypes.byref(nfev))
    points = np.array(trace[:min(nfev.value, CAP) * n]).reshape(-1, n)
    return status, np.array(x[:]), np.array(fx[:]), points, nfev.value


def c_residuals(lib, sys, n):
    def F(z):
        f = (D * n)()
        lib.hyt_eval(sys, _arr(z), f)
        return np.array(f[:])
    return F


def scipy_hybr(lib, sys, x0, xtol, maxfev):
    F, calls = c_residuals(lib, sys, len(x0)), []

    def traced(z):
        calls.append([float(v) for v in z])
        return F(z)

    options = {"xtol": xtol} if maxfev is None else {"xtol": xtol, "maxfev": maxfev}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sol = root(traced, x0, method="hybr", options=options)
    return sol, np.array(calls).reshape(-1, len(x0))


def same_points(a, b):
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def _bits(p):
    """A point's bits, every NaN as one (which NaN an operation on two passes on is the
    compiler's choice of operand order, so NaN points are compared as same_points does)."""
    return np.where(np.isnan(p), np.nan, p).tobytes()


def read_back(points, reference):
    """The number of the reference's points that the C read back instead of evaluating, or
    -1 when its points are not the reference's with only points met before left out (to the
    bit, -0.0 too), in order."""
    points = np.asarray(points, dtype=float).reshape(len(points), -1)
    seen, j, skipped = set(), 0, 0
    for p in np.asarray(reference, dtype=float):
        key = _bits(p)
        if j < len(points) and _bits(points[j]) == key:
            j += 1
        elif key in seen:
            skipped += 1
        else:
            return -1
        seen.add(key)
    return skipped if j == len(points) else -1


def minpack_calls(calls, x0):
    """scipy's calls from MINPACK's own first evaluation on: scipy evaluates x0 before it
    (its shape check; 1.17 also its wrapper's first call), and MINPACK's next point is
    x0 + h e_1."""
    k = 0
    while k + 1 < len(calls) and np.array_equal(calls[k + 1], x0):
        k += 1
    return calls[k:], k


@pytest.mark.parametrize("setting", HYBR_SETTINGS)
@pytest.mark.parametrize("name", SYSTEMS)
def test_hybr_evaluates_the_points_scipy_does(lib, name, setting):
    sys, x0 = SYSTEMS[name]
    xtol, maxfev = HYBR_SETTINGS[setting]
    sol, calls = scipy_hybr(lib, sys, x0, xtol, maxfev)
    status, x, fx, points, nfev = c_hybr(lib, sys, x0, xtol, maxfev or 200 * (len(x0) + 1))
    ours, extra = minpack_calls(calls, x0)
    assert extra >= 1 and np.array_equal(calls[0], x0)
    skipped = read_back(points, ours)
    assert skipped >= 0, f"{name}: C and scipy part"
    assert nfev == len(ours) - skipped and sol.nfev in (len(ours), len(ours) + extra)
    if name.startswith("nan_region"):
        assert skipped > 0  # a new Jacobian at the first x, whose steps all failed
    assert status == STATUS[sol.status]
    assert np.array_equal(x, sol.x) and np.array_equal(fx, sol.fun, equal_nan=True)


def test_hybr_known_roots_and_exits(lib):
    """The outcomes themselves, at the planner's tolerance and budget."""
    expect = {"rosenbrock": [1.0, 1.0], "helical_valley": [1.0, 0.0, 0.0],
              "wallis_cubic": [2.0945514815423265], "cos_minus_x_from_0": [0.7390851332151607],
              "sum_product_squares": [1.0, 2.0, 3.0], "member_domain_1e3": [0.09, 0.09]}
    for name, root_x in expect.items():
        sys, x0 = SYSTEMS[name]
        status, x, fx, _, _ = c_hybr(lib, sys, x0, search.ROOT_XTOL, search.ROOT_MAXFEV)
        assert status == 0 and np.allclose(x, root_x, rtol=0, atol=2e-15), name
        assert max(abs(fx)) <= 1e-14, name
    for name in ("freudenstein_roth", "no_root", "nan_region"):
        sys, x0 = SYSTEMS[name]
        status, x, fx, _, _ = c_hybr(lib, sys, x0, search.ROOT_XTOL, search.ROOT_MAXFEV)
        assert status == 2 and max(abs(fx)) > 0.5, name  # no progress, no root
    status, *_ = c_hybr(lib, *SYSTEMS["powell_badly_scaled"], search.ROOT_XTOL, 40)
    assert status == 1


@pytest.mark.parametrize("name", [k for k, (_, x0) in SYSTEMS.items() if len(x0) >= 2])
def test_hybr_early_exit_as_dissip_hybr(lib, name):
    """ep_hybr with ftol = ROOT_FTOL is the planner's search.hybr: the same z (or the same
    refusal) after the same number of evaluations of F."""
    sys, x0 = SYSTEMS[name]
    n = len(x0)
    F, evaluated = c_residuals(lib, sys, n), []

    def counted(z):
        evaluated.append([float(v) for v in z])
        return list(F(z))

    for maxfev in (search.ROOT_MAXFEV, search.ROOT_MAXFEV_WARM, 12):
        evaluated.clear()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            z, _ = search.hybr(counted, list(x0), maxfev)
        status, x, fx, points, nfev = c_hybr(lib, sys, x0, search.ROOT_XTOL, maxfev,
                                             ftol=list(search.ROOT_FTOL[:n]))
        accepted = bool(np.all(np.abs(fx) <= 1e-10))
        assert read_back(points, evaluated) >= 0, (name, maxfev)
        assert accepted == (z is not None), (name, maxfev)
        if accepted:
            assert np.array_equal(x, np.asarray(z, dtype=float)), (name, maxfev)


def test_hybr_random_starts(lib):
    """From seeded random starts around each system's root the two evaluate the same points
    (but where f(x0) is not finite: ep_hybr's status 3 at once, where scipy goes on failing
    every step)."""
    rng = np.random.default_rng(20261217)
    for name, (sys, x0) in SYSTEMS.items():
        for _ in range(6):
            start = [v + rng.normal(0.0, 1.0 + abs(v)) for v in x0]
            sol, calls = scipy_hybr(lib, sys, start, search.ROOT_XTOL, search.ROOT_MAXFEV)
            status, x, _, points, nfev = c_hybr(lib, sys, start, search.ROOT_XTOL,
                                                search.ROOT_MAXFEV)
            if status == 3:
                # f(x0) not finite: the C stops at once; scipy cannot move from there either
                assert np.array_equal(x, start) and not np.all(np.isfinite(sol.fun))
                assert np.array_equal(sol.x, start) and nfev == 1
                continue
            assert read_back(points, minpack_calls(calls, start)[0]) >= 0, (name, start)
            assert status == STATUS[sol.status] and np.array_equal(x, sol.x), (name, start)


def test_hybr_random_quadratic_systems(lib):
    """Seeded random quadratic systems of 1-3 unknowns (roots or none, well or badly scaled)
    from random starts: the same points as scipy, whatever the path (steps that fail, new
    Jacobians, the budget, no progress)."""
    rng = np.random.default_rng(15)
    statuses = set()
    for trial in range(150):
        n = 1 + trial % 3
        per = 1 + n + n * (n + 1) // 2
        coef = rng.normal(0.0, 1.0, n * per) * 10.0 ** rng.integers(-3, 4, n * per)
        start = list(rng.normal(0.0, 2.0, n))
        c = _arr(coef)

        def F(z):
            f = (D * n)()
            lib.hyt_eval_poly(n, c, _arr(z), f)
            return np.array(f[:])

        calls = []

        def traced(z):
            calls.append([float(v) for v in z])
            return F(z)

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sol = root(traced, start, method="hybr",
                       options={"xtol": search.ROOT_XTOL, "maxfev": search.ROOT_MAXFEV})
        x, fx, trace, nfev = _arr(start), (D * n)(), (D * (CAP * n))(), ctypes.c_int()
        status = lib.hyt_solve_poly(n, c, x, search.ROOT_XTOL, search.ROOT_MAXFEV, fx, trace,
                                    CAP, ctypes.byref(nfev))
        points = np.array(trace[:nfev.value * n]).reshape(-1, n)
        ours, _ = minpack_calls(np.array(calls).reshape(-1, n), start)
        assert read_back(points, ours) >= 0, (trial, list(coef), start)
        assert status == STATUS[sol.status] and np.array_equal(np.array(x[:]), sol.x), trial
        statuses.add(status)
    assert statuses == {0, 1, 2}  # every exit was exercised


def c_powell(lib, fn, x0, lo, hi, xtol, ftol, maxfev):
    n = len(x0)
    x, trace, nfev = _arr(x0), (D * (CAP * n))(), ctypes.c_int()
    f = lib.hyt_minimise(fn, n, x, _arr(lo), _arr(hi), xtol, ftol, maxfev or 0, trace, CAP,
                         ctypes.byref(nfev))
    return f, np.array(x[:]), np.array(trace[:min(nfev.value, CAP) * n]).reshape(-1, n), nfev.value


def scipy_powell(lib, fn, x0, lo, hi, xtol, ftol, maxfev):
    calls = []

    def traced(z):
        calls.append([float(v) for v in z])
        return lib.hyt_value(fn, _arr(z))

    options = {"xtol": xtol, "ftol": ftol}
    if maxfev is not None:
        options["maxfev"] = maxfev
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = minimize(traced, x0, method="Powell", bounds=list(zip(lo, hi)), options=options)
    return res, np.array(calls).reshape(-1, len(x0))


@pytest.mark.parametrize("setting", POWELL_SETTINGS)
@pytest.mark.parametrize("name", FUNCTIONS)
def test_powell_evaluates_the_points_scipy_does(lib, name, setting):
    fn, x0, lo, hi = FUNCTIONS[name]
    xtol, ftol, maxfev = POWELL_SETTINGS[setting]
    res, calls = scipy_powell(lib, fn, x0, lo, hi, xtol, ftol, maxfev)
    f, x, points, nfev = c_powell(lib, fn, x0, lo, hi, xtol, ftol, maxfev)
    assert same_points(points, calls)
    assert nfev == res.nfev and f == res.fun and np.array_equal(x, res.x)
    assert np.all(points >= np.array(lo)) and np.all(points <= np.array(hi))


def test_powell_known_minima(lib):
    """The minima themselves with the planner's options."""
    expect = {"quadratic": ([1.0, -0.5], 1e-12), "rosenbrock_box": ([1.0, 1.0], 1e-6),
              "minimum_on_bound": ([2.0, 0.75], 1e-9), "quadratic_3d": ([0.5, -1.0, 2.0], 1e-8)}
    for name, (xmin, tol) in expect.items():
        fn, x0, lo, hi = FUNCTIONS[name]
        _, x, _, _ = c_powell(lib, fn, x0, lo, hi, search.LENGTH_XTOL, search.PLANE_FTOL, 400)
        assert np.allclose(x, xmin, rtol=0, atol=tol), name


def test_powell_random_boxes(lib):
    """Seeded random boxes and starts inside them: the same points as scipy."""
    rng = np.random.default_rng(1217)
    for name, (fn, x0, lo, hi) in FUNCTIONS.items():
        for _ in range(4):
            a = [rng.uniform(l, 0.5 * (l + h)) for l, h in zip(lo, hi)]
            b = [rng.uniform(0.5 * (l + h), h) for l, h in zip(lo, hi)]
            start = [rng.uniform(p, q) for p, q in zip(a, b)]
            res, calls = scipy_powell(lib, fn, start, a, b, search.LENGTH_XTOL,
                                      search.PLANE_FTOL, 400)
            f, x, points, nfev = c_powell(lib, fn, start, a, b, search.LENGTH_XTOL,
                                          search.PLANE_FTOL, 400)
            assert same_points(points, calls), (name, a, b, start)
            assert f == res.fun or (math.isnan(f) and math.isnan(res.fun))
