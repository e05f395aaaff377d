"""Heat conduction and a viscosity that depends on the temperature.

Each particle carries a temperature ``T`` and a conductivity ``k``; the
fluid's temperature follows the heat equation ``rho c_p dT/dt =
div(k grad T)`` in the SPH form of Cleary & Monaghan (1999)
(:func:`smoothflow._core.physics.heat_conduction`). Wall particles with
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

    def diffusivity(self, rho0: float) -> float:
        """Thermal diffusivity ``k / (rho0 c_p)`` [m^2/s]."""
        return self.k / (rho0 * self.c_p)
