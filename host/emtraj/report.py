"""Reports of a planned trajectory: the `plan --json` object, CSV samples, the summary."""
from __future__ import annotations

import io
import math

import numpy as np

from .fileio import atomic_write_text
from .trajectory import Trajectory


def trajectory_report(traj: Trajectory, solve_time_s: float) -> dict:
    """The `emtraj plan --json` object (a stable interface: keep these keys)."""
    pk = traj.peaks()
    return {
        "planner": traj.planner,
        "regenerative": traj.planner == "regenerative",
        "case": traj.case,
        "structure": traj.structure,
        "switch_times_s": traj.switch_times,
        "arcs": [{"kind": a.kind, "t0_s": a.t0, "duration_s": a.duration} for a in traj.arcs],
        "energy_regen_J": traj.energy(True),
        "energy_no_regen_J": traj.energy(False),
        "tmin_s": traj.tmin,
        "duration_s": traj.duration,
        "distance_rad": traj.move.distance,
        "peak": pk,
        "limits": {n: (v if math.isfinite(v) else None) for n, v in
                   (("velocity", traj.limits.velocity), ("acceleration", traj.limits.acceleration),
                    ("jerk", traj.limits.jerk))},
        "solve_time_s": solve_time_s,
    }


def write_csv(traj: Trajectory, path, dt: float) -> int:
    """Samples t,pos,vel,acc,jerk every dt from 0 to tf inclusive; returns the row count."""
    n = int(math.floor(traj.duration / dt + 1e-9)) + 1
    t = np.arange(n) * dt
    if t[-1] < traj.duration - 1e-12 * traj.duration:
        t = np.append(t, traj.duration)
    s = traj.sample(t)
    buf = io.StringIO()
    buf.write("t,pos,vel,acc,jerk\n")
    for row in zip(s.t, s.pos, s.vel, s.acc, s.jerk):
        buf.write(",".join(repr(float(x)) for x in row) + "\n")
    atomic_write_text(path, buf.getvalue())
    return len(t)
