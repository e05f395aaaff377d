"""Walls that travel with their velocity (a piston)."""

from __future__ import annotations

import numpy as np

from .._core.update import axpy
from .term import Term


class MovingWalls(Term):
    """Wall particles ``ids`` (permanent ids) move with their velocity after
    each step, ``x <- x + dt v``; the other walls carry their velocity in
    place (a lid)."""

    name = "moving_walls"
    drifts = True

    def __init__(self, ids):
        self.ids = np.asarray(ids, np.int64)
        self._moving = None

    def reset(self) -> None:
        self._moving = None

    def after_step(self, model, dt: float) -> None:
        pa = model.particles
        if self._moving is None:
            self._moving = np.isin(pa.id, self.ids)
        axpy(pa.x, dt, pa.v, self._moving)
