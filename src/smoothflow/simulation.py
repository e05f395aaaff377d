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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ._core.update import axpy, fluid_extremes, wrap_periodic
from .domain import Domain
from .integrators import INTEGRATORS
from .neighbours import CellList
from .output import VTUSeries, plot_state, write_h5
from .particles import Particles
from .scheme import Scheme, Workspace
from .timestep import TimeStepPolicy, clip_to
from .timing import Stopwatch
from .walls import Planes

log = logging.getLogger(__name__)


class BlowUp(RuntimeError):
    """The run went unstable; the message says where and when."""


@dataclass
class Callback:
    """``fn(sim)`` called every ``interval`` seconds of simulated time, from
    t = 0 and at the end time."""

    interval: float
    fn: Callable
    next_t: float = 0.0


@dataclass
class Stats:
    steps: int = 0
    wall_s: float = 0.0
    max_density_error: float = 0.0
    collisions: int = 0
    rhs_evaluations: int = 0
    dt_min: float = np.inf
    dt_max: float = 0.0
    limit_counts: dict = field(default_factory=dict)

    def particle_steps_per_s(self, n: int) -> float:
        return n * self.steps / self.wall_s if self.wall_s > 0 else 0.0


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
    """

    def __init__(self, particles: Particles, domain: Domain, scheme: Scheme, t_end: float,
                 policy: TimeStepPolicy, integrator: str = "kdk", walls: Planes | None = None,
                 out: Path | None = None, output_interval: float = 0.0, reorder_every: int = 25,
                 skin: float = 0.0, name: str = "run"):
        if particles.dim != domain.dim or scheme.dim != domain.dim:
            raise ValueError(f"dimensions differ: particles {particles.dim}, domain {domain.dim}, scheme {scheme.dim}")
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
        #: a case's measurement object (surge front, velocity profiles), if any
        self.recorder = None
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.vtu = VTUSeries(self.out)
            (self.out / "h5").mkdir(exist_ok=True)
            self.add_callback(output_interval if output_interval > 0 else self.t_end, self.write_snapshot)
            self.finals.append(self._final_outputs)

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
                self._blow_up("non-finite positions", ~np.isfinite(pa.x).all(1))
            try:
                with self.clock("neighbours"):
                    self.neighbours.update(pa.x)
            except ValueError:  # the search grid would be huge: particles have flown off
                dim = self.domain.dim
                away = ((pa.x < self._lo_box[:dim]) | (pa.x > self._hi_box[:dim])).any(1) & pa.fluid
                self._blow_up("particles left the domain during the step", away)
            self.scheme.density_rate(pa, self.neighbours, self.period, self.work, self.clock)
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
        self.neighbours.invalidate()
        if self.integrator.rates is not None:
            self.integrator.rates = self.work.rates()

    # ------------------------------------------------------------- schedules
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
        write_h5(self.out / "h5" / f"snap_{self.snapshots:05d}.h5", self.particles, self.t, self.step_count)
        self.snapshots += 1

    def _final_outputs(self, sim=None) -> None:
        plot_state(self.out / "final_state.png", self.particles, self.t, self.name)

    # ------------------------------------------------------------------- run
    def diagnose(self) -> tuple[float, float]:
        """|u|max and |a|max over fluid; stops with :class:`BlowUp` if a value
        is not finite or a fluid particle has left the domain."""
        pa = self.particles
        if self.integrator.rates is None:
            self.integrator.rates = self.rhs()
        if self._extremes.shape[0] != pa.n:
            self._extremes = np.zeros((pa.n, 4))
        u, a, err, finite, outside = fluid_extremes(pa.x, pa.v, self.work.dv_dt, pa.rho, pa.fluid,
                                                    self.scheme.rho0, self._lo_box, self._hi_box,
                                                    self._extremes)
        if not finite or outside:
            bad = self._extremes[:, 3] > 0
            what = f"{outside} fluid particles left the domain {self.domain.lo}..{self.domain.hi}"
            if not finite:
                bad = ~np.isfinite(self._extremes[:, :3]).all(1)
                what = "non-finite velocity, acceleration or density"
            self._blow_up(what, bad)
        self.stats.max_density_error = max(self.stats.max_density_error, err)
        return u, a

    def _blow_up(self, what: str, bad: np.ndarray):
        pa = self.particles
        ids = pa.id[bad][:5].tolist()
        where = np.array2string(pa.x[bad][:5], precision=3)
        raise BlowUp(
            f"{what} at t = {self.t:.6g} s, step {self.step_count}: {int(bad.sum())} particles, "
            f"first ids {ids} at {where}; last dt = {self.dt:.3g} s limited by '{self.dt_limit}'. "
            f"Likely causes: a time step above the stability limit (lower cfl or dt), too low a "
            f"sound speed c0, or particles packed too closely at the start."
        )

    def step(self) -> None:
        """One time step. :attr:`clock` accumulates the wall time of its
        stages: ``neighbours``, ``eos_walls``, ``velocity_gradient``,
        ``momentum``, ``boundaries`` (periodic wrap, collisions),
        ``shifting``, ``diagnose`` (extremes and dt), ``reorder`` and
        ``step`` (the whole step; the remainder is the integrator's
        updates and Python)."""
        clock = self.clock
        with clock("step"):
            with clock("diagnose"):
                u, a = self.diagnose()
                dt, limit = self.policy(u, a)
            t_next = self._next_event()
            self.dt = clip_to(self.t, dt, t_next)
            self.dt_limit = limit
            self.integrator.step(self.particles, self.rhs, self.constrain, self.dt)
            if self.scheme.shifting != "none":
                with clock("shifting"):
                    pa = self.particles
                    self.neighbours.update(pa.x)
                    self.scheme.shift(pa, self.neighbours, self.period, self.work)
                    axpy(pa.x, 1.0, self.work.dr, pa.fluid)
                self.constrain()
            # land exactly on scheduled times
            self.t = t_next if self.dt == t_next - self.t else self.t + self.dt
            self.step_count += 1
            st = self.stats
            st.steps += 1
            st.dt_min = min(st.dt_min, self.dt)
            st.dt_max = max(st.dt_max, self.dt)
            st.limit_counts[limit] = st.limit_counts.get(limit, 0) + 1
            # cell order from the first step on (a lattice's own order is far from it in 3D)
            if self.reorder_every and (self.step_count % self.reorder_every == 0 or self.step_count == 1):
                with clock("reorder"):
                    self.reorder()

    def run(self, progress: bool = False) -> Stats:
        """Advance to ``t_end``; writers and callbacks run on their schedules.

        Ctrl-C or SIGTERM ends the run after the current step: the state
        reached is written as a snapshot and the end-of-run outputs are made,
        and :attr:`interrupted` is set.
        """
        stop = []
        handlers = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                handlers[sig] = signal.signal(sig, lambda *_: stop.append(True))
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=self.t_end, unit="s", unit_scale=False, bar_format=
                       "{l_bar}{bar}| t={n:.3f}/{total:.3f} s [{elapsed}<{remaining}]{postfix}")
        start = time.perf_counter()
        eps = 1e-12 * max(self.t_end, 1.0)
        try:
            self._run_due()
            while self.t < self.t_end - eps and not stop:
                self.step()
                self._run_due()
                if bar is not None and (self.step_count % 20 == 0 or self.t >= self.t_end - eps):
                    bar.n = self.t
                    bar.set_postfix_str(f"step {self.step_count}, dt {self.dt:.2e} s, N {self.particles.n}",
                                        refresh=False)
                    bar.refresh()
            self.diagnose()
        finally:
            self.stats.wall_s += time.perf_counter() - start
            if bar is not None:
                bar.close()
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
        self.interrupted = bool(stop)
        if self.interrupted:
            log.warning("interrupted at t = %.6g s (step %d)", self.t, self.step_count)
            self.write_snapshot()
        for fn in self.finals:
            fn(self)
        return self.stats
