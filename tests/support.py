"""Tests-only helpers shared by several test files (imported as `from support import ...`)."""
from __future__ import annotations

import numpy as np
import pytest

from emtraj.axis.limits import Limits, Move
from emtraj.axis.model import Motor
from emtraj.verify import oracle


def _have_casadi() -> bool:
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


# The referee (emtraj.verify.referee) needs casadi; the tests that call it carry this mark, the
# others in their file run without it.
needs_casadi = pytest.mark.skipif(not _have_casadi(), reason="the referee needs casadi")


def sampled_check(traj, n=4001, tol=1e-9):
    """Independent of Trajectory.violations: verify's oracle (boundary conditions and the joints
    between arcs; every finite limit against the exact peaks and dense samples) within tol, and a
    position that is monotone on n samples (a rest-to-rest optimum does not overshoot)."""
    assert oracle.bc_error(traj) <= tol
    assert oracle.limit_overshoot(traj) <= tol
    s = traj.sample(np.linspace(0.0, traj.duration, n))
    d = np.diff(s.pos) * traj.move.direction
    assert np.all(d >= -tol * abs(traj.move.distance))


# An axis and move whose regenerative optimum has P < 0 on 0.4 ms only (0.0471-0.0476 s, down to
# -1.9 mW against a peak of 18 W), inside one optimal arc of 44 ms.
DIP_MOTOR = Motor(0.0005798457021794742, 0.0014008451423965721, 0.0, 12.290911544292022, 0.07949804968830972)
DIP_LIMITS = Limits(10.333747883142959, 160.83377049240715, 7440.274121058222)
DIP_MOVE = Move(19.523507451861278, 19.701440794458946, 0.09166110209484823)
