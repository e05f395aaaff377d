"""Neighbour search: cell-linked list (production) and brute force (oracle).

Both give the same CSR structure: the neighbours of particle ``i`` are
``nbr_j[nbr_start[i]:nbr_start[i + 1]]``, every ``j != i`` closer than the
search radius (minimum image on periodic axes).
"""

from __future__ import annotations

import numpy as np

from ._core import neighbours as core
from .domain import Domain


class CellList:
    """Cell-linked list with cells at least ``radius + skin`` wide.

    With ``skin > 0`` it is a Verlet list: built with radius ``radius + skin``
    and reused until some particle has moved more than ``skin / 2`` since the
    build, so that no pair closer than ``radius`` can be missing. The list
    then also holds pairs a little beyond ``radius``; kernels are zero there.

    On periodic axes the box is split into ``floor(L / radius)`` equal cells
    (so ``L >= radius`` is required, and ``L >= 2 radius`` for the minimum
    image to be unique); elsewhere the grid spans the particles' extent.

    After :meth:`update`, :attr:`order` holds the particle ids sorted by cell,
    which :meth:`Simulation.reorder` uses to put particles in memory order.
    """

    def __init__(self, domain: Domain, radius: float, skin: float = 0.0):
        self.domain = domain
        self.skin = float(skin)
        self.radius = float(radius) + self.skin
        self.builds = 0
        self._x0 = None
        dim = domain.dim
        for d in range(dim):
            L = domain.hi[d] - domain.lo[d]
            if domain.periodic[d] and L < 2.0 * self.radius:
                raise ValueError(
                    f"periodic axis {d} is {L:g} long; it must be at least twice the "
                    f"kernel support ({2 * self.radius:g}) for the minimum image to be unique"
                )
        self.period = domain.period
        self.periodic = np.zeros(3, np.bool_)
        self.periodic[:dim] = domain.periodic
        self.nbr_start = np.zeros(1, np.int64)
        self.nbr_j = np.zeros(0, np.int32)
        self.order = np.zeros(0, np.int64)

    def _grid(self, x):
        dim = x.shape[1]
        lo = np.zeros(dim)
        cell = np.ones(dim)
        ncell = np.ones(3, np.int64)
        for d in range(dim):
            if self.periodic[d]:
                L = self.period[d]
                ncell[d] = max(int(L / self.radius), 1)
                lo[d] = self.domain.lo[d]
                cell[d] = L / ncell[d]
            else:
                lo[d] = x[:, d].min()
                extent = x[:, d].max() - lo[d]
                ncell[d] = int(extent / self.radius) + 1
                cell[d] = self.radius
        total = int(np.prod(ncell))
        if total > max(64 * x.shape[0], 1 << 22):
            raise ValueError(
                f"particles spread over {total} search cells for {x.shape[0]} particles "
                f"(extent {np.ptp(x, axis=0)} m): a particle has escaped far from the others"
            )
        return lo, cell, ncell

    def state(self) -> dict[str, np.ndarray]:
        """What a checkpoint needs to rebuild this exact list: the positions
        of the last build while the list is being reused (empty otherwise)."""
        return {"x0": self._x0.copy()} if self._x0 is not None else {}

    def restore(self, state: dict, x: np.ndarray) -> None:
        """Rebuild the list :meth:`state` described (the build is
        deterministic, so the list is the one the saved run was using), or
        force a rebuild at the next :meth:`update`; ``x`` are the current
        positions, which must match the list's particle count."""
        self.invalidate()
        x0 = state.get("x0")
        if x0 is not None and self.skin > 0:
            if x0.shape != x.shape:
                raise ValueError(
                    f"neighbour-list positions {x0.shape} do not match the particles {x.shape}"
                )
            self.build(np.array(x0))

    def invalidate(self) -> None:
        """Force a rebuild at the next :meth:`update` (after a reordering)."""
        self._x0 = None

    def update(self, x: np.ndarray) -> bool:
        """Make the list valid for positions ``x`` (N, dim); returns whether
        it was rebuilt."""
        if (
            self._x0 is not None
            and self._x0.shape == x.shape
            and core.max_displacement2(x, self._x0, self.period) < (0.5 * self.skin) ** 2
        ):
            return False
        self.build(x)
        return True

    def build(self, x: np.ndarray) -> None:
        """Rebuild the list for positions ``x``."""
        n = x.shape[0]
        lo, cell, ncell = self._grid(x)
        cell_of = np.empty(n, np.int64)
        cell_start = np.empty(int(np.prod(ncell)) + 1, np.int64)
        self.order = np.empty(n, np.int64)
        core.sort_by_cell(x, lo, cell, ncell, self.periodic, cell_of, cell_start, self.order)
        if self.nbr_start.shape[0] != n + 1:
            self.nbr_start = np.zeros(n + 1, np.int64)
        self.nbr_j = core.build_neighbour_list(
            x,
            self.radius,
            self.period,
            ncell,
            self.periodic,
            cell_of,
            cell_start,
            self.order,
            self.nbr_start,
        )
        self._x0 = x.copy() if self.skin > 0 else None
        self.builds += 1


class BruteForce:
    """O(N^2) search behind the same interface; the test oracle."""

    def __init__(self, domain: Domain, radius: float):
        self.domain = domain
        self.radius = float(radius)

    def update(self, x: np.ndarray) -> bool:
        n = x.shape[0]
        dx = self.domain.min_image(x[:, None, :] - x[None, :, :])
        close = (dx**2).sum(-1) < self.radius**2
        np.fill_diagonal(close, False)
        self.nbr_start = np.concatenate([[0], np.cumsum(close.sum(1))]).astype(np.int64)
        self.nbr_j = np.nonzero(close)[1].astype(np.int32)
        self.order = np.arange(n)
        return True
