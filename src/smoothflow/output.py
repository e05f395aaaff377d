"""Writers: ParaView series (.vtu + .pvd), HDF5 snapshots, PNG pictures.

Every file is written under a temporary name and renamed into place, so a
run killed at any moment leaves only complete files.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np
from pyevtk.hl import pointsToVTK
from pyevtk.vtk import VtkGroup, VtkParallelFile, VtkPUnstructuredGrid

from .fields import FIELDS, Field


@contextmanager
def atomic(path: Path, mode: str = "w"):
    """``with atomic(path) as f:`` writes a text file under a temporary name
    beside ``path`` and renames it into place when the block succeeds."""
    path = Path(path)
    tmp = path.with_name("." + path.name + ".tmp")
    try:
        with open(tmp, mode, newline="") as f:
            yield f
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def remove_partial(out: Path) -> int:
    """Delete the temporary files a killed run left in ``out`` and its
    subfolders (hidden names containing ``.tmp``); returns how many."""
    stale = [p for p in Path(out).rglob(".*.tmp*") if p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)


#: a derived snapshot field, besides the declared ones (:mod:`smoothflow.fields`)
SPEED = Field("speed", "|u|", "m/s")


def _fields(pa) -> dict[str, tuple[Field, np.ndarray]]:
    """The snapshot fields of ``pa`` (declared ``snapshot``) and the speed."""
    out = {k: (FIELDS[k], a) for k, a in pa.arrays("snapshot").items()}
    out["speed"] = (SPEED, np.linalg.norm(pa.v, axis=1))
    return out


class VTUSeries:
    """One ``.vtu`` per snapshot under ``out/vtk`` and a ``.pvd`` index that
    names only complete files."""

    def __init__(self, out: Path, name: str = "particles"):
        self.dir = Path(out) / "vtk"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.entries: list[tuple[float, str]] = []

    def filename(self, k: int, pieces: bool = False) -> str:
        """Snapshot ``k``'s file: its ``.vtu``, or with ``pieces`` the
        ``.pvtu`` of its per-process pieces."""
        return f"{self.name}_{k:05d}.{'pvtu' if pieces else 'vtu'}"

    def piece(self, k: int, rank: int) -> str:
        """The name of process ``rank``'s piece of snapshot ``k`` (a run
        over several processes)."""
        return f"{self.name}_{k:05d}_{rank}.vtu"

    def write(self, pa, t: float) -> Path:
        """Snapshot ``pa`` at ``t`` as the next ``.vtu``, added to the ``.pvd``."""
        return self._add(t, write_vtu(self.dir / self.filename(len(self.entries)), pa))

    def write_index(self, pa, t: float, processes: int) -> Path:
        """The next snapshot as the ``.pvtu`` of the ``processes`` pieces
        (:meth:`piece`, written already) whose fields are those of ``pa``,
        added to the ``.pvd``."""
        k = len(self.entries)
        pieces = [self.piece(k, r) for r in range(processes)]
        return self._add(t, write_pvtu(self.dir / self.filename(k, pieces=True), pieces, pa))

    def _add(self, t: float, final: Path) -> Path:
        self.entries.append((t, final.name))
        # VtkGroup stores paths relative to the folder of the .pvd
        group = VtkGroup(str(self.dir.parent / f".{self.name}.tmp"))
        for tk, fname in self.entries:
            group.addFile(filepath=str(self.dir / fname), sim_time=tk)
        group.save()
        os.replace(self.dir.parent / f".{self.name}.tmp.pvd", self.dir.parent / f"{self.name}.pvd")
        return final


def write_vtu(path: Path, pa) -> Path:
    """Every particle field of ``pa`` as point data of a ``.vtu`` file
    (written under a temporary name, then renamed)."""
    path = Path(path)
    tmp = path.with_name("." + path.stem + ".tmp")
    xyz = [np.ascontiguousarray(pa.x[:, d]) if d < pa.dim else np.zeros(pa.n) for d in range(3)]
    pointsToVTK(str(tmp), *xyz, data=_point_data(pa))
    os.replace(str(tmp) + ".vtu", path)
    return path


def write_pvtu(path: Path, pieces: list[str], pa) -> Path:
    """The ``.pvtu`` index of the ``.vtu`` ``pieces`` beside it (names
    relative to its folder), each with the point fields of ``pa`` as
    :func:`write_vtu` writes them: one ParaView dataset of a run's
    per-process files (written under a temporary name, then renamed)."""
    path = Path(path)
    tmp = path.with_name("." + path.stem + ".tmp")
    index = VtkParallelFile(str(tmp), VtkPUnstructuredGrid)
    index.openGrid(ghostlevel=0)
    index.openData("PPoint")
    for label, value in _point_data(pa).items():
        vector = isinstance(value, tuple)
        index.addHeader(
            label, dtype=(value[0] if vector else value).dtype, ncomp=3 if vector else 1
        )
    index.closeData("PPoint")
    index.openElement("PPoints")
    index.addHeader("points", dtype=np.dtype(np.float64), ncomp=3)
    index.closeElement("PPoints")
    for piece in pieces:
        index.addPiece(source=piece)
    index.closeGrid()
    index.save()
    os.replace(str(tmp) + ".pvtu", path)
    return path


def _point_data(pa) -> dict:
    """The point data :func:`write_vtu` writes: label -> array, or a tuple
    of three arrays for a vector field."""
    data = {}
    for key, (f, a) in _fields(pa).items():
        if key == "x":
            continue
        if a.ndim == 2:
            value = tuple(
                np.ascontiguousarray(a[:, d]) if d < pa.dim else np.zeros(pa.n) for d in range(3)
            )
        else:
            value = np.ascontiguousarray(a, dtype=np.float64 if a.dtype.kind == "f" else np.int32)
        data[f.label] = value
    return data


def write_h5(path: Path, pa, t: float, step: int, **attrs) -> None:
    """Every particle field of ``pa`` as a dataset; time, step and ``attrs``
    as file attributes."""
    path = Path(path)
    tmp = path.with_name("." + path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        for key, (field, a) in _fields(pa).items():
            f.create_dataset(key, data=a).attrs["unit"] = field.unit
        f.attrs["t"] = t
        f.attrs["step"] = step
        for k, v in attrs.items():
            f.attrs[k] = v
    os.replace(tmp, path)


def read_h5(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """Datasets and attributes of a snapshot written by :func:`write_h5`."""
    with h5py.File(path, "r") as f:
        return {k: f[k][()] for k in f}, dict(f.attrs)


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed), imported
    only when a figure is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_state(path: Path, pa, t: float, title: str = "") -> None:
    """PNG of the particles coloured by speed (2D; 3D shows an x-y projection)."""
    plt = pyplot()

    speed = np.linalg.norm(pa.v, axis=1)
    fluid = pa.kind == 0
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    x = pa.x
    size = max(0.5, 2e4 / max(pa.n, 1))
    ax.scatter(x[~fluid, 0], x[~fluid, 1], s=size, c="0.6", marker="s", linewidths=0)
    sc = ax.scatter(x[fluid, 0], x[fluid, 1], s=size, c=speed[fluid], cmap="viridis", linewidths=0)
    fig.colorbar(sc, ax=ax, label="speed [m/s]")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title} t = {t:.3f} s".strip())
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def save_figure(fig, path: Path) -> None:
    """Save a matplotlib figure atomically."""
    path = Path(path)
    tmp = path.with_name("." + path.stem + ".tmp" + path.suffix)
    fig.savefig(tmp)
    os.replace(tmp, path)
