"""Checkpoint files: a run's whole state in one HDF5 file, verified on read.

A checkpoint holds groups of arrays (``particles``, ``rates``,
``neighbours``, ``term_<name>`` (physics terms), ``measure_<name>``
(measurements), ``schedules``) and scalar attributes (time, step, time-step
state, counters, the configuration as TOML text). It is
written under a temporary name and renamed, and carries a SHA-256 of its
content: a truncated or corrupted file is refused with a
:class:`CheckpointError` instead of being half read. Nothing is unpickled
or evaluated.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import h5py
import numpy as np

FORMAT = "smoothflow-checkpoint/1"
PATTERN = "step_*.h5"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message says which file and why."""


def _digest(groups: dict[str, dict[str, np.ndarray]], attrs: dict) -> str:
    h = hashlib.sha256(json.dumps(attrs, sort_keys=True).encode())
    for g in sorted(groups):
        for k in sorted(groups[g]):
            a = np.ascontiguousarray(groups[g][k])
            h.update(f"{g}/{k}:{a.dtype.str}:{a.shape}".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def write(path: Path, groups: dict[str, dict[str, np.ndarray]], attrs: dict) -> Path:
    """Write ``groups`` (name -> arrays by name) and JSON-serialisable
    ``attrs`` to ``path`` atomically."""
    path = Path(path)
    tmp = path.with_name("." + path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["attrs"] = json.dumps(attrs, sort_keys=True)
        f.attrs["sha256"] = _digest(groups, attrs)
        for g, arrays in groups.items():
            grp = f.create_group(g)
            for k, a in arrays.items():
                grp.create_dataset(k, data=a)
    os.replace(tmp, path)
    return path


def read(path: Path) -> tuple[dict[str, dict[str, np.ndarray]], dict]:
    """The groups and attributes of a checkpoint; :class:`CheckpointError`
    if the file is missing, not a checkpoint, truncated or corrupted."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise CheckpointError(
                    f"{path}: not a smoothflow checkpoint (format {f.attrs.get('format')!r}, "
                    f"expected {FORMAT!r})"
                )
            attrs = json.loads(f.attrs["attrs"])
            expected = f.attrs["sha256"]
            groups = {g: {k: f[g][k][()] for k in f[g]} for g in f}
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(
            f"{path}: unreadable checkpoint (truncated or corrupted?): {exc}"
        ) from None
    if _digest(groups, attrs) != expected:
        raise CheckpointError(f"{path}: checksum mismatch, the file is corrupted")
    return groups, attrs


def path_for(folder: Path, step: int) -> Path:
    return Path(folder) / f"step_{step:09d}.h5"


def newest(folder: Path) -> tuple[Path, dict, dict, list[str]]:
    """The newest readable checkpoint in ``folder``: its path, groups,
    attributes, and the problems of newer ones that were skipped."""
    skipped = []
    for path in sorted(Path(folder).glob(PATTERN), reverse=True):
        try:
            groups, attrs = read(path)
            return path, groups, attrs, skipped
        except CheckpointError as exc:
            skipped.append(str(exc))
    raise CheckpointError(
        f"{folder}: no readable checkpoint" + (f" ({'; '.join(skipped)})" if skipped else "")
    )


def prune(folder: Path, keep: int) -> None:
    """Delete all but the ``keep`` newest checkpoints."""
    for path in sorted(Path(folder).glob(PATTERN), reverse=True)[keep:]:
        path.unlink(missing_ok=True)
