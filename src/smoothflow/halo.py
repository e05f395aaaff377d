"""The halo: image rows after the owned particles, so that pair passes see
plain Euclidean separations.

A pair pass loops over the N owned particles (the rows that have a
neighbour list) and reads its neighbours ``j`` from arrays of N + M rows:
the owned rows, then M images. A :class:`Halo` decides which images exist
(:meth:`Halo.select`, at each neighbour build) and writes their rows
(:meth:`Halo.fill`, before each pass that reads a field of the neighbours).
:class:`PeriodicImages` makes them from the particles within reach of a
periodic face, shifted by the box length; a domain-decomposed run will make
them from other processes' particles behind the same two methods (only the
implicit viscous solve asks for :attr:`Halo.sources`, which assumes local
images).

The model keeps each field a pass reads in one buffer of N + M rows and
its owned array as a view of the first N (:meth:`Halo.extended`), so passes
write owned rows in place and only the M image rows are copied.
"""

from __future__ import annotations

import numpy as np

from ._core.update import copy_rows
from .domain import Domain

#: particle fields that change only at a neighbour build (a restore, a
#: migration, a refinement): :meth:`Halo.extended` fills their images once
#: per selection and buffer (of the 27 fills of a 3D step, 8 were of the
#: mass and the kind)
STATIC_FIELDS = ("m", "kind", "phase", "id")


class Halo:
    """No images: every field is its owned array (an open box, one process).

    Attributes
    ----------
    n_images : int
        M, the image rows after the owned ones.
    """

    n_images = 0
    #: filling images is an exchange every process takes part in (over
    #: several processes), so :meth:`append` and :meth:`extended` fill even
    #: where none come
    collective = False

    def __init__(self):
        self._buffers: dict[str, np.ndarray] = {}
        # the buffers whose images are current: the STATIC_FIELDS' since the
        # last selection, the held fields' since the hold
        self._static: dict[str, np.ndarray] = {}
        self._holding: frozenset = frozenset()

    def hold(self, names: tuple[str, ...]) -> None:
        """Fill the images of the fields ``names`` once until :meth:`release`:
        their owned rows do not change in between (the positions and
        velocities from a density-rate evaluation to the acceleration at
        the same state, :meth:`~smoothflow.model.Model.rhs`)."""
        self.release()
        self._holding = frozenset(names)

    def release(self) -> None:
        """The held fields' images are filled again at their next use."""
        for name in self._holding - set(STATIC_FIELDS):
            self._static.pop(name, None)
        self._holding = frozenset()

    def select(self, x: np.ndarray) -> None:
        """Choose the images for the owned positions ``x`` (N, dim); called
        at every neighbour build, which the images then serve until the next."""

    def fill(self, name: str, a: np.ndarray) -> None:
        """Write the image rows ``a[N:]`` of field ``name`` from its owned
        rows ``a[:N]`` (positions are shifted to the image's place)."""

    def fill_all(self, fields: dict[str, np.ndarray]) -> None:
        """:meth:`fill` each of ``fields`` (name: buffer); over several
        processes in one exchange."""
        for name, a in fields.items():
            self.fill(name, a)

    @property
    def sources(self) -> np.ndarray:
        """The owned row each image copies (M,), for solves that iterate
        over image values within one pass; only for local images."""
        return np.zeros(0, np.int64)

    def extended(self, owner, *names: str) -> tuple[np.ndarray, ...]:
        """The arrays ``owner.<name>`` (N rows) with their image rows: each
        an (N + M)-row buffer whose first N rows are ``owner.<name>``, which
        is made a view of it (so a pass writes owned rows in place; a field
        rebound since, by a reorder or a restore, is copied in again). The
        :data:`STATIC_FIELDS` are filled once per selection and buffer, the
        held ones (:meth:`hold`) once per hold."""
        return self.extended_groups((owner, names))

    def extended_groups(self, *groups) -> tuple[np.ndarray, ...]:
        """:meth:`extended` of each ``(owner, names)`` of ``groups`` (the
        particles' fields and the workspace's, say), in that order, with the
        images filled in one :meth:`fill_all` (over several processes one
        exchange: a pass asks for what it reads at once)."""
        m = self.n_images
        if m == 0 and not self.collective:
            return tuple(getattr(owner, name) for owner, names in groups for name in names)
        out, stale = [], {}
        for owner, names in groups:
            for name in names:
                a = getattr(owner, name)
                n = a.shape[0]
                buf = self._buffers.get(name)
                if buf is None or a.base is not buf or buf.shape[0] != n + m:
                    buf = np.empty((n + m, *a.shape[1:]), a.dtype)
                    buf[:n] = a
                    setattr(owner, name, buf[:n])
                    self._buffers[name] = buf
                if self._static.get(name) is not buf:
                    stale[name] = buf
                    if name in STATIC_FIELDS or name in self._holding:
                        self._static[name] = buf
                out.append(buf)
        self.fill_all(stale)
        return tuple(out)

    def _check_rows(self, name: str, a: np.ndarray, n: int) -> None:
        """Raise ValueError unless ``a`` has the ``n`` owned rows and the
        images, in one C-contiguous block (the image rows are written in place)."""
        if a.shape[0] != n + self.n_images:
            raise ValueError(
                f"field {name!r} has {a.shape[0]} rows; the halo serves {n} owned particles "
                f"and {self.n_images} images"
            )
        if not a.flags.c_contiguous:
            raise ValueError(f"field {name!r} is not C-contiguous (a view of a larger array?)")

    def append(self, name: str, a: np.ndarray) -> np.ndarray:
        """``a`` (N rows) with its image rows, in a new array (``a`` itself
        when there are none, unless :attr:`collective`): for neighbour builds
        and one-off searches."""
        if self.n_images == 0 and not self.collective:
            return a
        buf = np.empty((a.shape[0] + self.n_images, *a.shape[1:]), a.dtype)
        buf[: a.shape[0]] = a
        self.fill(name, buf)
        return buf


class PeriodicImages(Halo):
    """Images of the particles within ``width`` of a periodic face, shifted
    by the box length across it; corners (a particle near two periodic faces)
    get the images of images. With ``width`` = support + Verlet skin and
    positions wrapped into the box at each build, every pair closer than the
    support until the next build is a pair of an owned particle with an owned
    particle or an image (positions move less than skin / 2 in between).

    Parameters
    ----------
    domain : Domain
        The box; images are made across its periodic axes.
    width : float
        How far from a face a particle gets an image [m]; a periodic axis
        must be at least twice as long (each pair then has one image within
        reach: the minimum image).
    """

    def __init__(self, domain: Domain, width: float):
        super().__init__()
        for d in range(domain.dim):
            L = domain.hi[d] - domain.lo[d]
            if domain.periodic[d] and L < 2.0 * width:
                raise ValueError(
                    f"periodic axis {d} is {L:g} long; it must be at least twice the "
                    f"kernel support plus skin ({2 * width:g}) for the images to be unique"
                )
        self.domain = domain
        self.width = float(width)
        self._src = np.zeros(0, np.int64)
        self._shift = np.zeros((0, domain.dim))
        self._n = 0

    @property
    def n_images(self) -> int:
        return self._src.shape[0]

    @property
    def sources(self) -> np.ndarray:
        return self._src

    def select(self, x: np.ndarray) -> None:
        n, dim = x.shape
        src = np.arange(n)
        pos = x.copy()
        shift = np.zeros((n, dim))
        for d, periodic in enumerate(self.domain.periodic):
            if not periodic:
                continue
            lo, hi = self.domain.lo[d], self.domain.hi[d]
            L = hi - lo
            # images of the owned rows and of the images made across earlier axes
            rows = pos[:, d].copy()
            for near, sign in ((rows < lo + self.width, 1.0), (rows >= hi - self.width, -1.0)):
                k = np.flatnonzero(near)
                s = shift[k].copy()
                s[:, d] += sign * L
                src = np.concatenate([src, src[k]])
                shift = np.concatenate([shift, s])
                pos = np.concatenate([pos, x[src[k]] + s])
        self._n = n
        self._src = src[n:]
        self._shift = shift[n:]
        self._static.clear()

    def fill(self, name: str, a: np.ndarray) -> None:
        n = self._n
        self._check_rows(name, a, n)
        if a.ndim == 1:
            a[n:] = a[self._src]
        else:  # a loop over the rows: a third of numpy's fancy indexing at a few hundred rows
            copy_rows(a, n, self._src)
        if name == "x":
            a[n:] += self._shift
