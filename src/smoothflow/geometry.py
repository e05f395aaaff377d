"""Particle lattices for fluid blocks and wall layers."""

from __future__ import annotations

import numpy as np


def lattice(lo, hi, dx: float) -> np.ndarray:
    """Cell-centred square/cubic lattice filling the box ``[lo, hi]``.

    Points sit at ``lo + (k + 1/2) dx``, so a block of width ``L`` holds
    ``round(L / dx)`` particles along that axis and its edges lie half a
    spacing beyond the outermost particles.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    counts = np.rint((hi - lo) / dx).astype(int)
    if np.any(counts < 1):
        raise ValueError(f"box {lo.tolist()}..{hi.tolist()} is thinner than one spacing dx={dx:g}")
    axes = [lo[d] + (np.arange(counts[d]) + 0.5) * dx for d in range(lo.size)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def hexagonal(
    lo, hi, dx: float, up: int, periodic
) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """A 2D hexagonal lattice of area ``dx^2`` per point filling the box
    ``[lo, hi]``, in rows across the ``up`` axis.

    Points lie ``a = dx (2 / sqrt 3)^(1/2)`` apart along a row and rows
    ``b = dx^2 / a`` apart (equilateral triangles), row k at ``lo + (k +
    1/2) b`` and its points a quarter spacing off the cell centres, to one
    side in even rows and to the other in odd ones. A periodic axis holds a
    whole number of spacings (an even number of rows), the spacing across
    it then stretched to keep the area; with both axes periodic the area
    is ``a b`` as they come out. Under pressure, particles move on their
    own less from it than from a square lattice (water under air at rest,
    0.3 s: largest speeds 0.16 against 0.36 m/s, measured), and the
    Rayleigh-Taylor growth rate comes out right from it (docs, validation).

    Returns the points, each one's column (its place along its row: a
    column zigzags by ``a / 2`` from row to row) and ``(a, b)``.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    L = hi - lo
    along = 1 - up
    a, b = dx * (2.0 / np.sqrt(3.0)) ** 0.5, dx * (np.sqrt(3.0) / 2.0) ** 0.5
    if periodic[along]:
        a = L[along] / max(1, round(L[along] / a))
        b = dx * dx / a
    if periodic[up]:
        b = L[up] / max(2, 2 * round(L[up] / (2 * b)))
        a = a if periodic[along] else dx * dx / b
    n, m = int(np.rint(L[along] / a)), int(np.rint(L[up] / b))
    if n < 1 or m < 1:
        raise ValueError(f"box {lo.tolist()}..{hi.tolist()} is thinner than one spacing dx={dx:g}")
    row = np.repeat(np.arange(m), n)
    column = np.tile(np.arange(n), m)
    points = np.empty((n * m, 2))
    points[:, along] = lo[along] + (column + 0.25 + 0.5 * (row % 2)) * a
    points[:, up] = lo[up] + (row + 0.5) * b
    return points, column, (a, b)


def refine(points: np.ndarray, dx: float, level: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split each cell-centred lattice point of spacing ``dx`` into the
    ``2^(dim L)`` centres of its sub-cells of spacing ``dx / 2^L``
    (``L = level[i]``; 0 keeps the point). The sub-lattices tile the parent
    cells exactly, so the volume (and, at the density of the parent, the
    mass) is the parent's. Returns the points and each one's parent index.
    """
    points = np.asarray(points, float)
    dim = points.shape[1]
    out, parent = [], []
    for L in np.unique(level):
        sel = np.nonzero(level == L)[0]
        k = 2**L
        offsets = lattice([-0.5 * dx] * dim, [0.5 * dx] * dim, dx / k)  # k^dim sub-cell centres
        out.append((points[sel, None, :] + offsets[None, :, :]).reshape(-1, dim))
        parent.append(np.repeat(sel, k**dim))
    order = np.argsort(np.concatenate(parent), kind="stable")  # children in parent order
    return np.concatenate(out)[order], np.concatenate(parent)[order]


def tank_walls(size, height: float, dx: float, layers: int) -> np.ndarray:
    """Wall particles of an open-topped box tank ``[0, size]`` (inner faces).

    ``size`` gives the inner extent per axis, the vertical axis (index 1)
    replaced by the wall ``height``. ``layers`` rows of particles lie behind
    the bottom and each side, on the same lattice as :func:`lattice` fluid,
    the first row half a spacing behind each inner face. A side that is not
    a whole number of spacings long has its far wall moved onto its face
    (``size + (k + 1/2) dx``): the lattice alone would put it up to half a
    spacing off, and the fluid would meet the particles away from the face
    its collision plane and pressure sensors sit on.
    """
    size = np.asarray(size, float).copy()
    size[1] = height
    pad = layers * dx
    side = [d for d in range(size.size) if d != 1]
    axes = [-pad + (np.arange(int(np.rint((height + pad) / dx))) + 0.5) * dx]  # floor to top
    for d in side:
        n = int(np.ceil(size[d] / dx - 0.5 - 1e-9))  # lattice centres strictly inside the side
        x = -pad + (np.arange(n + 2 * layers) + 0.5) * dx  # the lattice of the padded box
        shift = size[d] - n * dx  # in (-dx/2, dx/2]; round-off for a whole number of spacings
        if abs(shift) > 1e-9 * dx:
            x[x > n * dx] += shift
        axes.insert(d, x)
    grid = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([g.ravel() for g in grid], axis=1)
    inside = (pts[:, 1] > 0.0) & np.all((pts[:, side] > 0.0) & (pts[:, side] < size[side]), axis=1)
    return pts[~inside]
