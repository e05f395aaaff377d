"""The particle set: one struct-of-arrays container for fluid and walls."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

FLUID, WALL = 0, 1


@dataclass
class Particles:
    """Fluid and wall particles, told apart by ``kind``.

    Attributes
    ----------
    x : (N, dim) float64
        Position [m].
    v : (N, dim) float64
        Velocity [m/s]; for walls the prescribed wall velocity.
    m : (N,) float64
        Mass [kg] (per unit depth in 2D).
    rho : (N,) float64
        Density [kg/m^3].
    kind : (N,) int8
        0 fluid, 1 wall.
    id : (N,) int64
        Permanent particle number, unchanged by reordering.
    p : (N,) float64
        Pressure [Pa], from the equation of state (derived each step).
    T : (N,) float64 or None
        Temperature [K] (runs with heat conduction, :mod:`smoothflow.heat`).
    k : (N,) float64 or None
        Thermal conductivity [W/(m K)]; a wall particle with k > 0 holds its
        temperature, with k = 0 it insulates.
    """

    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    rho: np.ndarray
    kind: np.ndarray
    id: np.ndarray = field(default=None)
    p: np.ndarray = field(default=None)
    T: np.ndarray = field(default=None)
    k: np.ndarray = field(default=None)

    def __post_init__(self):
        self.x = np.array(self.x, dtype=np.float64)
        n, dim = self.x.shape
        if dim not in (1, 2, 3):
            raise ValueError(f"positions must have 1, 2 or 3 columns, got {dim}")
        self.v = np.array(np.broadcast_to(self.v, (n, dim)), dtype=np.float64)
        self.m = np.array(np.broadcast_to(self.m, (n,)), dtype=np.float64)
        self.rho = np.array(np.broadcast_to(self.rho, (n,)), dtype=np.float64)
        self.kind = np.array(np.broadcast_to(self.kind, (n,)), dtype=np.int8)
        self.id = np.arange(n, dtype=np.int64) if self.id is None else np.asarray(self.id, np.int64)
        self.p = np.zeros(n) if self.p is None else np.asarray(self.p, np.float64)
        if (self.T is None) != (self.k is None):
            raise ValueError("T and k go together: give both (heat conduction) or neither")
        if self.T is not None:
            self.T = np.array(np.broadcast_to(self.T, (n,)), dtype=np.float64)
            self.k = np.array(np.broadcast_to(self.k, (n,)), dtype=np.float64)
        self._fluid = None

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

    def arrays(self) -> dict[str, np.ndarray]:
        """Every per-particle field by name (T and k only with heat conduction)."""
        return {
            f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None
        }

    def permute(self, order: np.ndarray) -> None:
        """Reorder every array by ``order`` (e.g. a cell sort, for locality)."""
        for name, a in self.arrays().items():
            setattr(self, name, np.ascontiguousarray(a[order]))
        self._fluid = None

    @classmethod
    def concat(cls, *parts: Particles) -> Particles:
        """Join particle sets (ids renumbered from 0). If some carry a
        temperature, the others get T = 0 K and k = 0 (insulating)."""
        heat = {}
        if any(q.T is not None for q in parts):
            heat = {
                f: np.concatenate(
                    [getattr(q, f) if q.T is not None else np.zeros(q.n) for q in parts]
                )
                for f in ("T", "k")
            }
        return cls(
            x=np.concatenate([q.x for q in parts]),
            v=np.concatenate([q.v for q in parts]),
            m=np.concatenate([q.m for q in parts]),
            rho=np.concatenate([q.rho for q in parts]),
            kind=np.concatenate([q.kind for q in parts]),
            **heat,
        )
