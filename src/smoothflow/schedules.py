"""When a callback, writer or checkpoint is due: one family of schedules.

A schedule is called with the simulation after every step (and once at the
start) and says whether it is due; when it is, it advances its own state.
Schedules in simulated time also name the next time the run must land on
exactly (:meth:`Schedule.next_time`): the step is clipped to it, as output
times always were. ``a | b`` is due when either is (:class:`AnyOf`).
Modelled on the schedules of Oceananigans.jl (``src/Utils/schedules.jl``).

Every schedule keeps what a restart needs in :meth:`Schedule.state`, saved
in checkpoints under the name of what it schedules.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod

import numpy as np


def _eps(sim) -> float:
    """How close to a scheduled time counts as on it (round-off of t)."""
    return 1e-9 * max(sim.t_end, 1.0)


class Schedule(ABC):
    """The protocol: ``schedule(sim)`` says whether it is due now; the other
    methods have defaults a subclass overrides where it needs to."""

    @abstractmethod
    def __call__(self, sim) -> bool:
        """Whether it is due at ``sim.t`` / ``sim.step_count`` (advancing its state if so)."""

    def next_time(self, sim) -> float:
        """The next simulated time after ``sim.t`` the run must land on
        (inf: none)."""
        return np.inf

    def state(self) -> np.ndarray:
        return np.zeros(0)

    def restore(self, state: np.ndarray, sim, old_t_end: float) -> None:  # noqa: B027 (no state)
        """Take back a :meth:`state`; ``old_t_end`` is the end time of the
        run that saved it (a later end time restarts what had run out)."""

    def reset(self) -> None:  # noqa: B027 (a no-op but for wall-clock schedules)
        """Start counting again from now (wall-clock schedules)."""

    def __or__(self, other: Schedule) -> AnyOf:
        return AnyOf(self, other)


class TimeInterval(Schedule):
    """Due at ``start`` (default: the time it is first asked), every
    ``interval`` seconds of simulated time after it, and at the end time;
    ``interval = inf``: once."""

    def __init__(self, interval: float, start: float | None = None):
        if not interval > 0:
            raise ValueError(f"interval = {interval!r}: a time interval must be > 0 (inf: once)")
        self.interval = float(interval)
        self.next_t = None if start is None else float(start)

    def _next(self, sim) -> float:
        if self.next_t is None:
            self.next_t = sim.t
        return self.next_t

    def __call__(self, sim) -> bool:
        eps = _eps(sim)
        if sim.t < self._next(sim) - eps:
            return False
        nxt = self.next_t + self.interval
        if nxt >= sim.t_end - eps:
            last = np.isfinite(self.interval) and self.next_t < sim.t_end - eps
            nxt = sim.t_end if last else np.inf
        self.next_t = nxt
        return True

    def next_time(self, sim) -> float:
        t = self._next(sim)
        return t if t > sim.t else np.inf

    def state(self) -> np.ndarray:
        return np.array([np.nan if self.next_t is None else self.next_t])

    def restore(self, state, sim, old_t_end: float) -> None:
        self.next_t = None if np.isnan(state[0]) else float(state[0])
        ran_out = self.next_t is not None and not np.isfinite(self.next_t)
        if old_t_end < sim.t_end and ran_out and np.isfinite(self.interval):
            self.next_t = sim.t + self.interval


class SpecifiedTimes(Schedule):
    """Due at each of ``times`` [s] (sorted; the run lands on them)."""

    def __init__(self, *times: float):
        self.times = np.sort(np.asarray(times, float))
        self.k = 0

    def __call__(self, sim) -> bool:
        eps = _eps(sim)
        due = False
        while self.k < self.times.size and sim.t >= self.times[self.k] - eps:
            self.k += 1
            due = True
        return due

    def next_time(self, sim) -> float:
        later = self.times[self.k :]
        later = later[later > sim.t]
        return float(later[0]) if later.size else np.inf

    def state(self) -> np.ndarray:
        return np.array([self.k], float)

    def restore(self, state, sim, old_t_end: float) -> None:
        self.k = int(state[0])


class IterationInterval(Schedule):
    """Due after every ``n``-th step (step counts that are multiples of n)."""

    def __init__(self, n: int):
        if int(n) < 1:
            raise ValueError(f"n = {n!r}: a step interval must be at least 1")
        self.n = int(n)

    def __call__(self, sim) -> bool:
        return sim.step_count > 0 and sim.step_count % self.n == 0


class WallTimeInterval(Schedule):
    """Due when ``seconds`` of wall-clock time have passed since it was last
    due (or :meth:`reset`); not saved: a restart counts afresh."""

    def __init__(self, seconds: float):
        if not seconds > 0:
            raise ValueError(f"seconds = {seconds!r}: a wall-clock interval must be > 0")
        self.seconds = float(seconds)
        self.last = time.perf_counter()

    def __call__(self, sim) -> bool:
        now = time.perf_counter()
        if now - self.last < self.seconds:
            return False
        self.last = now
        return True

    def reset(self) -> None:
        self.last = time.perf_counter()


class AnyOf(Schedule):
    """Due when any of its schedules is (each one is asked, so each keeps
    its own count); ``AnyOf()`` is never due."""

    def __init__(self, *schedules: Schedule):
        self.schedules = schedules

    def __call__(self, sim) -> bool:
        return any([s(sim) for s in self.schedules])  # a list: ask every one

    def next_time(self, sim) -> float:
        return min((s.next_time(sim) for s in self.schedules), default=np.inf)

    def state(self) -> np.ndarray:
        return np.concatenate(
            [[s.state().size for s in self.schedules]] + [s.state() for s in self.schedules]
        ).astype(float)

    def restore(self, state, sim, old_t_end: float) -> None:
        k = len(self.schedules)
        sizes, offset = state[:k].astype(int), k
        for s, size in zip(self.schedules, sizes, strict=True):
            s.restore(state[offset : offset + size], sim, old_t_end)
            offset += size

    def reset(self) -> None:
        for s in self.schedules:
            s.reset()
