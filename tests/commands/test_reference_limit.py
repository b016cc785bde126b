"""`[drive] reference_limit` is kept within what the Teensy's DAC stage can output (10.235 V):
above it the DAC would clip where the controller does not see it.  One line, exit 2."""
from __future__ import annotations

import json

import pytest

from conftest import EXAMPLES
from emtraj.axis.config import DAC_REFERENCE_MAX_V
from emtraj.cli import main

LAB = (EXAMPLES / "lab_flywheel.toml").read_text()


def lab_with_reference_limit(tmp_path, volts: str):
    path = tmp_path / "axis.toml"
    path.write_text(LAB.replace("[drive]\n", f"[drive]\nreference_limit = {volts}\n", 1))
    return path


def test_the_dac_range_is_the_stage_s_top_code():
    # MCP4822 code 4095, 2047 codes of 0.5 mV above the stage's zero, times the x10 stage
    assert DAC_REFERENCE_MAX_V == pytest.approx(10.235, abs=1e-12)


@pytest.mark.parametrize("command", ["plan", "gen"])
def test_a_reference_limit_above_the_dac_range_is_refused(tmp_path, capsys, command):
    axis = lab_with_reference_limit(tmp_path, "10.24")
    out = tmp_path / "out"
    args = [command, str(axis), *(["--out", str(out)] if command == "gen" else [])]
    assert main(args) == 2
    cap = capsys.readouterr()
    err = cap.err.splitlines()
    assert cap.out == "" and len(err) == 1, err
    assert err[0] == (f"emtraj {command}: error: [drive] reference_limit = 10.24 V is above the 10.235 V the "
                      "Teensy's DAC stage can output: the reference would clip where the controller does not see it")
    assert not out.exists()


def test_a_reference_limit_at_the_dac_range_is_accepted(tmp_path, capsys):
    assert main(["plan", str(lab_with_reference_limit(tmp_path, "10.235")), "--json"]) == 0
    drive = json.loads(capsys.readouterr().out)["drive"]
    assert "reference_limit" not in drive["defaults"] and drive["within_limits"]
