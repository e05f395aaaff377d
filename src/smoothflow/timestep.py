"""Adaptive time step: the smallest of the limits the scheme and its terms
give, times a safety factor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the default safety factor C. Measured with the kick-drift-kick integrator
#: and the quintic spline at h = dx (docs, theory page "Time step"): the
#: default dam break runs to t = 1 s at C = 0.6 and is stopped by the density
#: guard at 0.8 and 1.0; the hydrostatic tank at H/dx = 20 holds still for
#: 10^5 steps at every C up to 0.8; but at C = 0.4 the Buchner impact at
#: H/dx = 40 compresses the fluid past the guard's 10 % (T = 2.54), which at
#: C = 0.25 it does not (8.6 %), and at C = 0.35 the quick suite's Buchner
#: plateau (H/dx = 20) misses its tolerance (0.112 against 0.1). At C = 0.3
#: the full suite keeps every verdict of 0.25 and the Buchner plateau passes
#: (1.2 % against 5.5 %): the default, 1.2x fewer steps than 0.25
CFL = 0.3


#: how each named limit grows with the smoothing length, ``limit ~ h^p``:
#: acoustic ``h / (c0 + |u|)``, force ``sqrt(h / |a|)``, viscous and thermal
#: ``0.125 h^2 / diffusivity``; a limit not named here is taken as not growing
#: (every level gets the finest one's)
H_POWER = {"acoustic": 1.0, "force": 0.5, "viscous": 2.0, "thermal": 2.0}


def time_levels(limits: dict[str, float], h: np.ndarray, h_min: float, levels: int) -> np.ndarray:
    """Each particle's step as a power-of-two multiple ``tau`` of the finest
    step: the largest ``2^k <= 2^levels`` with ``2^k min(limits) <= min_k
    limit_k (h_i / h_min)^p_k``, the limits scaled to the particle's own
    ``h`` by :data:`H_POWER` (the global ``|u|max`` and ``|a|max`` in
    them bound every particle's own). The neighbour limiter comes after
    (:func:`~smoothflow._core.update.limit_levels`)."""
    finest = min(limits.values())
    r = np.asarray(h, float) / h_min
    own = np.min([lim * r ** H_POWER.get(k, 0.0) for k, lim in limits.items()], axis=0)
    k = np.floor(np.log2(np.maximum(own / finest, 1.0) * (1.0 + 1e-12)))
    return 2.0 ** np.clip(k, 0, levels)


@dataclass(frozen=True)
class TimeStepPolicy:
    """``dt = C min(limits)``, or a fixed step.

    The limits come from the scheme (acoustic ``h / (c0 + |u|max)``, force
    ``sqrt(h / |a|max)``: :meth:`~smoothflow.scheme.Scheme.step_limits`) and
    its terms (viscous ``0.125 h^2 / nu``, thermal ``0.125 h^2 / chi``:
    :mod:`smoothflow.physics`); the run gathers them each step.

    Parameters
    ----------
    cfl : float
        Safety factor C.
    dt_fixed : float
        If > 0, use this step instead (no adaptivity).
    levels : int
        Time levels of a variable-resolution run: particles whose limits
        allow it step 2, 4, ... up to ``2^levels`` times the finest step
        (:func:`time_levels`; 0: one step for all).
    """

    cfl: float = CFL
    dt_fixed: float = 0.0
    levels: int = 0

    def __call__(self, limits: dict[str, float]) -> tuple[float, str]:
        """The step and the name of the active limit (the first of equals)."""
        if self.dt_fixed > 0:
            return self.dt_fixed, "fixed"
        name = min(limits, key=limits.get)
        return self.cfl * limits[name], name


def clip_to(t: float, dt: float, t_next: float) -> float:
    """Shorten ``dt`` so that ``t_next`` is hit exactly; split the remaining
    interval in two equal steps rather than leave a sliver."""
    rest = t_next - t
    if dt >= rest * (1.0 - 1e-12):
        return rest
    if dt > 0.5 * rest:
        return 0.5 * rest
    return dt
