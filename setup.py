"""Build hook for the one thing pyproject.toml cannot declare: the C planner engine.

firmware/plan/*.c (portable C99, no CPython API) is compiled into the shared library
emtraj/_cplan<EXT_SUFFIX>, which emtraj.planners.cengine loads with ctypes, together with the
host-only firmware/plan/host/*.c (the binding's timed call, POSIX clock_gettime: never part of
the engine's firmware builds, which take firmware/plan/*.c alone).  setuptools' own
Extension machinery drives the compiler, so `pip install .` and `pip install -e .` build it
with no other step.  The extension is optional: without a C compiler the install still
succeeds, and the C engine then reports how to get it (reinstall with gcc, or use
`--engine python`).  Everything else about the package is in pyproject.toml.
"""
from glob import glob

from setuptools import Extension, setup

PLAN_DIR = "firmware/plan"
HOST_DIR = f"{PLAN_DIR}/host"
# relative paths, as setuptools requires: the engine, then the host-only binding helpers
SOURCES = sorted(glob(f"{PLAN_DIR}/*.c")) + sorted(glob(f"{HOST_DIR}/*.c"))

ext_modules = [Extension(
    "emtraj._cplan",
    sources=SOURCES,
    depends=sorted(glob(f"{PLAN_DIR}/*.h")) + sorted(glob(f"{HOST_DIR}/*.h")),  # a header change rebuilds the library
    include_dirs=[PLAN_DIR],
    # as firmware/plan/Makefile's lib, but -O3 (10 % fewer instructions, the same bits: no
    # flag here lets the compiler reassociate); no fused multiply-add (-ffp-contract=off), so
    # that the library rounds every operation as the Python reference and the Cortex-M7 build do
    extra_compile_args=["-std=c99", "-O3", "-Wall", "-Wextra", "-ffp-contract=off"],
    libraries=["m"],
    optional=True,  # no compiler: a warning, and the C engine says what is missing
)] if SOURCES else []

setup(ext_modules=ext_modules)
