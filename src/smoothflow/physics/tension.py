"""Surface tension: the continuum surface force at interfaces between
phases and at a liquid's free surface.

The force per volume of Brackbill, Kothe & Zemach (1992), ``F = sigma kappa
grad c``, in the SPH form of Morris (2000) and Adami, Hu & Adams (2010):

1. the colour gradient ``n_i`` of each fluid particle, the gradient of
   "not my phase" (:func:`colour_gradient`): it points out of the particle's
   phase, into the other phase or into the void above a free surface; its
   integral across an interface is 1 (the jump of the colour);
2. the curvature ``kappa_i = -div n^`` of the unit normals ``n^ = n / |n|``
   over the neighbours that have a normal (``|n| > NORMAL_EPS / h``; a
   neighbour of the other phase with its normal turned round), and
   ``dv_i/dt += sigma kappa_i n_i / rho_i`` (:func:`surface_force`).

The divergence is corrected to first order, ``div n^ = tr(G M^-1)`` with the
kernel-gradient moment ``M`` of the same neighbours: those with a normal lie
in a band a few particles thick across the interface, and Adami et al.'s
scalar normalisation ``dim tr G / tr M``, exact for an isotropic layout,
then weighs the tangential curvature ``dim`` times. Measured on a circle of
radius R = 10 dx on the lattice (water-like drop in a liquid of the same
density): the total force sum_i m_i a_i . r^ was 15 % above 2 pi R sigma / R
with the scalar form, 1 % below it with the corrected one.

Wall particles count as the particle's own phase: the liquid meets a wall
at 90 degrees (no contact angle model yet). The force is not a pair force:
momentum is conserved as far as the integral of sigma kappa n over a closed
interface vanishes, to the discretisation error. Confined flows need a
background pressure (``p_background``): without one, the static drop's
interface particles cluster and the run stops on the density guard.

References
----------
J. U. Brackbill, D. B. Kothe, C. Zemach, J. Comput. Phys. 100 (1992) 335.
J. P. Morris, Int. J. Numer. Meth. Fluids 33 (2000) 333.
S. Adami, X. Y. Hu, N. A. Adams, J. Comput. Phys. 229 (2010) 5011.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._core._fast import FAST
from .._core.kernels import kernel, pair_h
from .._core.physics import FLUID, phase_of, same_phase, separation
from .term import Term

#: the colour gradient, times h, from which a particle has an interface
#: normal (about 1 / (2 h) across an interface, small in the bulk): measured
#: on the static drop (R / dx = 10), 0.01 lets the bulk's noisy normals into
#: the curvature and the drop falls apart; 0.1 holds it
NORMAL_EPS = 0.1


@nb.njit(cache=True, inline="always", fastmath=FAST)
def _norm(a, i, dim):
    """|a_i| of a row of an (N, dim) array."""
    s = 0.0
    for d in range(dim):
        s += a[i, d] * a[i, d]
    return np.sqrt(s)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def colour_gradient(x, m, rho, kind, phase, nbr_start, nbr_j, h, hv, kid, sigma_k, n_c):
    """``n_i = - sum_j V_j grad_i W_ij`` over the neighbours j of particle
    i's own phase and the walls (``V = m / rho``): the gradient of the
    colour ``1 - c_i`` that is 0 in i's phase and 1 elsewhere (in another
    phase, in the void); zero on wall rows. ``phase`` None: one phase."""
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        s0 = s1 = s2 = 0.0
        if kind[i] == FLUID:
            ph = phase_of(phase, i)
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                if kind[j] == FLUID and not same_phase(phase, ph, j):
                    continue
                d0, d1, d2, r2 = separation(x, i, j)
                _, f = kernel(np.sqrt(r2), pair_h(h, hv, i, j), kid, dim, sigma_k)
                c = -m[j] / rho[j] * f
                s0 += c * d0
                s1 += c * d1
                s2 += c * d2
        n_c[i, 0] = s0
        if dim > 1:
            n_c[i, 1] = s1
        if dim > 2:
            n_c[i, 2] = s2


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def surface_force(
    x, m, rho, kind, phase, nbr_start, nbr_j, h, hv, kid, sigma_k, n_c, eps, sigma_t, dv_dt
):
    """CSF: ``dv_i/dt += sigma kappa_i n_i / rho_i``, ``kappa_i = -div n^_i``
    with the divergence corrected to first order over the neighbours that
    have a normal: ``div n^ = tr(G M^-1)``, ``G = sum_j V_j (n^_j - n^_i)
    (x) grad_i W_ij``, ``M = sum_j V_j x_ji (x) grad_i W_ij``; exact for a
    linear field of normals whatever the neighbours' layout (the band of
    particles with a normal is thin across the interface: the scalar
    normalisation ``dim tr G / tr M`` of Adami et al. (2010) then weighs
    the tangential curvature dim times)."""
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        if kind[i] != FLUID:
            continue
        a = _norm(n_c, i, dim)
        if a <= eps:
            continue
        G = np.zeros((dim, dim))
        M = np.zeros((dim, dim))
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] != FLUID:
                continue
            b = _norm(n_c, j, dim)
            if b <= eps:
                continue
            sign = 1.0 if same_phase(phase, phase_of(phase, i), j) else -1.0
            d0, d1, d2, r2 = separation(x, i, j)
            _, f = kernel(np.sqrt(r2), pair_h(h, hv, i, j), kid, dim, sigma_k)
            g = (d0, d1, d2)
            vf = m[j] / rho[j] * f
            for d in range(dim):
                dn = sign * n_c[j, d] / b - n_c[i, d] / a
                for e in range(dim):
                    G[d, e] += vf * dn * g[e]
                    M[d, e] -= vf * g[d] * g[e]
        if np.abs(np.linalg.det(M)) < 1e-6 * (np.trace(M) / dim) ** dim or np.trace(M) <= 0.0:
            continue  # too few neighbours with a normal to take a gradient
        div = np.trace(G @ np.linalg.inv(M))
        c = -sigma_t * div / rho[i]
        for d in range(dim):
            dv_dt[i, d] += c * n_c[i, d]


class SurfaceTension(Term):
    """``surface_tension = sigma`` [N/m] (> 0): the continuum surface force
    at every interface between phases and at free surfaces (module
    docstring; validated between phases, the static drop; at a free surface
    the force on a circle is 14 % low at R = 10 dx and 9 % high at 20 dx,
    not validated yet), after the momentum pass of each evaluation, and the
    capillary limit of the time step (Brackbill et al. 1992)::

        dt <= sqrt(rho_min h^3 / (2 pi sigma))

    with the smallest reference density of the phases."""

    name = "surface_tension"

    def __init__(self, sigma: float):
        if not sigma > 0.0:
            raise ValueError(f"surface_tension = {sigma!r}: allowed > 0 (0 switches it off)")
        self.sigma = float(sigma)
        self.n_c = None

    @classmethod
    def from_params(cls, params):
        return cls(params.surface_tension) if params.surface_tension > 0 else None

    def reset(self) -> None:
        self.n_c = None

    def limits(self, model) -> dict[str, float]:
        sc = model.scheme
        rho_min = float(sc.phase_table[:, 0].min()) if sc.multiphase else sc.rho0
        return {"capillary": np.sqrt(rho_min * model.h_min**3 / (2.0 * np.pi * self.sigma))}

    def accelerations(self, model) -> None:
        pa, sc = model.particles, model.scheme
        if self.n_c is None or self.n_c.shape != pa.x.shape:
            self.n_c = np.zeros_like(pa.x)
        x, m, rho, kind = model.extended(pa, "x", "m", "rho", "kind")
        phase = sc.phase_rows(pa, model.neighbours)
        lists = model.pair_lists()
        colour_gradient(x, m, rho, kind, phase, *lists, self.n_c)
        n_c = model.neighbours.halo.append("n_colour", self.n_c)
        eps = NORMAL_EPS / model.h_min
        surface_force(x, m, rho, kind, phase, *lists, n_c, eps, self.sigma, model.work.dv_dt)
