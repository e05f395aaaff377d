"""Neighbour search: cell-linked list (production) and brute force (oracle).

Both give the same CSR structure: the neighbours of particle ``i`` are
``nbr_j[nbr_start[i]:nbr_start[i + 1]]``, every ``j != i`` closer than the
search radius. The cell list sees Euclidean separations (periodic
neighbours are image rows, :mod:`smoothflow.halo`); the brute-force oracle
takes the minimum image on periodic axes instead.
"""

from __future__ import annotations

import numpy as np

from ._core import neighbours as core
from .domain import Domain
from .halo import Halo, PeriodicImages


class CellList:
    """Cell-linked list with cells at least ``radius + skin`` wide.

    With ``skin > 0`` it is a Verlet list: built with radius ``radius + skin``
    and reused until some particle has moved more than ``skin / 2`` since the
    build, so that no pair closer than ``radius`` can be missing. The list
    then also holds pairs a little beyond ``radius``; kernels are zero there.

    Separations are Euclidean: across the periodic faces of ``domain`` the
    neighbours are image rows after the owned ones, which :attr:`halo`
    selects at each build (:mod:`smoothflow.halo`; ``nbr_j`` indexes the
    rows of ``halo.append(name, a)`` or ``halo.extended(owner, name)``), and
    :meth:`build` makes lists for the owned rows only. The grid spans the
    positions' extent.

    After a build, :attr:`order` holds the owned rows sorted by cell, which
    :meth:`Model.reorder` uses to put particles in memory order.
    """

    def __init__(self, domain: Domain, radius: float, skin: float = 0.0):
        self.skin = float(skin)
        self.radius = float(radius) + self.skin
        #: the image rows across the periodic faces, within the search radius
        self.halo = PeriodicImages(domain, self.radius) if any(domain.periodic) else Halo()
        self.builds = 0
        #: per-particle smoothing lengths with the image rows (None: uniform)
        self.h = None
        self._x0 = None
        self.nbr_start = np.zeros(1, np.int64)
        self.nbr_j = np.zeros(0, np.int32)
        self.order = np.zeros(0, np.int64)
        #: each owned row's neighbour count at the last build, in the rows'
        #: current order (a reordering permutes it; empty once the rows changed)
        self.counts = np.zeros(0, np.int64)

    def _grid(self, x):
        dim = x.shape[1]
        lo, hi = core.extent(x)
        ncell = np.ones(3, np.int64)
        ncell[:dim] = ((hi - lo) / self.radius).astype(np.int64) + 1
        total = int(np.prod(ncell))
        if total > max(64 * x.shape[0], 1 << 22):
            raise ValueError(
                f"particles spread over {total} search cells for {x.shape[0]} particles "
                f"(extent {np.ptp(x, axis=0)} m): a particle has escaped far from the others"
            )
        return lo, np.full(dim, self.radius), ncell

    def state(self) -> dict[str, np.ndarray]:
        """What a checkpoint needs to rebuild this exact list: the positions
        of the last build while the list is being reused (empty otherwise)."""
        return {"x0": self._x0.copy()} if self._x0 is not None else {}

    def invalidate(self, order: np.ndarray | None = None) -> None:
        """Force a rebuild at the next :meth:`update`; :attr:`order` is void
        until then. With the ``order`` the rows were put in (a reordering),
        :attr:`counts` follows them; without (other rows), it is dropped."""
        self._x0 = None
        self.order = np.zeros(0, np.int64)
        same = order is not None and len(order) == len(self.counts)
        self.counts = self.counts[order] if same else np.zeros(0, np.int64)

    def valid(self, x: np.ndarray) -> bool:
        """Whether the list still holds every pair closer than ``radius``
        for the owned positions ``x`` (N, dim): built for as many particles,
        none of which has moved ``skin / 2`` since."""
        return (
            self._x0 is not None
            and self._x0.shape == x.shape
            and core.max_displacement2(x, self._x0) < (0.5 * self.skin) ** 2
        )

    def moved(self, x: np.ndarray) -> float:
        """The largest distance a particle has moved since the build (inf
        without a reusable list for as many particles)."""
        if self._x0 is None or self._x0.shape != x.shape:
            return np.inf
        return float(np.sqrt(core.max_displacement2(x, self._x0)))

    def update(self, x: np.ndarray) -> bool:
        """Make the list valid for the owned positions ``x`` (N, dim);
        returns whether it was rebuilt."""
        if self.valid(x):
            return False
        self.build(x)
        return True

    def build(
        self, x: np.ndarray, h: np.ndarray | None = None, kappa: float = 0.0, kinds=None
    ) -> None:
        """Rebuild for the owned positions ``x`` (N, dim), inside the box on
        periodic axes: select the images, then the lists of the N owned rows
        over the owned and image rows. With per-particle smoothing lengths
        ``h`` (N,) (variable resolution) a pair is kept within ``kappa h_ij +
        skin`` (``h_ij = (h_i + h_j) / 2``, at most the list's radius), and
        :attr:`h` holds them with the image rows for the pair passes. With
        ``kinds`` (the particles: the owner of the ``kind`` field) a wall
        particle's row lists its fluid neighbours only."""
        n = x.shape[0]
        self.halo.select(x)
        kind = None if kinds is None else self.halo.extended(kinds, "kind")[0]
        x = self.halo.append("x", x)
        self.h = None if h is None else self.halo.append("h", h)
        if h is not None and kappa * h.max(initial=0.0) + self.skin > self.radius * (1 + 1e-12):
            raise ValueError(
                f"a particle's support kappa h = {kappa * h.max():g} m is beyond the "
                f"neighbour search radius {self.radius - self.skin:g} m"
            )
        n_all = x.shape[0]
        lo, cell, ncell = self._grid(x)
        cell_of = np.empty(n_all, np.int64)
        cell_start = np.empty(int(np.prod(ncell)) + 1, np.int64)
        order = np.empty(n_all, np.int64)
        core.sort_by_cell(x, lo, cell, ncell, cell_of, cell_start, order)
        self.order = order if n == n_all else order[order < n]
        if self.nbr_start.shape[0] != n + 1:
            self.nbr_start = np.zeros(n + 1, np.int64)
        self.nbr_j = core.build_neighbour_list(
            x,
            n,
            self.radius,
            ncell,
            cell_of,
            cell_start,
            order,
            self.nbr_start,
            self.h,
            kappa,
            self.skin,
            kind,
        )
        self._x0 = x[:n].copy() if self.skin > 0 else None
        self.counts = np.diff(self.nbr_start)
        self.builds += 1


class BruteForce:
    """O(N^2) search behind the same interface; the test oracle."""

    def __init__(self, domain: Domain, radius: float):
        self.domain = domain
        self.radius = float(radius)
        self.h = None

    def update(self, x: np.ndarray) -> bool:
        n = x.shape[0]
        dx = self.domain.min_image(x[:, None, :] - x[None, :, :])
        close = (dx**2).sum(-1) < self.radius**2
        np.fill_diagonal(close, False)
        self.nbr_start = np.concatenate([[0], np.cumsum(close.sum(1))]).astype(np.int64)
        self.nbr_j = np.nonzero(close)[1].astype(np.int32)
        self.order = np.arange(n)
        return True
