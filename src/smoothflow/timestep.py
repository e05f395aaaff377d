"""Adaptive time step: acoustic, body-force, viscous and thermal limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimeStepPolicy:
    """``dt = C min(h / (c0 + |u|max), sqrt(h / |a|max), 0.125 h^2 / nu, 0.125 h^2 / chi)``.

    The acoustic (CFL) limit of Monaghan (1992), the force limit, the
    viscous limit of Morris et al. (1997) and the same diffusion limit for
    the heat equation (Cleary & Monaghan 1999), with the thermal
    diffusivity ``chi = k / (rho c_p)``.

    Parameters
    ----------
    h : float
        Smoothing length [m].
    c0 : float
        Sound speed [m/s].
    nu : float
        Kinematic viscosity [m^2/s] (0: no viscous limit).
    chi : float
        Largest thermal diffusivity [m^2/s] (0: no heat equation).
    cfl : float
        Safety factor C.
    dt_fixed : float
        If > 0, use this step instead (no adaptivity).
    """

    h: float
    c0: float
    nu: float
    chi: float = 0.0
    cfl: float = 0.25
    dt_fixed: float = 0.0

    def limits(self, u_max: float, a_max: float, nu: float | None = None) -> dict[str, float]:
        """Each limit by name, before the factor C; ``nu`` replaces the
        policy's viscosity (the largest of a non-Newtonian fluid)."""
        nu = self.nu if nu is None else nu
        out = {"acoustic": self.h / (self.c0 + u_max)}
        out["force"] = np.sqrt(self.h / a_max) if a_max > 0 else np.inf
        out["viscous"] = 0.125 * self.h**2 / nu if nu > 0 else np.inf
        out["thermal"] = 0.125 * self.h**2 / self.chi if self.chi > 0 else np.inf
        return out

    def __call__(self, u_max: float, a_max: float, nu: float | None = None) -> tuple[float, str]:
        """Return the step and the name of the active constraint."""
        if self.dt_fixed > 0:
            return self.dt_fixed, "fixed"
        lim = self.limits(u_max, a_max, nu)
        name = min(lim, key=lim.get)
        return self.cfl * lim[name], name


def clip_to(t: float, dt: float, t_next: float) -> float:
    """Shorten ``dt`` so that ``t_next`` is hit exactly; split the remaining
    interval in two equal steps rather than leave a sliver."""
    rest = t_next - t
    if dt >= rest * (1.0 - 1e-12):
        return rest
    if dt > 0.5 * rest:
        return 0.5 * rest
    return dt
