"""Time integrators. They know nothing of physics: they get the state, a
right-hand side and the map of evolved fields.

The state is any object with the array attributes named in ``evolved`` and a
boolean ``fluid`` mask. Three kinds of field:

- drift fields, whose rate is another state field (``x <- v``): they move
  only fluid rows (walls carry a velocity but stay in place);
- kicked fields (``v <- dv_dt``), whose rate depends on the positions and
  the drift-type fields;
- drift-type fields (``rho <- drho_dt``), whose rate depends on positions
  and velocities.

``rhs(names)`` evaluates the named rates at the current state and returns
them by name; ``constrain()`` is applied after every position update
(wall collisions).
"""

from __future__ import annotations

import numpy as np

from ._core.update import axpy, axpy_levels

#: kicked rate -> what the pairs with a coarser time level add to it
#: (:meth:`KickDriftKick.step_levels`)
LEVEL_EXTRA = {"dv_dt": "dv_level"}


class _Integrator:
    def __init__(self, evolved: dict, kicked: tuple):
        self.evolved = evolved
        self.kicked = {f: r for f, r in evolved.items() if f in kicked}
        self.rates = None

    def _split(self, state):
        drift = {f: r for f, r in self.evolved.items() if hasattr(state, r)}
        density = {f: r for f, r in self.evolved.items() if f not in drift and f not in self.kicked}
        return drift, density

    def _everyone(self, state) -> np.ndarray:
        n = state.fluid.shape[0]
        if getattr(self, "_all", None) is None or self._all.shape[0] != n:
            self._all = np.ones(n, np.bool_)
        return self._all

    def invalidate(self) -> None:
        """Forget cached rates (after the state was changed from outside)."""
        self.rates = None


class KickDriftKick(_Integrator):
    """Symplectic kick-drift-kick (velocity Verlet), with the density
    advanced like a position::

        v_{n+1/2} = v_n + dt/2 a(x_n, rho_n)
        x_{n+1}   = x_n + dt v_{n+1/2}
        rho_{n+1} = rho_n + dt rho'(x_{n+1}, v_{n+1/2})
        v_{n+1}   = v_{n+1/2} + dt/2 a(x_{n+1}, rho_{n+1})

    The density must sit on the position side of the staggering: kicked
    together with the velocity, the acoustic pair (v, rho) is advanced like
    forward Euler and every sound wave grows. One evaluation of each rate
    per step; the acceleration at the end of a step is kept in
    :attr:`rates` for the first kick of the next. Second order for rates
    that do not depend on position (the 0-D test); the density rate taken
    at x_{n+1} instead of x_{n+1/2} costs an O(dt^2) local error otherwise.
    """

    name = "kdk"

    #: ``fn(dt_kick, before)`` called after each kick with the kicked field's
    #: values before it (the implicit viscous step hooks in here)
    after_kick = None

    def _kick(self, state, dt: float, everyone) -> None:
        for f, r in self.kicked.items():
            before = getattr(state, f).copy() if self.after_kick is not None else None
            axpy(getattr(state, f), dt, self.rates[r], everyone)
            if self.after_kick is not None:
                self.after_kick(dt, before)

    def step(self, state, rhs, constrain, dt: float) -> None:
        drift, density = self._split(state)
        everyone = self._everyone(state)
        if self.rates is None:  # every rate: the acceleration needs the gradient pass first
            self.rates = rhs(tuple(r for f, r in self.evolved.items() if f not in drift))
        self._kick(state, 0.5 * dt, everyone)
        for f, r in drift.items():
            axpy(getattr(state, f), dt, getattr(state, r), state.fluid)
        constrain()
        rates = rhs(tuple(density.values()))
        for f, r in density.items():
            axpy(getattr(state, f), dt, rates[r], everyone)
        self.rates = rhs(tuple(self.kicked.values()))
        self._kick(state, 0.5 * dt, everyone)

    def step_levels(
        self,
        state,
        rhs,
        constrain,
        dt: float,
        tau: np.ndarray,
        drift=None,
        wake=None,
        n_sub: int | None = None,
    ) -> int:
        """One step of ``dt`` on power-of-two time levels: particle i is
        kicked every ``tau[i]`` finest steps ``dt_f = dt / max(tau)``
        (block time steps; ``tau`` powers of two dividing ``max(tau)``, 1 for
        wall rows), every particle drifts every finest step::

            at each finest time t_s = s dt_f, for the particles with s % tau_i == 0:
                drho_i = rho'_i(x(t_s), v)             (their neighbours where they are)
                rho_i  = rho_i + tau_i dt_f drho_i     (s > 0)
                a_i    = a_i(x(t_s), rho(t_s))         over the neighbours kicked now
                v_i    = v_i + tau_i dt_f / 2 (a_i + a_level_i)  (twice between s = 0 and the end)
            x = x + dt_f v                             (every fluid particle)

        Each particle on its own is the kick-drift-kick of :meth:`step` with
        its own step. A pair acts only when both are kicked, at the coarser
        one's level: the rhs adds ``a_level`` (``dv_level``), so that both
        get the impulse ``max(tau_i, tau_j) dt_f / 2 F_ij`` and the pair
        forces obey Newton's third law across levels (momentum conserved to
        round-off). ``rhs(names, w)`` evaluates the rates of the rows with
        kick weight ``w > 0`` (finest steps); the kept :attr:`rates` must
        belong to ``tau`` (all particles kicked). ``drift(dt_f)`` is called
        after each drift (moving walls).

        Wake-up (after Saitoh & Makino 2009): before each finest time inside
        the step, ``wake(s)`` may end the step there (the flow has sped up
        so that a level's step is too long). Every particle then ends its
        own step early, after ``w_i = ((s - 1) mod tau_i) + 1`` finest steps
        (its density by ``w_i dt_f drho_i``, its last half kick ``w_i dt_f /
        2``, a pair ``max(w_i, w_j) dt_f / 2``: still equal and opposite).
        The half kicks at the start were those of the whole step, so the
        woken particles took a first-order step; the next step starts on
        fresh levels. The state at the end is synchronised, as after
        :meth:`step`. ``n_sub`` is the finest steps in the step (default
        ``max(tau)``; over several processes that of all). Returns the finest
        steps taken (``n_sub`` unless woken)."""
        _, density = self._split(state)
        everyone = self._everyone(state)
        n_sub = int(tau.max()) if n_sub is None else n_sub
        dt_f = dt / n_sub
        rates = self.rates
        for s in range(n_sub + 1):
            end = s == n_sub
            if 0 < s < n_sub and wake is not None and wake(s):
                end, tau = True, np.mod(s - 1, tau) + 1.0  # what is left of each step
            if s > 0:
                active = tau if end else np.where(s % tau == 0, tau, 0.0)
                rates = rhs(tuple(density.values()), active)
                for f, r in density.items():
                    axpy_levels(getattr(state, f), dt_f, active, rates[r], everyone)
                rates = rhs(tuple(self.kicked.values()), active)
            else:
                active = tau
            # the end of one step's kick and the start of the next: the same rates
            half_kicks = (s > 0) + (not end)
            for f, r in self.kicked.items():
                for rate in (rates[r], rates[LEVEL_EXTRA[r]]):
                    axpy_levels(getattr(state, f), 0.5 * dt_f * half_kicks, active, rate, everyone)
            if end:
                break
            axpy(state.x, dt_f, state.v, state.fluid)
            if drift is not None:
                drift(dt_f)
            constrain()
        self.rates = rates
        return s


class PredictorCorrector(_Integrator):
    """Explicit midpoint predictor-corrector, second order, two evaluations
    of every rate per step::

        y_{n+1/2} = y_n + dt/2 F(y_n)          (predictor, every evolved field)
        y_{n+1}   = y_n + dt F(y_{n+1/2})      (corrector)
    """

    name = "pc"

    def step(self, state, rhs, constrain, dt: float) -> None:
        drift, _ = self._split(state)
        everyone = self._everyone(state)
        rated = {f: r for f, r in self.evolved.items() if f not in drift}
        y0 = {f: getattr(state, f).copy() for f in self.evolved}
        for half, factor in ((True, 0.5), (False, 1.0)):
            rates = self.rates if half and self.rates is not None else rhs(tuple(rated.values()))
            velocity = {r: getattr(state, r).copy() for r in drift.values()}
            if not half:
                for f in self.evolved:
                    getattr(state, f)[...] = y0[f]
            for f, r in rated.items():
                axpy(getattr(state, f), factor * dt, rates[r], everyone)
            for f, r in drift.items():
                axpy(getattr(state, f), factor * dt, velocity[r], state.fluid)
            constrain()
        self.rates = None


INTEGRATORS = {c.name: c for c in (KickDriftKick, PredictorCorrector)}
