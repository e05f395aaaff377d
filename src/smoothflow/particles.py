"""The particle set: one struct-of-arrays container for fluid and walls."""

from __future__ import annotations

import numpy as np

from .fields import FIELDS, of_role

FLUID, WALL = 0, 1


class Particles:
    """Fluid and wall particles, told apart by ``kind``.

    One attribute per state field of :mod:`smoothflow.fields` (``x``, ``v``,
    ``m``, ``rho``, ``kind``, ``id``, ``p`` and, with heat conduction, ``T``
    and ``k``), each an array with the particles along its first axis. A
    field not given takes its declared default; ``x``, ``m``, ``rho`` and
    ``kind`` must be given; a field of an optional group (``T``, ``k``) is
    None unless the whole group is given. Scalars broadcast.
    """

    def __init__(self, **arrays):
        unknown = [k for k in arrays if k not in FIELDS or FIELDS[k].role != "state"]
        if unknown:
            names = ", ".join(f.name for f in of_role("state", groups=_all_groups()))
            raise ValueError(f"unknown particle field(s) {unknown}; fields: {names}")
        x = np.asarray(arrays["x"], dtype=np.float64) if "x" in arrays else None
        if x is None or x.ndim != 2 or x.shape[1] not in (1, 2, 3):
            raise ValueError(
                f"positions x must have shape (N, dim) with dim 1, 2 or 3, got "
                f"{None if x is None else x.shape}"
            )
        n, dim = x.shape
        groups = {f.group for f in FIELDS.values() if f.group and arrays.get(f.name) is not None}
        for group in groups:
            members = [f.name for f in of_role("state", (group,)) if f.group == group]
            if any(arrays.get(m) is None for m in members):
                raise ValueError(f"{' and '.join(members)} go together ({group}): give all or none")
        self.groups = frozenset(groups)
        for f in of_role("state", _all_groups()):
            present = not f.group or f.group in groups
            setattr(self, f.name, f.make(arrays.get(f.name), n, dim) if present else None)
        self._fluid = None

    def __repr__(self) -> str:
        return f"Particles(n={self.n}, dim={self.dim}, fields={list(self.arrays())})"

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    @property
    def fluid(self) -> np.ndarray:
        """Boolean mask of fluid particles (cached; kinds only change by
        :meth:`permute`)."""
        if self._fluid is None or self._fluid.shape != self.kind.shape:
            self._fluid = self.kind == FLUID
        return self._fluid

    def add_group(self, group: str, **arrays) -> None:
        """Give the particles an optional group of fields (``heat``: ``T``
        and ``k``), each from ``arrays`` or its default."""
        for f in of_role("state", (group,)):
            if f.group == group:
                setattr(self, f.name, f.make(arrays.get(f.name), self.n, self.dim))
        self.groups = self.groups | {group}

    def arrays(self, flag: str | None = None) -> dict[str, np.ndarray]:
        """Every state field present by name; with ``flag`` (``checkpoint``,
        ``snapshot`` or ``permute``) only those declared so."""
        return {
            f.name: getattr(self, f.name)
            for f in of_role("state", self.groups)
            if flag is None or getattr(f, flag)
        }

    def permute(self, order: np.ndarray) -> None:
        """Reorder every array by ``order`` (e.g. a cell sort, for locality)."""
        for name, a in self.arrays("permute").items():
            setattr(self, name, np.ascontiguousarray(a[order]))
        self._fluid = None

    @classmethod
    def concat(cls, *parts: Particles) -> Particles:
        """Join particle sets (ids renumbered from 0). A field of an optional
        group that some parts carry takes its default in the others (no
        temperature: T = 0 K and k = 0, insulating)."""
        groups = set().union(*(q.groups for q in parts))
        names = [f.name for f in of_role("state", groups) if f.name not in ("id", "p")]
        out = {}
        for name in names:
            f = FIELDS[name]
            out[name] = np.concatenate(
                [
                    getattr(q, name)
                    if getattr(q, name, None) is not None
                    else f.make(None, q.n, q.dim)
                    for q in parts
                ]
            )
        return cls(**out)


def _all_groups() -> set[str]:
    return {f.group for f in FIELDS.values() if f.group}
