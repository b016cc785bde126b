"""Shared fixtures: the paper's two axes (docs/errata.md)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from emtraj.planners.axisfile import load_axis
from emtraj.axis.model import Motor
from emtraj.axis.limits import Limits

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

NUMERICAL_MOTOR = Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27)
NUMERICAL_LIMITS = Limits(100 * math.pi, 1e4, 1.5e6)
LAB_MOTOR = Motor(2.08e-6, 3.37e-7, 7.03e-5, 53.9, 5.18e-2)
LAB_LIMITS = Limits(130.0, 350.0, 8000.0)


@pytest.fixture
def lab_axis():
    return load_axis(EXAMPLES / "lab_flywheel.toml")


@pytest.fixture(params=["numerical_200ms.toml", "numerical_185ms.toml"])
def numerical_axis(request):
    return load_axis(EXAMPLES / request.param)


def cli(capsys, *args):
    """emtraj's command line in this process: (exit status, stdout, stderr)."""
    from emtraj.cli import main
    rc = main([str(a) for a in args])
    out = capsys.readouterr()
    return rc, out.out, out.err
