#!/usr/bin/env python3
"""End-to-end test of the fluctus Python package (python/fluctus).

    test_reader.py FLUCTUS_BINARY WORK_DIR

Writes a small noise-probe deck into WORK_DIR, runs it through the driver (one
rank, no mpirun), then reads every kind of file it wrote with the package and
checks them against the deck and against the exact statistics of the noise
probe; and a small particle deck with snapshots, read back by read_particles
and listed by open_run. Plain Python (no pytest): prints each failure and "N passed, M failed"
last, and exits non-zero on any failure. PYTHONPATH must reach python/ (CTest
sets it); MPLBACKEND=Agg is not needed but harmless.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import traceback
from pathlib import Path

try:
    import h5py
    import numpy as np

    import fluctus
except ImportError as e:
    print(f"test_reader: cannot import {e.name} with {sys.executable} (run scripts/setup, "
          f"or pip install numpy h5py matplotlib; PYTHONPATH={os.environ.get('PYTHONPATH', '')!r})")
    print("0 passed, 1 failed")
    sys.exit(1)

REPO = Path(__file__).resolve().parents[2]

# The deck. A non-cubic grid (nx, ny, nz) = (18, 16, 14), N = 4032 cells (about
# 16^3), with unequal spacings and a non-zero origin, so that any mix-up of the
# (z, y, x) order shows in the shape, the spacing or the offset.
CELLS = [18, 16, 14]               # x, y, z
LENGTH = [36.0, 8.0, 14.0]         # spacing 2, 0.5, 1
ORIGIN = [1.0, -2.0, 0.5]
STEPS, DT, SEED = 8, 0.01, 4242
OUTPUT_EVERY, DIAGNOSTICS_EVERY = 1, 3
CHECKPOINT_EVERY, KEEP_CHECKPOINTS = 2, 2
NAME = "probe"


def deck_text(out_dir: Path) -> str:
    return f"""# written by tests/python/test_reader.py
[run]
name = "{NAME}"
steps = {STEPS}
dt = {DT}
seed = {SEED}

[grid]
cells = {CELLS}
length = {LENGTH}
origin = {ORIGIN}
periodic = [true, true, true]

[output]
dir = "{out_dir}"
every = {OUTPUT_EVERY}
checkpoint_every = {CHECKPOINT_EVERY}
keep_checkpoints = {KEEP_CHECKPOINTS}
diagnostics_every = {DIAGNOSTICS_EVERY}

[log]
progress_every = 0

[noise_probe]
amplitude = 1.0
passes = 1
"""


class Ctx:
    """What every check needs: the paths and the deck as written."""

    binary: Path
    work: Path
    out: Path
    deck_path: Path
    deck: dict


ctx = Ctx()


def expected_series_steps() -> list[int]:
    # A row at the start, every diagnostics_every steps, and at the final step.
    return sorted(set(range(0, STEPS + 1, DIAGNOSTICS_EVERY)) | {STEPS})


def shape_zyx() -> tuple[int, int, int]:
    return (CELLS[2], CELLS[1], CELLS[0])


def close(a, b, tol=1e-12) -> bool:
    return bool(np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=tol, atol=tol))


def expect_raises(exc_type, fn, *must_contain: str):
    """Calls fn, asserts it raises exc_type with every string of must_contain in the message."""
    try:
        fn()
    except exc_type as e:
        msg = str(e)
        for s in must_contain:
            assert s in msg, f"{exc_type.__name__} message {msg!r} lacks {s!r}"
        return e
    raise AssertionError(f"expected {exc_type.__name__}, nothing raised")


# --------------------------------------------------------------------------
# Checks


def check_run_listing():
    run = fluctus.open_run(ctx.out)
    assert run.name == NAME, run.name
    assert run.steps == list(range(0, STEPS + 1, OUTPUT_EVERY)), run.steps
    assert [p.name for p in run.field_files] == [f"{NAME}_{s:08d}.h5" for s in run.steps]
    assert run.diagnostics is not None and run.diagnostics.name == f"{NAME}_diagnostics.h5", run.diagnostics
    # Checkpoints at 2, 4, 6, 8; the rotation keeps the newest two.
    assert run.checkpoint_steps == [6, 8], run.checkpoint_steps
    assert [p.name for p in run.checkpoints] == ["checkpoint_00000006.h5", "checkpoint_00000008.h5"]
    assert run.faults == []
    assert run.field_file() == run.field_files[-1]
    assert run.field_file(3).name == f"{NAME}_00000003.h5"
    expect_raises(fluctus.MissingDataError, lambda: run.field_file(99), "step 99")
    # XDMF sidecars sit beside the field files.
    for p in run.field_files:
        assert p.with_suffix(".xmf").is_file(), p


def check_field_shape_and_metadata():
    run = fluctus.open_run(ctx.out)
    spacing_zyx = [LENGTH[2] / CELLS[2], LENGTH[1] / CELLS[1], LENGTH[0] / CELLS[0]]
    for step, path in zip(run.steps, run.field_files):
        assert fluctus.steps(path) == [step]
        assert fluctus.fields(path) == ["noise", "noise_mean", "noise_var"], fluctus.fields(path)
        data, meta = fluctus.read_field(path, "noise")
        assert isinstance(data, np.ndarray) and data.dtype == np.float64
        assert data.shape == shape_zyx(), (data.shape, shape_zyx())
        assert close(meta["gridSpacing"], spacing_zyx), meta["gridSpacing"]
        assert close(meta["gridGlobalOffset"], ORIGIN[::-1]), meta["gridGlobalOffset"]
        assert close(meta["position"], [0.5, 0.5, 0.5]), meta["position"]
        assert meta["unitSI"] == 1.0 and close(meta["unitDimension"], np.zeros(7))
        assert meta["axisLabels"] == ["z", "y", "x"] and meta["dataOrder"] == "C"
        assert close(meta["time"], step * DT) and close(meta["dt"], DT), (meta["time"], meta["dt"])
        assert meta["step"] == step and meta["name"] == "noise"
        assert isinstance(meta["geometry"], str)
        # Cell centres along x start half a cell in from the origin.
        z, y, x = fluctus.coordinates(data.shape, meta)
        assert close([z[0], y[0], x[0]], [ORIGIN[2] + 0.5, ORIGIN[1] + 0.25, ORIGIN[0] + 1.0])
        assert close(x[-1], ORIGIN[0] + LENGTH[0] - 1.0)
        # The same through the Run and with an explicit step; an open h5py file works too.
        d2, _ = run.read_field("noise", step)
        with h5py.File(path, "r") as f:
            d3, _ = fluctus.read_field(f, "noise", step=step)
        assert np.array_equal(data, d2) and np.array_equal(data, d3)
    # Step 0 is the state before the first step: the noise is drawn by advance().
    d0, _ = run.read_field("noise", 0)
    assert np.all(d0 == 0.0)
    d1, _ = run.read_field("noise", 1)
    assert np.all(d1 != 0.0)


def check_deck_round_trip():
    run = fluctus.open_run(ctx.out)
    values, text = fluctus.read_deck(run.field_files[-1])
    assert isinstance(text, str) and tomllib.loads(text) == values
    for section, entries in ctx.deck.items():
        assert section in values, f"stored deck lacks [{section}]"
        for key, v in entries.items():
            assert values[section][key] == v, f"{section}.{key}: stored {values[section][key]!r}, deck {v!r}"
    # Every file holds the same resolved deck; the checkpoint also under /checkpoint.
    for p in [run.diagnostics, run.field_files[0], *run.checkpoints]:
        assert fluctus.read_deck(p) == (values, text), p
    assert fluctus.read_attributes(run.checkpoints[-1], "/checkpoint")["deck"] == text
    assert run.read_deck().values == values


def check_root_attributes():
    run = fluctus.open_run(ctx.out)
    for p in [run.field_files[-1], run.diagnostics, run.checkpoints[-1]]:
        a = fluctus.read_attributes(p)
        assert a["software"] == "fluctus", a["software"]
        assert a["seed"] == SEED and isinstance(a["seed"], int), a["seed"]
        assert a["ranks"] == 1 and isinstance(a["ranks"], int), a["ranks"]
        assert a["deckSource"] == str(ctx.deck_path), a["deckSource"]
        assert isinstance(a["softwareVersion"], str)
        assert a["unitSystem"] == "reduced" and a["lengthUnitSI"] == 1.0
        assert not any(isinstance(v, bytes) for v in a.values())
    f = fluctus.read_attributes(run.field_files[-1])
    assert f["openPMD"] == "1.1.0" and f["iterationEncoding"] == "fileBased"
    assert f["iterationFormat"] == f"{NAME}_%T.h5", f["iterationFormat"]
    c = fluctus.read_attributes(run.checkpoints[-1], "/checkpoint")
    assert c["format"] == "fluctus-checkpoint" and c["step"] == 8 and close(c["time"], 8 * DT)
    assert c["seed"] == SEED and c["ranks"] == 1


def check_series():
    run = fluctus.open_run(ctx.out)
    s = fluctus.read_series(run.diagnostics)
    assert list(s)[:2] == ["step", "time"], list(s)
    assert {"noise_probe.mean", "noise_probe.variance"} <= set(s), list(s)
    expected = expected_series_steps()
    assert s["step"].dtype == np.int64 and s["step"].tolist() == expected, s["step"]
    for name, col in s.items():
        assert col.shape == (len(expected),), (name, col.shape)
    assert close(s["time"], np.array(expected) * DT)
    assert run.read_series().keys() == s.keys()
    # The observables are the spatial mean and variance of the field written at
    # the same step (every step has a field file here).
    for i, step in enumerate(expected):
        f, _ = run.read_field("noise", step)
        assert close(s["noise_probe.mean"][i], f.mean(), 1e-10), (step, s["noise_probe.mean"][i], f.mean())
        assert close(s["noise_probe.variance"][i], np.mean(f**2) - f.mean() ** 2, 1e-10), step
    # A checkpoint's series holds the rows up to its step that a run continued
    # from it must keep: the regular rows (the extra final-step row comes after).
    for step, path in zip(run.checkpoint_steps, run.checkpoints):
        c = fluctus.read_series(path)
        n = len(c["step"])
        assert c.keys() == s.keys()
        for name in s:
            assert np.array_equal(c[name], s[name][:n]), (path, name)
        regular = [k for k in range(0, step + 1, DIAGNOSTICS_EVERY)]
        assert set(regular) <= set(c["step"].tolist()) and c["step"][-1] <= step, (path, c["step"])


def exact_noise_statistics(shape):
    """Per-cell variance of unit white noise after one (2D+1)-point average in a
    periodic box, and the sum over lags r of rho(r)^2 (rho the correlation), from
    the kernel's autocorrelation computed on the grid itself."""
    k = np.zeros(shape)
    k[0, 0, 0] = 1.0
    for axis in range(3):
        for sgn in (1, -1):
            idx = [0, 0, 0]
            idx[axis] = sgn
            k[tuple(idx)] = 1.0
    k /= k.sum()  # 1/7 each
    c = np.real(np.fft.ifftn(np.abs(np.fft.fftn(k)) ** 2))  # C(r) = sum_s w_s w_{s+r}
    var = c[0, 0, 0]
    rho2 = float(np.sum((c / var) ** 2))
    return var, rho2


def check_noise_variance():
    """mean(noise^2) over 8 independent steps of 4032 cells vs the exact 1/7.

    For a Gaussian field Cov(f_i^2, f_j^2) = 2 C_ij^2, so the sample mean of f^2
    over N cells has variance 2 var^2 S / N with S = sum_r rho(r)^2 = 1 + 6 (2/7)^2
    (face neighbours) + 12 (2/7)^2 (edge diagonals) + 6 (1/7)^2 (two apart) = 127/49.
    Steps draw independent noise (keyed by step), so M steps divide it by M.
    """
    run = fluctus.open_run(ctx.out)
    var, rho2 = exact_noise_statistics(shape_zyx())
    assert abs(var - 1.0 / 7.0) < 1e-14, var
    assert abs(rho2 - 127.0 / 49.0) < 1e-12, rho2
    draws = [run.read_field("noise", s)[0] for s in run.steps if s >= 1]
    n_cells, m = draws[0].size, len(draws)
    per_step = np.array([np.mean(d**2) for d in draws])
    sigma_step = var * np.sqrt(2.0 * rho2 / n_cells)
    sigma = sigma_step / np.sqrt(m)
    est = per_step.mean()
    z = (est - var) / sigma
    print(f"  noise variance: mean(noise^2) = {est:.6f} over {m} steps x {n_cells} cells, exact 1/7 = {var:.6f}, "
          f"sigma = {sigma:.6f} (per step {sigma_step:.6f}, measured spread {per_step.std(ddof=1):.6f}), z = {z:+.2f}")
    assert abs(z) < 4.0, f"mean(noise^2) = {est} is {z:+.2f} sigma from 1/7"
    # sigma is honest: the spread of the per-step values matches it (usually
    # true: 7 degrees of freedom put the ratio in [0.3, 2] with p > 0.999).
    ratio = per_step.std(ddof=1) / sigma_step
    assert 0.3 < ratio < 2.0, f"per-step spread / predicted sigma = {ratio}"
    # The running per-cell statistics of the last file are those of the draws.
    stack = np.stack(draws)
    mean_field, _ = run.read_field("noise_mean", STEPS)
    var_field, _ = run.read_field("noise_var", STEPS)
    assert close(mean_field, stack.mean(axis=0), 1e-10)
    assert close(var_field, stack.var(axis=0, ddof=1), 1e-10)


def check_plot():
    from matplotlib.figure import Figure

    run = fluctus.open_run(ctx.out)
    s = fluctus.read_series(run.diagnostics)
    png = ctx.work / "variance.png"
    fig = fluctus.plot_series(s, ["noise_probe.variance"], reference={"noise_probe.variance": 1 / 7}, min_step=1,
                              title="noise probe")
    assert isinstance(fig, Figure)
    fig.savefig(png)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, len(data)
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("time") and len(ax.lines) == 2  # data and the exact line
    assert close(ax.lines[0].get_xdata(), s["time"][1:])
    # Into a given Axes, all observables, and from a path.
    own = Figure()
    a = own.add_subplot()
    assert fluctus.plot_series(str(run.diagnostics), ax=a) is own and len(a.lines) == 2
    assert len(fluctus.plot_series(s, separate=True).axes) == 2
    expect_raises(fluctus.MissingDataError, lambda: fluctus.plot_series(s, "nope"), "nope", "noise_probe.variance")
    # The command-line script.
    out = ctx.work / "series.png"
    r = subprocess.run([sys.executable, str(REPO / "python/scripts/plot_series.py"), str(run.diagnostics),
                        "--column", "noise_probe.variance", "--column", "noise_probe.mean",
                        "--reference", "noise_probe.variance=1/7", "--separate", "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
    r = subprocess.run([sys.executable, str(REPO / "python/scripts/plot_series.py"), str(run.diagnostics),
                        "--column", "nope", "-o", str(ctx.work / "nope.png")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "no column 'nope'" in r.stderr, (r.returncode, r.stderr)


def check_errors():
    run = fluctus.open_run(ctx.out)
    field = run.field_files[-1]
    text = ctx.work / "not_hdf5.h5"
    text.write_text("hello\n")
    e = expect_raises(fluctus.NotFluctusFileError, lambda: fluctus.read_attributes(text), str(text), "not an HDF5 file")
    assert e.path == str(text)
    foreign = ctx.work / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["software"] = "someone-else"
        f.create_dataset("diagnostics/step", data=[0.0])
    for fn in (fluctus.read_series, fluctus.read_deck, fluctus.read_attributes, fluctus.steps):
        expect_raises(fluctus.NotFluctusFileError, lambda: fn(foreign), str(foreign), "not a fluctus file",
                      "someone-else")
    bare = ctx.work / "bare.h5"
    with h5py.File(bare, "w") as f:
        f.attrs["software"] = "fluctus"
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_deck(bare), str(bare), "'deck'")
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_series(bare), str(bare), "/diagnostics")
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_field(bare, "noise"), str(bare), "/data")
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_field(field, "nope"), str(field), "'nope'",
                  "noise_var")
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_field(field, "noise", step=3), str(field),
                  "iteration 3")
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_series(field), str(field), "diagnostics")
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_attributes(field, "/nope"), "'/nope'")
    expect_raises(FileNotFoundError, lambda: fluctus.read_field(ctx.work / "missing.h5", "noise"), "missing.h5")
    expect_raises(fluctus.NotFluctusFileError, lambda: fluctus.read_field(ctx.out, "noise"), "directory")
    empty = ctx.work / "empty_dir"
    empty.mkdir(exist_ok=True)
    expect_raises(fluctus.NotFluctusFileError, lambda: fluctus.open_run(empty), str(empty), "no fluctus output")
    expect_raises(FileNotFoundError, lambda: fluctus.open_run(ctx.work / "nowhere"), "nowhere")
    # A series whose columns disagree in length is refused.
    broken = ctx.work / "broken_series.h5"
    shutil.copy(run.diagnostics, broken)
    with h5py.File(broken, "a") as f:
        del f["diagnostics/time"]
        f["diagnostics/time"] = [0.0]
    expect_raises(fluctus.FluctusError, lambda: fluctus.read_series(broken), str(broken), "disagree in length")
    # All of them are FluctusError, and the missing ones are LookupErrors too.
    assert issubclass(fluctus.MissingDataError, fluctus.FluctusError)
    assert issubclass(fluctus.MissingDataError, LookupError)
    assert issubclass(fluctus.NotFluctusFileError, fluctus.FluctusError)


PARTICLE_DECK = """
[run]
name = "gas"
steps = 10
dt = 0.0
seed = 5

[grid]
cells = [4, 4, 2]
length = [4.0, 4.0, 2.0]
periodic = [true, true, true]

[output]
dir = "{out}"
every = 5
checkpoint_every = 0
diagnostics_every = 5

[particles]
collision_model = "dsmc"
density = 0.1125395395196383
particles_per_cell = 5
temperature = 1.0
dt_over_tau = 0.2
snapshots = true
"""


def check_particle_snapshots():
    """A particle run with snapshots: open_run lists them apart from the field
    files (one run, not two), and read_particles gives every particle."""
    work = ctx.work / "particles"
    work.mkdir(exist_ok=True)
    out = work / "out"
    deck = work / "gas.toml"
    deck.write_text(PARTICLE_DECK.format(out=out))
    r = subprocess.run([str(ctx.binary), "run", str(deck)], cwd=work, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"driver exited {r.returncode}:\n{r.stdout}\n{r.stderr}"
    run = fluctus.open_run(out)
    assert run.name == "gas", run.name
    assert run.steps == [0, 5, 10] and run.particle_steps == [0, 5, 10], (run.steps, run.particle_steps)
    assert all(p.name == f"gas_particles_{s:08d}.h5" for s, p in zip(run.particle_steps, run.particle_files))
    count = fluctus.read_series(run.diagnostics)["particles.count"]
    for step, path in zip(run.particle_steps, run.particle_files):
        col, meta = fluctus.read_particles(path)
        n = len(col["x"])
        assert n == 160 and int(count[run.particle_steps.index(step)]) == n, (n, count)
        assert meta["step"] == step and meta["mass"] == 1.0 and list(meta["rankCounts"]) == [n], meta
        for axis, length in zip("xyz", (4.0, 4.0, 2.0)):
            assert (col[axis] >= 0).all() and (col[axis] < length).all(), axis
        assert len(np.unique(col["id"])) == n
        assert np.isfinite(col["vx"]).all() and (col["species"] == 0).all()
    expect_raises(fluctus.MissingDataError, lambda: fluctus.read_particles(run.field_files[0]),
                  str(run.field_files[0]), "no particle group")


CHECKS = [
    check_run_listing,
    check_field_shape_and_metadata,
    check_deck_round_trip,
    check_root_attributes,
    check_series,
    check_noise_variance,
    check_plot,
    check_errors,
    check_particle_snapshots,
]


def run_driver() -> None:
    if ctx.work.exists():
        shutil.rmtree(ctx.work)
    ctx.work.mkdir(parents=True)
    ctx.out = ctx.work / "out"
    ctx.deck_path = ctx.work / "probe.toml"
    text = deck_text(ctx.out)
    ctx.deck_path.write_text(text)
    ctx.deck = tomllib.loads(text)
    r = subprocess.run([str(ctx.binary), "run", str(ctx.deck_path)], cwd=ctx.work, capture_output=True, text=True,
                       timeout=60)
    if r.returncode != 0:
        raise RuntimeError(f"driver exited {r.returncode}:\n{r.stdout}\n{r.stderr}")


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(f"usage: {argv[0]} FLUCTUS_BINARY WORK_DIR", file=sys.stderr)
        return 2
    ctx.binary = Path(argv[1]).resolve()
    ctx.work = Path(argv[2]).resolve()
    try:
        run_driver()
    except Exception:
        traceback.print_exc()
        print("0 passed, 1 failed")
        return 1
    passed = failed = 0
    for check in CHECKS:
        try:
            check()
        except Exception:
            failed += 1
            print(f"FAILED {check.__name__}")
            traceback.print_exc()
        else:
            passed += 1
            print(f"ok     {check.__name__}")
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
