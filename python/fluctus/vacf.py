"""Time correlations of a fluctus ``<name>_correlator.h5`` file (the
``[correlator]`` component) and the theories of a Brownian bead's velocity
autocorrelation function (VACF) in a gas, docs/theory.md "Time correlations".

    import fluctus.vacf as vacf
    c = vacf.read_correlator("out/bead/bead_correlator.h5")   # the only series
    th = vacf.BeadTheory.from_file("out/bead/bead_correlator.h5", mass=50, radius=2)
    fig = vacf.plot_vacf(c, th)

The theories (all for C(t) = d⁻¹ Σᵢ ⟨Vᵢ(t₀) Vᵢ(t₀ + t)⟩ of a bead of mass M and
radius a in a fluid of mass density ρ, kinematic viscosity ν, at k_BT):

- C(0) = k_BT/M (equipartition);
- after the sonic time a/c, the plateau k_BT/(M + M_f/2), M_f = (4/3)π a³ ρ
  (the added mass of the displaced fluid);
- the long-time tail k_BT/(12 ρ (π ν t)^{3/2}), and in a periodic box of side
  L its transverse-mode sum (2 k_BT/(3 ρ L³)) Σ_{k≠0} e^{−ν k² t}, k = 2πn/L;
- in the free-molecular (Knudsen) regime, the exponential decay
  C(0) e^{−γ t/M} with Epstein's specular-sphere friction
  γ = (4π/3) a² n m v̄, v̄ = √(8 k_BT/(π m)) (a piston of area A with gas on
  both sides: γ = 2 A n m v̄);
- the diffusion coefficient ∫₀^∞ C dt = k_BT/(4π η a) (slip), less
  ξ k_BT/(6π η L) in a periodic box, ξ = 2.837297.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from .reader import MissingDataError, _decode, _filename, _open, read_deck

GROUP = "/correlator"
XI_PERIODIC = 2.837297  # Hasimoto's finite-box constant of the Stokes drag


@dataclasses.dataclass
class Correlation:
    """One series of a correlator file (arrays per lag, attributes as plain values)."""

    name: str
    observables: list[str]
    lag: np.ndarray  # samples
    time: np.ndarray
    c: np.ndarray
    error: np.ndarray
    count: np.ndarray
    msd: np.ndarray
    msd_error: np.ndarray
    integral: np.ndarray
    integral_error: np.ndarray
    block_correlation: np.ndarray
    attrs: dict[str, Any]


def series_names(source: Any) -> list[str]:
    """The series of a correlator file (the deck's ``correlator.series`` entries)."""
    with _open(source) as f:
        if GROUP not in f:
            raise MissingDataError(_filename(f), f"no group {GROUP!r}: not a correlator file")
        return sorted(f[GROUP].keys())


def read_correlator(source: Any, series: str | None = None) -> Correlation:
    """Series ``series`` of a correlator file (default: the only one)."""
    with _open(source) as f:
        path = _filename(f)
        if GROUP not in f:
            raise MissingDataError(path, f"no group {GROUP!r}: not a correlator file")
        names = sorted(f[GROUP].keys())
        if series is None:
            if len(names) != 1:
                raise MissingDataError(path, f"several series {names}: name one")
            series = names[0]
        if series not in names:
            raise MissingDataError(path, f"no series {series!r} (the file has {names})")
        g = f[GROUP][series]
        attrs = {k: _decode(v) for k, v in g.attrs.items()}
        data = {k: np.asarray(g[k][()]) for k in ("lag", "time", "correlation", "correlation_error", "count", "msd",
                                                   "msd_error", "integral", "integral_error", "block_correlation")}
    obs = attrs.get("observables", [series])
    return Correlation(series, list(obs) if isinstance(obs, list) else [obs], data["lag"], data["time"],
                       data["correlation"], data["correlation_error"], data["count"], data["msd"], data["msd_error"],
                       data["integral"], data["integral_error"], data["block_correlation"], attrs)


def hard_sphere_viscosity(mass: float, diameter: float, kT: float) -> float:
    """η = 1.016 (5/(16 d²)) √(m k_BT/π), the dilute hard-sphere gas (first Sonine correction)."""
    return 1.016 * 5.0 / (16.0 * diameter * diameter) * math.sqrt(mass * kT / math.pi)


@dataclasses.dataclass
class BeadTheory:
    """The parameters of the theories; None leaves out the curves that need it."""

    kT: float = 1.0
    M: float | None = None  # bead (or piston) mass
    radius: float | None = None  # bead radius a
    rho: float | None = None  # fluid mass density
    m: float = 1.0  # fluid particle mass
    nu: float | None = None  # kinematic viscosity η/ρ
    box: float | None = None  # side L of a cubic periodic box
    area: float | None = None  # piston area A (instead of a bead)

    @classmethod
    def from_file(cls, source: Any, **override: Any) -> "BeadTheory":
        """kT, ρ, m, ν (hard spheres) and a cubic box from the file's deck
        ([particles], [grid]); the series attributes M, radius, area if a
        component wrote them; then ``override`` (None values are ignored)."""
        t = cls()
        try:
            deck = read_deck(source).values
        except (MissingDataError, OSError):
            deck = {}
        p = deck.get("particles")
        if p is not None:
            t.kT = float(p.get("temperature", 1.0))
            t.rho = float(p.get("density", 1.0))
            t.m = float(p.get("mass", 1.0))
            t.nu = hard_sphere_viscosity(t.m, float(p.get("diameter", 1.0)), t.kT) / t.rho
        length = deck.get("grid", {}).get("length")
        if length is not None and len(set(length)) == 1:
            t.box = float(length[0])
        for k, v in override.items():
            if v is not None:
                setattr(t, k, v)
        return t

    @property
    def c0(self) -> float | None:
        return None if self.M is None else self.kT / self.M

    @property
    def fluid_mass(self) -> float | None:
        """M_f = (4/3)π a³ ρ."""
        if self.radius is None or self.rho is None:
            return None
        return 4.0 / 3.0 * math.pi * self.radius**3 * self.rho

    @property
    def plateau(self) -> float | None:
        """k_BT/(M + M_f/2)."""
        if self.M is None or self.fluid_mass is None:
            return None
        return self.kT / (self.M + 0.5 * self.fluid_mass)

    def tail(self, t: np.ndarray) -> np.ndarray | None:
        """k_BT/(12 ρ (π ν t)^{3/2})."""
        if self.rho is None or self.nu is None:
            return None
        return self.kT / (12.0 * self.rho * (math.pi * self.nu * np.asarray(t, dtype=float)) ** 1.5)

    def box_tail(self, t: np.ndarray) -> np.ndarray | None:
        """(2 k_BT/(3 ρ L³)) Σ_{k≠0} e^{−ν k² t}, k = 2πn/L (the sum factorises over x, y, z)."""
        if self.rho is None or self.nu is None or self.box is None:
            return None
        t = np.asarray(t, dtype=float)
        alpha = self.nu * (2 * math.pi / self.box) ** 2 * t
        n_max = int(math.ceil(math.sqrt(40.0 / max(float(np.min(alpha[alpha > 0])), 1e-12)))) if np.any(alpha > 0) else 1
        n = np.arange(1, n_max + 1, dtype=float)
        r = 2.0 * np.exp(-np.outer(alpha, n * n)).sum(axis=1)  # Σ_n e^{−α n²} = 1 + r
        # (1 + r)³ − 1 without cancelling at late times (r → 0).
        return 2.0 * self.kT / (3.0 * self.rho * self.box**3) * (3 * r + 3 * r * r + r**3)

    @property
    def mean_speed(self) -> float:
        """v̄ = √(8 k_BT/(π m))."""
        return math.sqrt(8.0 * self.kT / (math.pi * self.m))

    @property
    def gamma(self) -> float | None:
        """Epstein's free-molecular friction: (4π/3) a² n m v̄ (bead) or 2 A n m v̄ (piston)."""
        if self.rho is None:
            return None
        nm = self.rho  # n m
        if self.area is not None:
            return 2.0 * self.area * nm * self.mean_speed
        if self.radius is None:
            return None
        return 4.0 * math.pi / 3.0 * self.radius**2 * nm * self.mean_speed

    def epstein(self, t: np.ndarray) -> np.ndarray | None:
        """C(0) e^{−γ t/M}."""
        if self.c0 is None or self.gamma is None:
            return None
        return self.c0 * np.exp(-self.gamma * np.asarray(t, dtype=float) / self.M)

    @property
    def diffusion(self) -> float | None:
        """Slip Stokes–Einstein k_BT/(4π η a), less ξ k_BT/(6π η L) in a periodic box."""
        if self.rho is None or self.nu is None or self.radius is None:
            return None
        eta = self.rho * self.nu
        d = self.kT / (4 * math.pi * eta * self.radius)
        if self.box is not None:
            d -= XI_PERIODIC * self.kT / (6 * math.pi * eta * self.box)
        return d


def plot_vacf(c: Correlation, theory: BeadTheory | None = None, *, integral: bool = False,
              figsize: tuple[float, float] | None = None) -> Any:
    """C(t)/C(0) on log-log axes (positive values, 1σ error bars) with the
    theories ``theory`` allows; with ``integral``, a second panel of ∫₀ᵗ C dt
    against the Stokes–Einstein D. C(0) is the theory's k_BT/M if known, else
    the measured one. Returns the matplotlib figure."""
    import matplotlib.pyplot as plt

    theory = theory or BeadTheory()
    fig, axes = plt.subplots(1, 2 if integral else 1, figsize=figsize or ((11, 4.5) if integral else (6.5, 4.5)),
                             squeeze=False)
    ax = axes[0, 0]
    c0 = theory.c0 if theory.c0 is not None else float(c.c[0])
    t, y, e = c.time[1:], c.c[1:] / c0, c.error[1:] / c0
    ok = np.isfinite(y) & (y > 0)
    ax.errorbar(t[ok], y[ok], yerr=np.where(np.isfinite(e[ok]), e[ok], 0), fmt="o", ms=3, lw=1, capsize=2,
                label=f"{c.name} ({c.attrs.get('samples', '?')} samples)")
    tt = np.geomspace(t[t > 0].min(), t.max(), 200) if np.any(t > 0) else t
    if theory.c0 is not None:
        ax.axhline(1.0, color="k", lw=0.8, ls=":", label=r"$C(0) = k_BT/M$")
    if theory.plateau is not None:
        ax.axhline(theory.plateau / c0, color="C2", ls="--", label=r"$k_BT/(M + M_f/2)$")
    for curve, style, label in ((theory.tail(tt), "C3", r"$k_BT/(12\rho(\pi\nu t)^{3/2})$"),
                                (theory.box_tail(tt), "C4", r"periodic box: $\frac{2k_BT}{3\rho L^3}\sum_{k\neq 0} e^{-\nu k^2 t}$"),
                                (theory.epstein(tt), "C1", r"Epstein $e^{-\gamma t/M}$")):
        if curve is not None:
            ax.plot(tt, curve / c0, color=style, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    if np.any(ok):
        ax.set_ylim(max(0.3 * float(np.min(y[ok])), 1e-6), 2.0)
    ax.set_xlabel("t")
    ax.set_ylabel("C(t)/C(0)")
    ax.legend(fontsize=8)
    if integral:
        ax2 = axes[0, 1]
        ax2.errorbar(c.time, c.integral, yerr=np.where(np.isfinite(c.integral_error), c.integral_error, 0), fmt="o",
                     ms=3, lw=1, capsize=2, label=r"$\int_0^t C\,dt$")
        if theory.diffusion is not None:
            ax2.axhline(theory.diffusion, color="C3", ls="--", label="slip Stokes–Einstein D" +
                        (" (periodic box)" if theory.box is not None else ""))
        if theory.gamma is not None and theory.M is not None:
            ax2.axhline(theory.kT / theory.gamma, color="C1", ls=":", label=r"Epstein $k_BT/\gamma$")
        ax2.set_xscale("log")
        ax2.set_xlabel("t")
        ax2.set_ylabel(r"$\int_0^t C\,dt$")
        ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="Plot C(t)/C(0) of a fluctus correlator file on log-log axes "
                                 "with the theories of a Brownian bead (or piston) in a gas.")
    ap.add_argument("file", help="<run.name>_correlator.h5")
    ap.add_argument("--series", help="the series (deck entry) to plot; default: the only one")
    ap.add_argument("--mass", type=float, help="bead or piston mass M")
    ap.add_argument("--radius", type=float, help="bead radius a")
    ap.add_argument("--area", type=float, help="piston area A (Epstein's piston friction)")
    ap.add_argument("--kT", type=float, help="k_BT (default: particles.temperature of the deck)")
    ap.add_argument("--rho", type=float, help="fluid mass density (default: particles.density)")
    ap.add_argument("--nu", type=float, help="kinematic viscosity (default: dilute hard spheres of the deck)")
    ap.add_argument("--box", type=float, help="side of the cubic periodic box (default: grid.length if cubic)")
    ap.add_argument("--no-box", action="store_true", help="leave out the periodic-box tail and correction")
    ap.add_argument("--integral", action="store_true", help="add a panel of int_0^t C dt against D")
    ap.add_argument("-o", "--output", default="vacf.png", help="image to write (default vacf.png)")
    args = ap.parse_args(argv)
    c = read_correlator(args.file, args.series)
    attrs = c.attrs
    th = BeadTheory.from_file(args.file, M=args.mass if args.mass is not None else attrs.get("mass"),
                              radius=args.radius if args.radius is not None else attrs.get("radius"),
                              area=args.area if args.area is not None else attrs.get("area"), kT=args.kT,
                              rho=args.rho, nu=args.nu, box=args.box)
    if args.no_box:
        th.box = None
    fig = plot_vacf(c, th, integral=args.integral)
    fig.savefig(args.output, dpi=120)
    print(f"{args.output}: {c.name}, {len(c.lag)} lags to t = {c.time[-1]:g}, C(0) = {c.c[0]:.6g} +- {c.error[0]:.2g}"
          + (f" (k_BT/M = {th.c0:.6g})" if th.c0 is not None else "")
          + f", int C dt = {c.integral[-1]:.6g} +- {c.integral_error[-1]:.2g}"
          + (f" (Stokes-Einstein {th.diffusion:.6g})" if th.diffusion is not None else ""))
    return 0
