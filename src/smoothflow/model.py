"""The model: particle state, physics and neighbour structure, stepped by dt.

A :class:`Model` knows nothing of end times, outputs or checkpoints files:
``step(dt)`` advances it, ``state()`` copies what it needs to go on bit for
bit and ``restore()`` takes that back. :class:`~smoothflow.simulation.Simulation`
owns the clock and everything scheduled around it. One step::

    integrator.step(particles, rhs, constrain, dt)
        rhs():       update_neighbours() -> scheme passes -> terms' rates
        constrain(): collisions with the wall geometry
        after each kick: the terms' after_kick (implicit viscosity)
    the terms' after_step (moving walls, XSPH, shifting)
    every reorder_every steps: particles put in cell order
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ._core.neighbours import level_lists
from ._core.update import fluid_extremes, limit_levels, wrap_periodic
from .diagnostics import particle_h
from .domain import Domain
from .fields import of_role
from .incompressible import Projection
from .integrators import INTEGRATORS
from .neighbours import CellList
from .particles import Particles
from .physics import terms_for
from .scheme import NO_TAU, Scheme, Workspace
from .timestep import H_POWER, time_levels
from .timing import Stopwatch
from .walls import Planes

#: the hooks of :class:`~smoothflow.physics.term.Term` the model calls
HOOKS = ("limits", "rates", "accelerations", "after_kick", "after_step")


class Unstable(Exception):
    """A state the model cannot go on from (non-finite values, particles
    out of the domain): the check, what failed, the offending rows and
    optionally a value per particle with its label. The simulation turns it
    into a :class:`~smoothflow.guard.BlowUp` with the full diagnosis."""

    def __init__(self, check: str, what: str, bad, value=None, label: str = ""):
        super().__init__(check, what, bad, value, label)


#: a step on time levels ends early when a particle's step has grown past
#: this factor times its limit (:meth:`Model.wake`): at the default C = 0.3 a
#: step runs at C = 0.36 at most (the default dam break runs stably at 0.6:
#: :data:`~smoothflow.timestep.CFL`)
WAKE = 1.2


@dataclass
class Stats:
    """Counters of the trajectory (saved in checkpoints) and of this session's
    work (``session_steps``, ``wall_s``: not saved)."""

    steps: int = 0
    session_steps: int = 0
    wall_s: float = 0.0
    max_density_error: float = 0.0
    collisions: int = 0
    rhs_evaluations: int = 0
    #: conjugate-gradient iterations of the implicit viscous solves (viscosity = implicit)
    cg_iterations: int = 0
    #: Jacobi sweeps of the pressure solves (method = incompressible)
    ppe_iterations: int = 0
    #: refinement events: particles split, pairs merged (``[[refine]]`` zones)
    splits: int = 0
    merges: int = 0
    #: finest steps taken within steps on time levels, and such steps ended
    #: early by a wake-up (:meth:`Model.wake`)
    substeps: int = 0
    wakeups: int = 0
    dt_min: float = np.inf
    dt_max: float = 0.0
    limit_counts: dict = field(default_factory=dict)

    def particle_steps_per_s(self, n: int) -> float:
        return n * self.session_steps / self.wall_s if self.wall_s > 0 else 0.0


class Model:
    """Particles advanced by a scheme, its physics terms and an integrator.

    Parameters
    ----------
    particles, domain, scheme :
        State, box and numerical method.
    integrator : str
        ``kdk`` or ``pc``.
    walls : Planes or None
        Wall geometry for collision handling.
    skin : float
        Verlet skin of the neighbour list, as a fraction of the support
        radius (0: rebuild at every evaluation).
    reorder_every : int
        Sort particles by cell every this many steps (memory locality; 0:
        never).
    terms : sequence of Term
        Physics terms besides those the scheme's options call for
        (:func:`smoothflow.physics.terms_for`): moving walls, XSPH, ...

    Attributes
    ----------
    neighbours : CellList
        Lists of the owned particles over the owned rows and, across
        periodic faces, the images of its ``halo`` (:mod:`smoothflow.halo`);
        the fields a pass reads of its neighbours come from :meth:`extended`.
    work : Workspace
        Rates and scratch arrays.
    terms : list of Term
        The physics terms, in the order their hooks run.
    clock : Stopwatch
        Wall seconds per stage.
    stats : Stats
    steps : int
        Steps taken (the reorder schedule counts them).
    """

    def __init__(
        self,
        particles: Particles,
        domain: Domain,
        scheme: Scheme,
        integrator: str = "kdk",
        walls: Planes | None = None,
        skin: float = 0.0,
        reorder_every: int = 25,
        terms=(),
    ):
        if particles.dim != domain.dim or scheme.dim != domain.dim:
            raise ValueError(
                f"dimensions differ: particles {particles.dim}, domain {domain.dim}, "
                f"scheme {scheme.dim}"
            )
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator = {integrator!r}: allowed: {', '.join(INTEGRATORS)}")
        self.particles = particles
        self.domain = domain
        self.scheme = scheme
        self.walls = walls
        self.reorder_every = reorder_every
        self.integrator = INTEGRATORS[integrator](scheme.evolved, scheme.kicked)
        self.neighbours = CellList(domain, scheme.support, skin * scheme.support)
        self.period = domain.period
        self.clock = Stopwatch()
        self.stats = Stats()
        self.steps = 0
        #: the :class:`~smoothflow.parallel.Distributed` of a run over several
        #: processes (None: one)
        self.parallel = None
        self._forget_levels()
        self._level_buffers = None
        self._h_min = None
        #: the finest steps in a step on the last :meth:`time_levels` (the
        #: largest ``tau`` over every process)
        self.n_sub = 1
        self.terms = terms_for(scheme, extra=terms)
        for term in self.terms:
            for group in term.groups:
                if group not in particles.groups:
                    need = " and ".join(f.name for f in of_role("state", (group,)) if f.group)
                    raise ValueError(
                        f"the physics term {term.name!r} needs the particle fields {need} "
                        f"({group}): give them to Particles"
                    )
        self._hooks = {h: [t for t in self.terms if t.overrides(h)] for h in HOOKS}
        if self._hooks["after_kick"]:
            if integrator != "kdk":
                names = ", ".join(repr(t.name) for t in self._hooks["after_kick"])
                raise ValueError(
                    f"the physics term(s) {names} act after each kick: they need integrator = 'kdk'"
                )
            self.integrator.after_kick = self._after_kick
        # the box particles must stay in; a periodic axis has none (positions are
        # wrapped into it at each neighbour build, and overhang by < skin / 2 between)
        self._lo_box = np.full(3, -np.inf)
        self._hi_box = np.full(3, np.inf)
        for d in range(domain.dim):
            if not domain.periodic[d]:
                self._lo_box[d], self._hi_box[d] = domain.lo[d], domain.hi[d]
        self._lo_wrap = np.zeros(3)
        self._lo_wrap[: domain.dim] = domain.lo
        #: the incompressible scheme's step (None: the integrator's)
        self.projection = None
        if scheme.incompressible:
            if "refine" in particles.groups or any(t.name == "refine" for t in self.terms):
                raise ValueError(
                    "method = 'incompressible' does not take variable resolution yet "
                    "([[refine]] zones, particles with their own h): allowed with "
                    "method = 'weakly_compressible'"
                )
            self.projection = Projection(scheme.ppe_tol, scheme.ppe_max_iter)
            Projection.start(particles, scheme)
        self._allocate()

    def _allocate(self) -> None:
        n, dim = self.particles.n, self.particles.dim
        self.work = Workspace(n, dim)
        self.hits = np.zeros(n, np.int32)
        #: per particle: |u|^2, |a|^2, density error, outside (see :meth:`extremes`)
        self.extremes_rows = np.zeros((n, 4))

    # ------------------------------------------------------------------ stages
    def rhs(self, names=("drho_dt", "dv_dt"), tau: np.ndarray = NO_TAU) -> dict[str, np.ndarray]:
        """The named rates at the current state.

        ``drho_dt`` rebuilds the neighbour list, runs the velocity gradient
        pass and the terms' rates; ``dv_dt`` alone reuses them (the
        integrators ask for it at the positions of the last ``drho_dt``).
        With time levels ``tau`` (per row, 0: not kicked now) only the rows
        kicked now, and ``dv_level`` besides
        (:meth:`~smoothflow.integrators.KickDriftKick.step_levels`).
        Raises :class:`Unstable` for non-finite positions or particles that
        have flown off.
        """
        try:
            self._rhs(self.particles, names, tau)
        except BaseException:
            self.neighbours.halo.release()
            raise
        return self.work.rates()

    def _rhs(self, pa, names, tau) -> None:
        """:meth:`rhs`'s passes. The images of the positions and velocities
        are filled once from the density rate to the acceleration (neither
        changes in between: the integrators take the acceleration at the
        state of the last density rate, the density alone updated)."""
        if "drho_dt" in names:
            self.update_neighbours()
            self.neighbours.halo.hold(("x", "v"))
            self.scheme.density_rate(pa, self.neighbours, self.period, self.work, self.clock, tau)
            for term in self._hooks["rates"]:
                with self.clock(term.name):
                    term.rates(self)
            self._gradients_everywhere = tau.size == 0 or bool((tau > 0).all())
        if "dv_dt" in names:
            levels, scale = self._level_lists(tau) if tau.size else (None, None)
            self.scheme.acceleration(
                pa, self.neighbours, self.period, self.work, self.clock, levels
            )
            for term in self._hooks["accelerations"]:
                with self.clock(term.name):
                    term.accelerations(self)
            if scale is not None:
                self.work.dv_level *= scale
            self.stats.rhs_evaluations += 1
            self.neighbours.halo.release()

    def _level_lists(self, w: np.ndarray) -> tuple:
        """The pair lists of the rows kicked now with the kick weights ``w``
        (finest steps: a row's time level, or what it has left of it; 0:
        not kicked; :func:`~smoothflow._core.neighbours.level_lists`) and
        the factor ``unit / w`` that scales ``dv_level`` to the weight of the
        first (None: 1 everywhere), kept for each pattern of weights until
        the neighbour list is built anew; with every row kicked, the full
        list serves as the first."""
        nb = self.neighbours
        w_all = nb.halo.append("tau", w)  # (an exchange over processes: every call)
        key = w_all.tobytes()
        if self._level_buffers is None or self._level_buffers[0] != nb.builds:
            self._level_buffers = (nb.builds, {})
        kept = self._level_buffers[1]
        if key not in kept:
            n = nb.nbr_start.shape[0]
            start_now, start_coarser = np.empty(n, np.int64), np.empty(n, np.int64)
            j_now, unit = np.empty_like(nb.nbr_j), np.empty(n - 1)
            used, j_coarser = level_lists(
                w_all,
                nb.nbr_start,
                nb.nbr_j,
                start_now,
                j_now,
                start_coarser,
                unit,
            )
            if used == nb.nbr_j.shape[0]:  # every pair: the list itself
                start_now, j_now = nb.nbr_start, nb.nbr_j
            scale = np.divide(unit, w, out=np.zeros_like(unit), where=unit > 0)
            lists = (start_now, j_now[:used], start_coarser, j_coarser)
            kept[key] = (lists, None if np.all(scale[unit > 0] == 1.0) else scale[:, None])
        return kept[key]

    def update_neighbours(self, ahead: float = 0.0) -> None:
        """Make the neighbour list valid for the current positions. A
        rebuild first wraps the positions on periodic axes into the box and
        selects the images; between rebuilds the images follow their
        particles (so the lists stay valid across a periodic face). With
        ``ahead``, a rebuild lists the pairs at the positions a step of
        that length will drift the particles to (:meth:`drifted`; the list
        then lasts as long from there as one built there would). Raises
        :class:`Unstable` for non-finite positions (over several processes,
        on every one; one reduction with the list's validity)."""
        pa = self.particles
        with self.clock("neighbours"):
            finite, valid = bool(np.isfinite(pa.x).all()), self.neighbours.valid(pa.x)
            if self.parallel is not None:
                finite, valid = (not bad for bad in self.parallel.max_each([not finite, not valid]))
            if not finite:
                raise Unstable("non-finite", "non-finite positions", ~np.isfinite(pa.x).all(1))
            if valid:
                return
            self.wrap(pa.x)
            try:
                self._build_neighbours(self.drifted(ahead) if ahead else pa.x)
            except ValueError:  # the search grid would be huge: particles have flown off
                dim = self.domain.dim
                away = ((pa.x < self._lo_box[:dim]) | (pa.x > self._hi_box[:dim])).any(1)
                raise Unstable(
                    "outside domain",
                    "particles left the domain during the step",
                    away & pa.fluid,
                    np.linalg.norm(pa.v, axis=1),
                    "|u| [m/s]",
                ) from None

    def drifted(self, dt: float) -> np.ndarray:
        """Where a kick-drift-kick step of ``dt`` drifts the particles, from
        this state's velocities and accelerations: ``x + dt (v + dt / 2
        a)`` for fluid particles (before wall collisions; ``a`` = 0 until
        the rates are evaluated), ``x`` for walls."""
        pa = self.particles
        a = self.work.dv_dt if self.integrator.rates is not None else 0.0
        step = dt * (pa.v + 0.5 * dt * a)
        return pa.x + np.where(pa.fluid[:, None], step, 0.0)

    def _build_neighbours(self, x: np.ndarray) -> None:
        """The neighbour build, with the particles' own smoothing lengths
        in a variable-resolution run; wall rows without their wall
        neighbours where no stage reads them (:attr:`.Scheme.walls_list_walls`)."""
        pa = self.particles
        kinds = None if self.scheme.walls_list_walls else pa
        self.neighbours.build(x, particle_h(pa, None), self.scheme.W.kappa, kinds)

    def in_box(self) -> Particles:
        """The particles with positions wrapped into the box on periodic axes
        (a shallow copy; the particles themselves, without periodic axes):
        what snapshots show. The state itself is wrapped only at neighbour
        builds, and can overhang a periodic face by up to skin / 2 between."""
        if not any(self.domain.periodic):
            return self.particles
        out = copy.copy(self.particles)
        out.x = self.particles.x.copy()
        self.wrap(out.x)
        return out

    def wrap(self, x: np.ndarray) -> None:
        """Map the positions ``x`` into the box on periodic axes, in place
        (nothing without periodic axes)."""
        if any(self.domain.periodic):
            wrap_periodic(x, self._lo_wrap, self.period)

    def extended(self, owner, *names: str) -> tuple[np.ndarray, ...]:
        """The fields ``owner.<name>`` (of the particles or the workspace)
        with the image rows a pair pass reads: :meth:`Halo.extended`."""
        return self.neighbours.halo.extended(owner, *names)

    def rates(self) -> dict[str, np.ndarray]:
        """The rates of the current state: kept from the last step, or
        evaluated now (the first step, after a restore)."""
        if self.integrator.rates is None:
            self.integrator.rates = self.rhs()
        return self.integrator.rates

    def constrain(self) -> None:
        """Collision handling against the wall geometry (the periodic wrap
        waits for the next neighbour build: :meth:`update_neighbours`)."""
        pa = self.particles
        if self.walls is not None:
            with self.clock("boundaries"):
                self.stats.collisions += self.walls.collide(pa.x, pa.v, pa.fluid, self.hits)

    def _after_kick(self, dt: float, v_before: np.ndarray) -> None:
        for term in self._hooks["after_kick"]:
            with self.clock(term.name):
                term.after_kick(self, dt, v_before)

    def pair_lists(self) -> tuple:
        """``(nbr_start, nbr_j, h, hv, kernel id, kernel sigma)``: the
        neighbour list and kernel arguments a term's pair pass takes after its
        particle arrays (:meth:`Scheme.pair_lists`; the list must be valid for the positions, and the arrays
        :meth:`extended`)."""
        return self.scheme.pair_lists(self.neighbours)

    @property
    def h_min(self) -> float:
        """The smallest smoothing length [m]: the scheme's ``h``, or the
        finest particle's in a variable-resolution run (the step limits
        scale with it; over several processes, the finest of all, kept
        until the particles change)."""
        pa = self.particles
        if "refine" not in pa.groups:
            return self.scheme.h
        if self._h_min is None:
            h = self._over_all(float(pa.h.min(initial=np.inf)), "MIN")
            self._h_min = h if np.isfinite(h) else self.scheme.h
        return self._h_min

    def _over_all(self, value, op: str):
        """``value`` (a number or a flag), or over several processes its
        ``op`` (``MAX``: the largest, or any flag; ``MIN``: the smallest, or
        every flag) over them all."""
        if self.parallel is None:
            return value
        return type(value)(self.parallel.reduce([value], op)[0])

    def step_limits(self, u_max: float, a_max: float) -> dict[str, float]:
        """Every time-step limit by name [s], before the safety factor: the
        scheme's (acoustic, force) and the terms' (viscous, thermal, ...),
        at the smallest smoothing length :attr:`h_min`; the acoustic one at
        the particles' largest sound speed (:meth:`Scheme.sound_speed`). The
        incompressible scheme has the flow's instead of the scheme's
        (:meth:`~smoothflow.incompressible.Projection.limits`)."""
        sc = self.scheme
        if self.projection is not None:
            limits = self.projection.limits(self, u_max, a_max)
        else:
            limits = sc.step_limits(u_max, a_max, self.h_min, sc.sound_speed(self.particles))
        for term in self._hooks["limits"]:
            limits.update(term.limits(self))
        return limits if self.parallel is None else self.parallel.min_each(limits)

    def check_levels(self, levels: int) -> None:
        """Raise ValueError, naming what stands in the way, unless this
        model can step on ``levels`` time levels: the kick-drift-kick
        integrator, particles with their own h (variable resolution), and
        no term with rates of its own or acting after each kick."""
        why = []
        if self.integrator.name != "kdk":
            why.append(f"integrator = {self.integrator.name!r} (allowed: 'kdk')")
        if "refine" not in self.particles.groups:
            why.append(
                "uniform resolution (time levels follow the particles' h: add [[refine]] zones)"
            )
        for hook in ("rates", "after_kick"):
            why += [f"the physics term {t.name!r} ({hook})" for t in self._hooks[hook]]
        if why:
            raise ValueError(f"time_levels = {levels}: not with " + "; ".join(why))

    def time_levels(
        self, limits: dict[str, float], levels: int, dt: float = 0.0
    ) -> np.ndarray | None:
        """Each row's step as a multiple ``tau`` of the finest, for a step
        with the ``limits`` (:meth:`step_limits`) on up to ``levels`` time
        levels: from the particle's own h (:func:`smoothflow.timestep.time_levels`),
        then limited so that no fluid neighbours (pairs within their support)
        have steps differing by more than a factor 2
        (:func:`~smoothflow._core.update.limit_levels`, repeated
        until it holds); 1 on wall rows. None when every particle takes the
        finest step (no time levels asked for, or uniform resolution);
        :attr:`n_sub` is then 1, else the largest ``tau``. Over several
        processes the particles first move to their boxes' owners for a
        step of up to ``2^levels dt`` (``dt`` the finest step:
        :meth:`~smoothflow.parallel.Distributed.before_step`), and every
        decision is taken over all of them."""
        pa, par = self.particles, self.parallel
        self.n_sub = 1
        if levels == 0 or "refine" not in pa.groups:
            return None
        if par is not None:
            par.before_step(dt * 2.0**levels)
            pa = self.particles
        tau = np.where(pa.fluid, time_levels(limits, pa.h, self.h_min, levels), 1.0)
        if self._over_all(float(tau.max(initial=1.0)), "MAX") == 1.0:
            return None
        self.update_neighbours()
        nb = self.neighbours
        pairs = (
            nb.halo.append("fluid", pa.fluid),
            nb.halo.append("x", pa.x),
            nb.halo.append("h", pa.h),
            self.scheme.W.kappa,
            nb.nbr_start,
            nb.nbr_j,
        )
        out = np.empty_like(tau)
        while self._over_all(limit_levels(nb.halo.append("tau", tau), *pairs, out), "MAX"):
            tau = out.copy()
        self.n_sub = int(self._over_all(float(out.max(initial=1.0)), "MAX"))
        return None if self.n_sub == 1 else out

    def wake(self, u_max: float, a_max: float, dt_f: float, tau: np.ndarray, cfl: float):
        """The wake-up test of a step on time levels ``tau`` of finest step
        ``dt_f``, begun with ``|u|max`` and ``|a|max`` (after Saitoh & Makino
        2009, who wake a particle whose step a fast neighbour has made too
        long): ``wake(s)`` before each finest time s inside the step, True
        when some particle's step ``tau_i dt_f`` has grown past
        :data:`WAKE` times ``cfl`` times its own limit (each limit of
        :meth:`step_limits` at its h, :data:`~smoothflow.timestep.H_POWER`),
        with the largest fluid speed and acceleration of the step so far (the
        acceleration of each row at its last kick). The levels come from the
        global ``|u|max`` and ``|a|max``, so a fast particle shortens every level's
        step; the integrator then ends the step for all
        (:meth:`~smoothflow.integrators.KickDriftKick.step_levels`). Over
        several processes the longest steps and the speeds are those of all."""
        pa, work, par = self.particles, self.work, self.parallel
        f = pa.fluid
        r = pa.h[f] / self.h_min
        longest = {
            k: float((tau[f] / r ** H_POWER.get(k, 0.0)).max(initial=0.0))
            for k in self.step_limits(u_max, a_max)
        }
        if par is not None:
            longest = dict(zip(longest, par.max_each(list(longest.values()))))
        seen = [u_max, a_max]

        def wake(s: int) -> bool:
            a = work.dv_dt[f] + work.dv_level[f]
            now = [(pa.v[f] ** 2).sum(1).max(initial=0.0), (a**2).sum(1).max(initial=0.0)]
            now = np.sqrt(now if par is None else par.max_each(now))
            seen[:] = np.maximum(seen, now).tolist()
            limits = self.step_limits(*seen)
            return any(dt_f * longest[k] > WAKE * cfl * lim for k, lim in limits.items())

        return wake

    def extremes(self) -> tuple:
        """Over fluid particles: ``|u|max``, ``|a|max``, ``max |rho/rho0 - 1|``
        (expansions only in the bulk with ``tension = bulk``), the kinetic
        energy, whether all are finite and how many particles are outside
        the domain; :attr:`extremes_rows` holds the per-particle
        values (``|u|^2``, ``|a|^2``, density error, outside)."""
        pa = self.particles
        self.rates()
        rho0 = self.scheme.reference_density(pa)  # per particle with several phases
        found = fluid_extremes(
            pa.x,
            pa.v,
            self.work.dv_dt,
            pa.m,
            pa.rho / rho0 if np.ndim(rho0) else pa.rho,
            pa.fluid,
            1.0 if np.ndim(rho0) else rho0,
            self.work.w_sum,
            self.scheme.expansion_w_sum,
            self._lo_box,
            self._hi_box,
            self.extremes_rows,
        )
        return found if self.parallel is None else self.parallel.extremes(found)

    def step(self, dt: float, tau: np.ndarray | None = None, wake=None) -> float:
        """Advance by ``dt``: the integrator's step, the terms' after-step
        actions, and every :attr:`reorder_every` steps (and after the first,
        since a lattice's own order is far from cell order in 3D) the cell
        sort. With time levels ``tau`` (:meth:`time_levels`), ``dt`` is the
        step of the coarsest and the integrator's
        :meth:`~smoothflow.integrators.KickDriftKick.step_levels` takes it
        in ``max(tau)`` finest steps, ended early where ``wake`` (:meth:`wake`)
        says so; the terms that move walls
        (:attr:`~smoothflow.physics.term.Term.drifts`) act after each.
        Returns the time advanced."""
        after = self._hooks["after_step"]
        if self.parallel is not None:
            self.parallel.before_step(dt)
        if self.projection is not None:
            self.projection.step(self, dt)
        elif tau is None:
            self.integrator.step(self.particles, self.rhs, self.constrain, dt)
            self._tau_rates = None  # the kept rates have no dv_level now
        else:
            stale = self.integrator.rates is None or not np.array_equal(tau, self._tau_rates)
            partial = not self._gradients_everywhere
            if self.parallel is not None:  # (every process evaluates, or none)
                stale, partial = map(bool, self.parallel.max_each([stale, partial]))
            if stale:  # the first kick's rates, with the pair weights of these levels
                names = ("drho_dt", "dv_dt") if partial else ("dv_dt",)
                self.integrator.rates = self.rhs(names, tau)
            drifts = [t for t in after if t.drifts]

            def drift(dt_f):
                for term in drifts:
                    term.after_step(self, dt_f)

            n_sub = self.n_sub
            taken = self.integrator.step_levels(
                self.particles, self.rhs, self.constrain, dt, tau, drift, wake, n_sub
            )
            # woken: the kept rates have the pair weights of the shortened steps
            self._tau_rates = tau if taken == n_sub else None
            self.stats.substeps += taken
            self.stats.wakeups += taken < n_sub
            dt *= taken / n_sub
            after = [t for t in after if not t.drifts]
        for term in after:
            term.after_step(self, dt)
        self.steps += 1
        every = self.reorder_every
        if every and (self.steps % every == 0 or self.steps == 1):
            with self.clock("reorder"):
                self.reorder()
        return dt

    def replace(self, particles: Particles) -> None:
        """Go on with another particle set (a restore, or refinement events
        that changed the count): new workspace, the terms reset, the rates
        and the neighbour list to be made anew."""
        self.particles = particles
        self._allocate()
        for term in self.terms:
            term.reset()
        self.integrator.invalidate()
        self.neighbours.invalidate()
        self._forget_levels()
        self._h_min = None

    def _forget_levels(self) -> None:
        #: the time levels the kept rates were evaluated with (their ``dv_level``)
        self._tau_rates = None
        #: the last gradient pass covered every row (its stresses can serve a momentum pass)
        self._gradients_everywhere = False

    def reorder(self) -> None:
        """Put particles in cell order (from the last neighbour build; none
        when the particles changed since)."""
        order = self.neighbours.order
        if len(order) != self.particles.n:
            return
        self.particles.permute(order)
        self.work.permute(order)
        if self._tau_rates is not None:
            self._tau_rates = self._tau_rates[order]
        for term in self.terms:
            term.reset()
        self.neighbours.invalidate(order)
        if self.integrator.rates is not None:
            self.integrator.rates = self.work.rates()

    # ------------------------------------------------------------------- state
    def state(self) -> tuple[dict, dict]:
        """A copy of what the model needs to go on bit for bit: groups of
        arrays (``particles``, the kept rates and viscosities ``rates``, the
        neighbour list's reference positions, each term's ``term_<name>``)
        and the step count. Over several processes the whole state, every
        process's rows by id (:meth:`~smoothflow.parallel.Distributed.gather`):
        what a run on any number of processes restarts from."""
        groups, attrs = self.own_state()
        return (groups if self.parallel is None else self.parallel.gather(groups)), attrs

    def restore(self, groups: dict, attrs: dict) -> None:
        """Continue from a :meth:`state` (over several processes each takes
        the rows of its box); raises ValueError if it is of another
        dimension."""
        if self.parallel is not None:
            groups = self.parallel.share(groups)
        self.restore_own(groups, attrs)

    def own_state(self) -> tuple[dict, dict]:
        """:meth:`state` of this process's rows."""
        groups = {
            "particles": {k: a.copy() for k, a in self.particles.arrays("checkpoint").items()},
            "neighbours": self.neighbours.state(),
        }
        if self.integrator.rates is not None:
            # the viscosities too: the implicit viscous solve after the next kick uses them
            groups["rates"] = {k: a.copy() for k, a in self.work.arrays("checkpoint").items()}
            if self._tau_rates is not None:
                groups["rates"]["tau"] = self._tau_rates.copy()
        for term in self.terms:
            if term.state():
                groups[f"term_{term.name}"] = term.state()
        return groups, {"step": self.steps}

    def restore_own(self, groups: dict, attrs: dict) -> None:
        """Continue from an :meth:`own_state`."""
        pa = Particles(**{k: np.array(a) for k, a in groups["particles"].items()})
        if pa.dim != self.domain.dim:
            raise ValueError(f"the saved state is {pa.dim}D and this model {self.domain.dim}D")
        self.replace(pa)
        for term in self.terms:
            term.restore(groups.get(f"term_{term.name}", {}))
        if "rates" in groups:
            rates = dict(groups["rates"])
            tau = rates.pop("tau", None)
            self._tau_rates = None if tau is None else np.array(tau)
            for name, a in rates.items():
                getattr(self.work, name)[:] = a
            self.integrator.rates = self.work.rates()
        # rebuild the list the saved run was using (the build is deterministic), or
        # force a rebuild at the next evaluation
        self.neighbours.invalidate()
        x0 = groups.get("neighbours", {}).get("x0")
        if x0 is not None and self.neighbours.skin > 0:
            if x0.shape != pa.x.shape:
                raise ValueError(
                    f"neighbour-list positions {x0.shape} do not match the particles {pa.x.shape}"
                )
            self._build_neighbours(np.array(x0))
        self.steps = int(attrs["step"])
