"""fluctus post-processing: read the HDF5 output of a fluctus run and plot it.

Python is for post-processing only; the C++ library never imports it. Use it
from the source tree with ``PYTHONPATH=<repo>/python`` or ``pip install
./python``. Needs numpy, h5py and matplotlib (matplotlib only for plotting).

    import fluctus
    run = fluctus.open_run("out/noise_probe")          # a Run: files by step
    noise, meta = fluctus.read_field(run.field_files[-1], "noise")  # (z, y, x)
    series = fluctus.read_series(run.diagnostics)      # dict of numpy columns
    deck, text = fluctus.read_deck(run.field_files[-1])
    fig = fluctus.plot_series(series, "noise_probe.variance",
                              reference={"noise_probe.variance": 1 / 7})
    fig.savefig("variance.png")
"""

from .reader import (
    CHECKPOINT_FORMAT,
    SOFTWARE,
    Deck,
    FluctusError,
    MissingDataError,
    NotFluctusFileError,
    Run,
    coordinates,
    fields,
    open_run,
    read_attributes,
    read_deck,
    read_field,
    read_particles,
    read_series,
    steps,
)
from .structure_factor import (
    DynamicStructureFactorData,
    StructureFactorData,
    read_dynamic_structure_factor,
    read_structure_factor,
)
from .vacf import BeadTheory, Correlation, read_correlator, series_names

__version__ = "0.1.0"


def plot_structure_factor(*args, **kwargs):
    """Plots S(k) against |k|; see :func:`fluctus.structure_factor.plot_structure_factor`."""
    from .structure_factor import plot_structure_factor as _plot

    return _plot(*args, **kwargs)


def plot_series(*args, **kwargs):
    """Plots observables against time; see :func:`fluctus.plot.plot_series`.

    matplotlib is imported on first use, so the readers work without it.
    """
    from .plot import plot_series as _plot_series

    return _plot_series(*args, **kwargs)


def plot_vacf(*args, **kwargs):
    """Plots C(t)/C(0) with the bead theories; see :func:`fluctus.vacf.plot_vacf`."""
    from .vacf import plot_vacf as _plot

    return _plot(*args, **kwargs)


__all__ = [
    "CHECKPOINT_FORMAT",
    "SOFTWARE",
    "Deck",
    "FluctusError",
    "MissingDataError",
    "NotFluctusFileError",
    "Run",
    "coordinates",
    "fields",
    "open_run",
    "plot_series",
    "plot_structure_factor",
    "read_structure_factor",
    "read_dynamic_structure_factor",
    "StructureFactorData",
    "DynamicStructureFactorData",
    "BeadTheory",
    "Correlation",
    "plot_vacf",
    "read_correlator",
    "series_names",
    "read_attributes",
    "read_deck",
    "read_field",
    "read_series",
    "steps",
    "__version__",
]
