"""Refinement events during a run: particles split and merge as the flow
carries them across the edges of the refinement zones."""

from __future__ import annotations

import numpy as np

from ..particles import Particles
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
    count. The events are found among the particles in id order (the same
    events, new ids and rows whatever order a run keeps them in); over
    several processes the first finds them among every process's particles
    and each goes on with its box's share. A split or merge starts the
    integrator afresh (the rates are evaluated for the new particles) and is
    counted in ``stats.splits`` and ``stats.merges``."""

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
            pa, omega = _by_id(model, omega)
            par = model.parallel
            if par is None or par.rank == 0:
                found = adapt(pa, self.zones, self.t, model.scheme, model.domain, omega, self.cap)
            if par is not None:  # the first process's events for all (no particles: none)
                mine = found if par.rank == 0 and (found[1] or found[2]) else (None, 0, 0)
                found = par.comm.bcast(mine)
            pa, splits, merges = found
            if splits or merges:
                if par is not None:
                    pa = Particles(**par.share({"particles": pa.arrays()})["particles"])
                model.replace(pa)
                model.stats.splits += splits
                model.stats.merges += merges

    def state(self) -> dict[str, np.ndarray]:
        return {"t": np.array([self.t])}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        self.t = float(state["t"][0]) if "t" in state else 0.0


def _by_id(model, omega):
    """The particles in id order, over several processes every process's
    (:meth:`~smoothflow.parallel.Distributed.gather`), with their vorticity
    ``omega`` (or None)."""
    rows = model.particles.arrays()
    if omega is not None:
        rows["omega"] = omega
    if model.parallel is None:
        order = np.argsort(rows["id"], kind="stable")
        rows = {k: a[order] for k, a in rows.items()}
    else:
        rows = model.parallel.gather({"particles": rows})["particles"]
    omega = rows.pop("omega", None)
    return Particles(**rows), omega
