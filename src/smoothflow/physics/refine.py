"""Refinement events during a run: particles split and merge as the flow
carries them across the edges of the refinement zones."""

from __future__ import annotations

import numpy as np

from ..refinement import Vorticity, adapt, vorticity
from .term import Term

#: steps between two looks for particles to split or merge (a particle moves
#: about 0.03 h a step at C = 0.3 and |u| = c0 / 10: a tenth of h in 10 steps)
EVERY = 10


class Refine(Term):
    """Every :data:`EVERY` steps, split the fluid particles that have
    entered a finer zone and merge those that have left one
    (:func:`~smoothflow.refinement.adapt`); zones move with their
    velocity, and a :class:`~smoothflow.refinement.Vorticity` criterion
    reads the vorticity of the last evaluation; ``cap`` limits the particle
    count. A split or merge starts the integrator afresh (the rates are
    evaluated for the new particles) and is counted in ``stats.splits`` and
    ``stats.merges``."""

    name = "refine"
    groups = ("refine",)

    def __init__(self, zones, every: int = EVERY, cap: int = 0):
        self.zones = list(zones)
        self.every = int(every)
        #: the most particles splits may make (0: no cap)
        self.cap = int(cap)
        #: the zones' clock [s] (they travel ``velocity t``)
        self.t = 0.0
        #: a criterion reads the vorticity
        self._follows = any(isinstance(z, Vorticity) for z in self.zones)

    def after_step(self, model, dt: float) -> None:
        self.t += dt
        if (model.steps + 1) % self.every:
            return
        with model.clock("refine"):
            omega = vorticity(model.work.grad_v) if self._follows else None
            pa, splits, merges = adapt(
                model.particles, self.zones, self.t, model.scheme, model.domain, omega, self.cap
            )
            if pa is not model.particles:
                model.replace(pa)
                model.stats.splits += splits
                model.stats.merges += merges

    def state(self) -> dict[str, np.ndarray]:
        return {"t": np.array([self.t])}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        self.t = float(state["t"][0]) if "t" in state else 0.0
