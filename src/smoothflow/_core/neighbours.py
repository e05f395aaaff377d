"""Cell-linked-list neighbour search into a compressed (CSR) neighbour list.

The list for particle ``i`` is ``nbr_j[nbr_start[i]:nbr_start[i+1]]``: every
``j != i`` with ``|x_ij| < radius``, in ascending cell order, for the first
``n`` rows of the positions; ``j`` runs over all rows (the owned particles
and the images after them, :mod:`smoothflow.halo`: separations are plain
Euclidean ones). Cells are at least ``radius`` wide, so the 3^dim
surrounding cells hold every candidate. The build is a serial counting sort of
particles by cell followed by two parallel gather passes (count, then fill);
no atomics, so the result is deterministic for any thread count.
"""

import numba as nb
import numpy as np

from ._fast import FAST


@nb.njit(cache=True)
def sort_by_cell(x, lo, cell, ncell, cell_of, cell_start, cell_particles):
    """Counting sort of particles into cells.

    Outputs: ``cell_of[i]`` the linear cell index of particle i,
    ``cell_start`` (ncells + 1) offsets into ``cell_particles``, the particle
    ids ordered by cell (and by id within a cell).
    """
    n, dim = x.shape
    ncells = cell_start.shape[0] - 1
    for i in range(n):
        lin = 0
        stride = 1
        for d in range(dim):
            c = int(np.floor((x[i, d] - lo[d]) / cell[d]))
            c = min(max(c, 0), ncell[d] - 1)
            lin += c * stride
            stride *= ncell[d]
        cell_of[i] = lin
    cell_start[:] = 0
    for i in range(n):
        cell_start[cell_of[i] + 1] += 1
    for c in range(ncells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        cell_particles[fill[c]] = i
        fill[c] += 1


@nb.njit(cache=True, inline="always", fastmath=FAST)
def _axis_offsets(c, n):
    """First neighbouring cell offset and how many there are."""
    lo = -1 if c > 0 else 0
    hi = 1 if c < n - 1 else 0
    return lo, hi - lo + 1


@nb.njit(cache=True, inline="always", fastmath=FAST)
def _scan(i, x, radius2, ncell, cell_of, cell_start, cell_particles, out, k0, write):
    """Visit the candidates of particle i; count them, and store them if
    ``write``. Returns the number found."""
    dim = x.shape[1]
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    c = cell_of[i]
    cx0 = c % nx
    cy0 = (c // nx) % ny
    cz0 = c // (nx * ny)
    ox0, nox = _axis_offsets(cx0, nx)
    oy0, noy = _axis_offsets(cy0, ny)
    oz0, noz = _axis_offsets(cz0, nz)
    found = 0
    for kz in range(noz):
        cz = cz0 + oz0 + kz
        for ky in range(noy):
            cy = cy0 + oy0 + ky
            for kx in range(nox):
                cx = cx0 + ox0 + kx
                lin = cx + nx * (cy + ny * cz)
                for k in range(cell_start[lin], cell_start[lin + 1]):
                    j = cell_particles[k]
                    if j == i:
                        continue
                    r2 = 0.0
                    for d in range(dim):
                        dx = x[i, d] - x[j, d]
                        r2 += dx * dx
                    if write:
                        if r2 < radius2:
                            out[k0 + found] = j
                            found += 1
                    else:
                        found += r2 < radius2  # branch-free count
    return found


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def build_neighbour_list(x, n, radius, ncell, cell_of, cell_start, cell_particles, nbr_start):
    """Count pass and fill pass over the first ``n`` rows; returns ``nbr_j``
    and fills ``nbr_start`` (n + 1). ``ncell`` always has 3 entries (1 on
    axes beyond ``dim``).
    """
    radius2 = radius * radius
    counts = np.zeros(n, np.int64)
    dummy = np.zeros(1, np.int32)
    for i in nb.prange(n):
        counts[i] = _scan(
            i,
            x,
            radius2,
            ncell,
            cell_of,
            cell_start,
            cell_particles,
            dummy,
            0,
            False,
        )
    nbr_start[0] = 0
    for i in range(n):
        nbr_start[i + 1] = nbr_start[i] + counts[i]
    nbr_j = np.empty(nbr_start[n], np.int32)
    for i in nb.prange(n):
        _scan(
            i,
            x,
            radius2,
            ncell,
            cell_of,
            cell_start,
            cell_particles,
            nbr_j,
            nbr_start[i],
            True,
        )
    return nbr_j


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def max_displacement2(x, x0):
    """``max_i |x_i - x0_i|^2`` (Verlet-list check; a periodic wrap since the
    build counts as the jump it is)."""
    n, dim = x.shape
    out = np.zeros(n)
    for i in nb.prange(n):
        s = 0.0
        for d in range(dim):
            dx = x[i, d] - x0[i, d]
            s += dx * dx
        out[i] = s
    return out.max() if n > 0 else 0.0
