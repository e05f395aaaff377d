"""The SPH rates of seed section 4.3, as gather passes over a CSR neighbour list.

Stages, each a barrier for the next (all particles finish one before any
reads its result):

1. :func:`pressure` -- equation of state p = f(rho), seed eq. (14).
2. :func:`adami_wall` -- wall pressure, density and ghost velocity
   (Adami, Hu & Adams 2012), only with that wall model.
3. ``velocity_gradient`` -- <grad u> (seed eq. 13), D and sigma
   (seed eq. 15), and the continuity rate (seed eq. 12) with optional
   density diffusion, fused in one pass;
4. ``momentum`` -- du/dt of seed eq. (16) in its symmetric form:

the two fused pair passes, one implementation each, written out per
dimension in :mod:`.physics2d` and :mod:`.physics3d`, with their scalars in
one :class:`PairParams` record; then, with the mirror form of the
artificial viscosity against walls, :func:`mirror_wall_viscosity` (its wall
normals from :func:`wall_normals` at each neighbour build).

Array arguments: ``x, v (N, dim)``; ``m, rho, p (N,)``; ``kind (N,) int8``
(0 fluid, 1 wall); ``v_visc (N, dim)`` is the velocity the viscous terms
see (the particle velocity for fluid, the ghost velocity for Adami walls);
``sigma (N, dim, dim)``. After the neighbour list, ``h, hv``: the scheme's
smoothing length and, at variable resolution, the per-particle ones (image
rows included; None otherwise); every pair term then takes ``h_ij = (h_i +
h_j) / 2`` (:func:`.kernels.pair_h`) in the kernel, in ``eta^2 = 0.01
h_ij^2`` and in the delta-SPH and Monaghan terms.
"""

from typing import NamedTuple

import numba as nb
import numpy as np

from ._fast import FAST
from .kernels import kernel, pair_h

FLUID, WALL = 0, 1


class PairParams(NamedTuple):
    """The scalars of the fused pair passes (:mod:`.physics2d`,
    :mod:`.physics3d`), by name: one record instead of a dozen positional
    floats, so that two swapped values cannot pass silently. Built by
    :meth:`smoothflow.scheme.Scheme.pair_params` with the exact types below
    (numba compiles once per combination of types)."""

    h: float  # smoothing length [m]
    kid: int  # kernel id
    sigma_k: float  # kernel normalisation
    visc: int  # VISC_*
    mu: float  # dynamic viscosity of the stress form [Pa s]
    lam: float  # second viscosity [Pa s]
    c0: float  # sound speed [m/s]
    alpha: float  # Monaghan artificial viscosity
    beta: float
    wall_continuity: bool  # walls get a continuity rate (dynamic boundary particles)
    wall_av: int  # WALL_AV_*: what the artificial viscosity sees of a wall neighbour
    p_background: float  # background pressure of the multiphase momentum form [Pa]


TAIT, LINEAR = 0, 1
VISC_NONE, VISC_STRESS, VISC_MORRIS = 0, 1, 2
NEWTONIAN, POWER_LAW, CROSS, CARREAU, BINGHAM, HERSCHEL_BULKLEY, MENDES_DUTRA = 0, 1, 2, 3, 4, 5, 6
PAPANASTASIOU, CAP = 0, 1
WALL_AV_VELOCITY, WALL_AV_MIRROR = 0, 1


@nb.njit(cache=True, inline="always", fastmath=FAST)
def separation(x, i, j):
    """``x_ij = x_i - x_j`` as three scalars, and ``r_ij^2``; the third
    component is 0 in 2D and the last two in 1D. (Periodic neighbours are
    image rows, :mod:`smoothflow.halo`: no minimum image here.)"""
    dim = x.shape[1]
    d0 = x[i, 0] - x[j, 0]
    d1 = x[i, 1] - x[j, 1] if dim > 1 else 0.0
    d2 = x[i, 2] - x[j, 2] if dim > 2 else 0.0
    return d0, d1, d2, d0 * d0 + d1 * d1 + d2 * d2


@nb.njit(cache=True, inline="always")
def _has_normal(n_wall, i, dim):
    s = 0.0
    for d in range(dim):
        s += abs(n_wall[i, d])
    return s > 0.0


@nb.njit(cache=True, inline="always")
def _put(a, i, a0, a1, a2):
    """``a[i] = (a0, a1, a2)``, the components ``a`` has."""
    dim = a.shape[1]
    a[i, 0] = a0
    if dim > 1:
        a[i, 1] = a1
    if dim > 2:
        a[i, 2] = a2


@nb.njit(cache=True, inline="always")
def _add(a, i, a0, a1, a2):
    """``a[i] += (a0, a1, a2)``, the components ``a`` has."""
    dim = a.shape[1]
    a[i, 0] += a0
    if dim > 1:
        a[i, 1] += a1
    if dim > 2:
        a[i, 2] += a2


@nb.njit(cache=True, inline="always", fastmath=FAST)
def eos_p(rho, eos, rho0, c0, gamma):
    """Seed eq. (14). Tait: p = B((rho/rho0)^gamma - 1), B = rho0 c0^2/gamma;
    linear: p = c0^2 (rho - rho0)."""
    if eos == TAIT:
        return rho0 * c0 * c0 / gamma * ((rho / rho0) ** gamma - 1.0)
    return c0 * c0 * (rho - rho0)


@nb.njit(cache=True, inline="always", fastmath=FAST)
def eos_rho(p, eos, rho0, c0, gamma):
    """Inverse of :func:`eos_p` (tension clipped where Tait has no inverse)."""
    if eos == TAIT:
        b = rho0 * c0 * c0 / gamma
        return rho0 * max(1.0 + p / b, 1e-6) ** (1.0 / gamma)
    return rho0 + p / (c0 * c0)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def pressure(rho, eos, rho0, c0, gamma, p):
    """p_i = f(rho_i) for every particle (seed eq. 14)."""
    for i in nb.prange(p.shape[0]):
        p[i] = eos_p(rho[i], eos, rho0, c0, gamma)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def pressure_phases(rho, phase, table, eos, p):
    """p_i = f_k(rho_i) with the constants of particle i's phase k (seed
    eq. 14; ``table[k] = rho0, c0, gamma``)."""
    for i in nb.prange(p.shape[0]):
        k = phase[i]
        p[i] = eos_p(rho[i], eos, table[k, 0], table[k, 1], table[k, 2])


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def sound_speed_max(rho, phase, fluid, table):
    """The largest sound speed of the fluid rows at their densities, the
    Tait equation's (seed eq. 14) ``c_i^2 = dp/drho = c0_k^2 (rho_i /
    rho0_k)^(gamma_k - 1)`` with the constants of particle i's phase k
    (``table[k] = rho0, c0, gamma``); 0 without fluid rows. A light phase
    squeezed to twice its density (air trapped under an impact) carries
    sound 2^3 = 8 times faster than at rest when gamma = 7."""
    c = 0.0
    for i in nb.prange(rho.shape[0]):
        if fluid[i]:
            k = phase[i]
            c = max(c, table[k, 1] * (rho[i] / table[k, 0]) ** (0.5 * (table[k, 2] - 1.0)))
    return c


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def momentum_factors(rho, p, sigma, multiphase):
    """The per-particle factors of the momentum pass, once per particle
    instead of once per pair: columns ``1/rho``, ``p/rho^2`` and the upper
    triangle of ``sigma/rho^2`` by rows (sigma is symmetric, seed eq. 15:
    ``xx, xy, yy`` in 2D, ``xx, xy, xz, yy, yz, zz`` in 3D), for every row
    of ``rho`` (images included): three divisions fewer per pair. Measured
    on the 103k-particle dam break (2D), one thread: momentum pass 34 ->
    30 ms. With several phases, ``p`` and ``sigma`` themselves (the pair
    form of Hu & Adams 2006 weighs them by the pair's densities)."""
    n, dim = sigma.shape[0], sigma.shape[1]
    q = np.empty((n, 2 + dim * (dim + 1) // 2))
    for i in nb.prange(n):
        ir = 1.0 / rho[i]
        ir2 = 1.0 if multiphase else ir * ir
        q[i, 0] = ir
        q[i, 1] = p[i] * ir2
        c = 2
        for a in range(dim):
            for b in range(a, dim):
                q[i, c] = sigma[i, a, b] * ir2
                c += 1
    return q


@nb.njit(cache=True, inline="always")
def phase_of(phase, i):
    """Particle i's phase: 0 with ``phase`` None (one phase; numba then
    compiles the one-phase passes without a phase array)."""
    if phase is None:
        return 0
    return phase[i]


@nb.njit(cache=True, inline="always")
def same_phase(phase, k, j):
    """Whether particle j is of phase k (always with ``phase`` None)."""
    if phase is None:
        return True
    return phase[j] == k


@nb.njit(cache=True, inline="always")
def felt(phase, ptab, k, j, fluid_j):
    """1.0 if the velocity-gradient and continuity sums of a particle of
    phase k take fluid neighbour j, 0.0 if they leave it out (``ptab[k, 2 +
    l]``; always 1.0 with ``phase`` None, and for wall neighbours)."""
    if phase is None or not fluid_j:
        return 1.0
    return ptab[k, 2 + phase[j]]


@nb.njit(cache=True, inline="always", fastmath=FAST)
def pressure_pair(phase, m, rho, q, mu, i, j, fluid_j, p_b, v_i, mu2_i):
    """The pair's pressure factor ``s`` (the pair term is ``m_j s grad_i
    W_ij``) and its Morris factor (times ``u_ij r^2 / (r^2 + eta^2)``), from
    the factors ``q`` of :func:`momentum_factors`, ``v_i = m_i / rho_i`` and
    ``mu2_i = 2 mu_i / rho_i``. One phase (``phase`` None)::

        s = -(p_i / rho_i^2 + p_j / rho_j^2),   2 mu_i / (rho_i rho_j)

    several, Hu & Adams (2006) with the harmonic-mean viscosity::

        s = -(V_i^2 + V_j^2) / (m_i m_j) ((rho_j p_i + rho_i p_j) / (rho_i + rho_j) + p_b)

    and ``mu_ij (V_i^2 + V_j^2) / (m_i m_j)``."""
    if phase is None:
        return -(q[i, 1] + q[j, 1]), mu2_i * q[j, 0]
    v_j = m[j] * q[j, 0]
    k = (v_i * v_i + v_j * v_j) / (m[i] * m[j])
    s = -k * ((rho[j] * q[i, 1] + rho[i] * q[j, 1]) / (rho[i] + rho[j]) + p_b)
    visc = harmonic_viscosity(mu, i, j) if fluid_j else mu2_i * rho[i]
    return s, 0.5 * k * visc


@nb.njit(cache=True, inline="always", fastmath=FAST)
def harmonic_viscosity(mu, i, j):
    """``2 mu_ij`` of a pair across phases, ``mu_ij = 2 mu_i mu_j / (mu_i +
    mu_j)`` (the harmonic mean: Hu & Adams 2006; the flux of momentum
    through an interface is continuous), 0 if both are inviscid."""
    s = mu[i] + mu[j]
    return 4.0 * mu[i] * mu[j] / s if s > 0.0 else 0.0


#: wall rows per block of :func:`fluid_neighbours_first` (one scratch row each)
_PARTITION_BLOCK = 256


@nb.njit(cache=True, parallel=True)
def fluid_neighbours_first(kind, nbr_start, nbr_j, count):
    """Reorder the neighbour row of every wall particle so that its fluid
    neighbours come first (a stable partition: each part keeps its order),
    and set ``count[i]`` to how many there are (0 for fluid rows, whose
    rows are left as they are). The wall model then sums over
    ``nbr_j[nbr_start[i]:nbr_start[i] + count[i]]`` without testing each
    neighbour's kind (the same sums in the same order). Measured on the
    105k-particle 3D dam break, one thread, busy machine: :func:`adami_wall`
    14-15 -> 7-13 ms per call."""
    n = nbr_start.shape[0] - 1
    longest = 0
    for i in range(n):
        longest = max(longest, nbr_start[i + 1] - nbr_start[i])
    for b in nb.prange((n + _PARTITION_BLOCK - 1) // _PARTITION_BLOCK):
        walls = np.empty(longest, nbr_j.dtype)
        for i in range(b * _PARTITION_BLOCK, min(n, (b + 1) * _PARTITION_BLOCK)):
            if kind[i] != WALL:
                count[i] = 0
                continue
            s, e = nbr_start[i], nbr_start[i + 1]
            nf = nw = 0
            for k in range(s, e):
                j = nbr_j[k]
                if kind[j] == FLUID:
                    nbr_j[s + nf] = j
                    nf += 1
                else:
                    walls[nw] = j
                    nw += 1
            for k in range(nw):
                nbr_j[s + nf + k] = walls[k]
            count[i] = nf


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def surface_pressure(x, m, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, rho0, surface, p, w_sum):
    """No tension at the free surface: the kernel sum of each fluid particle
    over the rest volumes ``m_j / rho0`` (Shepard's sum, the particle itself
    included)::

        w_sum_i = sum_j (m_j / rho0) W_ij

    the fraction of its support that particles fill (about 1 inside the
    fluid or next to a wall, about 0.5 at a flat free surface), whatever
    their densities (with m_j / rho_j, expanded particles would fill their
    support by their own growth); and ``p_i = max(p_i, 0)`` where it is
    below ``surface``. Such a particle's negative pressure is the lost share
    of its continuity sum (it has moved away from the bulk or from a wall),
    not a tension of the liquid, and would pull it back. Wall rows get 1.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        if kind[i] != FLUID:
            w_sum[i] = 1.0
            continue
        w_self, _ = kernel(0.0, pair_h(h, hv, i, i), kid, dim, sigma_k)
        s = w_self * m[i]
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            _, _, _, r2 = separation(x, i, j)
            hij = pair_h(h, hv, i, j)
            w, _ = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
            s += w * m[j]
        s /= rho0
        w_sum[i] = s
        if s < surface and p[i] < 0.0:
            p[i] = 0.0


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def wall_normals(x, m, rho, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, n_wall):
    """Unit normal of each wall particle, into the fluid, from the gradient
    of the walls' own colour function::

        n_w = s / |s|,   s = -sum_k (m_k / rho_k) grad_w W_wk   (wall neighbours k)

    ``s`` points to where wall particles are missing: out of the wall's
    face (diagonally out of a corner; the outermost layer's points out of
    the wall, the same axis). Where it nearly vanishes (``|s|`` under 5 %
    of ``sum_k (m_k / rho_k) |grad_w W_wk|``: a middle layer, whose
    neighbours lie symmetrically above and below) the normal is 0 here and
    :func:`fill_wall_normals` gives it one. Only the normal's axis matters
    to :func:`mirror_wall_viscosity`, not its sign. Fluid rows get 0.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        s0 = s1 = s2 = scale = 0.0
        if kind[i] != FLUID:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                if kind[j] == FLUID:
                    continue
                d0, d1, d2, r2 = separation(x, i, j)
                hij = pair_h(h, hv, i, j)
                _, f = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
                c = -f * m[j] / rho[j]  # -grad_w W_wk = -f x_wk, f < 0
                s0 += c * d0
                s1 += c * d1
                s2 += c * d2
                scale += c * np.sqrt(r2)
        norm = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        inv = 1.0 / norm if norm > 0.05 * scale and norm > 0.0 else 0.0
        _put(n_wall, i, s0 * inv, s1 * inv, s2 * inv)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def fill_wall_normals(x, kind, nbr_start, nbr_j, n_wall):
    """A wall particle without a normal from :func:`wall_normals` takes the
    normal of its nearest wall neighbour that has one (none: it stays 0,
    as in the middle of a thin plate). ``n_wall`` has the image rows too."""
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    own = n_wall.copy()
    for i in nb.prange(n):
        if kind[i] == FLUID or _has_normal(own, i, dim):
            continue
        best, r_best = -1, np.inf
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] != FLUID and _has_normal(own, j, dim):
                _, _, _, r2 = separation(x, i, j)
                if r2 < r_best:
                    best, r_best = j, r2
        if best >= 0:
            for d in range(dim):
                n_wall[i, d] = own[best, d]


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def wall_pairs_without_tension(x, m, rho, p, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, dv_dt):
    """Takes the tension out of the fluid-wall pairs of the pressure term of
    :func:`.physics2d.momentum`: adds to ``dv_dt`` of each fluid particle i,
    over its wall neighbours j::

        sum_j m_j (min(p_i, 0) / rho_i^2 + min(p_j, 0) / rho_j^2) grad_i W_ij

    so that these pairs see ``max(p, 0)``: a wall pushes the fluid away but
    never pulls it in. A fluid particle leaving a wall loses the wall
    particles' share of its continuity sum, its density falls and its
    pressure goes negative, and the symmetric pressure term would pull it
    back into the wall (the scheme's ``tension = bulk``). Its own pass, so
    that the momentum pass is the same without it.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        if kind[i] != FLUID:
            continue
        ti = min(p[i], 0.0) / (rho[i] * rho[i])
        a0 = a1 = a2 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == FLUID or (ti == 0.0 and p[j] >= 0.0):
                continue
            d0, d1, d2, r2 = separation(x, i, j)
            hij = pair_h(h, hv, i, j)
            _, f = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
            c = m[j] * f * (ti + min(p[j], 0.0) / (rho[j] * rho[j]))
            a0 += c * d0
            a1 += c * d1
            a2 += c * d2
        _add(dv_dt, i, a0, a1, a2)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def mirror_wall_viscosity(x, v, m, rho, kind, nbr_start, nbr_j, hv, n_wall, prm, dv_dt):
    """Monaghan's artificial viscosity between each fluid particle i and its
    mirror image across the walls, added to ``dv_dt``: for each wall
    neighbour j with the normal ``n_j = n_wall[j]`` (:func:`wall_normals`),
    the pair term of :func:`.physics2d.momentum` with::

        u_ij . x_ij -> 2 ((u_i - u_j) . n_j) (x_ij . n_j),   grad_i W_ij -> F_ij (x_ij . n_j) n_j

    that is, i against a particle at its mirror position moving with its
    mirrored velocity, seen through the wall particle's kernel weight. The
    force is along n_j, damps the normal approach only and does negative
    work for any u_i: no wall friction (with the wall particle's own x_ij in
    the force and a mirrored velocity, its tangential part could do
    positive work). A wall particle without a normal exerts none. The
    scalars come in ``prm`` (:class:`PairParams`).
    """
    h, kid, sigma_k, alpha, beta, c0 = prm.h, prm.kid, prm.sigma_k, prm.alpha, prm.beta, prm.c0
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        if kind[i] != FLUID:
            continue
        a0 = a1 = a2 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == FLUID:
                continue
            d0, d1, d2, r2 = separation(x, i, j)
            n0 = n_wall[j, 0]
            n1 = n_wall[j, 1] if dim > 1 else 0.0
            n2 = n_wall[j, 2] if dim > 2 else 0.0
            dn = n0 * d0 + n1 * d1 + n2 * d2
            un = (v[i, 0] - v[j, 0]) * n0
            if dim > 1:
                un += (v[i, 1] - v[j, 1]) * n1
            if dim > 2:
                un += (v[i, 2] - v[j, 2]) * n2
            hij = pair_h(h, hv, i, j)
            mu_ij = hij * min(2.0 * un * dn, 0.0) / (r2 + 0.01 * hij * hij)
            if mu_ij == 0.0:
                continue
            _, f = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
            pi_ij = (-alpha * c0 * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rho[i] + rho[j]))
            c = -m[j] * pi_ij * f * dn
            a0 += c * n0
            a1 += c * n1
            a2 += c * n2
        _add(dv_dt, i, a0, a1, a2)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def adami_wall(
    x,
    v,
    m,
    rho,
    kind,
    nbr_start,
    nbr_j,
    h,
    hv,
    kid,
    sigma_k,
    g,
    no_slip,
    slip,
    eos,
    rho0,
    c0,
    gamma,
    p,
    rho_out,
    v_visc,
    n_fluid,
):
    """Generalised wall boundary condition, Adami, Hu & Adams (2012).

    For each wall particle w, from its fluid neighbours f (eqs. 22, 27 of
    the reference, with the wall at rest or moving uniformly, a_w = 0)::

        p_w  = (sum_f p_f W_wf + g . sum_f rho_f x_wf W_wf) / sum_f W_wf
        rho_w = f^{-1}(p_w)
        u~_w = sum_f u_f W_wf / sum_f W_wf
        v_visc_w = 2 u_w - u~_w  (no-slip)   or   u~_w  (free-slip)

    with the slip condition ``no_slip`` of every wall, or each wall
    particle's own from ``slip`` (1 free-slip, 0 no-slip) where that is not
    empty (a scene whose walls differ).

    The sums run over the first ``n_fluid[i]`` neighbours of wall particle
    i, its fluid ones (:func:`fluid_neighbours_first`). A wall particle with
    no fluid neighbour gets p = 0, rho = rho0 and its own velocity. Fluid
    rows of ``v_visc`` are set to ``v``.

    References
    ----------
    S. Adami, X. Y. Hu, N. A. Adams, "A generalized wall boundary condition
    for smoothed particle hydrodynamics", J. Comput. Phys. 231 (2012).
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        if kind[i] != WALL:
            for d in range(dim):
                v_visc[i, d] = v[i, d]
            continue
        sw = 0.0
        sp = 0.0
        sg = 0.0
        su0 = 0.0  # Shepard sum of the fluid velocity, by component (no allocation per particle)
        su1 = 0.0
        su2 = 0.0
        for k in range(nbr_start[i], nbr_start[i] + n_fluid[i]):
            j = nbr_j[k]
            d0, d1, d2, r2 = separation(x, i, j)
            gx = g[0] * d0 + g[1] * d1 + g[2] * d2
            hij = pair_h(h, hv, i, j)
            w, _ = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
            sw += w
            sp += p[j] * w
            sg += rho[j] * gx * w
            su0 += v[j, 0] * w
            if dim > 1:
                su1 += v[j, 1] * w
            if dim > 2:
                su2 += v[j, 2] * w
        if sw > 0.0:
            p[i] = (sp + sg) / sw
            rho_out[i] = eos_rho(p[i], eos, rho0, c0, gamma)
            stick = no_slip if slip.shape[0] == 0 else slip[i] == 0
            for d in range(dim):
                ut = (su0 if d == 0 else (su1 if d == 1 else su2)) / sw
                v_visc[i, d] = 2.0 * v[i, d] - ut if stick else ut
        else:
            p[i] = 0.0
            rho_out[i] = rho0
            for d in range(dim):
                v_visc[i, d] = v[i, d]


@nb.njit(cache=True, inline="always", fastmath=FAST)
def apparent_viscosity(gd, model, reg, K, n, mu0, mu_inf, tau0, m, lam_t, mu_max):
    """Viscosity mu(gamma_dot) of a generalised Newtonian fluid [Pa s].

    - power law: ``K gd^(n-1)``
    - Cross: ``mu_inf + (mu0 - mu_inf) / (1 + (K gd)^n)`` (K a time [s])
    - Carreau: ``mu_inf + (mu0 - mu_inf) (1 + (lam_t gd)^2)^((n-1)/2)``
    - Bingham (K = mu_p, n = 1) and Herschel-Bulkley: ``K gd^(n-1) + tau0 / gd``
      regularised after Papanastasiou (1987), ``tau0 (1 - exp(-m gd)) / gd``
      (``reg == PAPANASTASIOU``), or by the cap below alone (``reg == CAP``)
    - Mendes & Dutra (2004): ``(1 - exp(-mu0 gd / tau0)) (tau0 / gd + K gd^(n-1))``

    capped at ``mu_max`` when it is positive (a shear-thinning fluid at
    rest would otherwise have an unbounded viscosity). ``gd`` is floored at
    1e-12 1/s.
    """
    gd = max(gd, 1e-12)
    if model == POWER_LAW:
        mu = K * gd ** (n - 1.0)
    elif model == CROSS:
        mu = mu_inf + (mu0 - mu_inf) / (1.0 + (K * gd) ** n)
    elif model == CARREAU:
        mu = mu_inf + (mu0 - mu_inf) * (1.0 + (lam_t * gd) ** 2) ** (0.5 * (n - 1.0))
    elif model == BINGHAM or model == HERSCHEL_BULKLEY:
        yield_part = tau0 * -np.expm1(-m * gd) / gd if reg == PAPANASTASIOU else tau0 / gd
        mu = K * gd ** (n - 1.0) + yield_part
    elif model == MENDES_DUTRA:
        mu = -np.expm1(-mu0 * gd / tau0) * (tau0 / gd + K * gd ** (n - 1.0))
    else:
        mu = mu0
    return min(mu, mu_max) if mu_max > 0.0 else mu


@nb.njit(cache=True, fastmath=FAST)
def viscosities(gd, model, reg, K, n, mu0, mu_inf, tau0, m, lam_t, mu_max, out):
    """:func:`apparent_viscosity` of every shear rate in ``gd``, into ``out``."""
    for k in range(gd.shape[0]):
        out[k] = apparent_viscosity(gd[k], model, reg, K, n, mu0, mu_inf, tau0, m, lam_t, mu_max)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def generalised_stress(
    grad_v, kind, model, reg, K, n, mu0, mu_inf, tau0, m, lam_t, mu_max, T, beta_T, T_ref, sigma, mu
):
    """Stress of a generalised Newtonian fluid from the velocity gradient
    of the last ``velocity_gradient`` pass, for fluid rows::

        D_i = (<grad u>_i + <grad u>_i^T) / 2,   gamma_dot_i = sqrt(2 D_i : D_i)
        mu_i = exp(-beta_T (T_i - T_ref)) mu(gamma_dot_i)      (:func:`apparent_viscosity`)
        sigma_i = 2 mu_i D_i - (2 mu_i / dim) tr(D_i) I

    seed eq. (15) with a viscosity that depends on the shear rate (and
    lambda = -2 mu / dim, no bulk viscosity) and on the temperature ``T``:
    the exponential factor scales every viscosity and the yield stress
    alike (``beta_T = 0``, or an empty ``T``: no temperature dependence).
    Writes ``mu`` (the viscosity the Morris wall term of ``momentum``
    and the implicit solve then use) and ``sigma``.
    """
    n_p, dim, _ = grad_v.shape
    for i in nb.prange(n_p):
        if kind[i] != FLUID:
            continue
        dd = 0.0
        for a in range(dim):
            for b in range(dim):
                d_ab = 0.5 * (grad_v[i, a, b] + grad_v[i, b, a])
                dd += d_ab * d_ab
        mu_i = apparent_viscosity(
            np.sqrt(2.0 * dd), model, reg, K, n, mu0, mu_inf, tau0, m, lam_t, mu_max
        )
        if beta_T != 0.0 and T.shape[0] > 0:
            mu_i *= np.exp(-beta_T * (T[i] - T_ref))
        mu[i] = mu_i
        tr = 0.0
        for a in range(dim):
            tr += grad_v[i, a, a]
        for a in range(dim):
            for b in range(dim):
                sigma[i, a, b] = mu_i * (grad_v[i, a, b] + grad_v[i, b, a]) - (
                    2.0 * mu_i / dim * tr if a == b else 0.0
                )


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def shifting(x, m, rho, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, w_dx, coef, max_shift, dr):
    """Particle shifting of Sun et al. (2017), for fluid rows::

        dr_i = -coef (2h)^2 sum_j [1 + R (W_ij / W(dx))^n] grad_i W_ij m_j / rho_j,   R = 0.2, n = 4

    clipped to ``|dr_i| <= max_shift`` (times ``h_i / h`` at variable
    resolution, as ``(2h)^2`` is ``(2 h_i)^2`` and ``W(dx)`` is taken at the
    pair's spacing); ``coef`` is CFL * Mach in the reference. It moves particles from crowded to sparse places, which keeps
    the distribution regular without changing the velocities. Wall rows get 0.

    References
    ----------
    P. N. Sun, A. Colagrossi, S. Marrone, A. M. Zhang, "The delta-plus-SPH
    model", Comput. Methods Appl. Mech. Engrg. 315 (2017) 25, eq. (22);
    R (W/W(dx))^n is Monaghan's anti-clumping term (JCP 159, 2000).
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        s0 = s1 = s2 = 0.0
        hi = pair_h(h, hv, i, i)
        scale = coef * 4.0 * hi * hi
        if kind[i] == FLUID:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                d0, d1, d2, r2 = separation(x, i, j)
                hij = pair_h(h, hv, i, j)
                w, f = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
                q = w / w_dx * (hij / h) ** dim  # W(dx_ij, h_ij): dx / h is the same at every level
                c = (1.0 + 0.2 * q * q * q * q) * f * m[j] / rho[j]
                s0 += c * d0
                s1 += c * d1
                s2 += c * d2
        s0 *= -scale
        s1 *= -scale
        s2 *= -scale
        norm = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        limit = max_shift * (hi / h)  # dx_i / dx: the finer, the shorter
        clip = limit / norm if norm > limit else 1.0
        _put(dr, i, s0 * clip, s1 * clip, s2 * clip)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def wall_temperature(x, m, rho, T, k, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, T_seen):
    """The temperature the heat equation sees on each particle: its own
    for fluid and insulating walls; for a wall held at ``T_w = T_j`` (k > 0)
    the mirror of the fluid about it::

        T_seen_j = 2 T_w - sum_i T_i W_ij V_i / sum_i W_ij V_i     (fluid i, V_i = m_i / rho_i)

    the ghost construction Adami, Hu & Adams (2012) use for the no-slip
    velocity, which puts the fixed temperature on the wall surface rather
    than on the first layer of wall particles (that would move the wall
    half a particle spacing into it). A wall particle without fluid
    neighbours sees ``T_w``.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for j in nb.prange(n):
        T_seen[j] = T[j]
        if kind[j] == FLUID or k[j] <= 0.0:
            continue
        num = den = 0.0
        for q in range(nbr_start[j], nbr_start[j + 1]):
            i = nbr_j[q]
            if kind[i] != FLUID:
                continue
            _, _, _, r2 = separation(x, j, i)
            hij = pair_h(h, hv, i, j)
            w, _ = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
            wv = w * m[i] / rho[i]
            num += wv * T[i]
            den += wv
        if den > 0.0:
            T_seen[j] = 2.0 * T[j] - num / den


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def heat_conduction(x, m, rho, T, k, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, c_p, dT_dt):
    """Heat equation ``rho c_p dT/dt = div(k grad T)`` with the SPH
    Laplacian of Cleary & Monaghan (1999), for fluid rows::

        dT_i/dt = 1/c_p sum_j 4 m_j k_i k_j / (rho_i rho_j (k_i + k_j)) (T_i - T_j) x_ij . dW_ij / (r_ij^2 + eta^2)

    with ``eta^2 = 0.01 h^2``. The harmonic mean of the conductivities
    keeps the heat flux continuous across a jump of ``k``; a particle with
    ``k = 0`` exchanges no heat (an insulating wall). ``T`` is the
    temperature seen (:func:`wall_temperature`: on walls held at a
    temperature, the ghost value); wall rows get 0. The pair terms times
    m_i are antisymmetric, so the fluid's heat ``sum m c_p T`` is
    conserved to round-off.

    References
    ----------
    P. W. Cleary, J. J. Monaghan, "Conduction modelling using smoothed
    particle hydrodynamics", J. Comput. Phys. 148 (1999) 227.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        s = 0.0
        if kind[i] == FLUID and k[i] > 0.0:
            for q in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[q]
                if k[j] <= 0.0:
                    continue
                _, _, _, r2 = separation(x, i, j)
                hij = pair_h(h, hv, i, j)
                _, f = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
                s += (
                    m[j]
                    * k[i]
                    * k[j]
                    / ((k[i] + k[j]) * rho[j])
                    * (T[i] - T[j])
                    * f
                    * r2
                    / (r2 + 0.01 * hij * hij)
                )
            s *= 4.0 / (rho[i] * c_p)
        dT_dt[i] = s


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def viscous_matvec(nbr_start, nbr_j, coef, diag, fluid, u, out):
    """out = A u over the fluid rows of ``out``: A_ii = diag_i, A_ij = coef_k
    (fluid j); ``u`` has the image rows after the owned ones."""
    for i in nb.prange(out.shape[0]):
        if not fluid[i]:
            out[i] = 0.0
            continue
        s = diag[i] * u[i]
        for k in range(nbr_start[i], nbr_start[i + 1]):
            s += coef[k] * u[nbr_j[k]]
        out[i] = s


@nb.njit(cache=True)
def _fill_images(u, n, sources):
    """Image rows of a vector: ``u[n + k] = u[sources[k]]``."""
    for k in range(sources.shape[0]):
        u[n + k] = u[sources[k]]


#: rows per block of :func:`weighted_dot`
DOT_BLOCK = 2048


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def weighted_dot(a, b, w):
    """``sum_i w_i a_i b_i``, deterministic: partial sums over fixed blocks of
    rows, added in block order. (A ``prange`` reduction leaves the order to
    the threading layer: under TBB, whose scheduling is dynamic, the same
    run gave different round-off, and restarts were not bit-identical.)"""
    n = a.shape[0]
    blocks = (n + DOT_BLOCK - 1) // DOT_BLOCK
    part = np.zeros(blocks)
    for k in nb.prange(blocks):
        s = 0.0
        for i in range(k * DOT_BLOCK, min(n, (k + 1) * DOT_BLOCK)):
            s += w[i] * a[i] * b[i]
        part[k] = s
    s = 0.0
    for k in range(blocks):
        s += part[k]
    return s


@nb.njit(cache=True, fastmath=FAST)
def implicit_system(x, m, rho, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, mu, v_visc, dt, v_star):
    """The backward-Euler viscous system of :func:`implicit_viscosity`:
    ``(coef, diag, b, w)``, the off-diagonal entries per neighbour pair
    (fluid neighbours only), the diagonal, the right-hand side (N, dim)
    with the wall neighbours' ghost velocities moved into it, and the row
    weights m_i (0 off the fluid) that make the system symmetric."""
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    coef = np.zeros(nbr_j.shape[0])
    diag = np.ones(n)
    fluid = kind[:n] == FLUID
    b = np.zeros((n, dim))
    for i in range(n):
        if not fluid[i]:
            continue
        for d in range(dim):
            b[i, d] = v_star[i, d]
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            _, _, _, r2 = separation(x, i, j)
            hij = pair_h(h, hv, i, j)
            _, f = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
            fj = kind[j] == FLUID
            mu_p = 0.5 * (mu[i] + (mu[j] if fj else mu[i]))
            kij = m[j] * 2.0 * mu_p * f * r2 / (rho[i] * rho[j] * (r2 + 0.01 * hij * hij))
            diag[i] -= dt * kij
            if fj:
                coef[k] = dt * kij
            else:
                for d in range(dim):
                    b[i, d] -= dt * kij * v_visc[j, d]
    w = np.where(fluid, m[:n], 0.0)
    return coef, diag, b, w


@nb.njit(cache=True, fastmath=FAST)
def implicit_viscosity(
    x,
    m,
    rho,
    kind,
    nbr_start,
    nbr_j,
    h,
    hv,
    kid,
    sigma_k,
    mu,
    v_visc,
    dt,
    v_star,
    v,
    tol,
    max_iter,
    sources,
):
    """Backward-Euler viscous step of the fluid velocities, solved by
    conjugate gradients::

        u_i - dt sum_j k_ij (u_i - u_j) = v*_i,   k_ij = m_j 2 mu_ij F_ij r_ij^2 / (rho_i rho_j (r_ij^2 + 0.01 h^2))

    the Morris, Fox & Zhu (1997) viscous term of ``momentum`` taken at
    the new velocities (``F_ij r_ij^2 = x_ij . grad_i W_ij < 0``, so the
    operator is dissipative). Wall neighbours enter with their ghost
    velocities ``v_visc`` (known, moved to the right-hand side). Rows
    multiplied by m_i make the matrix symmetric positive definite (mu_ij and
    F_ij are symmetric), so plain CG with a Jacobi preconditioner converges;
    each velocity component is one solve, started from ``v``. Writes the
    new fluid velocities into ``v``; returns the largest iteration count and the final relative
    residual. No step-size limit from viscosity remains (Weiler et al. 2018
    solve the same kind of system). ``v_star`` and ``v`` have the owned
    rows, the other arrays the images after them too: image ``k`` is a copy
    of the owned row ``sources[k]`` (:attr:`smoothflow.halo.Halo.sources`),
    refreshed in the iterate before each product. (Over several processes
    the same iteration runs in Python, its images exchanged and its sums
    taken over all: :func:`smoothflow.physics.viscosity.distributed_cg`.)

    References
    ----------
    M. Weiler, D. Koschier, M. Brand, J. Bender, Comput. Graph. Forum 37 (2018) 145.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    n_all = n + sources.shape[0]
    coef, diag, b, w = implicit_system(
        x, m, rho, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, mu, v_visc, dt, v_star
    )
    fluid = kind[:n] == FLUID
    most, worst = 0, 0.0
    r = np.zeros(n)
    z = np.zeros(n)
    p = np.zeros(n_all)
    q = np.zeros(n)
    u = np.zeros(n_all)
    p_own = p[:n]
    for d in range(dim):
        for i in range(n):
            u[i] = v[i, d] if fluid[i] else 0.0
        _fill_images(u, n, sources)
        viscous_matvec(nbr_start, nbr_j, coef, diag, fluid, u, q)
        for i in range(n):
            r[i] = b[i, d] - q[i] if fluid[i] else 0.0
            z[i] = r[i] / diag[i]
            p[i] = z[i]
        b_d = b[:, d].copy()
        norm_b = np.sqrt(weighted_dot(b_d, b_d, w)) + 1e-300
        rz = weighted_dot(r, z, w)
        it = 0
        res = np.sqrt(weighted_dot(r, r, w)) / norm_b
        while res > tol and it < max_iter:
            _fill_images(p, n, sources)
            viscous_matvec(nbr_start, nbr_j, coef, diag, fluid, p, q)
            alpha = rz / weighted_dot(p_own, q, w)
            for i in range(n):
                u[i] += alpha * p[i]
                r[i] -= alpha * q[i]
                z[i] = r[i] / diag[i]
            rz_new = weighted_dot(r, z, w)
            beta = rz_new / rz
            rz = rz_new
            for i in range(n):
                p[i] = z[i] + beta * p[i]
            res = np.sqrt(weighted_dot(r, r, w)) / norm_b
            it += 1
        for i in range(n):
            if fluid[i]:
                v[i, d] = u[i]
        most = max(most, it)
        worst = max(worst, res)
    return most, worst
