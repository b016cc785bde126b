"""Two shortcuts of the C energies (firmware/plan/emtraj_plan_energy.c) keep the bits they replace,
checked on random arguments by a small C driver compiled against the file itself:

* pow_int(x, n), the double-double x^n that calls the libm's pow only where pow may round
  otherwise, equals pow(x, n) for n = 2..5 on 400,000 arguments from 1e-9 to 1e4 (a quarter
  of them with their last bits scrambled);
* a factor f0 + f1 S1(s) + f2 C2(s) that one_sign() declares free of roots on [-h, h] has none
  there for factor_roots() either, on 400,000 draws with f0 within a factor 2 of the bound.

About 2 s (one gcc run, one run of the driver)."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from conftest import ROOT

PLAN = ROOT / "firmware" / "plan"

DRIVER = r"""
#include "emtraj_plan_energy.c"
#include <stdio.h>
#include <stdlib.h>

static uint64_t state = 88172645463325252u;
static double u01(void)
{
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return (double)(state >> 11) / 9007199254740992.0;
}
static double log_uniform(double lo, double hi) { return exp(log(lo) + u01() * (log(hi) - log(lo))); }

int main(void)
{
    long i, pow_bad = 0, skipped = 0, root_bad = 0;
    int n;
    for (i = 0; i < 400000; ++i) {
        double x = log_uniform(1e-9, 1e4);
        if (i % 4 == 0) {
            uint64_t b;
            memcpy(&b, &x, sizeof b);
            b ^= state & 0xffu;
            memcpy(&x, &b, sizeof b);
        }
        for (n = 2; n <= 5; ++n)
            pow_bad += pow_int(x, n) != pow(x, (double)n);
    }
    for (i = 0; i < 400000; ++i) {
        const double k = log_uniform(1e-3, 1e4), h = log_uniform(1e-6, 20.0) / k;
        const double f1 = (u01() - 0.5) * log_uniform(1e-3, 1e3);
        const double f2 = (u01() - 0.5) * log_uniform(1e-3, 1e3) * k;
        double S1_max, C2_max, f0, roots[4];
        basis_bounds(k, h, &S1_max, &C2_max);
        f0 = (u01() < 0.5 ? -1.0 : 1.0) * (fabs(f1) * S1_max + fabs(f2) * C2_max)
             * log_uniform(0.5, 2.0);
        if (one_sign(f0, f1, f2, S1_max, C2_max)) {
            ++skipped;
            root_bad += factor_roots(k, h, f0, f1, f2, roots) != 0;
        }
    }
    printf("%ld %ld %ld\n", pow_bad, skipped, root_bad);
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_energy_shortcuts_keep_the_bits(tmp_path):
    src = tmp_path / "energy_bits.c"
    exe = tmp_path / "energy_bits"
    src.write_text(DRIVER)
    build = subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", f"-I{PLAN}", "-o", str(exe), str(src),
                            str(PLAN / "emtraj_plan_arcs.c"), str(PLAN / "emtraj_plan_num.c"), "-lm"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-2000:]
    out = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    pow_bad, skipped, root_bad = map(int, out.stdout.split())
    assert pow_bad == 0
    assert skipped > 50000  # the draws reach the bound's side where the shortcut applies
    assert root_bad == 0
