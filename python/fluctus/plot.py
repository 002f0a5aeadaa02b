"""Plots of fluctus diagnostics with matplotlib.

Figures are made with :class:`matplotlib.figure.Figure` directly, not through
pyplot, so nothing here needs a display or touches pyplot's global state:
``fig.savefig("out.png")`` works under any backend (and with MPLBACKEND=Agg).
"""

from __future__ import annotations

import argparse
import os
import sys
from fractions import Fraction
from typing import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .reader import FluctusError, MissingDataError, read_attributes, read_series

__all__ = ["plot_series", "observables", "main"]

_FIXED = ("step", "time")


def observables(series: Mapping[str, np.ndarray]) -> list[str]:
    """The observable columns of a series (every column but "step" and "time"), in order."""
    return [n for n in series if n not in _FIXED]


def plot_series(
    series: Mapping[str, np.ndarray] | str | os.PathLike[str],
    names: str | Sequence[str] | None = None,
    ax: Axes | None = None,
    *,
    x: str = "time",
    reference: Mapping[str, float] | None = None,
    separate: bool = False,
    title: str | None = None,
    logy: bool = False,
    min_step: int | None = None,
    figsize: tuple[float, float] | None = None,
) -> Figure:
    """Plots observables of a diagnostics series against time and returns the figure.

    ``series`` is a dict of columns as returned by :func:`fluctus.read_series`
    (or a path, which is read with it). ``names`` picks the observables
    (default: all of them). ``x`` is the abscissa column, "time" (simulation
    time units) or "step". ``reference`` maps observable names to exact or
    theoretical values, drawn as dashed horizontal lines in the observable's
    colour. With ``separate`` each observable gets its own axes, stacked
    with a shared abscissa; otherwise all share one axes (``ax`` if given,
    in which case the figure returned is ``ax.figure`` and ``separate`` must
    be False). ``logy`` uses a logarithmic ordinate. ``min_step`` drops the
    rows before that step (e.g. 1 to leave out the state before the first
    step, which for the noise probe is all zeros).

    Raises :class:`fluctus.MissingDataError` naming the available columns if
    a name (or ``x``) is not in the series.
    """
    if isinstance(series, (str, os.PathLike)):
        series = read_series(series)
    if names is None:
        names = observables(series)
    elif isinstance(names, str):
        names = [names]
    names = list(names)
    if not names:
        raise MissingDataError(None, "no observable to plot: the series has only the columns "
                               f"{list(series)}")
    for n in [x, *names]:
        if n not in series:
            raise MissingDataError(None, f"no column {n!r} in the series; columns: {list(series)}")
    reference = dict(reference or {})
    for n in reference:
        if n not in names:
            raise MissingDataError(None, f"reference given for {n!r}, which is not plotted ({names})")

    if ax is not None:
        if separate:
            raise ValueError("plot_series: separate=True makes its own axes; do not pass ax")
        fig = ax.figure
        axes = [ax] * len(names)
    else:
        rows = len(names) if separate else 1
        fig = Figure(figsize=figsize or (7.0, 2.2 + 2.0 * rows), layout="constrained")
        grid = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
        axes = [grid[i] if separate else grid[0] for i in range(len(names))]

    keep = slice(None)
    if min_step is not None:
        keep = np.asarray(series["step"]) >= min_step
        if not np.any(keep):
            raise MissingDataError(None, f"no row with step >= {min_step}; last step {series['step'][-1]}")
    xs = np.asarray(series[x], dtype=float)[keep]
    for i, (n, a) in enumerate(zip(names, axes)):
        color = f"C{i}"
        a.plot(xs, np.asarray(series[n], dtype=float)[keep], marker="o", markersize=3, lw=1.2, color=color, label=n)
        if n in reference:
            a.axhline(reference[n], ls="--", lw=1.0, color=color, label=f"{n} exact = {reference[n]:.6g}")
        if logy:
            a.set_yscale("log")
        if separate:
            a.set_ylabel(n)
    for a in {id(a): a for a in axes}.values():
        a.grid(True, alpha=0.3)
        a.legend(fontsize="small", loc="best")
        if not separate:
            a.set_ylabel(names[0] if len(names) == 1 else "value")
    axes[-1].set_xlabel("time (simulation units)" if x == "time" else x)
    if title:
        if ax is None:
            fig.suptitle(title)
        else:
            ax.set_title(title)
    return fig


def _parse_reference(text: str) -> tuple[str, float]:
    name, sep, value = text.rpartition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--reference wants NAME=VALUE, got {text!r}")
    try:
        v = float(Fraction(value.strip()))  # a decimal or a fraction such as 1/7
    except (ValueError, ZeroDivisionError) as e:
        raise argparse.ArgumentTypeError(f"--reference {text!r}: {value!r} is not a number or fraction") from e
    return name, v


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``plot_series DIAGNOSTICS.h5 [--column NAME]... -o out.png``."""
    p = argparse.ArgumentParser(
        prog="plot_series",
        description="Plot observables of a fluctus diagnostics file (or a checkpoint's series) "
                    "against time and write an image.")
    p.add_argument("diagnostics", help="<name>_diagnostics.h5 or checkpoint_<step>.h5")
    p.add_argument("-c", "--column", action="append", dest="columns", metavar="NAME",
                   help="observable to plot (repeatable; default: all)")
    p.add_argument("-o", "--output", help="image to write (.png, .pdf, .svg); required unless --list")
    p.add_argument("--x", choices=("time", "step"), default="time", help="abscissa (default: time)")
    p.add_argument("--reference", action="append", type=_parse_reference, default=[], metavar="NAME=VALUE",
                   help="draw an exact value for an observable, e.g. noise_probe.variance=1/7 (a decimal or a fraction)")
    p.add_argument("--separate", action="store_true", help="one panel per observable")
    p.add_argument("--logy", action="store_true", help="logarithmic ordinate")
    p.add_argument("--min-step", type=int, metavar="N", help="leave out the rows before step N")
    p.add_argument("--title", help="figure title (default: the file name and run)")
    p.add_argument("--dpi", type=float, default=120.0)
    p.add_argument("--list", action="store_true", help="print the columns and exit")
    args = p.parse_args(argv)
    if not args.list and not args.output:
        p.error("-o/--output is required (or --list)")
    try:
        series = read_series(args.diagnostics)
        if args.list:
            for n in series:
                print(n)
            return 0
        title = args.title
        if title is None:
            attrs = read_attributes(args.diagnostics)
            title = (f"{os.path.basename(args.diagnostics)}  (fluctus {attrs.get('softwareVersion', '?')}, "
                     f"{attrs.get('ranks', '?')} rank(s), seed {attrs.get('seed', '?')})")
        fig = plot_series(series, args.columns, x=args.x, reference=dict(args.reference),
                          separate=args.separate, title=title, logy=args.logy, min_step=args.min_step)
        fig.savefig(args.output, dpi=args.dpi)
    except (FluctusError, OSError) as e:
        print(f"plot_series: {e}", file=sys.stderr)
        return 1
    print(args.output)
    return 0
