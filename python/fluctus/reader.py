"""Readers for the HDF5 files a fluctus run writes.

The layouts are those documented in the C++ headers
``include/fluctus/io/{output,time_series,checkpoint,xdmf}.hpp``:

* field files ``<name>_<step:08d>.h5`` (openPMD 1.1.0, file-based): one
  iteration ``/data/<step>`` with attributes ``time``, ``dt``, ``timeUnitSI``
  and scalar mesh records ``/data/<step>/meshes/<record>``, float64 arrays of
  shape ``(nz, ny, nx)`` (C order, ``axisLabels = ["z", "y", "x"]``);
* the diagnostics file ``<name>_diagnostics.h5``: the group ``/diagnostics``
  with attribute ``columns = ["step", "time", observables...]`` and one
  float64 dataset per column;
* checkpoints ``checkpoint_<step:08d>.h5``: the group ``/checkpoint``
  (``format = "fluctus-checkpoint"``) with the diagnostics series under
  ``/checkpoint/diagnostics``.

Every file carries the run attributes on ``/``: ``software = "fluctus"``,
``softwareVersion``, ``gitCommit``, ``ranks``, ``seed``, ``deck`` (the
resolved TOML deck), ``deckSource``, ``unitSystem`` and the SI factors.

Each reader takes a path or an open ``h5py.File`` (or group of one); a path is
opened read-only and closed again before the function returns. Problems raise
:class:`FluctusError` subclasses whose message names the file and what is
missing.
"""

from __future__ import annotations

import contextlib
import os
import re
import tomllib
from pathlib import Path
from typing import Any, Iterator, NamedTuple

import h5py
import numpy as np

__all__ = [
    "FluctusError",
    "NotFluctusFileError",
    "MissingDataError",
    "Deck",
    "Run",
    "open_run",
    "read_field",
    "fields",
    "steps",
    "read_attributes",
    "read_deck",
    "read_series",
    "read_particles",
]

#: Value of the root attribute ``software`` in every file fluctus writes.
SOFTWARE = "fluctus"
#: Value of ``/checkpoint``'s ``format`` attribute.
CHECKPOINT_FORMAT = "fluctus-checkpoint"


class FluctusError(Exception):
    """A fluctus file could not be read as asked.

    ``path`` is the file (``None`` if unknown) and ``what`` the reason.
    """

    def __init__(self, path: str | os.PathLike[str] | None, what: str) -> None:
        self.path = None if path is None else os.fspath(path)
        self.what = what
        super().__init__(f"{self.path}: {what}" if self.path else what)


class NotFluctusFileError(FluctusError):
    """The file is not HDF5, or is HDF5 but was not written by fluctus."""


class MissingDataError(FluctusError, LookupError):
    """A fluctus file lacks the iteration, record, group or attribute asked for."""


class Deck(NamedTuple):
    """The resolved deck stored in a file: ``values`` (parsed by tomllib) and ``text``.

    Unpacks as ``values, text = read_deck(path)``.
    """

    values: dict[str, Any]
    text: str


# --------------------------------------------------------------------------
# Opening files


def _decode(value: Any) -> Any:
    """An attribute value as plain Python: bytes -> str, numpy scalars -> int/float,
    string arrays -> lists of str; numeric arrays stay numpy arrays."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray):
        if value.dtype.kind in ("O", "S", "U"):
            return [_decode(v) for v in value.tolist()]
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


@contextlib.contextmanager
def _open(source: Any, *, require_fluctus: bool = True) -> Iterator[h5py.File]:
    """Yields an open h5py file for a path or an already open file/group.

    A path must exist and be HDF5; with ``require_fluctus`` its root attribute
    ``software`` must be "fluctus". A file handed in is not closed.
    """
    if isinstance(source, (h5py.File, h5py.Group)):
        f = source.file
        if require_fluctus:
            _check_fluctus(f, f.filename)
        yield f
        return
    path = Path(os.fspath(source))
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if path.is_dir():
        raise NotFluctusFileError(path, "is a directory, not a fluctus HDF5 file (use open_run for a run directory)")
    if not h5py.is_hdf5(path):
        raise NotFluctusFileError(path, "not an HDF5 file, so not a fluctus output file")
    with h5py.File(path, "r") as f:
        if require_fluctus:
            _check_fluctus(f, path)
        yield f


def _check_fluctus(f: h5py.File, path: Any) -> None:
    software = _decode(f.attrs.get("software"))
    if software != SOFTWARE:
        found = "no 'software' attribute" if software is None else f"software={software!r}"
        raise NotFluctusFileError(path, f"not a fluctus file (root attribute software='fluctus' expected, {found})")


def _filename(f: h5py.File) -> str:
    return f.filename


# --------------------------------------------------------------------------
# Attributes and deck


def read_attributes(source: Any, group: str = "/") -> dict[str, Any]:
    """The attributes of ``group`` (default the root) as a dict of plain values.

    Strings are ``str`` (bytes are decoded as UTF-8), scalars ``int``/``float``,
    string arrays lists of ``str``, numeric arrays numpy arrays. On the root of
    a fluctus file this includes ``software``, ``softwareVersion``,
    ``gitCommit``, ``ranks``, ``seed``, ``deck``, ``deckSource``, ``unitSystem``,
    ``lengthUnitSI``, ``massUnitSI``, ``timeUnitSI``, ``temperatureUnitSI`` (and
    the openPMD root attributes in a field file). ``read_attributes(p,
    "/checkpoint")`` gives a checkpoint's step, time, dt, seed, ranks, deck.
    """
    with _open(source) as f:
        if group not in f:
            raise MissingDataError(_filename(f), f"no group {group!r}")
        return {k: _decode(v) for k, v in f[group].attrs.items()}


def read_deck(source: Any) -> Deck:
    """The resolved TOML deck stored in a fluctus file, parsed and as text.

    Read from the root attribute ``deck`` (every fluctus file), or from
    ``/checkpoint``'s ``deck`` when the root lacks it.
    """
    with _open(source) as f:
        path = _filename(f)
        text = _decode(f.attrs.get("deck"))
        if text is None and "checkpoint" in f:
            text = _decode(f["checkpoint"].attrs.get("deck"))
        if text is None:
            raise MissingDataError(path, "no 'deck' attribute on '/' (nor on '/checkpoint')")
    if not isinstance(text, str):
        raise FluctusError(path, f"the 'deck' attribute is not a string ({type(text).__name__})")
    try:
        values = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise FluctusError(path, f"the stored deck is not valid TOML: {e}") from e
    return Deck(values, text)


# --------------------------------------------------------------------------
# Field files (openPMD)


def _iterations(f: h5py.File) -> list[int]:
    if "data" not in f or not isinstance(f["data"], h5py.Group):
        return []
    return sorted(int(k) for k in f["data"].keys() if k.isdigit())


def _iteration(f: h5py.File, step: int | None) -> int:
    """The iteration to read: ``step``, or the only one in the file."""
    path = _filename(f)
    available = _iterations(f)
    if not available:
        raise MissingDataError(path, "no openPMD iteration (no /data/<step> group): not a field file")
    if step is None:
        if len(available) > 1:
            raise FluctusError(path, f"holds iterations {available}: pass step=")
        return available[0]
    step = int(step)
    if step not in available:
        raise MissingDataError(path, f"no iteration {step} (/data/{step}); the file holds {available}")
    return step


def _meshes(f: h5py.File, step: int) -> h5py.Group:
    meshes_path = _decode(f.attrs.get("meshesPath", "meshes/")).strip("/")
    group = f"/data/{step}/{meshes_path}"
    if group not in f:
        raise MissingDataError(_filename(f), f"no meshes group {group}")
    return f[group]


def steps(source: Any) -> list[int]:
    """The iterations (steps) stored under ``/data`` of a field file, ascending."""
    with _open(source) as f:
        return _iterations(f)


def fields(source: Any, step: int | None = None) -> list[str]:
    """Names of the mesh records of a field file (of iteration ``step`` if it holds several)."""
    with _open(source) as f:
        it = _iteration(f, step)
        return sorted(k for k, v in _meshes(f, it).items() if isinstance(v, h5py.Dataset))


def read_field(source: Any, name: str, step: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    """Reads mesh record ``name`` of a field file.

    Returns ``(data, meta)``: ``data`` a float64 numpy array of shape
    ``(nz, ny, nx)`` (z slowest, as stored), and ``meta`` a dict with the
    openPMD record attributes under their names, ``gridSpacing``,
    ``gridGlobalOffset``, ``position`` (numpy arrays in (z, y, x) order),
    ``unitSI``, ``unitDimension``, ``gridUnitSI``, ``axisLabels``,
    ``geometry``, ``dataOrder``, ``timeOffset``, plus the iteration's
    ``time``, ``dt`` and ``timeUnitSI``, and ``step``, ``name``, ``path``.
    ``data * meta["unitSI"]`` is in SI; the cell centres along axis a are
    ``gridGlobalOffset[a] + (i + position[a]) * gridSpacing[a]``
    (see :func:`coordinates`).

    ``step`` selects the iteration; it may be omitted for fluctus field files,
    which hold one each.
    """
    with _open(source) as f:
        path = _filename(f)
        it = _iteration(f, step)
        meshes = _meshes(f, it)
        if name not in meshes or not isinstance(meshes[name], h5py.Dataset):
            have = sorted(k for k, v in meshes.items() if isinstance(v, h5py.Dataset))
            raise MissingDataError(path, f"no field {name!r} at step {it} ({meshes.name}/{name}); fields: {have}")
        ds = meshes[name]
        data = ds[()]
        meta: dict[str, Any] = {k: _decode(v) for k, v in ds.attrs.items()}
        for k, v in f[f"/data/{it}"].attrs.items():
            meta[k] = _decode(v)
        for required in ("gridSpacing", "gridGlobalOffset", "position", "unitSI", "unitDimension"):
            if required not in meta:
                raise MissingDataError(path, f"field {ds.name} lacks the openPMD attribute {required!r}")
        if "time" not in meta:
            raise MissingDataError(path, f"iteration /data/{it} lacks the openPMD attribute 'time'")
        for k in ("gridSpacing", "gridGlobalOffset", "position", "unitDimension"):
            meta[k] = np.asarray(meta[k], dtype=float)
        meta.update(step=it, name=name, path=path)
    if data.ndim != len(meta["gridSpacing"]):
        raise FluctusError(path, f"field {name!r} has {data.ndim} dimensions but gridSpacing has {len(meta['gridSpacing'])}")
    return data, meta


def coordinates(shape: tuple[int, ...], meta: dict[str, Any]) -> list[np.ndarray]:
    """Positions of the samples of a record along each axis, in its (z, y, x) order
    and length units (multiply by ``meta["gridUnitSI"]`` for metres)."""
    return [
        meta["gridGlobalOffset"][a] + (np.arange(n) + meta["position"][a]) * meta["gridSpacing"][a]
        for a, n in enumerate(shape)
    ]


# --------------------------------------------------------------------------
# Time series


def read_particles(source: Any, step: int | None = None, species: str = "gas") -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Reads the particles of a snapshot file ``<name>_particles_<step>.h5``.

    Returns ``(columns, meta)``: ``columns`` maps ``x``, ``y``, ``z`` (length
    units), ``vx``, ``vy``, ``vz`` (length/time), ``id`` and ``species`` to
    numpy arrays with one value per particle (in rank order); ``meta`` holds
    the group's attributes (``mass``, ``n_eff``, ``layout``), the iteration's
    ``time``, and ``step``, ``path``, ``rankCounts``.
    """
    with _open(source) as f:
        path = _filename(f)
        it = _iteration(f, step)
        group = f"/data/{it}/particles/{species}"
        if group not in f:
            raise MissingDataError(path, f"no particle group {group} (not a particle snapshot?)")
        g = f[group]
        names = ("x", "y", "z", "vx", "vy", "vz", "id", "species")
        missing = [n for n in names if n not in g]
        if missing:
            raise MissingDataError(path, f"particle group {group} lacks {missing}")
        columns = {n: g[n][()] for n in names}
        meta: dict[str, Any] = {k: _decode(v) for k, v in g.attrs.items()}
        meta.update({k: _decode(v) for k, v in f[f"/data/{it}"].attrs.items()})
        meta.update(step=it, path=path, rankCounts=np.asarray(g["x"].attrs.get("rankCounts", [len(columns["x"])])))
    sizes = {n: len(c) for n, c in columns.items()}
    if len(set(sizes.values())) != 1:
        raise FluctusError(path, f"particle columns of different lengths: {sizes}")
    return columns, meta


def _series_group(f: h5py.File, group: str | None) -> str:
    if group is not None:
        if group not in f:
            raise MissingDataError(_filename(f), f"no diagnostics group {group!r}")
        return group
    for g in ("/diagnostics", "/checkpoint/diagnostics"):
        if g in f:
            return g
    raise MissingDataError(_filename(f), "no diagnostics series (neither /diagnostics nor /checkpoint/diagnostics)")


def read_series(source: Any, group: str | None = None) -> dict[str, np.ndarray]:
    """The diagnostics time series of a diagnostics file or a checkpoint.

    Returns a dict of 1-D numpy arrays in the stored column order: ``"step"``
    (int64), ``"time"``, then every observable (float64, NaN where an
    observable was not sampled). ``group`` defaults to ``/diagnostics``, else
    ``/checkpoint/diagnostics``.
    """
    with _open(source) as f:
        path = _filename(f)
        g = f[_series_group(f, group)]
        names = _decode(g.attrs.get("columns"))
        if names is None:
            raise MissingDataError(path, f"group {g.name} lacks the 'columns' attribute")
        if isinstance(names, str):
            names = [names]
        out: dict[str, np.ndarray] = {}
        for n in names:
            if n not in g or not isinstance(g[n], h5py.Dataset):
                raise MissingDataError(path, f"column {n!r} listed in {g.name}/columns has no dataset {g.name}/{n}")
            out[n] = np.asarray(g[n][()], dtype=float)
        rows = _decode(g.attrs.get("rows"))
    for required in ("step", "time"):
        if required not in out:
            raise MissingDataError(path, f"series {g.name} has no {required!r} column")
    lengths = {n: len(v) for n, v in out.items()}
    if len(set(lengths.values())) > 1 or (rows is not None and lengths["step"] != rows):
        raise FluctusError(path, f"series columns disagree in length: {lengths} (rows={rows})")
    s = out["step"]
    if np.all(np.isfinite(s)) and np.all(s == np.round(s)):
        out["step"] = s.astype(np.int64)
    return out


# --------------------------------------------------------------------------
# Run directories

_FIELD_RE = re.compile(r"^(?P<prefix>.+)_(?P<step>\d{8,})\.h5$")
_PARTICLES_RE = re.compile(r"^(?P<prefix>.+)_particles_(?P<step>\d{8,})\.h5$")
_FAULT_RE = re.compile(r"^(?P<prefix>.+)_(?P<step>\d{8,})_fault\.h5$")
_CHECKPOINT_RE = re.compile(r"^checkpoint_(?P<step>\d{8,})\.h5$")
_DIAGNOSTICS_SUFFIX = "_diagnostics.h5"


class Run:
    """The files of one fluctus output directory (``output.dir``).

    Attributes (paths are :class:`pathlib.Path`, lists ascend by step):

    ``dir``, ``name`` (the file prefix, ``run.name`` of the deck),
    ``steps`` and ``field_files`` (the field files ``<name>_<step:08d>.h5``),
    ``diagnostics`` (``<name>_diagnostics.h5`` or ``None``),
    ``checkpoint_steps`` and ``checkpoints`` (complete ``checkpoint_*.h5``;
    ``.part`` files are ignored), ``faults`` (``<name>_<step>_fault.h5``),
    ``particle_steps`` and ``particle_files`` (the particle snapshots
    ``<name>_particles_<step>.h5`` of ``particles.snapshots``).
    """

    def __init__(self, directory: str | os.PathLike[str], name: str | None = None) -> None:
        d = Path(os.fspath(directory))
        if not d.is_dir():
            raise FileNotFoundError(f"{d}: no such run directory")
        self.dir = d
        entries = sorted(p.name for p in d.iterdir() if p.is_file())
        if name is None:
            diag = [e[: -len(_DIAGNOSTICS_SUFFIX)] for e in entries if e.endswith(_DIAGNOSTICS_SUFFIX)]
            prefixes = sorted({m["prefix"] for e in entries
                               if (m := _FIELD_RE.match(e)) and m["prefix"] != "checkpoint" and not _PARTICLES_RE.match(e)})
            candidates = sorted(set(diag) | set(prefixes))
            if len(candidates) > 1:
                raise FluctusError(d, f"holds the output of several runs {candidates}: pass name=")
            if not candidates and not any(_CHECKPOINT_RE.match(e) for e in entries):
                raise NotFluctusFileError(d, "no fluctus output here (no <name>_<step>.h5, <name>_diagnostics.h5 "
                                          "or checkpoint_<step>.h5)")
            name = candidates[0] if candidates else None
        self.name = name
        fields_by_step: dict[int, Path] = {}
        faults: dict[int, Path] = {}
        checkpoints: dict[int, Path] = {}
        particles: dict[int, Path] = {}
        for e in entries:
            if (m := _PARTICLES_RE.match(e)) and m["prefix"] == name:
                particles[int(m["step"])] = d / e
            elif (m := _CHECKPOINT_RE.match(e)):
                checkpoints[int(m["step"])] = d / e
            elif (m := _FAULT_RE.match(e)) and m["prefix"] == name:
                faults[int(m["step"])] = d / e
            elif (m := _FIELD_RE.match(e)) and m["prefix"] == name:
                fields_by_step[int(m["step"])] = d / e
        self.steps = sorted(fields_by_step)
        self.field_files = [fields_by_step[s] for s in self.steps]
        self.checkpoint_steps = sorted(checkpoints)
        self.checkpoints = [checkpoints[s] for s in self.checkpoint_steps]
        self.faults = [faults[s] for s in sorted(faults)]
        self.particle_steps = sorted(particles)
        self.particle_files = [particles[s] for s in self.particle_steps]
        diag = d / f"{name}{_DIAGNOSTICS_SUFFIX}" if name else None
        self.diagnostics = diag if diag is not None and diag.is_file() else None

    def __repr__(self) -> str:
        return (f"Run({str(self.dir)!r}, name={self.name!r}, steps={self.steps}, "
                f"checkpoints={self.checkpoint_steps}, diagnostics={self.diagnostics is not None})")

    def field_file(self, step: int | None = None) -> Path:
        """The field file of ``step`` (default: the last one)."""
        if not self.field_files:
            raise MissingDataError(self.dir, f"no field files {self.name}_<step>.h5")
        if step is None:
            return self.field_files[-1]
        if step not in self.steps:
            raise MissingDataError(self.dir, f"no field file for step {step}; steps: {self.steps}")
        return self.field_files[self.steps.index(step)]

    def fields(self, step: int | None = None) -> list[str]:
        """Record names of the field file of ``step`` (default: the last)."""
        return fields(self.field_file(step))

    def read_field(self, name: str, step: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """:func:`read_field` on the field file of ``step`` (default: the last)."""
        return read_field(self.field_file(step), name)

    def read_series(self) -> dict[str, np.ndarray]:
        """The diagnostics series: from the diagnostics file, else the newest checkpoint."""
        if self.diagnostics is not None:
            return read_series(self.diagnostics)
        if self.checkpoints:
            return read_series(self.checkpoints[-1])
        raise MissingDataError(self.dir, f"no {self.name}{_DIAGNOSTICS_SUFFIX} and no checkpoint")

    def _any_file(self) -> Path:
        files = ([self.diagnostics] if self.diagnostics else []) + self.field_files + self.checkpoints
        if not files:
            raise MissingDataError(self.dir, "no fluctus file")
        return files[0]

    def read_deck(self) -> Deck:
        """The resolved deck (from the diagnostics file, else any field file or checkpoint)."""
        return read_deck(self._any_file())

    def read_attributes(self) -> dict[str, Any]:
        """The run attributes on '/' of one of the run's files."""
        return read_attributes(self._any_file())


def open_run(directory: str | os.PathLike[str], name: str | None = None) -> Run:
    """Lists the fluctus files of an output directory; see :class:`Run`.

    ``name`` (the file prefix) is needed only when the directory holds the
    output of several runs.
    """
    return Run(directory, name)
