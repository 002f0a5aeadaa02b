#!/usr/bin/env python3
"""Plot a particle gas at equilibrium against kinetic theory, from its snapshots.

    fluctus run examples/dsmc_equilibrium.toml --set particles.snapshots=true \\
        --set output.every=20 --set run.steps=2000
    python/scripts/plot_particle_equilibrium.py out/dsmc_equilibrium --min-step 200 \\
        -o docs/figures/dsmc_equilibrium.png

Reads every particle snapshot (<name>_particles_<step>.h5) of the run at or
after --min-step and draws
  * the velocity components, pooled, in units of sqrt(k_B T_s/m) about the
    snapshot's mean velocity, against the unit normal: T_s is the snapshot's
    kinetic temperature (walls exchange energy with the gas, so the whole
    distribution breathes with the gas's total energy, coherently over many
    snapshots: that is a test of T, printed against the deck's, not of the
    distribution's shape);
  * the speeds against Maxwell's distribution 4 pi c^2 exp(-c^2/2)/(2 pi)^(3/2);
  * the number of particles per particle cell (the grid's cells times
    particles.refinement) against the binomial of N particles in M equal cells
    (variance N/M (1 - 1/M): Poisson but for the fixed total).
For each it prints chi^2 over the bins expected to hold at least 5 counts,
its degrees of freedom and the p-value (Wilson-Hilferty), treating the
snapshots as independent: choose snapshots a few collision times apart.
Runs from the source tree as it is (it finds ../fluctus); needs no display.
"""
import argparse
import math
import os
import sys

import numpy as np

try:
    import fluctus
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import fluctus


def chi2_test(observed, expected):
    """(chi^2, dof, p) over the bins with expected >= 5; p from the Wilson-Hilferty cube root."""
    keep = expected >= 5.0
    o, e = observed[keep], expected[keep]
    chi2 = float(((o - e) ** 2 / e).sum())
    dof = int(keep.sum()) - 1
    z = ((chi2 / dof) ** (1.0 / 3.0) - (1.0 - 2.0 / (9.0 * dof))) / math.sqrt(2.0 / (9.0 * dof))
    return chi2, dof, 0.5 * math.erfc(z / math.sqrt(2.0))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--min-step", type=int, default=0, help="use snapshots from this step on")
    ap.add_argument("-o", "--output", default="particle_equilibrium.png")
    args = ap.parse_args(argv)

    run = fluctus.open_run(args.run_dir)
    files = [p for s, p in zip(run.particle_steps, run.particle_files) if s >= args.min_step]
    if not files:
        sys.exit(f"{args.run_dir}: no particle snapshots at or after step {args.min_step} "
                 "(run with --set particles.snapshots=true)")
    deck = run.read_deck().values
    grid, part = deck["grid"], deck["particles"]
    refinement = part.get("refinement", [1, 1, 1])
    ncell = [int(n) * int(r) for n, r in zip(grid["cells"], refinement)]
    length = [float(x) for x in grid["length"]]
    origin = [float(x) for x in grid.get("origin", [0.0, 0.0, 0.0])]

    comps, speeds, counts, temps = [], [], [], []
    for path in files:
        col, meta = fluctus.read_particles(path)
        v = np.stack([col["vx"], col["vy"], col["vz"]])
        v -= v.mean(axis=1, keepdims=True)
        kT = float(meta["mass"]) * float((v * v).sum()) / (3.0 * v.shape[1])
        temps.append(kT)
        c = v / math.sqrt(kT / float(meta["mass"]))
        comps.append(c.ravel())
        speeds.append(np.sqrt((c * c).sum(axis=0)))
        idx = [np.clip(((col[a] - origin[d]) / length[d] * ncell[d]).astype(int), 0, ncell[d] - 1)
               for d, a in enumerate("xyz")]
        flat = (idx[2] * ncell[1] + idx[1]) * ncell[0] + idx[0]
        counts.append(np.bincount(flat, minlength=ncell[0] * ncell[1] * ncell[2]))
    comps, speeds, counts = np.concatenate(comps), np.concatenate(speeds), np.concatenate(counts)
    n_particles = len(speeds) // len(files)
    m_cells = ncell[0] * ncell[1] * ncell[2]

    # Velocity components against the unit normal.
    edges = np.linspace(-4.5, 4.5, 46)
    obs_c, _ = np.histogram(comps, bins=edges)
    cdf = np.array([0.5 * math.erfc(-x / math.sqrt(2.0)) for x in edges])
    exp_c = len(comps) * np.diff(cdf)
    chi_c = chi2_test(obs_c, exp_c)
    # Speeds against Maxwell: P(c < x) = erf(x/sqrt2) - sqrt(2/pi) x exp(-x^2/2).
    sedges = np.linspace(0.0, 5.0, 41)
    obs_s, _ = np.histogram(speeds, bins=sedges)
    scdf = np.array([math.erf(x / math.sqrt(2.0)) - math.sqrt(2.0 / math.pi) * x * math.exp(-0.5 * x * x)
                     for x in sedges])
    exp_s = len(speeds) * np.diff(scdf)
    chi_s = chi2_test(obs_s, exp_s)
    # Cell counts against the binomial B(N, 1/M).
    kmax = int(counts.max()) + 1
    obs_n = np.bincount(counts, minlength=kmax + 1)[: kmax + 1].astype(float)
    k = np.arange(kmax + 1)
    p = 1.0 / m_cells
    log_pmf = np.array([math.lgamma(n_particles + 1) - math.lgamma(j + 1) - math.lgamma(n_particles - j + 1)
                        for j in k]) + k * math.log(p) + (n_particles - k) * math.log1p(-p)
    exp_n = len(counts) * np.exp(log_pmf)
    chi_n = chi2_test(obs_n, exp_n)
    mean, var = counts.mean(), counts.var()

    print(f"{len(files)} snapshots from step {args.min_step}, {n_particles} particles, {m_cells} particle cells")
    temps = np.array(temps)
    print(f"kinetic k_B T over the snapshots: {temps.mean():.5f} (deck {float(part['temperature']):g}), "
          f"standard deviation {temps.std(ddof=1):.5f} (canonical sqrt(2/(3N)) = {math.sqrt(2 / (3 * n_particles)):.5f})")
    print(f"velocity components: chi2 {chi_c[0]:.1f} / {chi_c[1]} dof, p = {chi_c[2]:.3f}")
    print(f"speeds: mean {speeds.mean():.5f} ({math.sqrt(8 / math.pi):.5f}), chi2 {chi_s[0]:.1f} / {chi_s[1]} dof, "
          f"p = {chi_s[2]:.3f}")
    print(f"cell counts: mean {mean:.4f}, variance/mean {var / mean:.4f} ({1 - p:.4f}), "
          f"chi2 {chi_n[0]:.1f} / {chi_n[1]} dof, p = {chi_n[2]:.3f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, e, o, x, title, chi in (
        (axes[0], edges, obs_c, exp_c, "velocity components (v - mean)/sqrt(k_BT_s/m)", chi_c),
        (axes[1], sedges, obs_s, exp_s, "speed |v - mean|/sqrt(k_BT_s/m)", chi_s),
    ):
        w = np.diff(e)
        centre = 0.5 * (e[1:] + e[:-1])
        norm = o.sum() * w
        ax.semilogy(centre, x / norm, "-", color="k", lw=1, label="theory")
        ax.semilogy(centre, np.where(o > 0, o / norm, np.nan), "o", ms=3, label="particles")
        ax.set_xlabel(title)
        ax.set_ylabel("probability density")
        ax.set_title(f"chi2 {chi[0]:.0f}/{chi[1]} dof, p = {chi[2]:.2f}", fontsize=9)
        ax.legend(fontsize=8)
    axes[2].semilogy(k, exp_n / len(counts), "-", color="k", lw=1, label=f"binomial B(N, 1/M), N/M = {n_particles / m_cells:g}")
    axes[2].semilogy(k, np.where(obs_n > 0, obs_n / len(counts), np.nan), "o", ms=3, label="particles")
    axes[2].set_xlabel("particles per cell")
    axes[2].set_ylabel("fraction of cells")
    axes[2].set_title(f"var/mean {var / mean:.3f} ({1 - p:.3f}); chi2 {chi_n[0]:.0f}/{chi_n[1]}, p = {chi_n[2]:.2f}",
                      fontsize=9)
    axes[2].legend(fontsize=8)
    fig.suptitle(f"{run.name}: {len(files)} snapshots of {n_particles} particles", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
