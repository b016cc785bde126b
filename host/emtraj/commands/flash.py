"""`emtraj flash`: build firmware/teensy41 against gen/ and upload it to a Teensy 4.1.

    emtraj flash [--tool auto|pio|arduino] [--gen AXIS.toml [--excite]] [--dry-run]

* pio (PlatformIO, `pip install platformio`): `pio run -e teensy41 -t upload`
  in firmware/teensy41 (its platformio.ini includes ../../gen);
* arduino: `arduino-cli compile --fqbn teensy:avr:teensy41 --library
  firmware/core --library gen ... --output-dir BUILD` and then
  `teensy_loader_cli --mcu=TEENSY41 -w -v BUILD/emtraj_teensy41.ino.hex`
  (press the Teensy's button if it does not enter the bootloader itself).

auto (the default) takes pio when it is on PATH, else arduino-cli with
teensy_loader_cli.  A missing tool is one line on stderr and exit status 2
(EmtrajError), as is a failing build or upload (with the tool's last line).

--gen AXIS.toml first renders the axis' move into gen/ (as `emtraj gen AXIS
--out gen`), or with --excite the identification excitation (emtraj.rig.excite),
whose log is the input of `emtraj identify`; a move that needs more voltage or
current than [drive] gives is refused unless --allow-saturation (emtraj.motion.drive).
--dry-run prints the commands and runs nothing, also when the tools are not
installed (it names them and how to install them).

The sketch's control tick is fixed at build time (TICK_US in emtraj_teensy41.ino,
1 ms); an axis whose [controller] period differs (a fast axis at the period the
period rule recommends) is refused here, with the period named, rather than
uploaded to a board that would refuse it at boot as a configuration fault.
"""
from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from ..errors import EmtrajError
from ..motion.drive import add_allow_saturation

FQBN = "teensy:avr:teensy41"
TOOLS = ("auto", "pio", "arduino")
INSTALL = {
    "pio": "install PlatformIO (pip install platformio) so that `pio` is on PATH",
    "arduino-cli": "install arduino-cli and the Teensy platform (arduino-cli core install teensy:avr)",
    "teensy_loader_cli": "install teensy_loader_cli (Debian: apt-get install teensy-loader-cli)",
}


def register(sub):
    p = sub.add_parser("flash", help="build the Teensy 4.1 firmware against gen/ and upload it (PlatformIO, or "
                       "arduino-cli + teensy_loader_cli)",
                       description="Wraps `pio run -e teensy41 -t upload` (or arduino-cli + teensy_loader_cli) "
                                   "in firmware/teensy41; optionally renders gen/ first.")
    p.add_argument("--tool", choices=TOOLS, default="auto",
                   help="auto: pio if on PATH, else arduino-cli + teensy_loader_cli (default)")
    p.add_argument("--gen", metavar="AXIS.toml", default=None,
                   help="render this axis' move into gen/ first (as emtraj gen AXIS --out gen)")
    p.add_argument("--excite", action="store_true",
                   help="with --gen: render the identification excitation instead of the move")
    p.add_argument("--dry-run", action="store_true",
                   help="print the commands, run nothing (tools not installed are named, not required)")
    add_allow_saturation(p)
    p.set_defaults(func=run)


def _which(name: str, missing: list | None = None) -> str:
    """The tool's path; when it is not on PATH, EmtrajError, or (a dry run: `missing` given) its bare
    name, noted in `missing`."""
    path = shutil.which(name)
    if path is None:
        if missing is None:
            raise EmtrajError(f"`{name}` is not on PATH: {INSTALL[name]}")
        missing.append(name)
        return name
    return path


def commands(tool: str, root: Path, missing: list | None = None) -> tuple[str, list[tuple[list[str], Path]]]:
    """(the tool chosen, [(argv, cwd)]) for a build + upload; EmtrajError when a tool is missing,
    unless `missing` is a list (a dry run): then the commands name the tools and `missing` lists
    those not on PATH."""
    if tool == "auto":
        if shutil.which("pio"):
            tool = "pio"
        elif shutil.which("arduino-cli") and shutil.which("teensy_loader_cli"):
            tool = "arduino"
        elif missing is not None:
            tool = "pio"
        else:
            raise EmtrajError("no upload tool found: install PlatformIO (pip install platformio, for `pio`), "
                              "or arduino-cli with the Teensy platform and teensy_loader_cli")
    fw = root / "firmware" / "teensy41"
    if tool == "pio":
        return tool, [([_which("pio", missing), "run", "-e", "teensy41", "-t", "upload"], fw)]
    cli, loader = _which("arduino-cli", missing), _which("teensy_loader_cli", missing)
    build = root / "firmware" / "build" / "teensy41"
    sketch = fw / "emtraj_teensy41"
    return tool, [
        ([cli, "compile", "--fqbn", FQBN, "--library", str(root / "firmware" / "core"), "--library",
          str(root / "gen"), "--build-property", "build.extra_flags=-DEMTRAJ_FLOAT", "--output-dir", str(build),
          str(sketch)], root),
        ([loader, "--mcu=TEENSY41", "-w", "-v", str(build / "emtraj_teensy41.ino.hex")], root),
    ]


def sketch_tick_s(root: Path) -> float:
    """The Teensy sketch's control tick in s, read from its TICK_US (one place: the sketch)."""
    ino = root / "firmware" / "teensy41" / "emtraj_teensy41" / "emtraj_teensy41.ino"
    m = re.search(r"^#define\s+TICK_US\s+(\d+)", ino.read_text(), re.M)
    if m is None:
        raise EmtrajError(f"{ino}: no `#define TICK_US`: cannot check [controller] period")
    return int(m.group(1)) * 1e-6


def require_sketch_period(period: float, root: Path, where: str) -> None:
    """EmtrajError unless `period` (s) is the sketch's tick: the board refuses any other."""
    tick = sketch_tick_s(root)
    if abs(period - tick) > 1e-9 * tick:
        raise EmtrajError(f"{where}: [controller] period = {period:g} s, but the Teensy sketch ticks every "
                          f"{tick:g} s (TICK_US in firmware/teensy41/emtraj_teensy41/emtraj_teensy41.ino) and "
                          f"refuses any other period; this axis runs in `emtraj sim` only")


def gen_period(gen_dir: Path) -> float | None:
    """EMTRAJ_CTRL_PERIOD of gen/emtraj_params.h in s, or None when gen/ has none."""
    params = gen_dir / "emtraj_params.h"
    if not params.is_file():
        return None
    m = re.search(r"^#define\s+EMTRAJ_CTRL_PERIOD\s+EMTRAJ_R\(([^)]+)\)", params.read_text(), re.M)
    return float(m.group(1)) if m else None


def render_gen(axis_path: str, excite: bool, gen_dir: Path, allow_saturation: bool = False,
               write: bool = True) -> list[str]:
    """Plan (or the excitation), check it against the drive (emtraj.motion.drive), render and write gen/
    (all files or none); with write=False only the checks run (a dry run)."""
    from .. import codegen
    from ..planners.axisfile import load_axis
    from ..motion.drive import ALLOW_FLAG, require_within_drive
    axis = load_axis(axis_path)
    from ..rig.sim import source_root
    require_sketch_period(axis.section("controller")["period"], source_root(), axis_path)
    mode = axis.section("gen")["mode"]
    if excite:
        from ..rig.excite import excitation
        traj, note = excitation(axis), ""
    else:
        traj, note = codegen.plan_for_gen(axis)
    for line in require_within_drive(axis, traj, allow_saturation):
        print(f"emtraj flash: warning: {line} (flashed anyway: {ALLOW_FLAG})", file=sys.stderr)
    flags = codegen.gen_flags(axis, traj, mode, None, note, allow_saturation)
    files = codegen.render(axis, traj, mode, None, note, flags=flags)
    if write:
        codegen.write(gen_dir, files)
    return [str(gen_dir / name) for name in files]


def run(args) -> int:
    from ..rig.sim import source_root
    if args.excite and not args.gen:
        raise EmtrajError("--excite renders the excitation into gen/: give the axis with --gen AXIS.toml")
    root = source_root()
    missing = [] if args.dry_run else None
    tool, cmds = commands(args.tool, root, missing)
    if not args.gen:
        period = gen_period(root / "gen")
        if period is not None:
            require_sketch_period(period, root, str(root / "gen" / "emtraj_params.h"))
    if args.gen:
        files = render_gen(args.gen, args.excite, root / "gen", args.allow_saturation, write=not args.dry_run)
        if args.dry_run:
            print(f"# would render {'the excitation of ' if args.excite else ''}{args.gen} into {root / 'gen'}: "
                  + ", ".join(Path(f).name for f in files))
        else:
            for f in files:
                print(f"wrote {f}")
    for name in missing or []:
        print(f"# `{name}` is not on PATH: {INSTALL[name]}")
    for argv, cwd in cmds:
        line = f"(cd {shlex.quote(str(cwd))} && {shlex.join(argv)})"
        print(line, flush=True)
        if args.dry_run:
            continue
        try:
            res = subprocess.run(argv, cwd=cwd, stdout=sys.stdout, stderr=subprocess.PIPE, text=True)
        except OSError as exc:
            raise EmtrajError(f"cannot run {argv[0]}: {exc.strerror or exc}") from None
        if res.stderr:
            sys.stderr.write(res.stderr)
        if res.returncode != 0:
            last = next((ln for ln in reversed(res.stderr.splitlines()) if ln.strip()), "")
            raise EmtrajError(f"{Path(argv[0]).name} failed (exit status {res.returncode})"
                              + (f": {last.strip()}" if last else ""))
    if not args.dry_run:
        print(f"flashed with {tool}: open the serial monitor (pio device monitor) and type `move`")
    return 0
