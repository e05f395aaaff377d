"""Heat conduction and a viscosity that depends on the temperature.

Each particle carries a temperature ``T`` and a conductivity ``k``; the
fluid's temperature follows the heat equation ``rho c_p dT/dt =
div(k grad T)`` in the SPH form of Cleary & Monaghan (1999)
(:class:`HeatConduction`). Wall particles with
``k > 0`` hold their temperature (a heated or cooled wall), walls with
``k = 0`` insulate. The temperature enters the viscosity through the
exponential law::

    mu(gamma_dot, T) = exp(-beta_T (T - T_ref)) mu(gamma_dot, T_ref)

which scales every viscosity parameter and the yield stress alike: a block
that is stiff and plastic when cold flows when warm, as in the melting
animations of Paiva et al. (2006). The exponential (Reynolds) law is the
usual engineering fit of a liquid's viscosity over a limited temperature
range. The density does not depend on the temperature (no buoyancy).

References
----------
P. W. Cleary, J. J. Monaghan, J. Comput. Phys. 148 (1999) 227.
A. Paiva, F. Petronetto, T. Lewiner, G. Tavares, "Particle-based
non-Newtonian fluid animation for melting objects", SIBGRAPI 2006.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core import physics as core
from .term import Term


@dataclass(frozen=True)
class Heat:
    """The heat equation's material constants (SI units).

    Parameters
    ----------
    k : float
        Thermal conductivity of the fluid [W/(m K)].
    c_p : float
        Specific heat capacity [J/(kg K)].
    beta_T : float
        Temperature coefficient of the viscosity [1/K] (0: none).
    T_ref : float
        Temperature at which the viscosity parameters hold [K].
    """

    k: float = 0.6
    c_p: float = 4186.0
    beta_T: float = 0.0
    T_ref: float = 293.15

    def __post_init__(self):
        for key in ("k", "c_p"):
            if not getattr(self, key) > 0:
                raise ValueError(
                    f"{key} = {getattr(self, key)!r}: the heat equation needs {key} > 0"
                )

    def diffusivity(self, rho0: float, k: float | None = None) -> float:
        """Thermal diffusivity ``k / (rho0 c_p)`` [m^2/s] (of the conductivity
        ``k``, default the fluid's)."""
        return (self.k if k is None else k) / (rho0 * self.c_p)


class HeatConduction(Term):
    """``heat = cleary_monaghan``: the temperature rate of every fluid
    particle (:func:`smoothflow._core.physics.heat_conduction`), with the
    ghost temperatures of walls held at a temperature
    (:func:`~smoothflow._core.physics.wall_temperature`), and the diffusion
    limit of the time step ``0.125 h^2 / chi``, ``chi = k / (rho0 c_p)`` with
    the largest conductivity of the fluid (Cleary & Monaghan 1999; the same
    limit as the viscous one of Morris et al. 1997)."""

    name = "heat"
    groups = ("heat",)

    def __init__(self, heat: Heat):
        self.heat = heat
        self._chi = None

    @classmethod
    def from_scheme(cls, scheme):
        return cls(scheme.heat) if scheme.heat is not None else None

    def reset(self) -> None:
        self._chi = None

    def limits(self, model) -> dict[str, float]:
        pa = model.particles
        if self._chi is None:
            k = float(pa.k[pa.fluid].max()) if pa.fluid.any() else 0.0
            self._chi = self.heat.diffusivity(model.scheme.rho0, k)
        return {"thermal": 0.125 * model.h_min**2 / self._chi if self._chi > 0 else np.inf}

    def rates(self, model) -> None:
        pa, work = model.particles, model.work
        x, m, rho, T, k, kind = model.extended(pa, "x", "m", "rho", "T", "k", "kind")
        lists = model.pair_lists()
        core.wall_temperature(x, m, rho, T, k, kind, *lists, work.T_seen)
        (T_seen,) = model.extended(work, "T_seen")
        core.heat_conduction(x, m, rho, T_seen, k, kind, *lists, self.heat.c_p, work.dT_dt)
