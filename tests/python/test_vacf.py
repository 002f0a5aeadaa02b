#!/usr/bin/env python3
"""End-to-end test of fluctus.vacf and python/scripts/plot_vacf.py.

    test_vacf.py FLUCTUS_BINARY WORK_DIR

Runs a noise-probe deck with a [correlator] of noise_probe.mean through the
driver, reads the correlator file with fluctus.read_correlator and checks it
against the exact statistics (the spatial mean of 64 cells of white noise of
amplitude 0.5 is N(0, 0.25/64), independent between steps), checks the bead
theories of fluctus.vacf on numbers with known answers, and runs the plot
script. Plain Python: prints each failure and "N passed, M failed" last, and
exits non-zero on any failure. PYTHONPATH must reach python/ (CTest sets it).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import traceback
from pathlib import Path

try:
    import numpy as np

    import fluctus
    import fluctus.vacf as vacf
except ImportError as e:
    print(f"test_vacf: cannot import {e.name} with {sys.executable} (PYTHONPATH={os.environ.get('PYTHONPATH', '')!r})")
    print("0 passed, 1 failed")
    sys.exit(1)

REPO = Path(__file__).resolve().parents[2]
STEPS, EVERY, DT = 8000, 2, 0.1
C0 = 0.25 / 64


def deck_text(out: Path) -> str:
    return f"""[run]
name = "vacf"
steps = {STEPS}
dt = {DT}
seed = 77

[grid]
cells = [4, 4, 4]
length = [4.0, 4.0, 4.0]

[output]
dir = "{out}"

[log]
progress_every = 0
level = "quiet"

[noise_probe]
amplitude = 0.5

[correlator]
series = ["noise_probe.mean"]
every = {EVERY}
max_lag = 30
points = 8
blocks = 16
"""


class Ctx:
    binary: Path
    work: Path
    out: Path


ctx = Ctx()


def path() -> Path:
    return ctx.out / "vacf_correlator.h5"


def check_reads_the_exact_white_noise_correlation():
    assert fluctus.series_names(path()) == ["noise_probe.mean"]
    c = fluctus.read_correlator(path())
    assert c.name == "noise_probe.mean" and c.observables == ["noise_probe.mean"], (c.name, c.observables)
    samples = STEPS // EVERY
    assert c.attrs["samples"] == samples, c.attrs["samples"]
    assert c.attrs["sample_interval"] == EVERY * DT, c.attrs["sample_interval"]
    assert list(c.lag[:9]) == [0, 1, 2, 3, 4, 5, 6, 7, 8], c.lag
    assert np.allclose(c.time, c.lag * EVERY * DT)
    assert c.count[0] == samples and c.count[1] == samples - 1, c.count[:2]
    # C(0) = a²/N, C(t > 0) = 0, each within 4σ; ∫C dt = Δ C(0)/2 beyond lag 0.
    assert abs(c.c[0] - C0) < 4 * c.error[0], (c.c[0], c.error[0])
    z = np.abs(c.c[1:]) / c.error[1:]
    assert np.all(z < 4), z
    zi = np.abs(c.integral[1:] - 0.5 * EVERY * DT * C0) / c.integral_error[1:]
    assert np.all(zi < 4), zi


def check_theories():
    th = vacf.BeadTheory(kT=2.0, M=10.0, radius=1.5, rho=0.8, m=1.0, nu=0.7, box=None)
    assert math.isclose(th.c0, 0.2)
    mf = 4 / 3 * math.pi * 1.5**3 * 0.8
    assert math.isclose(th.fluid_mass, mf) and math.isclose(th.plateau, 2.0 / (10 + mf / 2))
    assert math.isclose(th.tail(np.array([3.0]))[0], 2.0 / (12 * 0.8 * (math.pi * 0.7 * 3.0) ** 1.5))
    vbar = math.sqrt(8 * 2.0 / math.pi)
    assert math.isclose(th.gamma, 4 * math.pi / 3 * 1.5**2 * 0.8 * vbar)
    assert math.isclose(th.epstein(np.array([1.0]))[0], 0.2 * math.exp(-th.gamma / 10))
    assert math.isclose(th.diffusion, 2.0 / (4 * math.pi * 0.8 * 0.7 * 1.5))
    # A large box: its mode sum is the infinite tail at t << L²/ν (less the k = 0 term);
    # at t >> L²/ν only the 6 smallest k remain (ν k₁² t = 30).
    big = dataclass_replace(th, box=60.0)
    t = np.array([1.0, 4.0])
    assert np.allclose(big.box_tail(t), th.tail(t) - 2 * 2.0 / (3 * 0.8 * 60.0**3), rtol=1e-6), (big.box_tail(t), th.tail(t))
    k2 = (2 * math.pi / 60.0) ** 2
    late = 30 / (0.7 * k2)
    assert math.isclose(big.box_tail(np.array([late]))[0], 2 * 2.0 / (3 * 0.8 * 60.0**3) * 6 * math.exp(-0.7 * k2 * late),
                        rel_tol=1e-6)
    assert math.isclose(big.diffusion, th.diffusion - vacf.XI_PERIODIC * 2.0 / (6 * math.pi * 0.8 * 0.7 * 60.0))
    piston = vacf.BeadTheory(kT=1.0, M=100.0, rho=0.5, area=16.0)
    assert math.isclose(piston.gamma, 2 * 16.0 * 0.5 * math.sqrt(8 / math.pi))
    assert math.isclose(vacf.hard_sphere_viscosity(1.0, 1.0, 1.0), 1.016 * 5 / 16 / math.sqrt(math.pi))


def dataclass_replace(obj, **kw):
    import dataclasses

    return dataclasses.replace(obj, **kw)


def check_plot_script():
    png = ctx.work / "vacf.png"
    r = subprocess.run([sys.executable, str(REPO / "python/scripts/plot_vacf.py"), str(path()), "--mass", "64",
                        "--radius", "1", "--rho", "1", "--nu", "1", "--integral", "-o", str(png)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert png.is_file() and png.stat().st_size > 1000, png
    assert "noise_probe.mean" in r.stdout, r.stdout


def main() -> int:
    ctx.binary = Path(sys.argv[1])
    ctx.work = Path(sys.argv[2])
    shutil.rmtree(ctx.work, ignore_errors=True)
    ctx.work.mkdir(parents=True)
    ctx.out = ctx.work / "out"
    deck = ctx.work / "vacf.toml"
    deck.write_text(deck_text(ctx.out))
    run = subprocess.run([str(ctx.binary), "run", str(deck)], capture_output=True, text=True)
    if run.returncode != 0:
        print(f"test_vacf: the driver failed ({run.returncode}): {run.stderr}")
        print("0 passed, 1 failed")
        return 1
    passed = failed = 0
    for check in (check_reads_the_exact_white_noise_correlation, check_theories, check_plot_script):
        try:
            check()
            passed += 1
        except Exception:  # noqa: BLE001 - report every failure
            failed += 1
            print(f"FAIL {check.__name__}")
            traceback.print_exc()
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
