"""Variable resolution: particles of refinement level L have the spacing
``dx / 2^L`` and the mass ``rho0 (dx / 2^L)^dim``; their smoothing lengths
are graded so that h changes smoothly where the spacing jumps."""

from __future__ import annotations

import numpy as np

from ._core import physics as core
from .domain import Domain
from .neighbours import CellList
from .particles import FLUID

#: the largest |grad h| of :func:`graded_h` (h changes by at most this much
#: per unit distance)
H_SLOPE = 0.05


def graded_h(x: np.ndarray, h: np.ndarray, domain: Domain, slope: float = H_SLOPE) -> np.ndarray:
    """The smallest smoothing lengths ``>= h`` whose gradient is at most
    ``slope``: the upper envelope ``h*_i = max_j (h_j - slope |x_ij|)``
    (j over all particles, i itself included).

    A level's own ``h / 2^L`` at an abrupt interface leaves the fine
    particles next to it with supports that sample their coarse neighbours
    (spacing ``2 dx_f``) too sparsely: the kernel gradients' zeroth moment
    ``sum_j V_j grad W_ij`` is then far from 0 there, and a tank at rest
    develops interface currents (measured: 0.3 m/s in a 0.5 m tank at dx =
    0.025, against 0.002 m/s at uniform resolution). With the envelope, the
    fine particles near the interface keep a support close to the coarse
    one, which they sample densely, and h falls to the fine level's over
    ``(h_c - h_f) / slope`` (Vacondio et al. 2013 keep the parent's support
    for split particles for the same reason).

    References
    ----------
    R. Vacondio, B. D. Rogers, P. K. Stansby, P. Mignosa, J. Feldman,
    Comput. Methods Appl. Mech. Eng. 256 (2013) 132.
    """
    h = np.asarray(h, float)
    reach = (h.max() - h.min()) / slope
    if reach == 0.0:
        return h.copy()
    nbrs = CellList(domain, reach)  # beyond reach, h_j - slope r <= min(h): no say
    nbrs.build(x)
    rows, j = pairs(nbrs, len(x))
    r = np.linalg.norm(x[rows] - nbrs.halo.append("x", x)[nbrs.nbr_j], axis=1)
    out = h.copy()
    np.maximum.at(out, rows, h[j] - slope * r)
    return out


#: iterations of :func:`relax` and its step (the shifting law's coefficient)
RELAX_ITERATIONS = 200
RELAX_COEF = 0.05
#: the kernel sum (at the coarsest h) below which a fluid particle is at a free
#: surface (about 0.5 on the surface, 1 a support below it)
SURFACE_SUM = 0.9


def relax(
    x: np.ndarray,
    h: np.ndarray,
    volume: np.ndarray,
    kind: np.ndarray,
    domain: Domain,
    scheme,
    iterations: int = RELAX_ITERATIONS,
) -> np.ndarray:
    """Positions with the fluid particles around each level interface
    relaxed until the zeroth moment of the kernel gradients vanishes::

        E_i = sum_j V_j grad_i W(x_ij, h_ij),   x_i <- x_i - 4 c h_i^2 E_i

    (the shifting law of :func:`~smoothflow._core.physics.shifting`
    without its anti-clumping term, c = :data:`RELAX_COEF`, each move at
    most 0.05 dx_i). Where the spacing jumps, a lattice that tiles space
    exactly is still a poor quadrature of ``int grad W = 0`` (the midpoint
    rule's error changes with the spacing), and in the symmetric pressure
    term a field of uniform p then pushes with ``2 p E_i / rho``: a tank at
    rest accelerates at up to several g there. Relaxing the particles the
    way SPH codes pack complex geometries (Zhu et al. 2021 in
    SPHinXsys; Colagrossi et al. 2012) removes it before the run. Only
    fluid particles within two supports of a particle of another h move,
    and none within a coarse support of a free surface (a fluid particle
    whose kernel sum at the coarsest h is below :data:`SURFACE_SUM`): their
    supports are cut by the surface, E points out of the fluid there, and
    relaxing it would push particles out through the surface. Walls stay.

    References
    ----------
    Y. Zhu, C. Zhang, Y. Yu, X. Hu, J. Hydrodyn. 33 (2021) 195.
    A. Colagrossi, B. Bouscasse, M. Antuono, S. Marrone, Comput. Phys.
    Commun. 183 (2012) 1641.
    """
    x = np.array(x, float)
    level_h = np.asarray(h, float)
    nbrs = CellList(domain, scheme.support)
    kappa = scheme.W.kappa
    fluid = kind == FLUID
    n = len(x)

    def extended():
        halo = nbrs.halo
        return halo.append("x", x), halo.append("V", volume), halo.append("kind", kind)

    def with_neighbours(mask):
        """``mask`` or a neighbour in the current list marked."""
        rows, j = pairs(nbrs, n)
        out = mask.copy()
        np.logical_or.at(out, rows, mask[j])
        return out

    # the transition band: a neighbour of another h, or a neighbour of such a particle
    nbrs.build(x, level_h, kappa)
    rows, j = pairs(nbrs, n)
    mixed = np.zeros(n, bool)
    np.logical_or.at(mixed, rows, level_h[j] != level_h[rows])
    band = with_neighbours(mixed)
    # free-surface particles (kernel sum at the coarse h below SURFACE_SUM) and
    # their neighbours at the coarse h stay: their supports are cut by the surface
    nbrs.build(x, None)
    xe, Ve, ke = extended()
    w_sum = np.empty(n)
    core.surface_pressure(  # w_sum = sum_j V_j W_ij (rho0 = 1; p untouched)
        xe, Ve, ke, *scheme.pair_lists(nbrs), 1.0, -1.0, np.zeros(len(xe)), w_sum
    )
    movable = fluid & band & ~with_neighbours(fluid & (w_sum < SURFACE_SUM))
    if not movable.any():
        return x
    dr = np.zeros_like(x)
    lo, period = np.asarray(domain.lo, float), np.asarray(domain.period, float)[: x.shape[1]]
    wrap = period > 0
    for _ in range(iterations):
        nbrs.build(x, level_h, kappa)
        xe, Ve, ke = extended()
        core.shifting(  # w_dx = inf: no anti-clumping term
            xe,
            Ve,
            np.ones(len(xe)),
            ke,
            *scheme.pair_lists(nbrs),
            np.inf,
            RELAX_COEF,
            0.05 * scheme.dx,
            dr,
        )
        x[movable] += dr[movable]
        x[:, wrap] = lo[wrap] + np.mod(x[:, wrap] - lo[wrap], period[wrap])
    return x


def pairs(nbrs: CellList, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(i, j)`` of every pair in a list over ``n`` particles, ``j`` the
    owned particle of each neighbour row (an image's source)."""
    owner = np.concatenate([np.arange(n), nbrs.halo.sources]).astype(np.int64)
    return np.repeat(np.arange(n), np.diff(nbrs.nbr_start)), owner[nbrs.nbr_j]
