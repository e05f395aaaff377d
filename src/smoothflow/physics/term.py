"""The protocol of a physics term that acts around the fused core passes.

The fused pair passes of :class:`~smoothflow.scheme.Scheme` (equation of
state, wall model, velocity gradient and stress, continuity, momentum) stay
as they are; every other effect is a :class:`Term`: heat conduction, the
implicit viscous solve, particle shifting, moving walls, XSPH, and the time-
step limits that belong to each. A term says which optional field groups it
needs, and overrides only the hooks it uses; the run calls each hook of each
term in registration order (:data:`smoothflow.physics.TERMS`).

Every hook gets the model: the object that holds ``particles``, ``scheme``,
``neighbours``, ``work`` (the :class:`~smoothflow.scheme.Workspace`),
``clock``, ``stats``, ``update_neighbours()``, ``constrain()`` (wall
collisions), and for a pair pass ``pair_lists()`` and ``extended(owner,
*names)``: the arrays of the neighbours ``j`` must come from it, since across a
periodic face (and later from other processes) they are image rows after
the owned ones (:mod:`smoothflow.halo`).
"""

from __future__ import annotations

import numpy as np


class Term:
    """A physics term; subclasses override the hooks they need.

    Class attributes
    ----------------
    name : str
        Its name, unique: checkpoints keep its state under it.
    groups : tuple of str
        Optional particle-field groups it needs (:mod:`smoothflow.fields`).
    params : dict
        Flat configuration keys it adds to every case (``--set KEY=VALUE``),
        name -> ``dict(default=..., help=..., unit=..., lo=..., hi=...)``;
        :meth:`from_params` reads them.
    drifts : bool
        Its :meth:`after_step` moves particles with their velocity (moving
        walls): with time levels it runs after every finest step.
    """

    name = ""
    groups: tuple = ()
    params: dict = {}
    #: its :meth:`after_step` is a motion (moving walls): on time levels it
    #: runs after every finest step, the others' after the coarsest
    drifts: bool = False

    @classmethod
    def from_scheme(cls, scheme) -> Term | None:
        """The term a scheme's own options call for (None: not wanted)."""
        return None

    @classmethod
    def from_params(cls, params) -> Term | None:
        """The term a case's parameters call for, from the keys in
        :attr:`params` (None: not wanted)."""
        return None

    def limits(self, model) -> dict[str, float]:
        """Time-step limits by name [s], before the safety factor C."""
        return {}

    def rates(self, model) -> None:
        """Add this term's rates to ``model.work`` after the velocity-gradient
        pass (a new neighbour list and ``drho_dt`` have just been made)."""

    def accelerations(self, model) -> None:
        """Add this term's accelerations to ``model.work.dv_dt`` after the
        momentum pass (a force that is not a pair term of the fused pass:
        surface tension)."""

    def after_kick(self, model, dt: float, v_before: np.ndarray) -> None:
        """Act after each kick of ``dt`` (``v_before``: velocities before it);
        only with the kick-drift-kick integrator."""

    def after_step(self, model, dt: float) -> None:
        """Act on the state after the integrator's step of ``dt``."""

    def reset(self) -> None:
        """Forget what depends on particle order or count (after a reorder or
        a restore)."""

    def state(self) -> dict[str, np.ndarray]:
        """Arrays a checkpoint must keep for the run to continue bit for bit."""
        return {}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Take back a :meth:`state`."""

    @classmethod
    def overrides(cls, hook: str) -> bool:
        """Whether the term has its own ``hook`` (the run calls only those)."""
        return getattr(cls, hook) is not getattr(Term, hook)
