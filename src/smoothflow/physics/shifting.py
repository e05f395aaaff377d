"""Particle shifting after each step (``shifting = sun2017``)."""

from __future__ import annotations

import numpy as np

from .._core import physics as core
from .._core.update import axpy
from .term import Term


class Shifting(Term):
    """Moves fluid particles from crowded to sparse places after each step,
    by the law of Sun et al. (2017)
    (:func:`~smoothflow._core.physics.shifting`), clipped to 0.1 dx; the
    velocities are not changed. For flows without a free surface (the law
    would pull the surface particles outwards).

    References
    ----------
    P. N. Sun, A. Colagrossi, S. Marrone, A. M. Zhang, "The delta-plus-SPH
    model", Comput. Methods Appl. Mech. Engrg. 315 (2017) 25.
    """

    name = "shifting"

    @classmethod
    def from_scheme(cls, scheme):
        return cls() if scheme.shifting == "sun2017" else None

    def after_step(self, model, dt: float) -> None:
        pa, work, sc = model.particles, model.work, model.scheme
        with model.clock("shifting"):
            model.update_neighbours()
            W = sc.W
            w_dx = W(np.array([sc.dx]), sc.h)[0][0]
            core.shifting(
                *model.extended(pa, "x", "m", "rho", "kind"),
                *model.pair_lists(),
                w_dx,
                sc.shift_coef,
                0.1 * sc.dx,
                work.dr,
            )
            axpy(pa.x, 1.0, work.dr, pa.fluid)
        model.constrain()
