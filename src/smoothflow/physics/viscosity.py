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
        it, _ = core.implicit_viscosity(
            *model.extended(pa, "x", "m", "rho", "kind"),
            *model.pair_lists(),
            *model.extended(work, "mu", "v_visc"),
            dt,
            pa.v.copy(),
            pa.v,
            IMPLICIT_TOL,
            IMPLICIT_MAX_ITER,
            model.neighbours.halo.sources,
        )
        model.stats.cg_iterations += it
