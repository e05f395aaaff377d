"""In-place array updates used by the integrators and the wall geometry."""

import numba as nb
import numpy as np

from ._fast import FAST


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def axpy(y, a, x, mask):
    """``y[i] += a * x[i]`` for rows with ``mask[i]`` true (y, x: (N,) or (N, d))."""
    yf = y.reshape(y.shape[0], -1)
    xf = x.reshape(x.shape[0], -1)
    for i in nb.prange(yf.shape[0]):
        if mask[i]:
            for d in range(yf.shape[1]):
                yf[i, d] += a * xf[i, d]


@nb.njit(cache=True)
def copy_rows(a, n, src):
    """``a[n + k] = a[src[k]]`` (a: C-contiguous, (N + M,) or (N + M, ...)):
    the image rows of a halo (:meth:`smoothflow.halo.PeriodicImages.fill`)."""
    af = a.reshape(a.shape[0], -1)
    for k in range(src.shape[0]):
        for d in range(af.shape[1]):
            af[n + k, d] = af[src[k], d]


@nb.njit(cache=True)
def pack_rows(a, rows, out, col):
    """``out[k, col:col + w] = a[rows[k]]`` (a: (N, w), out: (K, W), 8-byte
    words): a field's rows side by side with other fields' in one buffer
    (the halo over processes, :meth:`smoothflow.parallel.MPIHalo.fill_all`)."""
    for k in range(rows.shape[0]):
        r = rows[k]
        for d in range(a.shape[1]):
            out[k, col + d] = a[r, d]


@nb.njit(cache=True)
def unpack_rows(into, col, a, n):
    """``a[n + k] = into[k, col:col + w]``: :func:`pack_rows` undone into
    the rows from ``n`` on (the image rows)."""
    for k in range(into.shape[0]):
        for d in range(a.shape[1]):
            a[n + k, d] = into[k, col + d]


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def axpy_levels(y, a, tau, x, mask):
    """``y[i] += a * tau[i] * x[i]`` for rows with ``mask[i]`` true and
    ``tau[i] > 0``: an update of the particles of each time level by their
    own step, ``tau[i]`` finest steps (0: between its kicks)."""
    yf = y.reshape(y.shape[0], -1)
    xf = x.reshape(x.shape[0], -1)
    for i in nb.prange(yf.shape[0]):
        if mask[i] and tau[i] > 0.0:
            s = a * tau[i]
            for d in range(yf.shape[1]):
                yf[i, d] += s * xf[i, d]


@nb.njit(cache=True, parallel=True)
def limit_levels(tau, fluid, x, h, kappa, nbr_start, nbr_j, out):
    """One pass of the time-level limiter: ``out[i]`` = ``min(tau[i], 2
    tau[j])`` over the fluid neighbours j of fluid particle i within the
    support of their pair, ``|x_ij| < kappa (h_i + h_j) / 2`` (those it
    interacts with, whatever the list's skin holds besides: the levels do
    not depend on when the list was built). ``tau``, ``fluid``, ``x`` and
    ``h`` with image rows; ``out`` owned rows. Returns how many rows
    changed; repeated until none does, neighbours' steps differ by a factor
    2 at most."""
    n = nbr_start.shape[0] - 1
    dim = x.shape[1]
    changed = np.zeros(n, np.int64)
    for i in nb.prange(n):
        t = tau[i]
        if fluid[i]:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                if fluid[j] and 2.0 * tau[j] < t:
                    r2 = 0.0
                    for d in range(dim):
                        r2 += (x[i, d] - x[j, d]) ** 2
                    if r2 < (0.5 * kappa * (h[i] + h[j])) ** 2:
                        t = 2.0 * tau[j]
        out[i] = t
        changed[i] = t != tau[i]
    return changed.sum()


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def wrap_periodic(x, lo, period):
    """Map coordinates on periodic axes (``period[d] > 0``) into ``[lo, lo + L)``."""
    n, dim = x.shape
    for i in nb.prange(n):
        for d in range(dim):
            if period[d] > 0.0:
                x[i, d] = lo[d] + (x[i, d] - lo[d]) % period[d]


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def collide_planes(x, v, mask, plane_p, plane_n, restitution, gap, hits):
    """Rigid-body collision of particles with planar walls.

    The fluid must stay on the side each unit normal ``plane_n[k]`` points
    to, at least ``gap`` from the plane through ``plane_p[k]``. A particle
    found closer (or beyond) is put back at distance ``gap`` and its normal
    velocity, if it points into the wall, is reflected with the restitution
    coefficient ``e``: ``u_n <- -e u_n`` (seed section 5: collisions handled
    as in rigid-body simulation). ``hits[i]`` counts the collisions of
    particle i in this call.
    """
    n, dim = x.shape
    for i in nb.prange(n):
        hits[i] = 0
        if not mask[i]:
            continue
        for k in range(plane_p.shape[0]):
            dist = 0.0
            for d in range(dim):
                dist += (x[i, d] - plane_p[k, d]) * plane_n[k, d]
            if dist < gap:
                un = 0.0
                for d in range(dim):
                    x[i, d] += (gap - dist) * plane_n[k, d]
                    un += v[i, d] * plane_n[k, d]
                if un < 0.0:
                    for d in range(dim):
                        v[i, d] -= (1.0 + restitution) * un * plane_n[k, d]
                hits[i] += 1


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def fluid_extremes(x, v, a, m, rho, mask, rho0, w_sum, w_bulk, lo, hi, out):
    """Per fluid row: ``|v|^2``, ``|a|^2``, ``|rho/rho0 - 1|`` and whether x lies outside
    the box [lo, hi], into ``out`` (N, 4) (zero on other rows). An expansion
    (rho < rho0) counts only where the kernel sum ``w_sum`` is at least
    ``w_bulk`` (0: everywhere).

    Returns ``max |v|``, ``max |a|``, ``max |rho/rho0 - 1|``, the kinetic energy
    ``sum m |v|^2 / 2``, whether all of them are finite, and the number of fluid
    particles outside the box.
    """
    n, dim = v.shape
    for i in nb.prange(n):
        sv = 0.0
        sa = 0.0
        e = 0.0
        away = 0.0
        if mask[i]:
            for d in range(dim):
                sv += v[i, d] * v[i, d]
                sa += a[i, d] * a[i, d]
                if not (lo[d] <= x[i, d] <= hi[d]):
                    away = 1.0
            e = rho[i] / rho0 - 1.0
            e = e if e >= 0.0 or w_sum[i] >= w_bulk else 0.0
            e = abs(e)
        out[i, 0] = sv
        out[i, 1] = sa
        out[i, 2] = e
        out[i, 3] = away
    m0 = m1 = m2 = ke = 0.0
    finite = True
    outside = 0
    for i in range(n):
        finite = (
            finite and np.isfinite(out[i, 0]) and np.isfinite(out[i, 1]) and np.isfinite(out[i, 2])
        )
        m0 = max(m0, out[i, 0])
        m1 = max(m1, out[i, 1])
        m2 = max(m2, out[i, 2])
        ke += 0.5 * m[i] * out[i, 0]
        outside += int(out[i, 3])
    return np.sqrt(m0), np.sqrt(m1), m2, ke, finite, outside
