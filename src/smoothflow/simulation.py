"""Run control: the clock, named schedules, writers, checkpoints and the guard.

A :class:`Simulation` wraps a :class:`~smoothflow.model.Model` and owns
time: the end time, the time-step policy, and everything that happens on a
schedule (:mod:`smoothflow.schedules`): callbacks, snapshot writers,
measurements and checkpoints, each attached by name and saving its own
state by name. One step::

    checks of the state reached (non-finite values, domain, guard)
    dt = C min(the scheme's and the terms' limits), clipped so the next
         scheduled time is hit exactly
    model.step(dt)
    callbacks and writers that are due
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from . import checkpoint
from .guard import BlowUp, Guard, describe
from .measure import Integrals
from .model import Model, Stats, Unstable
from .output import VTUSeries, plot_state, remove_partial, write_h5, write_vtu
from .particles import Particles
from .schedules import AnyOf, Schedule, TimeInterval
from .timestep import TimeStepPolicy, clip_to

log = logging.getLogger(__name__)


#: a run with an output folder keeps a copy of the state every this many
#: steps: the last good state it writes when a check fails
BACKUP_EVERY = 10
#: checkpoints kept on disk (the newest readable one is used to restart)
KEEP_CHECKPOINTS = 2

__all__ = ["BlowUp", "Callback", "Simulation", "Stats"]


@dataclass
class Callback:
    """``fn(sim)``, called when ``schedule(sim)`` says it is due."""

    fn: Callable
    schedule: Schedule


class Simulation:
    """A model advanced in time to ``t_end``.

    Parameters
    ----------
    model : Model
        Particles, scheme, terms, neighbours, integrator.
    t_end : float
        End time [s].
    policy : TimeStepPolicy
        Safety factor of the adaptive step, or a fixed step.
    out : Path or None
        Run folder; None writes nothing.
    output_interval : float
        Snapshot interval [s] for the VTU/HDF5 writers (0: first and last only).
    name : str
        The run's name in outputs.
    guard : Guard or None
        Blow-up checks after every step (None: only non-finite values and
        particles leaving the domain stop the run).
    checkpoints : Schedule or None
        When to write a checkpoint besides the start, the end and an
        interruption (e.g. ``IterationInterval(1000) | WallTimeInterval(600)``;
        None: only then).
    on_blowup : str
        ``stop``, or ``rollback``: go back to the last checkpoint with half
        the CFL factor (and half a fixed dt), at most ``retries`` times.
    retries : int
        Rollbacks allowed before giving up.
    config : str
        The run's configuration (TOML text), stored in every checkpoint.

    Attributes
    ----------
    t, step_count, dt, dt_limit :
        The clock: time, steps, last step and its active limit.
    callbacks : dict
        Name -> :class:`Callback` (snapshots, measurements, your own).
    measures : dict
        Name -> measurement object (integrals, probes, ...; :meth:`record`).
    """

    def __init__(
        self,
        model: Model,
        t_end: float,
        policy: TimeStepPolicy | None = None,
        out: Path | None = None,
        output_interval: float = 0.0,
        name: str = "run",
        guard: Guard | None = Guard(),
        checkpoints: Schedule | None = None,
        on_blowup: str = "stop",
        retries: int = 3,
        config: str = "",
    ):
        if on_blowup not in ("stop", "rollback"):
            raise ValueError(f"on_blowup = {on_blowup!r}: allowed: stop, rollback")
        self.model = model
        self.t_end = float(t_end)
        self.policy = policy or TimeStepPolicy()
        if self.policy.levels:
            model.check_levels(self.policy.levels)
        self.out = Path(out) if out is not None else None
        self.output_interval = output_interval
        self.name = name
        self.guard = guard
        self.checkpoints = checkpoints or AnyOf()
        self.on_blowup = on_blowup
        self.retries = retries
        self.config = config
        self.t = 0.0
        self.step_count = 0
        self.dt = 0.0
        self.dt_limit = ""
        self.callbacks: dict[str, Callback] = {}
        #: each measurement's callbacks, by name (those its ``attach`` added)
        self.measure_callbacks: dict[str, list[str]] = {}
        self.measures: dict = {}
        #: ``fn(sim)`` called once when the run has finished (plots, tables)
        self.finals: list[Callable] = []
        self.vtu = None
        self.snapshots = 0
        self.interrupted = False
        #: one entry per rollback: time, step, check that failed, new cfl
        self.rollbacks: list[dict] = []
        self._ke = 0.0
        self._dt_first = 0.0
        self._backup = None
        self._last_checkpoint = None
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            remove_partial(self.out)
            self.vtu = VTUSeries(self.out)
            (self.out / "h5").mkdir(exist_ok=True)
            every = output_interval if output_interval > 0 else self.t_end
            self.add_callback(self.write_snapshot, TimeInterval(every), name="snapshots")
            self.finals.append(self._final_outputs)
            #: kinetic energy, mass, momentum, ... at every output time
            self.record(Integrals(self, every))

    # ------------------------------------------------------------ the model
    @property
    def particles(self):
        return self.model.particles

    @property
    def scheme(self):
        return self.model.scheme

    @property
    def domain(self):
        return self.model.domain

    @property
    def stats(self) -> Stats:
        return self.model.stats

    @property
    def clock(self):
        """Wall seconds per stage of the step (see :meth:`step`)."""
        return self.model.clock

    def step_limits(self, u_max: float, a_max: float) -> dict[str, float]:
        """The model's time-step limits (:meth:`Model.step_limits`)."""
        return self.model.step_limits(u_max, a_max)

    # ------------------------------------------------------------- schedules
    def add_callback(
        self, fn: Callable, schedule: Schedule | float, name: str | None = None
    ) -> str:
        """Call ``fn(sim)`` whenever ``schedule`` is due (a number: every that
        many seconds of simulated time from now, and at the end time; inf:
        once). Returns its name (``name``, or the function's, made unique),
        under which checkpoints keep its schedule."""
        if not isinstance(schedule, Schedule):
            schedule = TimeInterval(schedule)
        base = name or getattr(fn, "__name__", "callback").strip("<>")
        name, k = base, 1
        while name in self.callbacks:
            k += 1
            name = f"{base}_{k}"
        self.callbacks[name] = Callback(fn, schedule)
        return name

    def record(self, recorder):
        """Attach a measurement object by its ``name``: ``recorder.attach()``
        registers its callbacks; its ``state()`` and ``restore(arrays)``, if it
        has them, put its samples in checkpoints. Returns it."""
        if recorder.name in self.measures:
            raise ValueError(f"a measurement named {recorder.name!r} is attached already")
        self.measures[recorder.name] = recorder
        before = set(self.callbacks)
        recorder.attach()
        self.measure_callbacks[recorder.name] = [k for k in self.callbacks if k not in before]
        return recorder

    @property
    def recorder(self):
        """The first measurement object besides the integrals (a case's own), or None."""
        return next((m for k, m in self.measures.items() if k != "integrals"), None)

    def _next_event(self) -> float:
        return min([c.schedule.next_time(self) for c in self.callbacks.values()] + [self.t_end])

    def _run_due(self) -> None:
        for c in list(self.callbacks.values()):
            if c.schedule(self):
                c.fn(self)

    # ---------------------------------------------------------------- output
    @property
    def writes(self) -> bool:
        """Whether this process writes the outputs (over several processes
        the first; :mod:`smoothflow.parallel`)."""
        par = self.model.parallel
        return par is None or par.rank == 0

    def whole(self) -> Particles:
        """Every particle, with positions in the box (over several
        processes gathered from all, sorted by id: every process calls it)."""
        par = self.model.parallel
        return self.model.in_box() if par is None else par.whole_particles()

    def write_snapshot(self, sim=None) -> None:
        if self.out is None:
            return
        par = self.model.parallel
        if par is None:
            pa = self.model.in_box()
            self.vtu.write(pa, self.t)
        else:  # each process its piece of the series, the first the index and the HDF5 file
            own = self.model.in_box()
            write_vtu(self.vtu.dir / self.vtu.piece(len(self.vtu.entries), par.rank), own)
            pa = self.whole()  # every process has written its piece once this returns
            if not self.writes:
                self.vtu.entries.append((self.t, ""))
                self.snapshots += 1
                return
            self.vtu.write_index(own, self.t, par.comm.Get_size())
        sc = self.scheme
        write_h5(
            self.out / "h5" / f"snap_{self.snapshots:05d}.h5",
            pa,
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
            gravity=np.array(sc.g, float),
        )
        self.snapshots += 1

    def _final_outputs(self, sim=None) -> None:
        pa = self.whole()
        if self.writes:
            plot_state(self.out / "final_state.png", pa, self.t, self.name)

    # ------------------------------------------------------------- state
    def state(self) -> tuple[dict, dict]:
        """A copy of everything the run needs to continue bit for bit: the
        model's groups of arrays (particles, rates, neighbour list, terms),
        the schedules and measurements by name, the snapshot series, and
        scalars (time, step, time-step state, counters, configuration)."""
        groups, attrs = self.model.state()
        groups["schedules"] = {k: c.schedule.state() for k, c in self.callbacks.items()}
        if self.vtu is not None:
            groups["series"] = {
                "t": np.array([t for t, _ in self.vtu.entries], float),
                # 1: the snapshot is a .pvtu of per-process pieces
                "pieces": np.array([name.endswith(".pvtu") for _, name in self.vtu.entries], int),
            }
        for k, m in self.measures.items():
            if hasattr(m, "state"):
                groups[f"measure_{k}"] = m.state()
        stats = asdict(self.stats)
        del stats["session_steps"], stats["wall_s"]
        attrs.update(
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
        thread count. Schedules and measurements are matched by name; a
        later end time restarts the schedules that had run out at the old
        one."""
        saved = set(groups.get("schedules", {}))
        if saved != set(self.callbacks):
            raise checkpoint.CheckpointError(
                "the checkpoint was written by a run built differently: its schedules "
                f"{sorted(saved)} differ from this run's {sorted(self.callbacks)}"
            )
        try:
            self.model.restore(groups, attrs)
        except ValueError as exc:
            raise checkpoint.CheckpointError(str(exc)) from None
        self.t, self.step_count = float(attrs["t"]), int(attrs["step"])
        for k, c in self.callbacks.items():
            c.schedule.restore(np.asarray(groups["schedules"][k]), self, float(attrs["t_end"]))
        if self.vtu is not None:
            self.vtu.entries = [
                (float(t), self.vtu.filename(k, bool(p)))
                for k, (t, p) in enumerate(
                    zip(
                        groups["series"]["t"],
                        groups["series"].get("pieces", 0 * groups["series"]["t"]),
                    )
                )
            ]
        for k, m in self.measures.items():
            if hasattr(m, "restore"):
                m.restore(groups.get(f"measure_{k}", {}))
        self.dt, self.dt_limit = float(attrs["dt"]), attrs["dt_limit"]
        self.policy = replace(self.policy, cfl=attrs["cfl"], dt_fixed=attrs["dt_fixed"])
        self._dt_first, self._ke = attrs["dt_first"], attrs["ke"]
        self.snapshots = int(attrs["snapshots"])
        saved = dict(attrs["stats"], limit_counts=dict(attrs["stats"]["limit_counts"]))
        self.model.stats = Stats(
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
        self.checkpoints.reset()
        if self.out is None:
            self._last_checkpoint = self.state()
            return
        folder = self.out / "checkpoints"
        state, path = self.state(), checkpoint.path_for(folder, self.step_count)
        if self.writes:
            folder.mkdir(exist_ok=True)
            checkpoint.write(path, *state)
            checkpoint.prune(folder, KEEP_CHECKPOINTS)
        if self.model.parallel is not None:
            self.model.parallel.comm.Barrier()  # written before any process reads it back
        self._last_checkpoint = path

    def _checkpoint_state(self) -> tuple[dict, dict]:
        """The last checkpoint's content."""
        if isinstance(self._last_checkpoint, Path):
            return checkpoint.read(self._last_checkpoint)
        return self._last_checkpoint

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
        the domain, or a check of :attr:`guard` fails (over several
        processes: on every one, if one fails)."""
        par = self.model.parallel
        return self._diagnose() if par is None else par.agree(self._diagnose)

    def _diagnose(self) -> tuple[float, float]:
        pa = self.particles
        with self._unstable_is_blow_up():
            u, a, err, ke, finite, outside = self.model.extremes()
        rows = self.model.extremes_rows
        if not finite:
            raise self.blow_up(
                "non-finite",
                "non-finite velocity, acceleration or density",
                ~np.isfinite(rows[:, :3]).all(1),
            )
        if pa.T is not None and not np.isfinite(pa.T).all():
            raise self.blow_up("non-finite", "non-finite temperature", ~np.isfinite(pa.T))
        if outside:
            raise self.blow_up(
                "outside domain",
                f"{outside} fluid particles left the domain {self.domain.lo}..{self.domain.hi}",
                rows[:, 3] > 0,
                np.sqrt(rows[:, 0]),
                "|u| [m/s]",
            )
        if self.guard is not None:
            self.guard.check(self, err, ke, self._ke)
        self._ke = ke
        self.stats.max_density_error = max(self.stats.max_density_error, err)
        return u, a

    @contextmanager
    def _unstable_is_blow_up(self):
        """The model's :class:`~smoothflow.model.Unstable` becomes a
        :class:`BlowUp` with the diagnosis."""
        try:
            yield
        except Unstable as exc:
            raise self.blow_up(*exc.args) from None

    def _keep_diagnosis(self, exc: BlowUp) -> None:
        """Write ``blowup/``: the diagnosis, the failed state and the last
        good one (snapshot files); when the run stops there, the last good
        state also becomes the newest checkpoint (a restart begins there)."""
        if self.out is None:
            return
        failed = self.whole()
        groups, attrs = self._backup or self._checkpoint_state()
        if not self.writes:
            return
        folder = self.out / "blowup"
        folder.mkdir(exist_ok=True)
        good = Particles(**groups["particles"])
        files = [
            write_vtu(folder / f"failed_step{self.step_count}.vtu", failed),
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
        ``momentum``, ``boundaries`` (wall collisions), the terms'
        (``heat``, ``implicit_viscosity``, ``shifting``, ``xsph``),
        ``diagnose`` (extremes, blow-up checks and dt), ``reorder`` and
        ``step`` (the whole step; the remainder is the integrator's updates
        and Python)."""
        clock = self.clock
        with clock("step"):
            with clock("diagnose"):
                u, a = self.diagnose()
                limits = self.step_limits(u, a)
                dt, limit = self.policy(limits)
                if limit != "fixed":
                    self._dt_first = self._dt_first or dt
                    if self.guard is not None:
                        self.guard.check_dt(self, dt, self._dt_first)
                if self.out is not None and self.step_count % BACKUP_EVERY == 0:
                    self._backup = self.state()
                # time levels: dt is the finest step, the step taken the coarsest
                tau = self.model.time_levels(limits, self.policy.levels, dt)
            t_next = self._next_event()
            n_sub = self.model.n_sub
            self.dt = clip_to(self.t, dt * n_sub, t_next)
            self.dt_limit = limit
            wake = None
            if tau is not None and limit != "fixed":
                wake = self.model.wake(u, a, self.dt / n_sub, tau, self.policy.cfl)
            with self._unstable_is_blow_up():
                taken = self.model.step(self.dt, tau, wake)
            # land exactly on scheduled times
            landed = self.dt == t_next - self.t and taken == self.dt
            self.dt = taken
            self.t = t_next if landed else self.t + self.dt
            self.step_count += 1
            st = self.stats
            st.steps += 1
            st.session_steps += 1
            st.dt_min = min(st.dt_min, self.dt)
            st.dt_max = max(st.dt_max, self.dt)
            st.limit_counts[limit] = st.limit_counts.get(limit, 0) + 1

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
        par = self.model.parallel
        if progress and self.writes:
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
            with self._unstable_is_blow_up():
                self.model.rates()  # pressures of the initial state, for the first outputs
            self._run_due()
            if self._last_checkpoint is None:
                self.checkpoint()
            stopping = False
            while True:
                try:
                    stopping = bool(stop) if par is None else par.any(bool(stop))
                    if self.t >= self.t_end - eps or stopping:
                        self.diagnose()  # the state reached passes the checks too
                        break
                    self.step()
                    self._run_due()
                except BlowUp as exc:
                    self._recover(exc)
                    continue
                if self.checkpoints(self):
                    self.checkpoint()
                if bar is not None and (self.step_count % 20 == 0 or self.t >= self.t_end - eps):
                    bar.n = self.t
                    bar.set_postfix_str(
                        f"step {self.step_count}, dt {self.dt:.2e} s, N {self.particles.n}",
                        refresh=False,
                    )
                    bar.refresh()
            self.interrupted = stopping
            self.checkpoint()
        finally:
            self.stats.wall_s += time.perf_counter() - start
            if par is not None and par.watchdog is not None:
                par.watchdog.armed = False  # the run is over: no more steps to wait for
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
