"""The viscous terms beyond the fused passes: the explicit terms' time-step
limit, and the implicit solve of ``viscosity = implicit``.

The explicit viscous forces themselves (the seed's stress form, eqs. 15-16,
and the Morris et al. 1997 term) are computed inside the fused momentum
pass of :class:`~smoothflow.scheme.Scheme`.
"""

from __future__ import annotations

import numpy as np

from .._core import physics as core
from .term import Term

#: tolerance (relative residual) and iteration cap of the implicit viscous solve
IMPLICIT_TOL, IMPLICIT_MAX_ITER = 1e-8, 2000


class ViscousLimit(Term):
    """The viscous limit of an explicit viscous term, ``0.125 h^2 / nu``
    (Morris et al. 1997), ``nu = mu / rho0``.

    For a non-Newtonian or temperature-dependent viscosity ``nu`` is the
    largest of the fluid particles' at the last evaluation, but at least
    ``mu / rho0`` (``mu`` then stands for the viscosity expected: a
    shear-thickening fluid at rest has almost none, and its first steps
    would be unbounded)."""

    name = "viscous"

    def __init__(self, nu: float, variable: bool):
        self.nu, self.variable = nu, variable

    @classmethod
    def from_scheme(cls, scheme):
        if scheme.viscosity not in ("stress", "morris"):
            return None
        if scheme.multiphase:  # the largest kinematic viscosity of the phases
            nu = float((scheme.phase_table[:, 3] / scheme.phase_table[:, 0]).max())
            return cls(nu, scheme.variable_mu)
        return cls(scheme.mu / scheme.rho0, scheme.variable_mu)

    def limits(self, model) -> dict[str, float]:
        nu = self.nu
        pa = model.particles
        if self.variable and pa.fluid.any():
            nu_i = model.work.mu / model.scheme.reference_density(pa)
            nu = max(nu, float(nu_i[pa.fluid].max()))
        return {"viscous": 0.125 * model.h_min**2 / nu if nu > 0 else np.inf}


class ImplicitViscosity(Term):
    """``viscosity = implicit``: after each kick, the Morris viscous term
    over the kick's ``dt`` by backward Euler
    (:func:`~smoothflow._core.physics.implicit_viscosity`, conjugate
    gradients), with the viscosities of the last evaluation. No viscous
    time-step limit.

    The kick of the other forces comes first, so that the drift sees
    velocities near the viscous balance. The walls' ghost velocities come
    from the velocities before the kick: from the kicked ones they would lead
    the solution by the kick (F dt) and leave a channel's steady profile off
    by as much (16 % low, measured); from those before, the steady state is
    exact."""

    name = "implicit_viscosity"

    @classmethod
    def from_scheme(cls, scheme):
        return cls() if scheme.viscosity == "implicit" else None

    def after_kick(self, model, dt: float, v_before: np.ndarray) -> None:
        pa, work, sc = model.particles, model.work, model.scheme
        model.update_neighbours()
        sc.pressure_and_walls(pa, model.neighbours, model.period, work, v_before)
        fields = (
            *model.extended(pa, "x", "m", "rho", "kind"),
            *model.pair_lists(),
            *model.extended(work, "mu", "v_visc"),
            dt,
            pa.v.copy(),
        )
        if model.parallel is None:
            it, _ = core.implicit_viscosity(
                *fields, pa.v, IMPLICIT_TOL, IMPLICIT_MAX_ITER, model.neighbours.halo.sources
            )
        else:
            it = distributed_cg(model, core.implicit_system(*fields), pa.v)
        model.stats.cg_iterations += it


def distributed_cg(model, system: tuple, v: np.ndarray) -> int:
    """The conjugate-gradient iteration of
    :func:`~smoothflow._core.physics.implicit_viscosity` over the processes of
    a distributed run: the iterate's image rows exchanged through the halo
    before each product, each weighted sum taken over every process (so all
    iterate alike and stop together). ``system`` is this process's
    :func:`~smoothflow._core.physics.implicit_system`; writes the fluid rows
    of ``v``; returns the largest iteration count of the components. Its
    results match one process's to the solve's tolerance, not to round-off
    (the sums are added in another order)."""
    coef, diag, b, w = system
    nbrs, par, pa = model.neighbours, model.parallel, model.particles
    n, fluid = pa.n, pa.fluid
    start, j = nbrs.nbr_start, nbrs.nbr_j
    q = np.zeros(n)
    p = np.zeros(n + nbrs.halo.n_images)

    def dot(a, c) -> float:
        return par.sum(core.weighted_dot(a, c, w))

    def product(u) -> np.ndarray:  # q = A u, with u's image rows from the other processes
        nbrs.halo.fill("cg", u)
        core.viscous_matvec(start, j, coef, diag, fluid, u, q)
        return q

    most = 0
    for d in range(v.shape[1]):
        u, b_d = np.where(fluid, v[:, d], 0.0), np.ascontiguousarray(b[:, d])
        p[:n] = u
        r = np.where(fluid, b_d - product(p), 0.0)
        z = r / diag
        p[:n] = z
        norm_b = np.sqrt(dot(b_d, b_d)) + 1e-300
        rz, it = dot(r, z), 0
        while np.sqrt(dot(r, r)) / norm_b > IMPLICIT_TOL and it < IMPLICIT_MAX_ITER:
            q = product(p)
            alpha = rz / dot(p[:n], q)
            u += alpha * p[:n]
            r -= alpha * q
            z = r / diag
            rz, rz_old = dot(r, z), rz
            p[:n] = z + (rz / rz_old) * p[:n]
            it += 1
        v[fluid, d] = u[fluid]
        most = max(most, it)
    return most
