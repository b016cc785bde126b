"""The measuring oracle: how far a planned Trajectory is from its move and its limits.

Independent of the planners' own check (`Trajectory.violations`): it reads only the arcs'
end states, `Trajectory.peaks()` and `Trajectory.sample`, so a planner bug that fools its
own check still shows here. `emtraj bench` and the tests judge every plan by it.

* boundary-condition error (`bc_error`): the first arc's start state and the last arc's end
  state against the move, and the joints between arcs (position over D, velocity over
  max(D/tf, peak v), acceleration over max(D/tf^2, peak a), acceleration only when the jerk
  is limited; times over tf), and no negative arc duration;
* limit overshoot (`limit_overshoot`): (peak - limit)/limit for every finite limit, where the
  peak is the larger of `Trajectory.peaks()` (exact) and the maximum over SAMPLES samples
  plus the arc ends (`sampled_peaks`).

TOL is the bar both measures are held to.
"""
from __future__ import annotations

import math

import numpy as np

TOL = 1e-9  # the bar for boundary conditions and limits (relative)
SAMPLES = 2000  # evenly spaced samples of the sampled peaks (plus every arc's ends)


def bc_error(traj) -> float:
    """Largest relative error of the boundary conditions and of the joints between arcs."""
    mv = traj.move
    D, tf = abs(mv.distance), mv.duration
    arcs = traj.arcs
    if not arcs:
        return 0.0 if D == 0.0 else math.inf
    pk = traj.peaks()
    sp = max(D, 1e-300)
    sv = max(D / tf, pk["velocity"], 1e-300)
    sa = max(D / tf ** 2, pk["acceleration"], 1e-300)
    jerk_limited = math.isfinite(traj.limits.jerk)
    p0, v0, a0, _ = arcs[0].start_state()
    p1, v1, a1, _ = arcs[-1].end_state()
    errs = [abs(p0 - mv.start) / sp, abs(p1 - mv.end) / sp, abs(v0) / sv, abs(v1) / sv,
            abs(arcs[0].t0) / tf, abs(arcs[-1].t0 + arcs[-1].duration - tf) / tf]
    if jerk_limited:
        errs += [abs(a0) / sa, abs(a1) / sa]
    for prev, nxt in zip(arcs[:-1], arcs[1:]):
        e, s = prev.end_state(), nxt.start_state()
        errs += [abs(e[0] - s[0]) / sp, abs(e[1] - s[1]) / sv,
                 abs(prev.t0 + prev.duration - nxt.t0) / tf]
        if jerk_limited:
            errs.append(abs(e[2] - s[2]) / sa)
    errs += [max(0.0, -a.duration) / tf for a in arcs]
    return float(max(errs))


def sampled_peaks(traj) -> dict:
    """Peak |velocity|, |acceleration| and |jerk| over SAMPLES samples and both ends of every arc."""
    t = np.unique(np.concatenate([np.linspace(0.0, traj.duration, SAMPLES),
                                  [a.t0 for a in traj.arcs], [traj.duration]]))
    s = traj.sample(t)
    # one-sided values at the arc ends (sample() takes the arc that starts at t)
    ends = [a.end_state() for a in traj.arcs]
    v = max(float(np.max(np.abs(s.vel))), max(abs(e[1]) for e in ends))
    a = max(float(np.max(np.abs(s.acc))), max(abs(e[2]) for e in ends))
    j = max(float(np.max(np.abs(s.jerk))), max(abs(e[3]) for e in ends))
    return {"velocity": v, "acceleration": a, "jerk": j}


def limit_overshoot(traj) -> float:
    """Largest (peak - limit)/limit over the finite limits; 0 when every peak is inside."""
    pk, sm = traj.peaks(), sampled_peaks(traj)
    worst = 0.0
    for name in ("velocity", "acceleration", "jerk"):
        lim = getattr(traj.limits, name)
        if math.isfinite(lim):
            worst = max(worst, (max(pk[name], sm[name]) - lim) / lim)
    return float(worst)


def velocity_limit_active(traj) -> bool:
    """Whether the profile reaches its velocity limit (to rounding)."""
    lim = traj.limits.velocity
    return math.isfinite(lim) and traj.peaks()["velocity"] >= lim * (1.0 - 1e-9)
