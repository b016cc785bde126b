"""The C controller, energy meter and plant: cmocka suites (native, float, sanitizers), the
Cortex-M7 cross-compile, and the C defaults checked against emtraj.rig.control (the one source)."""
from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from emtraj.planners.axisfile import axis_from_dict, load_axis
from emtraj.rig.control import controller_settings, derive_gains
from emtraj.axis.model import Motor

ROOT = Path(__file__).resolve().parents[2]
SIM = ROOT / "firmware" / "sim"
CORE = ROOT / "firmware" / "core"
MY_CORE = ("emtraj_ctrl.c", "emtraj_energy.c", "emtraj_safety.c")
SUITES = {"test_ctrl": 21, "test_energy": 6, "test_plant": 13, "test_safety": 8}

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                               reason="gcc and make are needed")


def _cmocka_available() -> bool:
    return Path("/usr/include/cmocka.h").is_file()


@needs_gcc
@pytest.mark.skipif(not _cmocka_available(), reason="libcmocka-dev is not installed")
@pytest.mark.parametrize("mode", ["release", "float", "asan"])
def test_cmocka_suites(mode, tmp_path):
    """Every cmocka suite passes natively (double), in float with -Wdouble-promotion, and under
    -fsanitize=address,undefined; all with -Wall -Wextra -Werror."""
    res = subprocess.run(["make", "-s", "-C", str(SIM), f"MODE={mode}", f"BUILD={tmp_path}", "test"],
                         capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    for suite, n in SUITES.items():
        assert f"== {tmp_path}/{suite}" in out
    passed = [int(x) for x in re.findall(r"\[  PASSED  \] (\d+) test\(s\)", out)]
    assert passed == list(SUITES.values()), out[-3000:]
    assert "FAILED" not in out
    assert "runtime error" not in out  # UBSan


@needs_gcc
@pytest.mark.skipif(not _cmocka_available(), reason="libcmocka-dev is not installed")
def test_feedforward_bounds_are_printed(tmp_path):
    """The stated feed-forward bounds (test_ctrl.c) hold with margin in double and float."""
    for mode in ("release", "float"):
        res = subprocess.run(["make", "-s", "-C", str(SIM), f"MODE={mode}", f"BUILD={tmp_path / mode}",
                              f"{tmp_path / mode}/test_ctrl"], capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr
        run = subprocess.run([str(tmp_path / mode / "test_ctrl")], capture_output=True, text=True, timeout=120)
        m0 = re.search(r"La = 0: +max \|ref - theta\| = (\S+) rad", run.stdout)
        m1 = re.search(r"La = 1 mH: max \|ref - theta\| = (\S+) rad", run.stdout)
        assert m0 and m1, run.stdout
        assert float(m0.group(1)) < 0.5e-4  # half the stated 1e-4
        assert float(m1.group(1)) < 0.5e-3


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="gcc-arm-none-eabi is not installed")
@pytest.mark.parametrize("name", MY_CORE)
def test_core_cross_compiles_for_cortex_m7(name, tmp_path):
    obj = tmp_path / (name + ".o")
    cmd = ["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-O2", "-Wall",
           "-Wextra", "-Werror", "-Wdouble-promotion", "-DEMTRAJ_FLOAT", "-std=c99", "-pedantic",
           f"-I{CORE}", "-c", str(CORE / name), "-o", str(obj)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    size = subprocess.run(["arm-none-eabi-size", str(obj)], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(x) for x in size.splitlines()[1].split()[:3])
    assert data == 0 and bss == 0  # no globals: all state in the caller's struct
    assert text < 6144  # bytes: the controller with its counts path is about 4.2 kB


DERIVE_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "emtraj_ctrl.h"
int main(int argc, char **argv)
{
    emtraj_ctrl_config_t c;
    emtraj_ctrl_default_config(&c);
    c.inertia = strtod(argv[1], NULL);
    c.viscous_friction = strtod(argv[2], NULL);
    c.resistance = strtod(argv[3], NULL);
    c.torque_constant = strtod(argv[4], NULL);
    if (argc != 6 || emtraj_ctrl_derive_gains(&c, strtod(argv[5], NULL)) != 0)
        return 3;
    printf("%.17g %.17g %.17g\n", c.kp, c.ki, c.kd);
    return 0;
}
"""

PARAMS_MAIN = r"""
#include <stdio.h>
#include "emtraj_params.h"
#include "emtraj_ctrl_params.h"
int main(void)
{
    emtraj_ctrl_config_t c;
    emtraj_ctrl_config_from_params(&c);
    printf("period %.17g\nkp %.17g\nki %.17g\nkd %.17g\nderivative_cutoff %.17g\nintegral_limit %.17g\n"
           "output_delay %.17g\ninertia %.17g\nviscous_friction %.17g\nconstant_torque %.17g\n"
           "gravity_torque %.17g\nresistance %.17g\ntorque_constant %.17g\ndrive_gain %.17g\n"
           "reference_limit %.17g\nsupply_voltage %.17g\nfollowing_error_limit %.17g\nmax_encoder_step %.17g\n",
           c.period, c.kp, c.ki, c.kd, c.derivative_cutoff, c.integral_limit, c.output_delay, c.inertia,
           c.viscous_friction, c.constant_torque, c.gravity_torque, c.resistance, c.torque_constant,
           c.drive_gain, c.reference_limit, c.supply_voltage, c.following_error_limit, c.max_encoder_step);
    return emtraj_ctrl_check_config(&c) != 0;
}
"""


def _build(tmp_path, name, source, extra_inc=()):
    src = tmp_path / f"{name}.c"
    src.write_text(source)
    exe = tmp_path / name
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{CORE}", *[f"-I{d}" for d in extra_inc],
           "-o", str(exe), str(src), str(CORE / "emtraj_ctrl.c"), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe


@needs_gcc
def test_c_gain_derivation_matches_python(tmp_path):
    """emtraj_ctrl_derive_gains (what the Teensy uses when the axis file gives no gains) is the
    same pole placement as emtraj.rig.control.derive_gains, in both of its branches."""
    exe = _build(tmp_path, "derive", DERIVE_MAIN)
    cases = [(2.08e-6, 3.37e-7, 53.9, 5.18e-2, 3.0), (2.08e-6, 3.37e-7, 53.9, 5.18e-2, 20.0),
             (7.2e-5, 1e-3, 5.0, 0.27, 10.0), (7.2e-5, 0.0, 5.0, 0.27, 1.0),
             (2.08e-6, 3.37e-7, 53.9, 5.18e-2, 0.5)]  # the last: 3 w tau < 1, kd = 0
    for I, F, Ra, kt, bw in cases:
        out = subprocess.run([str(exe), repr(I), repr(F), repr(Ra), repr(kt), repr(bw)], capture_output=True,
                             text=True, check=True).stdout.split()
        g = derive_gains(Motor(I, F, 0.0, Ra, kt), bw)
        for c, p in zip(map(float, out), (g.kp, g.ki, g.kd)):
            assert c == pytest.approx(p, rel=1e-12, abs=1e-15)
    assert derive_gains(Motor(*cases[-1][:2], 0.0, *cases[-1][2:4]), 0.5).kd == 0.0
    res = subprocess.run([str(exe), "1e-6", "0", "1", "0.1", "-1"], capture_output=True, text=True)
    assert res.returncode == 3  # an invalid bandwidth is refused


@needs_gcc
def test_c_defaults_from_generated_params_match_python(tmp_path):
    """The Teensy/sim mains fill the controller from gen/emtraj_params.h (emtraj_ctrl_params.h):
    the result equals emtraj.rig.control.controller_settings for the same axis file."""
    exe = _build(tmp_path, "params", PARAMS_MAIN, extra_inc=[ROOT / "gen"])
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    c_vals = {k: float(v) for k, v in (ln.split() for ln in out.splitlines())}
    py = controller_settings(load_axis(ROOT / "examples" / "lab_flywheel.toml")).c_config()
    assert set(c_vals) == set(py)
    for k, v in py.items():
        assert c_vals[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k


def test_gen_params_are_for_the_lab_axis():
    """The committed gen/ is the lab axis (the test above compares against it)."""
    text = (ROOT / "gen" / "emtraj_params.h").read_text()
    assert "lab_flywheel.toml" in text


def test_settings_validation():
    base = {"motor": {"inertia": 2.08e-6, "viscous_friction": 3.37e-7, "constant_torque": 7.03e-5,
                      "resistance": 53.9, "torque_constant": 5.18e-2},
            "move": {"start": 0.0, "end": 10.0, "duration": 1.0}}
    s = controller_settings(axis_from_dict(base))
    assert s.gains_derived and s.spectral_radius < 1.0
    assert s.derivative_cutoff == pytest.approx(5.0 * s.bandwidth)
    assert s.max_encoder_step == pytest.approx(1.5 * 24.0 / 5.18e-2 * 1e-3 + 2 * 2 * math.pi / 4096)
    given = dict(base, controller={"kp": 1.0, "ki": 0.0, "kd": 0.0, "derivative_cutoff": 100.0})
    s = controller_settings(axis_from_dict(given))
    assert (s.kp, s.ki, s.kd, s.derivative_cutoff, s.gains_derived) == (1.0, 0.0, 0.0, 100.0, False)
    from emtraj.errors import ConfigError
    with pytest.raises(ConfigError, match="unstable"):
        controller_settings(axis_from_dict(dict(base, controller={"kp": 1e4})))
    ff_only = controller_settings(axis_from_dict(dict(base, controller={"kp": 0.0, "ki": 0.0, "kd": 0.0})))
    assert ff_only.spectral_radius == pytest.approx(1.0)  # open loop on purpose: allowed
    with pytest.raises(ConfigError, match="too close"):
        controller_settings(axis_from_dict(dict(base, controller={"bandwidth": 200.0})))


LOCK_MAIN = r"""
#include "emtraj_ctrl.h"
int main(void)
{
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    emtraj_ctrl_default_config(&cfg);
    return emtraj_ctrl_init(&c, &cfg);
}
"""


@needs_gcc
@pytest.mark.parametrize("main_flags, core_flags, links", [
    ((), (), True), (("-DEMTRAJ_FLOAT",), ("-DEMTRAJ_FLOAT",), True),
    (("-DEMTRAJ_FLOAT",), (), False), ((), ("-DEMTRAJ_FLOAT",), False),
    (("-D__IMXRT1062__",), ("-DEMTRAJ_FLOAT",), True),  # a Teensy 4 build is float without any -D
    (("-D__IMXRT1062__",), (), False)])
def test_precision_lock_stops_a_mixed_build(tmp_path, main_flags, core_flags, links):
    """The precision is decided in emtraj_types.h; a caller and a controller built with different
    emtraj_real do not link (the init functions carry the precision in their symbol)."""
    src = tmp_path / "main.c"
    src.write_text(LOCK_MAIN)
    base = ["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", f"-I{CORE}", "-c"]
    subprocess.run([*base, *main_flags, str(src), "-o", str(tmp_path / "main.o")], check=True)
    subprocess.run([*base, *core_flags, str(CORE / "emtraj_ctrl.c"), "-o", str(tmp_path / "ctrl.o")], check=True)
    res = subprocess.run(["gcc", "-o", str(tmp_path / "main"), str(tmp_path / "main.o"), str(tmp_path / "ctrl.o"),
                          "-lm"], capture_output=True, text=True)
    assert (res.returncode == 0) == links, res.stderr
    if not links:
        assert "undefined reference to `emtraj_ctrl_init_f" in res.stderr
    both = subprocess.run([*base, "-DEMTRAJ_FLOAT", "-DEMTRAJ_DOUBLE", str(src), "-o", str(tmp_path / "x.o")],
                          capture_output=True, text=True)
    assert both.returncode != 0 and "not both" in both.stderr


@pytest.mark.skipif(shutil.which("g++") is None, reason="g++ is needed")
@pytest.mark.parametrize("adc", [False, True])
def test_teensy_sketch_compiles_against_api_stubs(adc):
    """The Teensy glue is not built here (no Teensy core); its syntax and its calls are checked
    with g++ against declaration-only stubs of the Teensyduino API it uses (IntervalTimer,
    QuadEncoder, SPI, Serial, and the registers it writes directly: the enable pin's GPIO clear
    register, the RTWDOG, the RAM vector table), and its C half is cross-compiled for the Cortex-M7.
    The sketch must apply the core's rules, not its own: the enable pin follows
    emtraj_ctrl_drive_enabled(), the supervisor runs in the tick, the watchdog is fed there only."""
    sketch = ROOT / "firmware" / "teensy41" / "emtraj_teensy41"
    # -D__IMXRT1062__ as every Teensy 4 recipe passes it: emtraj_types.h then selects float itself
    cmd = ["g++", "-std=gnu++17", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion",
           "-D__IMXRT1062__", f"-I{ROOT / 'firmware' / 'tests' / 'arduino_stubs'}", f"-I{CORE}", f"-I{sketch}",
           *(["-DPIN_ADC_VOLTAGE=A0", "-DPIN_ADC_CURRENT=A1"] if adc else []),
           "-x", "c++", str(sketch / "emtraj_teensy41.ino")]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    ino = (sketch / "emtraj_teensy41.ino").read_text()
    tick = ino[ino.index("static void control_tick(void)"):ino.index("/* ---- replies")]
    assert "emtraj_safety_tick(&safety, &ctrl, drive_fault)" in tick
    assert "emtraj_ctrl_energy_window(&ctrl)" in tick
    # the ADC is read before this tick's DAC write (identification's --sampling tick)
    assert tick.index("read_voltage()") < tick.index("drive_apply(out)")
    assert ino.count("watchdog_feed();") == 1 and "watchdog_feed();" in tick
    apply = ino[ino.index("static void drive_apply"):ino.index("static float read_voltage")]
    assert "emtraj_ctrl_drive_enabled(&ctrl)" in apply
    assert "digitalWriteFast(PIN_DRIVE_INHIBIT" not in ino  # active-high enable only
    # status reports a consistent snapshot of what the tick writes
    status = ino[ino.index("static void print_status"):ino.index("/* ---- commands")]
    masked = status[status.index("noInterrupts();"):status.index("\n    interrupts();")]
    assert "c = ctrl;" in masked and "m = meter;" in masked and "snprintf" not in masked
    # the banner goes out when the host opens the port, and on `hello`
    assert "if (dtr && !dtr_prev)\n        print_banner();" in ino and '"hello"' in ino
    # every pass of loop() is bounded: no draining until empty, no blocking write
    loop = ino[ino.index("void loop()"):]
    assert "k < COMMAND_BYTES_PER_PASS" in loop and "k < ROWS_PER_PASS" in loop
    assert "Serial.availableForWrite() < n" in loop and "while (row_tail != row_head)" not in loop
    if shutil.which("arm-none-eabi-gcc"):
        res = subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-O2",
                              "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-DEMTRAJ_FLOAT", "-std=c99",
                              f"-I{CORE}", f"-I{ROOT / 'gen'}", f"-I{ROOT / 'firmware' / 'plan'}", "-fsyntax-only",
                              str(sketch / "emtraj_glue.c")],
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr


def test_platformio_env():
    ini = (ROOT / "firmware" / "teensy41" / "platformio.ini").read_text()
    assert "[env:teensy41]" in ini and "board = teensy41" in ini
    # the precision comes from emtraj_types.h (float on __IMXRT1062__), not from a -D flag
    types = (CORE / "emtraj_types.h").read_text()
    assert "defined(__IMXRT1062__)" in types


SKETCH_SCENARIOS = ("boot", "move", "host_stops_reading", "usb_loss", "drive_fault", "stop", "loop_stall",
                    "tick_stall", "slow_host", "crash", "banner", "plan_go", "plan_refused", "plan_while_moving",
                    "plan_slow", "plan_hang", "long_line", "plan_refused_host_stalled", "plan_nan",
                    "cable_pulled", "start_while_turning", "partial_line_new_host", "unprintable_line",
                    "plan_past_encoder_range", "encoder_stuck", "encoder_reversed")


@pytest.fixture(scope="module")
def sketch_harness(tmp_path_factory):
    """The sketch itself, compiled natively with firmware/tests/sketch_harness.cpp, which
    implements the Teensyduino stubs and closes the loop with the simulated plant."""
    if shutil.which("g++") is None or shutil.which("gcc") is None:
        pytest.skip("gcc and g++ are needed")
    d = tmp_path_factory.mktemp("sketch")
    sketch = ROOT / "firmware" / "teensy41" / "emtraj_teensy41"
    inc = [f"-I{CORE}", f"-I{ROOT / 'gen'}", f"-I{ROOT / 'firmware' / 'sim'}", f"-I{sketch}",
           f"-I{ROOT / 'firmware' / 'tests' / 'arduino_stubs'}", f"-I{ROOT / 'firmware' / 'plan'}"]
    flags = ["-O1", "-Wall", "-Wextra", "-Werror", "-D__IMXRT1062__"]  # the Teensy's precision: float
    objs = []
    plan_c = sorted((ROOT / "firmware" / "plan").glob("*.c"))  # the sketch's `plan` command
    for src in [*sorted(CORE.glob("*.c")), *plan_c, sketch / "emtraj_glue.c",
                ROOT / "firmware" / "sim" / "emtraj_plant.c"]:
        obj = d / (src.stem + ".o")
        own = ["-O2", "-ffp-contract=off"] if src in plan_c else []  # the planner's (firmware/plan/Makefile)
        subprocess.run(["gcc", "-std=c99", "-pedantic", *flags, *own, *inc, "-c", str(src), "-o", str(obj)],
                       check=True)
        objs.append(obj)
    harness = d / "sketch_harness_cxx.o"
    subprocess.run(["g++", "-std=gnu++17", *flags, *inc, "-c", str(ROOT / "firmware" / "tests" / "sketch_harness.cpp"),
                    "-o", str(harness)], check=True)
    exes = {}
    # the sketch as it ships, and with a calibrated DAC stage gain whose range is below the
    # generated [drive] reference_limit
    for name, extra in (("sketch_harness", []), ("sketch_harness_low_stage_gain", ["-DDAC_STAGE_GAIN=9.5f"])):
        ino = d / f"{name}_ino.o"
        subprocess.run(["g++", "-std=gnu++17", *flags, *extra, *inc, "-c", "-x", "c++",
                        str(sketch / "emtraj_teensy41.ino"), "-o", str(ino)], check=True)
        exe = d / name
        # the harness wraps the planner: planning time with the tick running, a planner's NaN
        subprocess.run(["g++", "-o", str(exe), *map(str, objs), str(ino), str(harness), "-Wl,--wrap=emtraj_plan",
                        "-lm"], check=True)
        exes[name] = exe
    return exes


@pytest.mark.parametrize("scenario", SKETCH_SCENARIOS)
def test_sketch_on_the_simulated_rig(sketch_harness, scenario):
    """The sketch's own code on a simulated rig: boot inhibits and starts the watchdog; a move
    reaches 230 rad and streams every row; a host that stops reading, a USB loss and a loop()
    stall end in a controlled stop with the rotor at rest when the drive goes off; a drive fault
    and `stop` turn the drive off at once; a stopped tick is caught by loop() and starves the
    watchdog; a slow host loses rows but never blocks; a crash clears the enable pin first;
    the banner follows the host opening the port; an overlong line, or one with a NUL or a
    backspace, is refused whole; a pulled
    cable (DTR left high, the bus suspended) ends a hold as a lost host; move and go are refused
    while the rotor coasts; a line the last host left unfinished does not run on the next host's
    newline; a plan past the encoder's count range or the float reference's resolution is
    refused; a decoder that freezes or counts backwards at a move's start trips
    following_error within 0.1 s.  With the
    planner wrapped: a slow plan keeps the hold and the timeouts come back after the pass, a
    hanging plan latches loop_stall at 1 s, a NaN plan is refused, and refused plans are no
    host progress."""
    res = subprocess.run([str(sketch_harness["sketch_harness"]), scenario], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.startswith(f"{scenario}: ok")


def test_sketch_refuses_a_reference_limit_past_its_dac_stage(sketch_harness):
    """With DAC_STAGE_GAIN calibrated to 9.5 the stage tops out at 9.72 V, below the generated
    reference_limit of 10 V: the sketch starts in FAULT(config), never enables the drive, and
    `reset` does not clear it.  The shipped sketch (gain 10, 10.235 V) runs the move instead."""
    low = subprocess.run([str(sketch_harness["sketch_harness_low_stage_gain"]), "dac_below_reference_limit"],
                         capture_output=True, text=True, timeout=60)
    assert low.returncode == 0 and low.stdout.startswith("dac_below_reference_limit: ok"), low.stdout + low.stderr
    shipped = subprocess.run([str(sketch_harness["sketch_harness"]), "dac_below_reference_limit"],
                             capture_output=True, text=True, timeout=60)
    assert shipped.returncode == 1 and "FAILED; # state moving fault none" in shipped.stdout
