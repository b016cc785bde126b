"""The referee: an independent direct transcription of the minimum-energy problem.

This module re-solves the optimal-control problem of the paper (Eq. 10, with
the cost of Eq. 4 or of Eq. 36) by brute force, with no knowledge of the
structure of the optimum, so that the analytic planners (`emtraj.planners.regenerative`,
`emtraj.planners.dissipative`) can be checked against it.  It imports neither planner.

Formulation (move frame: positive distance D from 0, `Motor.in_move_frame`)
----------------------------------------------------------------------------
* N intervals of lengths h_k on [0, tf] (`mesh`, then `refined_mesh`).
  States position p and velocity v at the nodes; on interval k the
  acceleration is linear, a(t_k + c h_k) = a0_k + da_k c (0 <= c <= 1), i.e.
  the jerk da_k / h_k is piecewise constant and the triple integrator
  discretises *exactly*:
      p_{k+1} = p_k + h_k (v_k + h_k (a0_k / 2 + da_k / 6))
      v_{k+1} = v_k + h_k (a0_k + da_k / 2).
* With a jerk limit the acceleration is continuous (a0_{k+1} = a0_k + da_k),
  the rest-to-rest conditions of Eq. 6 hold in full (a(0) = a(tf) = 0) and
  |da_k| <= jlim h_k.  Without a jerk limit (the paper's Eq. 21 case) the
  acceleration may step: a0_k is a free control on every interval, so a is
  piecewise linear and may jump at every node, in particular at t = 0 and
  at tf.  That holds both the acceleration-step ends of Eq. 21 and any
  interior step, with no artificial jerk bound and no a(0) = a(tf) = 0.
* Limits hold on the whole profile, not only at the nodes (an infinite limit
  is no bound): a is linear on an interval, so |a| <= alim at both of its
  ends is exact; v is quadratic, and |v| <= vlim on its three Bernstein
  coefficients (v_k, v_k + h_k a0_k / 2, v_{k+1}) bounds it everywhere
  (conservative by O(h^2) where v touches vlim).  IPOPT's bound relaxation
  is off, so the profile is feasible to rounding.
* Cost.  Regenerative: the integral of P (Eq. 4).  On an interval P is a
  polynomial of degree 6 in c, so a 4-point Gauss-Legendre rule (exact to
  degree 7) integrates it exactly.  The alpha v a and gamma a terms
  integrate to zero on any rest-to-rest move and are dropped, which leaves a
  convex QP (IPOPT with Mehrotra's predictor-corrector).  Dissipative: the
  integral of max(P, 0) through an epigraph slack, s >= P and s >= 0 at the
  same quadrature nodes; the rule is an approximation at the kinks of
  max(P, 0), so the NLP objective is not the reported energy.
* `energy_J` is always `Trajectory.energy(regenerative)` of the referee's own
  profile, built as N constant-jerk polynomial arcs: the exact energy of a
  feasible profile, hence an upper bound on the true optimum (up to the
  solver tolerance).  A planner that comes out above it is suboptimal.
* Mesh.  The first and last N/10 intervals are graded geometrically down to
  1/1000 of the interior length: well above t_min the optimum starts and
  ends with jerk ramps far shorter than tf/N, which a uniform grid misses
  with a first-order error (0.1-0.6 % at N = 300 on random cases).  A second
  solve then moves half of the nodes to the jerk jumps of the first solution
  (ends of ramps, entries into cruise or coast), where a jump inside an
  interval costs an O(h^2) error.
* Scaling: time by tf, position by D (velocity by D/tf, acceleration by
  D/tf^2, jerk by D/tf^3), energy by E_ref = tf (R a0^2 + Q v0^2 + |alpha|
  v0 a0 + |beta| v0 + |gamma| a0 + |delta|) with v0 = D/tf, a0 = D/tf^2.
  The scaled power coefficients and the mesh are NLP parameters, so one
  compiled IPOPT instance per (N, accounting, jerk-limited) serves every
  axis, move and mesh.
* The dissipative problem is non-convex (P is indefinite in (v, a)); by
  default it is warm-started from the regenerative referee solution (solved
  first, internally) and converges to the local optimum near it.  On the
  paper's two cases a start from the double-S gives the same optimum (to
  2e-9).

Accuracy and cost (measured on the 2-core development machine, IPOPT 3.14 + MUMPS)
-----------------------------------------------------------------------------------
Relative discretisation error of `energy_J` on the paper's numerical case
(44 rad), against the analytic regenerative optimum (`emtraj.planners.regenerative`) and,
for the dissipative cost, against the referee at N = 2400; in brackets the
first (end-graded) pass alone (for the dissipative cost, its NLP objective):

    ================  =================  =================  =================
    case              N = 150            N = 300            N = 600
    ================  =================  =================  =================
    regen, 0.200 s    2.3e-7 (2.6e-4)    1.3e-7 (6.1e-5)    1.1e-8 (1.4e-5)
    regen, 0.185 s    1.5e-6 (2.8e-4)    1.5e-7 (2.0e-5)    1.4e-8 (1.7e-5)
    dissip, 0.200 s   5.8e-6 (3.7e-4)    3.7e-7 (9.6e-5)    2.5e-8 (1.9e-5)
    dissip, 0.185 s   8.9e-6 (5.2e-4)    9.4e-7 (4.9e-5)    6.7e-8 (3.4e-5)
    ================  =================  =================  =================

so the default N = 300 is within 1e-6 (0.0001 %) of the continuous optimum,
three orders of magnitude below the 0.1 % tolerance of the planner tests.
On ~400 random regenerative problems (tests/verify/test_referee.py and wider
sweeps) the referee was never more than 2e-5 above the analytic planner.
Solve times at N = 300, after the one-off ~0.1 s build of each NLP:
0.15-0.3 s regenerative, 0.7-1.2 s dissipative (including its one-pass
regenerative warm start), the larger figures with the second core busy.
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import EmtrajError
from ..motion.profile import chain_arcs, hold_trajectory, require_feasible, to_world
from ..motion.trajectory import Trajectory

DEFAULT_INTERVALS = 300
# Gauss-Legendre points per interval: exact for P (degree 6 in the local time).
N_GAUSS = 4
_GX, _GW = np.polynomial.legendre.leggauss(N_GAUSS)
GAUSS_C = 0.5 * (_GX + 1.0)  # nodes on [0, 1]
GAUSS_W = 0.5 * _GW  # weights on [0, 1]

IPOPT_TOL = 1e-10
IPOPT_MAX_ITER = 3000
# Ratio of the uniform interior interval to the first (and last) one (see `mesh`).
MESH_END_RATIO = 1000.0
# Share of the nodes that the refinement pass moves to the jerk jumps (see `refined_mesh`).
REFINE_SHARE = 0.5
REFINE_MAX_FACTOR = 100.0


@dataclass
class RefereeResult:
    """A referee solution, in the world frame of the move (SI units)."""

    energy_J: float  # exact energy of `trajectory` in the requested accounting
    objective_J: float  # the NLP objective (equals energy_J for regenerative)
    solve_time_s: float  # wall time of solve_referee (incl. the warm start, if computed)
    status: str  # IPOPT return status
    success: bool
    regenerative: bool
    n_intervals: int
    iterations: int
    t: np.ndarray  # node times, N + 1
    pos: np.ndarray  # node positions, N + 1
    vel: np.ndarray  # node velocities, N + 1
    acc: np.ndarray  # a(t_k+) for k < N and a(tf-) at k = N (a may step without a jerk limit)
    jerk: np.ndarray  # jerk on [t_k, t_{k+1}], N
    trajectory: Trajectory
    info: dict = field(default_factory=dict)


def _casadi():
    try:
        import casadi
    except ImportError:  # pragma: no cover - depends on the installation
        raise EmtrajError("the referee needs casadi: pip install emtraj[verify]") from None
    return casadi


def require_casadi() -> None:
    """EmtrajError with the install hint when casadi (the 'verify' extra) is missing."""
    _casadi()


@dataclass(frozen=True)
class _Layout:
    """Variables: p (N + 1), v (N + 1), a0 (N), da (N), then, dissipative only,
    the slacks s (N_GAUSS N; s[i N + k] at Gauss node i of interval k)."""

    N: int
    regenerative: bool
    jerk_limited: bool

    @property
    def sl_p(self):
        return slice(0, self.N + 1)

    @property
    def sl_v(self):
        return slice(self.N + 1, 2 * self.N + 2)

    @property
    def sl_a0(self):
        return slice(2 * self.N + 2, 3 * self.N + 2)

    @property
    def sl_da(self):
        return slice(3 * self.N + 2, 4 * self.N + 2)

    @property
    def sl_s(self):
        return slice(4 * self.N + 2, 4 * self.N + 2 + (0 if self.regenerative else N_GAUSS * self.N))

    @property
    def n_x(self):
        return self.sl_s.stop

    # constraints: p dynamics (N), v dynamics (N), acceleration (N), velocity
    # control point (N), epigraph (G N)
    @property
    def n_g(self):
        return 4 * self.N + (0 if self.regenerative else N_GAUSS * self.N)


def mesh(N: int) -> np.ndarray:
    """Interval lengths on [0, 1] (they sum to 1): uniform, graded geometrically at both ends.

    The first and last `round(N / 10)` intervals grow geometrically from
    h_c / 1000 to the uniform interior length h_c.  Near t = 0 and tf the
    optimum often has a jerk ramp far shorter than tf / N (jerk-limited moves
    well above t_min: t* = a*/jlim), and a uniform grid cannot resolve it: the
    energy error is then first order in 1/N (0.1-0.6 % at N = 300 on random
    cases).  The grading costs 20 % in interior resolution.
    """
    n_end = int(round(N / 10)) if N >= 20 else 0
    if n_end == 0:
        return np.full(N, 1.0 / N)
    ratio = MESH_END_RATIO ** (1.0 / n_end)
    grade = ratio ** -np.arange(n_end, 0, -1, dtype=float)  # h_c/1000 ... h_c/ratio
    rel = np.concatenate([grade, np.ones(N - 2 * n_end), grade[::-1]])
    return rel / rel.sum()


def _interval_powers(ca):
    """P at the Gauss nodes of one interval, and its integral, as CasADi SX functions.

    Inputs: the interval length h, v_k, a0_k, da_k and the scaled coefficients.
    """
    h, vk, a0, da = ca.SX.sym("h"), ca.SX.sym("v"), ca.SX.sym("a0"), ca.SX.sym("da")
    par = ca.SX.sym("par", 6)  # scaled R, Q, alpha, beta, gamma, delta
    r, q, al, b, g, d = (par[i] for i in range(6))
    powers = []
    for c in GAUSS_C:
        c = float(c)
        vq = vk + h * (a0 * c + 0.5 * da * c * c)
        aq = a0 + da * c
        powers.append(r * aq * aq + q * vq * vq + al * vq * aq + b * vq + g * aq + d)
    P = ca.vertcat(*powers)
    cost = h * ca.dot(ca.DM(GAUSS_W), P)
    return (ca.Function("interval_power", [h, vk, a0, da, par], [P]),
            ca.Function("interval_energy", [h, vk, a0, da, par], [cost]))


@functools.lru_cache(maxsize=16)
def _build(N: int, regenerative: bool, jerk_limited: bool):
    """Compile the scaled NLP once per (N, accounting, jerk-limited).

    Parameters: the 6 scaled power coefficients, then the N interval lengths.
    The NLP is an MX graph over `map`ped per-interval SX functions: it builds
    in ~0.1 s (an all-SX graph takes ~0.5 s at N = 300) and solves as fast.
    """
    ca = _casadi()
    L = _Layout(N, regenerative, jerk_limited)
    x = ca.MX.sym("x", L.n_x)
    par = ca.MX.sym("par", 6 + N)
    coef, hk = par[0:6], par[6:6 + N]
    p = x[L.sl_p]
    v = x[L.sl_v]
    a0 = x[L.sl_a0]
    da = x[L.sl_da]
    pk, pk1 = p[0:N], p[1:N + 1]
    vk, vk1 = v[0:N], v[1:N + 1]
    cons = [  # exact discretisation of the triple integrator, divided by h_k
        (pk1 - pk) / hk - (vk + hk * (0.5 * a0 + da / 6.0)),
        (vk1 - vk) / hk - (a0 + 0.5 * da),
    ]
    a_end = a0 + da
    if jerk_limited:  # continuity, and a(tf) = 0
        cons.append(a_end - ca.vertcat(a0[1:N], ca.MX(1, 1)))
    else:  # the end acceleration of each interval is bounded by alim (via lbg/ubg)
        cons.append(a_end)
    # middle Bernstein coefficient of the quadratic v on each interval: with the
    # node values it bounds v on the whole interval (|v| <= vlim via lbg/ubg)
    cons.append(vk + 0.5 * hk * a0)
    f_power, f_energy = _interval_powers(ca)
    if regenerative:
        f = ca.sum2(f_energy.map(N)(hk.T, vk.T, a0.T, da.T, coef))
    else:
        s = x[L.sl_s]
        powers = f_power.map(N)(hk.T, vk.T, a0.T, da.T, coef)  # N_GAUSS x N
        S = ca.reshape(s, N, N_GAUSS).T  # row i: slack at Gauss node i of every interval
        f = ca.dot(ca.DM(GAUSS_W), ca.mtimes(S, hk))
        cons.append(ca.reshape((S - powers).T, N_GAUSS * N, 1))
    nlp = {"x": x, "p": par, "f": f, "g": ca.vertcat(*cons)}
    opts = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": IPOPT_TOL,
        "ipopt.max_iter": IPOPT_MAX_ITER,
        "ipopt.jac_c_constant": "yes",
        "ipopt.mu_strategy": "adaptive",
        "ipopt.bound_relax_factor": 0.0,  # tiny intervals have tiny jerk bounds: no slack
    }
    if regenerative:  # a convex QP (alpha and gamma are zeroed): Mehrotra's predictor-corrector
        opts.update({"ipopt.hessian_constant": "yes", "ipopt.jac_d_constant": "yes",
                     "ipopt.mehrotra_algorithm": "yes"})
        del opts["ipopt.mu_strategy"]
    solver = ca.nlpsol("emtraj_referee", "ipopt", nlp, opts)
    return solver, L


def _scaled_coefficients(motor: Motor, D: float, tf: float):
    c = motor.coefficients
    v0, a0 = D / tf, D / (tf * tf)
    terms = np.array([c.R * a0 * a0, c.Q * v0 * v0, c.alpha * v0 * a0, c.beta * v0,
                      c.gamma * a0, c.delta]) * tf
    e_ref = float(np.sum(np.abs(terms)))
    if not (math.isfinite(e_ref) and e_ref > 0.0):
        raise EmtrajError("the referee cannot scale this problem (non-finite power coefficients)")
    return terms / e_ref, e_ref


def _bounds(L: _Layout, limits: Limits, D: float, tf: float, h: np.ndarray):
    N = L.N
    inf = np.inf
    vl = limits.velocity * tf / D
    alv = limits.acceleration * tf * tf / D
    jl = limits.jerk * tf ** 3 / D
    lbx = np.full(L.n_x, -inf)
    ubx = np.full(L.n_x, inf)
    lbx[L.sl_v], ubx[L.sl_v] = -vl, vl
    lbx[L.sl_a0], ubx[L.sl_a0] = -alv, alv
    if L.jerk_limited:
        lbx[L.sl_da], ubx[L.sl_da] = -jl * h, jl * h  # |jerk| <= jlim
    # rest-to-rest (Eq. 6)
    ip, iv, ia = L.sl_p.start, L.sl_v.start, L.sl_a0.start
    lbx[ip] = ubx[ip] = 0.0
    lbx[ip + N] = ubx[ip + N] = 1.0
    lbx[iv] = ubx[iv] = 0.0
    lbx[iv + N] = ubx[iv + N] = 0.0
    if L.jerk_limited:
        lbx[ia] = ubx[ia] = 0.0
    if not L.regenerative:
        lbx[L.sl_s] = 0.0
    lbg = np.zeros(L.n_g)
    ubg = np.zeros(L.n_g)
    if not L.jerk_limited:
        lbg[2 * N:3 * N], ubg[2 * N:3 * N] = -alv, alv
    lbg[3 * N:4 * N], ubg[3 * N:4 * N] = -vl, vl
    if not L.regenerative:
        ubg[4 * N:] = inf
    return lbx, ubx, lbg, ubg


def _initial_guess(L: _Layout, limits: Limits, D: float, tf: float, tau: np.ndarray):
    """A smooth guess: the minimum-jerk quintic, clipped to the limits."""
    p = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    v = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    a = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    vl, alv = limits.velocity * tf / D, limits.acceleration * tf * tf / D
    v = np.clip(v, -vl, vl)
    a = np.clip(a, -alv, alv)
    x0 = np.zeros(L.n_x)
    x0[L.sl_p], x0[L.sl_v] = p, v
    x0[L.sl_a0] = a[:-1]
    x0[L.sl_da] = np.diff(a)
    return x0


def _warm_vector(L: _Layout, warm, move: Move, D: float, tf: float, tau: np.ndarray):
    """Primal start in scaled move-frame variables from a RefereeResult or a Trajectory."""
    t = tau * tf
    sgn = float(move.direction)
    if isinstance(warm, RefereeResult) and warm.t.shape == t.shape and np.allclose(warm.t, t):
        pos, vel, acc = warm.pos, warm.vel, warm.acc
        a_start = acc[:-1]
        da = warm.jerk * np.diff(t)
    else:
        traj = warm.trajectory if isinstance(warm, RefereeResult) else warm
        s = traj.sample(t)
        pos, vel, acc = s.pos, s.vel, s.acc
        a_start = acc[:-1]
        a_end = traj.sample(t[1:] - 1e-12 * tf).acc
        da = a_end - a_start
    x0 = np.zeros(L.n_x)
    x0[L.sl_p] = sgn * (pos - move.start) / D
    x0[L.sl_v] = sgn * vel * tf / D
    x0[L.sl_a0] = sgn * a_start * tf * tf / D
    x0[L.sl_da] = sgn * da * tf * tf / D
    return x0


def _node_powers(L: _Layout, x: np.ndarray, par: np.ndarray, h: np.ndarray):
    N = L.N
    v = x[L.sl_v][:N]
    a0, da = x[L.sl_a0], x[L.sl_da]
    r, q, al, b, g, d = par
    out = []
    for c in GAUSS_C:
        vq = v + h * (a0 * c + 0.5 * da * c * c)
        aq = a0 + da * c
        out.append(r * aq * aq + q * vq * vq + al * vq * aq + b * vq + g * aq + d)
    return out


def _evaluate(L: _Layout, x: np.ndarray, tau: np.ndarray, at: np.ndarray, left: bool):
    """Scaled (p, v, a) of solution x (mesh nodes tau) at times `at` (one-sided limits)."""
    N = L.N
    k = np.searchsorted(tau, at, side="left" if left else "right") - 1
    k = np.clip(k, 0, N - 1)
    s = at - tau[k]
    h = np.diff(tau)
    p, v = x[L.sl_p][k], x[L.sl_v][k]
    a0 = x[L.sl_a0][k]
    u = x[L.sl_da][k] / h[k]
    return (p + s * (v + s * (0.5 * a0 + s * u / 6.0)), v + s * (a0 + 0.5 * s * u), a0 + s * u)


def _resample(L: _Layout, x: np.ndarray, tau: np.ndarray, tau_new: np.ndarray):
    """The primal vector of solution x, re-expressed on the mesh tau_new (exactly)."""
    p, v, _ = _evaluate(L, x, tau, tau_new, left=False)
    _, _, a_start = _evaluate(L, x, tau, tau_new[:-1], left=False)
    _, _, a_end = _evaluate(L, x, tau, tau_new[1:], left=True)
    y = np.zeros(L.n_x)
    y[L.sl_p], y[L.sl_v] = p, v
    y[L.sl_a0], y[L.sl_da] = a_start, a_end - a_start
    return y


def refined_mesh(L: _Layout, x: np.ndarray, h: np.ndarray, share: float = None) -> np.ndarray:
    """A mesh of the same size that puts `share` of its nodes at the jerk jumps of x.

    Where the optimum switches (the end of a jerk ramp, the entry into a
    cruise or a coast) its jerk jumps, and a jump inside an interval costs an
    energy error of order h^2.  The density of the new mesh is that of the old
    one plus, for each interior node, a bump over its two intervals of weight
    |jerk jump| (an acceleration step S counts as a jerk jump S / h), then
    equidistributed (inverse of the piecewise-linear cumulative density).
    The bump is capped at REFINE_MAX_FACTOR times the old density.
    """
    share = REFINE_SHARE if share is None else share
    N = L.N
    u = x[L.sl_da] / h
    a_end = x[L.sl_a0] + x[L.sl_da]
    hh = h[:-1] + h[1:]
    jump = np.abs(np.diff(u)) + 2.0 * np.abs(x[L.sl_a0][1:] - a_end[:-1]) / hh
    total = float(np.sum(jump))
    if not (np.isfinite(total) and total > 0.0):
        return h
    extra = np.zeros(N)
    extra[:-1] += jump / hh
    extra[1:] += jump / hh
    base = 1.0 / h  # integrates to N over [0, 1]
    # at most REFINE_MAX_FACTOR times denser than before (no degenerate intervals)
    rho = base + np.minimum((share / (1.0 - share) * N / total) * extra, REFINE_MAX_FACTOR * base)
    tau = np.concatenate([[0.0], np.cumsum(h)])
    cum = np.concatenate([[0.0], np.cumsum(rho * h)])
    tau_new = np.interp(np.linspace(0.0, cum[-1], N + 1), cum, tau)
    tau_new[0], tau_new[-1] = 0.0, 1.0
    h_new = np.diff(tau_new)
    return h_new if np.all(h_new > 0.0) else h


def _ipopt(solver, L, x0, coef, h, lbx, ubx, lbg, ubg):
    """One IPOPT solve on mesh h: (x, scaled objective, status, success, iterations, time)."""
    t0 = time.perf_counter()
    x0 = np.clip(x0, lbx, ubx)
    sol = solver(x0=x0, p=np.concatenate([coef, h]), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
    if not success:
        raise EmtrajError(f"the referee (IPOPT, N = {L.N}) did not converge: {status}")
    return (np.asarray(sol["x"]).ravel(), float(sol["f"]), status, success,
            int(stats.get("iter_count", -1)), time.perf_counter() - t0)


def _with_slacks(L: _Layout, x: np.ndarray, coef: np.ndarray, h: np.ndarray) -> np.ndarray:
    if not L.regenerative:
        N = L.N
        for i, P in enumerate(_node_powers(L, x, coef, h)):
            x[L.sl_s.start + i * N:L.sl_s.start + (i + 1) * N] = np.maximum(P, 0.0) + 1e-6
    return x


def _trajectory(L, x, h, motor, limits, move, D, tf, tm, regenerative):
    """The referee's profile as constant-jerk arcs (world frame), and its node arrays."""
    dt = h * tf
    vs, as_ = D / tf, D / (tf * tf)
    a0_m = x[L.sl_a0] * as_
    da_m = x[L.sl_da] * as_
    jerk_m = da_m / dt
    if L.jerk_limited:
        segs = [("referee", float(d), float(j), None) for d, j in zip(dt, jerk_m)]
    else:
        segs = [("referee", float(d), float(j), float(a)) for d, j, a in zip(dt, jerk_m, a0_m)]
    arcs = to_world(chain_arcs(segs), move)
    kind = "regenerative" if regenerative else "dissipative"
    traj = Trajectory(arcs, motor, limits, move, "referee",
                      f"direct transcription, N = {L.N}, {kind}", tm)
    sgn = float(move.direction)
    nodes = {"pos": move.start + sgn * x[L.sl_p] * D, "vel": sgn * x[L.sl_v] * vs,
             "acc": sgn * np.append(a0_m, a0_m[-1] + da_m[-1]), "jerk": sgn * jerk_m}
    return traj, nodes


def solve_referee(motor: Motor, limits: Limits, move: Move, regenerative: bool,
                  n_intervals: int = DEFAULT_INTERVALS, warm_start=None,
                  refine: bool = True) -> RefereeResult:
    """Solve the minimum-energy problem by direct transcription (see the module doc).

    `warm_start` (a RefereeResult or a Trajectory of the same move) seeds the
    primal variables.  For the dissipative problem the default warm start is
    the regenerative referee solution, computed here.  With `refine` (the
    default) the problem is solved twice: on the end-graded mesh, then on a
    mesh refined at the jerk jumps of the first solution (`refined_mesh`);
    info["objective_first_pass_J"] keeps the first objective, a measure of
    the discretisation error (exact energy of the first profile when
    regenerative, its quadrature approximation when dissipative).  Raises EmtrajError without casadi or when IPOPT
    fails, InfeasibleError for duration <= t_min.
    """
    t_start = time.perf_counter()
    N = int(n_intervals)
    if N < 2:
        raise EmtrajError(f"the referee needs at least 2 intervals, not {n_intervals}")
    tm = require_feasible(limits, move)
    D = abs(move.distance)
    tf = move.duration
    regenerative = bool(regenerative)
    if D == 0.0:  # nothing to optimise: hold still
        traj = hold_trajectory(motor, limits, move, "referee")
        e = traj.energy(regenerative)
        z = np.zeros(N + 1)
        return RefereeResult(e, e, time.perf_counter() - t_start, "Trivial_Hold", True, regenerative,
                             N, 0, np.linspace(0.0, tf, N + 1), z + move.start, z.copy(), z.copy(),
                             np.zeros(N), traj)
    jerk_limited = math.isfinite(limits.jerk)
    info = {}
    if not regenerative and warm_start is None:
        # a single pass is start enough (the refinement would not change the result)
        warm_start = solve_referee(motor, limits, move, True, N, refine=False)
        info["warm_start_time_s"] = warm_start.solve_time_s
        info["warm_start_energy_J"] = warm_start.energy_J
    solver, L = _build(N, regenerative, jerk_limited)
    coef, e_ref = _scaled_coefficients(motor.in_move_frame(move.direction), D, tf)
    if regenerative:
        # alpha v a and gamma a integrate to alpha [v^2/2] = gamma [v] = 0 on a
        # rest-to-rest move (with or without acceleration steps): dropping them
        # leaves the objective unchanged on every feasible point and makes the
        # QP's Hessian (R a^2 + Q v^2) positive semidefinite.
        coef = coef.copy()
        coef[2] = coef[4] = 0.0
    h = mesh(N)
    tau = np.concatenate([[0.0], np.cumsum(h)])
    tau[-1] = 1.0
    if warm_start is None:
        x0 = _initial_guess(L, limits, D, tf, tau)
    else:
        x0 = _warm_vector(L, warm_start, move, D, tf, tau)
    x0 = _with_slacks(L, x0, coef, h)
    bounds = _bounds(L, limits, D, tf, h)
    x, f, status, success, iters, t_ip = _ipopt(solver, L, x0, coef, h, *bounds)
    info.update({"ipopt_time_s": t_ip, "ipopt_iterations": iters, "e_ref_J": e_ref})
    if refine:
        info["objective_first_pass_J"] = f * e_ref
        h2 = refined_mesh(L, x, h)
        tau2 = np.concatenate([[0.0], np.cumsum(h2)])
        tau2[-1] = 1.0
        x0 = _with_slacks(L, _resample(L, x, tau, tau2), coef, h2)
        bounds = _bounds(L, limits, D, tf, h2)
        x, f, status, success, iters2, t_ip2 = _ipopt(solver, L, x0, coef, h2, *bounds)
        h, tau = h2, tau2
        iters += iters2
        info.update({"ipopt_time_s": t_ip + t_ip2, "ipopt_iterations": iters})
    traj, nodes = _trajectory(L, x, h, motor, limits, move, D, tf, tm, regenerative)
    energy = traj.energy(regenerative)
    return RefereeResult(
        energy_J=energy, objective_J=f * e_ref, solve_time_s=time.perf_counter() - t_start,
        status=status, success=success, regenerative=regenerative, n_intervals=N,
        iterations=iters, t=tau * tf, trajectory=traj, info=info, **nodes)
