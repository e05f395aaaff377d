"""Run control: time stepping, schedules, writers and callbacks.

One step::

    dt = policy(|u|max, |a|max)   clipped so the next scheduled time is hit exactly
    integrator.step(particles, rhs, constrain, dt)
        rhs():       neighbours.update(x) -> scheme.rates(...)
        constrain(): periodic wrap, collisions with the wall geometry
    callbacks and writers whose time has come
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from . import checkpoint
from ._core.update import fluid_extremes, wrap_periodic
from .domain import Domain
from .fields import of_role
from .guard import BlowUp, Guard, describe
from .integrators import INTEGRATORS
from .measure import Integrals
from .neighbours import CellList
from .output import VTUSeries, plot_state, remove_partial, write_h5, write_vtu
from .particles import Particles
from .physics import terms_for
from .scheme import Scheme, Workspace
from .timestep import TimeStepPolicy, clip_to
from .timing import Stopwatch
from .walls import Planes

log = logging.getLogger(__name__)


#: a run with an output folder keeps a copy of the state every this many
#: steps: the last good state it writes when a check fails
BACKUP_EVERY = 10
#: checkpoints kept on disk (the newest readable one is used to restart)
KEEP_CHECKPOINTS = 2


@dataclass
class Callback:
    """``fn(sim)`` called every ``interval`` seconds of simulated time, from
    t = 0 and at the end time."""

    interval: float
    fn: Callable
    next_t: float = 0.0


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
    dt_min: float = np.inf
    dt_max: float = 0.0
    limit_counts: dict = field(default_factory=dict)

    def particle_steps_per_s(self, n: int) -> float:
        return n * self.session_steps / self.wall_s if self.wall_s > 0 else 0.0


class Simulation:
    """A particle set advanced in time by a scheme.

    Parameters
    ----------
    particles, domain, scheme :
        State, box and numerical method.
    t_end : float
        End time [s].
    policy : TimeStepPolicy
        Time-step rule.
    integrator : str
        ``kdk`` or ``pc``.
    walls : Planes or None
        Wall geometry for collision handling.
    out : Path or None
        Run folder; None writes nothing.
    output_interval : float
        Snapshot interval [s] for the VTU/HDF5 writers (0: first and last only).
    reorder_every : int
        Sort particles by cell every this many steps (memory locality).
    skin : float
        Verlet skin of the neighbour list, as a fraction of the support
        radius (0: rebuild at every evaluation).
    guard : Guard or None
        Blow-up checks after every step (None: only non-finite values and
        particles leaving the domain stop the run).
    checkpoint_steps, checkpoint_seconds : int, float
        Write a checkpoint every this many steps and every this many wall
        seconds (0: not on that account); one is always written at the start,
        at the end and when the run is interrupted.
    on_blowup : str
        ``stop``, or ``rollback``: go back to the last checkpoint with half
        the CFL factor (and half a fixed dt), at most ``retries`` times.
    retries : int
        Rollbacks allowed before giving up.
    config : str
        The run's configuration (TOML text), stored in every checkpoint.
    terms : sequence of Term
        Physics terms besides those the scheme's options call for
        (:func:`smoothflow.physics.terms_for`): moving walls, XSPH, ...
    """

    def __init__(
        self,
        particles: Particles,
        domain: Domain,
        scheme: Scheme,
        t_end: float,
        policy: TimeStepPolicy,
        integrator: str = "kdk",
        walls: Planes | None = None,
        out: Path | None = None,
        output_interval: float = 0.0,
        reorder_every: int = 25,
        skin: float = 0.0,
        name: str = "run",
        guard: Guard | None = Guard(),
        checkpoint_steps: int = 0,
        checkpoint_seconds: float = 0.0,
        on_blowup: str = "stop",
        retries: int = 3,
        config: str = "",
        terms=(),
    ):
        if on_blowup not in ("stop", "rollback"):
            raise ValueError(f"on_blowup = {on_blowup!r}: allowed: stop, rollback")
        if particles.dim != domain.dim or scheme.dim != domain.dim:
            raise ValueError(
                f"dimensions differ: particles {particles.dim}, domain {domain.dim}, scheme {scheme.dim}"
            )
        self.particles = particles
        self.domain = domain
        self.scheme = scheme
        self.t_end = float(t_end)
        self.policy = policy
        self.integrator = INTEGRATORS[integrator](scheme.evolved, scheme.kicked)
        self.walls = walls
        self.out = Path(out) if out is not None else None
        self.output_interval = output_interval
        self.reorder_every = reorder_every
        self.name = name
        self.neighbours = CellList(domain, scheme.support, skin * scheme.support)
        self.work = Workspace(particles.n, particles.dim)
        self.period = domain.period
        self.hits = np.zeros(particles.n, np.int32)
        self._extremes = np.zeros((particles.n, 4))
        self._lo_box = np.full(3, -np.inf)
        self._hi_box = np.full(3, np.inf)
        self._lo_box[: domain.dim] = domain.lo
        self._hi_box[: domain.dim] = domain.hi
        self.t = 0.0
        self.step_count = 0
        self.dt = 0.0
        self.dt_limit = ""
        self.stats = Stats()
        #: wall seconds per stage of the step (see :meth:`step`)
        self.clock = Stopwatch()
        self.callbacks: list[Callback] = []
        #: ``fn(sim)`` called once when the run has finished (plots, tables)
        self.finals: list[Callable] = []
        self.vtu = None
        self.snapshots = 0
        self.interrupted = False
        #: measurement objects (surge front, profiles, probes, integrals), see
        #: :meth:`record`
        self.recorders: list = []
        self.guard = guard
        self.checkpoint_steps = checkpoint_steps
        self.checkpoint_seconds = checkpoint_seconds
        self.on_blowup = on_blowup
        self.retries = retries
        self.config = config
        #: one entry per rollback: time, step, check that failed, new cfl
        self.rollbacks: list[dict] = []
        #: the physics terms, in the order their hooks run
        self.terms = terms_for(scheme, extra=terms)
        for term in self.terms:
            for group in term.groups:
                if group not in particles.groups:
                    need = " and ".join(f.name for f in of_role("state", (group,)) if f.group)
                    raise ValueError(
                        f"the physics term {term.name!r} needs the particle fields {need} "
                        f"({group}): give them to Particles"
                    )
        self._hooks = {
            hook: [t for t in self.terms if t.overrides(hook)]
            for hook in ("limits", "rates", "after_kick", "after_step")
        }
        if self._hooks["after_kick"]:
            names = ", ".join(repr(t.name) for t in self._hooks["after_kick"])
            if integrator != "kdk":
                raise ValueError(
                    f"the physics term(s) {names} act after each kick: they need integrator = 'kdk'"
                )
            self.integrator.after_kick = self._after_kick
        self._ke = 0.0
        self._dt_first = 0.0
        self._backup = None
        self._last_checkpoint = None
        self._checkpoint_wall = time.perf_counter()
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            remove_partial(self.out)
            self.vtu = VTUSeries(self.out)
            (self.out / "h5").mkdir(exist_ok=True)
            self.add_callback(
                output_interval if output_interval > 0 else self.t_end, self.write_snapshot
            )
            self.finals.append(self._final_outputs)
        #: kinetic energy, mass, momentum, ... at every output time (runs with an output folder)
        self.integrals = None
        if self.out is not None:
            self.integrals = Integrals(self, output_interval if output_interval > 0 else self.t_end)
            self.integrals.attach()

    # ------------------------------------------------------------------ stages
    def rhs(self, names=("drho_dt", "dv_dt")) -> dict[str, np.ndarray]:
        """The named rates at the current state.

        ``drho_dt`` rebuilds the neighbour list and runs the velocity
        gradient pass; ``dv_dt`` alone reuses both (the integrators ask for it
        at the positions of the last ``drho_dt``).
        """
        pa = self.particles
        if "drho_dt" in names:
            if not np.isfinite(pa.x).all():
                raise self.blow_up("non-finite", "non-finite positions", ~np.isfinite(pa.x).all(1))
            try:
                with self.clock("neighbours"):
                    self.neighbours.update(pa.x)
            except ValueError:  # the search grid would be huge: particles have flown off
                dim = self.domain.dim
                away = ((pa.x < self._lo_box[:dim]) | (pa.x > self._hi_box[:dim])).any(1) & pa.fluid
                raise self.blow_up(
                    "outside domain",
                    "particles left the domain during the step",
                    away,
                    np.linalg.norm(pa.v, axis=1),
                    "|u| [m/s]",
                ) from None
            self.scheme.density_rate(pa, self.neighbours, self.period, self.work, self.clock)
            for term in self._hooks["rates"]:
                with self.clock(term.name):
                    term.rates(self)
        if "dv_dt" in names:
            self.scheme.acceleration(pa, self.neighbours, self.period, self.work, self.clock)
            self.stats.rhs_evaluations += 1
        return self.work.rates()

    def constrain(self) -> None:
        """Periodic wrap and collision handling against the wall geometry."""
        pa = self.particles
        with self.clock("boundaries"):
            if np.any(self.period > 0):
                wrap_periodic(pa.x, self._lo_box, self.period)
            if self.walls is not None:
                self.stats.collisions += self.walls.collide(pa.x, pa.v, pa.fluid, self.hits)

    def reorder(self) -> None:
        """Put particles in cell order (from the last neighbour build)."""
        order = self.neighbours.order
        self.particles.permute(order)
        self.work.permute(order)
        for term in self.terms:
            term.reset()
        self.neighbours.invalidate()
        if self.integrator.rates is not None:
            self.integrator.rates = self.work.rates()

    # ------------------------------------------------------------- schedules
    def record(self, recorder):
        """Attach a measurement object: ``recorder.attach()`` registers its
        callbacks; its ``state()`` and ``restore(arrays)``, if it has them,
        put its samples in checkpoints. Returns it."""
        self.recorders.append(recorder)
        recorder.attach()
        return recorder

    @property
    def recorder(self):
        """The first measurement object (a case's own), or None."""
        return self.recorders[0] if self.recorders else None

    def _measures(self) -> list:
        return ([self.integrals] if self.integrals is not None else []) + self.recorders

    def add_callback(self, interval: float, fn: Callable, start: float | None = None) -> None:
        """Call ``fn(sim)`` at ``start`` (default: now) and every ``interval``
        after it, and at the end time; ``interval = inf`` calls it once."""
        self.callbacks.append(Callback(interval, fn, next_t=self.t if start is None else start))

    def _next_event(self) -> float:
        return min([c.next_t for c in self.callbacks if c.next_t > self.t] + [self.t_end])

    def _run_due(self) -> None:
        eps = 1e-9 * max(self.t_end, 1.0)
        for c in self.callbacks:
            if self.t >= c.next_t - eps:
                c.fn(self)
                nxt = c.next_t + c.interval
                if nxt >= self.t_end - eps:
                    last = np.isfinite(c.interval) and c.next_t < self.t_end - eps
                    nxt = self.t_end if last else np.inf
                c.next_t = nxt

    # ---------------------------------------------------------------- output
    def write_snapshot(self, sim=None) -> None:
        if self.out is None:
            return
        self.vtu.write(self.particles, self.t)
        sc = self.scheme
        write_h5(
            self.out / "h5" / f"snap_{self.snapshots:05d}.h5",
            self.particles,
            self.t,
            self.step_count,
            dim=sc.dim,
            dx=sc.dx,
            h=sc.h,
            kernel=sc.kernel,
            rho0=sc.rho0,
            c0=sc.c0,
            name=self.name,
            lo=self.domain.lo,
            hi=self.domain.hi,
            periodic=np.array(self.domain.periodic),
        )
        self.snapshots += 1

    def _final_outputs(self, sim=None) -> None:
        plot_state(self.out / "final_state.png", self.particles, self.t, self.name)

    # ------------------------------------------------------------- state
    def state(self) -> tuple[dict, dict]:
        """A copy of everything the run needs to continue bit for bit:
        groups of arrays (particle fields, the kept acceleration and
        viscosities, the neighbour list's reference positions, the
        schedules, the snapshot series, the recorder's samples) and scalars
        (time, step, time-step state, counters, configuration)."""
        pa = self.particles
        groups = {
            "particles": {k: a.copy() for k, a in pa.arrays("checkpoint").items()},
            "schedule": {"next_t": np.array([c.next_t for c in self.callbacks], float)},
            "neighbours": self.neighbours.state(),
        }
        if self.integrator.rates is not None:
            # the viscosities too: the implicit viscous solve after the next kick uses them
            groups["rates"] = {k: a.copy() for k, a in self.work.arrays("checkpoint").items()}
        if self.vtu is not None:
            groups["series"] = {"t": np.array([t for t, _ in self.vtu.entries], float)}
        for k, rec in enumerate(self._measures()):
            if hasattr(rec, "state"):
                groups[f"recorder{k}"] = rec.state()
        for term in self.terms:
            if term.state():
                groups[f"term_{term.name}"] = term.state()
        stats = asdict(self.stats)
        del stats["session_steps"], stats["wall_s"]
        attrs = dict(
            t=self.t,
            step=self.step_count,
            dt=self.dt,
            dt_limit=self.dt_limit,
            cfl=self.policy.cfl,
            dt_fixed=self.policy.dt_fixed,
            dt_first=self._dt_first,
            ke=self._ke,
            snapshots=self.snapshots,
            t_end=self.t_end,
            stats=stats,
            config=self.config,
            rollbacks=self.rollbacks,
        )
        return groups, attrs

    def restore(self, groups: dict, attrs: dict) -> None:
        """Continue from a :meth:`state` (or a checkpoint file's content):
        the run then goes on exactly as the one that saved it, with the same
        thread count. A later end time restarts the schedules that had run
        out at the old one."""
        n_cb = len(groups["schedule"]["next_t"])
        if n_cb != len(self.callbacks):
            raise checkpoint.CheckpointError(
                f"the checkpoint has {n_cb} scheduled tasks and this run "
                f"{len(self.callbacks)}: it was written by a run built differently"
            )
        pa = Particles(**{k: np.array(a) for k, a in groups["particles"].items()})
        if pa.dim != self.domain.dim:
            raise checkpoint.CheckpointError(
                f"the checkpoint is {pa.dim}D and this run {self.domain.dim}D"
            )
        self.particles = pa
        for term in self.terms:
            term.reset()
            term.restore(groups.get(f"term_{term.name}", {}))
        self.work = Workspace(pa.n, pa.dim)
        self.hits = np.zeros(pa.n, np.int32)
        self.integrator.invalidate()
        if "rates" in groups:
            for name, a in groups["rates"].items():
                getattr(self.work, name)[:] = a
            self.integrator.rates = self.work.rates()
        self.neighbours.restore(groups.get("neighbours", {}), pa.x)
        self.t, self.step_count = float(attrs["t"]), int(attrs["step"])
        for c, t in zip(self.callbacks, groups["schedule"]["next_t"]):
            c.next_t = float(t)
            if (
                attrs["t_end"] < self.t_end
                and not np.isfinite(c.next_t)
                and np.isfinite(c.interval)
            ):
                c.next_t = self.t + c.interval
        if self.vtu is not None:
            self.vtu.entries = [
                (float(t), self.vtu.filename(k)) for k, t in enumerate(groups["series"]["t"])
            ]
        for k, rec in enumerate(self._measures()):
            if hasattr(rec, "restore"):
                rec.restore(groups.get(f"recorder{k}", {}))
        self.dt, self.dt_limit = float(attrs["dt"]), attrs["dt_limit"]
        self.policy = replace(self.policy, cfl=attrs["cfl"], dt_fixed=attrs["dt_fixed"])
        self._dt_first, self._ke, self.snapshots = (
            attrs["dt_first"],
            attrs["ke"],
            int(attrs["snapshots"]),
        )
        saved = dict(attrs["stats"], limit_counts=dict(attrs["stats"]["limit_counts"]))
        self.stats = Stats(
            **saved, session_steps=self.stats.session_steps, wall_s=self.stats.wall_s
        )
        self.rollbacks = list(attrs["rollbacks"])
        self._last_checkpoint = (
            (groups, attrs)
            if self.out is None
            else checkpoint.path_for(self.out / "checkpoints", self.step_count)
        )
        self._backup = None

    def checkpoint(self) -> None:
        """Write the state to ``checkpoints/step_NNNNNNNNN.h5`` (the two
        newest are kept), or keep it in memory if the run has no output
        folder."""
        self._checkpoint_wall = time.perf_counter()
        if self.out is None:
            self._last_checkpoint = self.state()
            return
        folder = self.out / "checkpoints"
        folder.mkdir(exist_ok=True)
        self._last_checkpoint = checkpoint.write(
            checkpoint.path_for(folder, self.step_count), *self.state()
        )
        checkpoint.prune(folder, KEEP_CHECKPOINTS)

    def _checkpoint_state(self) -> tuple[dict, dict]:
        """The last checkpoint's content."""
        if isinstance(self._last_checkpoint, Path):
            return checkpoint.read(self._last_checkpoint)
        return self._last_checkpoint

    def _checkpoint_due(self) -> bool:
        by_steps = self.checkpoint_steps > 0 and self.step_count % self.checkpoint_steps == 0
        by_wall = 0 < self.checkpoint_seconds <= time.perf_counter() - self._checkpoint_wall
        return by_steps or by_wall

    # ------------------------------------------------------------- blow-ups
    def blow_up(
        self,
        check: str,
        what: str,
        bad: np.ndarray,
        value: np.ndarray | None = None,
        label: str = "",
    ) -> BlowUp:
        """The :class:`BlowUp` for a failed check (see :func:`.guard.describe`)."""
        return describe(check, what, self, bad, value, label)

    def diagnose(self) -> tuple[float, float]:
        """``|u|max`` and ``|a|max`` over fluid, after the blow-up checks: raises
        :class:`BlowUp` if a value is not finite, a fluid particle has left
        the domain, or a check of :attr:`guard` fails."""
        pa = self.particles
        if self.integrator.rates is None:
            self.integrator.rates = self.rhs()
        if self._extremes.shape[0] != pa.n:
            self._extremes = np.zeros((pa.n, 4))
        u, a, err, ke, finite, outside = fluid_extremes(
            pa.x,
            pa.v,
            self.work.dv_dt,
            pa.m,
            pa.rho,
            pa.fluid,
            self.scheme.rho0,
            self._lo_box,
            self._hi_box,
            self._extremes,
        )
        if not finite:
            raise self.blow_up(
                "non-finite",
                "non-finite velocity, acceleration or density",
                ~np.isfinite(self._extremes[:, :3]).all(1),
            )
        if pa.T is not None and not np.isfinite(pa.T).all():
            raise self.blow_up("non-finite", "non-finite temperature", ~np.isfinite(pa.T))
        if outside:
            raise self.blow_up(
                "outside domain",
                f"{outside} fluid particles left the domain {self.domain.lo}..{self.domain.hi}",
                self._extremes[:, 3] > 0,
                np.sqrt(self._extremes[:, 0]),
                "|u| [m/s]",
            )
        if self.guard is not None:
            self.guard.check(self, err, ke, self._ke)
        self._ke = ke
        self.stats.max_density_error = max(self.stats.max_density_error, err)
        return u, a

    def _after_kick(self, dt: float, v_before: np.ndarray) -> None:
        """The terms' ``after_kick`` hooks (the implicit viscous solve)."""
        for term in self._hooks["after_kick"]:
            with self.clock(term.name):
                term.after_kick(self, dt, v_before)

    def step_limits(self, u_max: float, a_max: float) -> dict[str, float]:
        """Every time-step limit by name [s], before the safety factor: the
        scheme's (acoustic, force) and the terms' (viscous, thermal, ...)."""
        limits = self.scheme.step_limits(u_max, a_max)
        for term in self._hooks["limits"]:
            limits.update(term.limits(self))
        return limits

    def _keep_diagnosis(self, exc: BlowUp) -> None:
        """Write ``blowup/``: the diagnosis, the failed state and the last
        good one (snapshot files); when the run stops there, the last good
        state also becomes the newest checkpoint (a restart begins there)."""
        if self.out is None:
            return
        folder = self.out / "blowup"
        folder.mkdir(exist_ok=True)
        groups, attrs = self._backup or self._checkpoint_state()
        good = Particles(**groups["particles"])
        files = [
            write_vtu(folder / f"failed_step{self.step_count}.vtu", self.particles),
            write_vtu(folder / f"last_good_step{attrs['step']}.vtu", good),
        ]
        files.append(folder / f"last_good_step{attrs['step']}.h5")
        write_h5(files[-1], good, attrs["t"], attrs["step"])
        if self.on_blowup != "rollback" or len(self.rollbacks) >= self.retries:
            files.append(
                checkpoint.write(
                    checkpoint.path_for(self.out / "checkpoints", attrs["step"]), groups, attrs
                )
            )
        exc.files = [str(f) for f in files]
        text = folder / f"diagnosis_step{self.step_count}.txt"
        text.write_text(str(exc) + "\n")
        exc.files.append(str(text))

    def _recover(self, exc: BlowUp) -> None:
        """After a failed check: with ``on_blowup = rollback`` and tries
        left, go back to the last checkpoint with half the CFL factor (and
        half a fixed dt); otherwise re-raise, listing the rollbacks made."""
        self._keep_diagnosis(exc)
        if self.on_blowup != "rollback" or len(self.rollbacks) >= self.retries:
            if self.rollbacks:
                tries = "; ".join(
                    f"t = {r['t']:.6g} s ({r['check']}) -> back to t = {r['back_to']:.6g} s, "
                    f"cfl {r['cfl']:.4g}"
                    for r in self.rollbacks
                )
                exc.args = (
                    f"{exc.args[0]}\ngave up after {len(self.rollbacks)} rollbacks: {tries}",
                )
            raise exc
        cfl, dt_fixed = 0.5 * self.policy.cfl, 0.5 * self.policy.dt_fixed
        groups, attrs = self._checkpoint_state()
        rollbacks = self.rollbacks + [
            dict(
                t=exc.t,
                step=exc.step,
                check=exc.check,
                cfl=cfl,
                dt_fixed=dt_fixed,
                back_to=attrs["t"],
            )
        ]
        self.restore(groups, attrs)
        self.policy = replace(self.policy, cfl=cfl, dt_fixed=dt_fixed)
        self.rollbacks = rollbacks
        log.warning(
            "blow-up (%s) at t = %.6g s, step %d; rollback %d of %d to t = %.6g s with cfl = %.4g%s",
            exc.check,
            exc.t,
            exc.step,
            len(rollbacks),
            self.retries,
            self.t,
            cfl,
            f", dt = {dt_fixed:.3g} s" if dt_fixed > 0 else "",
        )

    # ------------------------------------------------------------------- run
    def step(self) -> None:
        """One time step. :attr:`clock` accumulates the wall time of its
        stages: ``neighbours``, ``eos_walls``, ``velocity_gradient``,
        ``momentum``, ``boundaries`` (periodic wrap, collisions),
        ``shifting``, ``diagnose`` (extremes, blow-up checks and dt),
        ``reorder`` and ``step`` (the whole step; the remainder is the
        integrator's updates and Python)."""
        clock = self.clock
        with clock("step"):
            with clock("diagnose"):
                u, a = self.diagnose()
                dt, limit = self.policy(self.step_limits(u, a))
                if limit != "fixed":
                    self._dt_first = self._dt_first or dt
                    if self.guard is not None:
                        self.guard.check_dt(self, dt, self._dt_first)
                if self.out is not None and self.step_count % BACKUP_EVERY == 0:
                    self._backup = self.state()
            t_next = self._next_event()
            self.dt = clip_to(self.t, dt, t_next)
            self.dt_limit = limit
            self.integrator.step(self.particles, self.rhs, self.constrain, self.dt)
            for term in self._hooks["after_step"]:
                term.after_step(self, self.dt)
            # land exactly on scheduled times
            self.t = t_next if self.dt == t_next - self.t else self.t + self.dt
            self.step_count += 1
            st = self.stats
            st.steps += 1
            st.session_steps += 1
            st.dt_min = min(st.dt_min, self.dt)
            st.dt_max = max(st.dt_max, self.dt)
            st.limit_counts[limit] = st.limit_counts.get(limit, 0) + 1
            # cell order from the first step on (a lattice's own order is far from it in 3D)
            if self.reorder_every and (
                self.step_count % self.reorder_every == 0 or self.step_count == 1
            ):
                with clock("reorder"):
                    self.reorder()

    def run(self, progress: bool = False) -> Stats:
        """Advance to ``t_end``; writers, callbacks and checkpoints run on
        their schedules, and the blow-up checks after every step.

        Ctrl-C or SIGTERM ends the run after the current step: a checkpoint
        and a snapshot of the state reached are written, the end-of-run
        outputs are made, and :attr:`interrupted` is set. A failed check
        raises :class:`BlowUp` (after writing ``blowup/``) unless
        ``on_blowup = rollback`` recovers from it.
        """
        stop = []
        handlers = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                handlers[sig] = signal.signal(sig, lambda *_: stop.append(True))
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(
                total=self.t_end,
                unit="s",
                unit_scale=False,
                bar_format="{l_bar}{bar}| t={n:.3f}/{total:.3f} s [{elapsed}<{remaining}]{postfix}",
            )
        start = time.perf_counter()
        eps = 1e-12 * max(self.t_end, 1.0)
        try:
            if (
                self.integrator.rates is None
            ):  # pressures of the initial state, for the first outputs
                self.integrator.rates = self.rhs()
            self._run_due()
            if self._last_checkpoint is None:
                self.checkpoint()
            while True:
                try:
                    if self.t >= self.t_end - eps or stop:
                        self.diagnose()  # the state reached passes the checks too
                        break
                    self.step()
                    self._run_due()
                except BlowUp as exc:
                    self._recover(exc)
                    continue
                if self._checkpoint_due():
                    self.checkpoint()
                if bar is not None and (self.step_count % 20 == 0 or self.t >= self.t_end - eps):
                    bar.n = self.t
                    bar.set_postfix_str(
                        f"step {self.step_count}, dt {self.dt:.2e} s, N {self.particles.n}",
                        refresh=False,
                    )
                    bar.refresh()
            self.interrupted = bool(stop)
            self.checkpoint()
        finally:
            self.stats.wall_s += time.perf_counter() - start
            if bar is not None:
                bar.close()
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
        if self.interrupted:
            log.warning("interrupted at t = %.6g s (step %d)", self.t, self.step_count)
            self.write_snapshot()
        for fn in self.finals:
            fn(self)
        return self.stats
