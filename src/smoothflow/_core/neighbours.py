"""Cell-linked-list neighbour search into a compressed (CSR) neighbour list.

The list for particle ``i`` is ``nbr_j[nbr_start[i]:nbr_start[i+1]]``: every
``j != i`` with ``|x_ij| < radius`` (for a wall row, if asked, every
fluid one), in ascending cell order (until the
Adami wall model puts a wall particle's fluid neighbours first), for the first
``n`` rows of the positions; ``j`` runs over all rows (the owned particles
and the images after them, :mod:`smoothflow.halo`: separations are plain
Euclidean ones). Cells are at least ``radius`` wide, so the 3^dim
surrounding cells hold every candidate. The build is a serial counting sort of
particles by cell, a copy of the positions in that order, and two parallel
passes over it (count, then fill); no atomics, so the result is
deterministic for any thread count.
"""

import numba as nb
import numpy as np

from ._fast import FAST


@nb.njit(cache=True)
def extent(x):
    """``(lo, hi)``: the smallest and largest coordinate on each axis, in
    one pass (NumPy's ``x.min(0)`` and ``x.max(0)`` on an (N, dim) array
    took 7 ms for 103k particles, a quarter of a 2D build)."""
    n, dim = x.shape
    if n == 0:
        return np.zeros(dim), np.zeros(dim)
    lo = x[0].copy()
    hi = x[0].copy()
    for i in range(1, n):
        for d in range(dim):
            lo[d] = min(lo[d], x[i, d])
            hi[d] = max(hi[d], x[i, d])
    return lo, hi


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


@nb.njit(cache=True, inline="always")
def _axis_offsets(c, n):
    """First neighbouring cell offset and how many there are."""
    lo = -1 if c > 0 else 0
    hi = 1 if c < n - 1 else 0
    return lo, hi - lo + 1


@nb.njit(cache=True, inline="always")
def _rows(c, ncell, cell_start, rows):
    """The candidate blocks of a particle in cell ``c``: for each of the
    3^(dim-1) rows of neighbouring cells along y and z, the range of
    ``cell_particles`` that its (up to 3) cells along x fill, one block
    since cells are numbered x fastest. Writes ``rows[r] = (start, end)``
    and returns the number of rows."""
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    cx0 = c % nx
    cy0 = (c // nx) % ny
    cz0 = c // (nx * ny)
    ox0, nox = _axis_offsets(cx0, nx)
    oy0, noy = _axis_offsets(cy0, ny)
    oz0, noz = _axis_offsets(cz0, nz)
    r = 0
    for kz in range(noz):
        for ky in range(noy):
            first = cx0 + ox0 + nx * (cy0 + oy0 + ky + ny * (cz0 + oz0 + kz))
            rows[r, 0] = cell_start[first]
            rows[r, 1] = cell_start[first + nox]
            r += 1
    return r


@nb.njit(cache=True, inline="always")
def _position(x, i, dim):
    """The coordinates of particle i, zero beyond ``dim``."""
    return x[i, 0], x[i, 1] if dim > 1 else 0.0, x[i, 2] if dim > 2 else 0.0


@nb.njit(cache=True, inline="always")
def _r2(xs, k, xi0, xi1, xi2, dim):
    """``|x_i - xs_k|^2``, summed in one order (both passes round alike)."""
    d = xi0 - xs[0, k]
    r2 = d * d
    if dim > 1:
        d = xi1 - xs[1, k]
        r2 += d * d
    if dim > 2:
        d = xi2 - xs[2, k]
        r2 += d * d
    return r2


@nb.njit(cache=True, inline="always")
def _reach2(radius2, hv, kappa, skin, i, j):
    """The squared search radius of pair (i, j): ``radius^2``, or with
    per-particle smoothing lengths ``hv`` ``(kappa h_ij + skin)^2``."""
    if hv is None:
        return radius2
    r = kappa * 0.5 * (hv[i] + hv[j]) + skin
    return r * r


#: the particle kind whose rows list every neighbour (:func:`build_neighbour_list`)
FLUID = 0


@nb.njit(cache=True)
def _fluid_in_cell_order(x, kind, cell_of, cell_particles, ncells):
    """The fluid rows in cell order (the order of ``cell_particles``):
    ``(start, rows, xs)``, ``start`` (ncells + 1) their offsets per cell,
    ``xs`` (dim, nf) their positions; empty without ``kind``."""
    dim = x.shape[1]
    start = np.zeros(ncells + 1 if kind is not None else 1, np.int64)
    if kind is None:
        return start, np.zeros(0, np.int64), np.zeros((dim, 0))
    for j in range(x.shape[0]):
        if kind[j] == FLUID:
            start[cell_of[j] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    rows = np.empty(start[ncells], np.int64)
    xs = np.empty((dim, start[ncells]))
    w = 0
    for k in range(cell_particles.shape[0]):
        j = cell_particles[k]
        if kind[j] == FLUID:
            rows[w] = j
            for d in range(dim):
                xs[d, w] = x[j, d]
            w += 1
    return start, rows, xs


@nb.njit(cache=True, parallel=True)
def build_neighbour_list(
    x, n, radius, ncell, cell_of, cell_start, cell_particles, nbr_start, hv, kappa, skin, kind
):
    """Count pass and fill pass over the first ``n`` rows; returns ``nbr_j``
    and fills ``nbr_start`` (n + 1). ``ncell`` always has 3 entries (1 on
    axes beyond ``dim``).

    With per-particle smoothing lengths ``hv`` (all rows; None: uniform) a
    pair is kept within its own support plus skin, ``kappa h_ij + skin``
    with ``h_ij = (h_i + h_j) / 2``; ``radius`` (the cell width) must then
    be at least the largest of these.

    With ``kind`` (all rows; None: every row lists every neighbour) the row
    of a particle that is not fluid (a wall particle) lists its fluid
    neighbours only, found among the fluid rows alone (copied in cell order
    too): the wall passes sum over those, and the scan of a wall particle
    far from the fluid is empty. On the 3D bench case (78 % of the
    particles walls) the wall-wall pairs were 70 % of the list (669k of
    954k pairs at 10 across); at 12 across, two threads, back to back with
    the full lists, the neighbour stage took 2.9-3.3 ms a step against
    4.5-4.7 (the step's total within the host's noise).

    The positions are first copied in cell order, one array per axis, so
    that the candidates in a row of neighbouring cells are one contiguous
    block: the count pass is a vectorised sum over it. The list is the same
    as a particle-by-particle scan of the 3^dim cells (same pairs, same
    order). No fast-math here: both passes must round ``r^2`` alike (a
    contracted or reassociated sum in one pass and not the other could
    count a pair at the radius that the fill then misses). Measured on the
    dam break, one thread, loaded machine, against that scan: 103k
    particles in 2D 61-120 -> 27-38 ms per build, 105k in 3D 440-480 ->
    220-290 ms.
    """
    radius2 = radius * radius
    n_all, dim = x.shape
    xs = np.empty((dim, n_all))
    for k in nb.prange(n_all):
        j = cell_particles[k]
        for d in range(dim):
            xs[d, k] = x[j, d]
    f_start, f_rows, f_xs = _fluid_in_cell_order(
        x, kind, cell_of, cell_particles, cell_start.shape[0] - 1
    )
    nrows = 3 ** (dim - 1)
    counts = np.zeros(n, np.int64)
    for i in nb.prange(n):
        rows = np.empty((nrows, 2), np.int64)
        xi0, xi1, xi2 = _position(x, i, dim)
        start, src, pos = cell_start, cell_particles, xs
        itself = 1  # i is among its own candidates
        if kind is not None and kind[i] != FLUID:  # among the fluid rows (i is not one)
            start, src, pos = f_start, f_rows, f_xs
            itself = 0
        r = _rows(cell_of[i], ncell, start, rows)
        found = 0
        for b in range(r):
            for k in range(rows[b, 0], rows[b, 1]):
                reach2 = _reach2(radius2, hv, kappa, skin, i, src[k])
                found += _r2(pos, k, xi0, xi1, xi2, dim) < reach2
        counts[i] = found - itself
    nbr_start[0] = 0
    for i in range(n):
        nbr_start[i + 1] = nbr_start[i] + counts[i]
    nbr_j = np.empty(nbr_start[n], np.int32)
    for i in nb.prange(n):
        rows = np.empty((nrows, 2), np.int64)
        xi0, xi1, xi2 = _position(x, i, dim)
        start, src, pos = cell_start, cell_particles, xs
        if kind is not None and kind[i] != FLUID:
            start, src, pos = f_start, f_rows, f_xs
        r = _rows(cell_of[i], ncell, start, rows)
        w = nbr_start[i]
        for b in range(r):
            for k in range(rows[b, 0], rows[b, 1]):
                j = src[k]
                if (
                    _r2(pos, k, xi0, xi1, xi2, dim) < _reach2(radius2, hv, kappa, skin, i, j)
                    and j != i
                ):
                    nbr_j[w] = j
                    w += 1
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


@nb.njit(cache=True)
def _gcd(a, b):
    while b:
        a, b = b, a % b
    return a


@nb.njit(cache=True, parallel=True)
def level_lists(w, nbr_start, nbr_j, start_now, j_now, start_coarser, unit):
    """The pairs of a step on time levels, from the full list: ``w`` the
    rows' kick weights in finest steps (whole numbers; image rows included;
    0: between its kicks). For each row kicked now, its neighbours kicked
    now (``start_now``, ``j_now``; ``j_now`` must hold ``len(nbr_j)``), and
    those of larger weight, each ``(w_j - w_i) / unit_i`` times
    (``start_coarser`` and the list returned), ``unit_i`` (owned rows) the
    greatest common divisor of the differences: ``w_i`` times the first sum
    plus ``unit_i`` times the second gives each pair the weight ``max(w_i,
    w_j)`` (with power-of-two levels ``unit_i = w_i`` or a multiple, and no
    pair repeated more than ``w_j / w_i - 1`` times). Rows not kicked now get
    empty lists. Returns the length of ``j_now`` used and the coarser list."""
    n = nbr_start.shape[0] - 1
    for i in nb.prange(n):
        a = c = 0
        wi = int(w[i] + 0.5)
        u = 0
        if wi > 0:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                wj = int(w[nbr_j[k]] + 0.5)
                a += wj > 0
                if wj > wi:
                    u = _gcd(u, wj - wi)
            if u > 0:
                for k in range(nbr_start[i], nbr_start[i + 1]):
                    wj = int(w[nbr_j[k]] + 0.5)
                    if wj > wi:
                        c += (wj - wi) // u
        unit[i] = u
        start_now[i + 1] = a
        start_coarser[i + 1] = c
    start_now[0] = start_coarser[0] = 0
    for i in range(n):
        start_now[i + 1] += start_now[i]
        start_coarser[i + 1] += start_coarser[i]
    j_coarser = np.empty(start_coarser[n], nbr_j.dtype)
    for i in nb.prange(n):
        wi = int(w[i] + 0.5)
        if wi > 0:
            a, c = start_now[i], start_coarser[i]
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                wj = int(w[j] + 0.5)
                if wj > 0:
                    j_now[a] = j
                    a += 1
                if wj > wi:
                    for _ in range((wj - wi) // unit[i]):
                        j_coarser[c] = j
                        c += 1
    return start_now[n], j_coarser


@nb.njit(cache=True, parallel=True)
def pairs_with(rows, members, nbr_start, nbr_j, start_out, j_out):
    """The part of a neighbour list from the ``rows`` (owned rows) to the
    ``members`` (image rows included): for each row with ``rows[i]``, its
    neighbours with ``members[j]`` (``start_out``, ``j_out``; ``j_out``
    must hold ``len(nbr_j)``); the other rows get empty lists. Returns the
    length of ``j_out`` used."""
    n = nbr_start.shape[0] - 1
    for i in nb.prange(n):
        c = 0
        if rows[i]:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                c += members[nbr_j[k]]
        start_out[i + 1] = c
    start_out[0] = 0
    for i in range(n):
        start_out[i + 1] += start_out[i]
    for i in nb.prange(n):
        if rows[i]:
            c = start_out[i]
            for k in range(nbr_start[i], nbr_start[i + 1]):
                if members[nbr_j[k]]:
                    j_out[c] = nbr_j[k]
                    c += 1
    return start_out[n]
