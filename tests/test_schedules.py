"""Schedules (tier 1): when each kind is due, what time it aligns the step to,
combinations, and their state across a restart; callbacks by name."""

from types import SimpleNamespace

import numpy as np
import pytest

from smoothflow import Domain, Model, Particles, Scheme, Simulation
from smoothflow.checkpoint import CheckpointError
from smoothflow.geometry import lattice
from smoothflow.schedules import (
    AnyOf,
    IterationInterval,
    SpecifiedTimes,
    TimeInterval,
    WallTimeInterval,
)


def _clock(t=0.0, t_end=1.0, step=0):
    return SimpleNamespace(t=t, t_end=t_end, step_count=step)


def _due_times(schedule, times, t_end=1.0):
    return [t for k, t in enumerate(times) if schedule(_clock(t, t_end, k))]


def test_time_interval_fires_from_its_start_every_interval_and_at_the_end():
    times = np.round(np.arange(0.0, 1.0001, 0.05), 12)
    assert _due_times(TimeInterval(0.3), times) == [0.0, 0.3, 0.6, 0.9, 1.0]
    assert _due_times(TimeInterval(np.inf, start=0.5), times) == [0.5]
    s = TimeInterval(0.3)
    s(_clock(0.0))
    assert s.next_time(_clock(0.1)) == pytest.approx(0.3)


def test_specified_times_fire_once_each_and_align_the_step():
    s = SpecifiedTimes(0.7, 0.25)
    assert s.next_time(_clock(0.0)) == 0.25
    assert _due_times(s, [0.0, 0.25, 0.5, 0.7, 0.9]) == [0.25, 0.7]
    assert s.next_time(_clock(0.9)) == np.inf


def test_step_and_wall_clock_intervals_and_their_combination():
    assert [k for k in range(1, 10) if IterationInterval(3)(_clock(step=k))] == [3, 6, 9]
    wall = WallTimeInterval(3600.0)
    assert not wall(_clock())
    wall.last -= 3601.0  # an hour has passed
    assert wall(_clock()) and not wall(_clock())
    either = IterationInterval(4) | SpecifiedTimes(0.5)
    assert isinstance(either, AnyOf)
    assert either.next_time(_clock(0.1)) == 0.5  # the step-count part aligns nothing
    assert _due_times(either, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]) == [0.4, 0.5]
    assert either.next_time(_clock(0.6)) == np.inf
    with pytest.raises(ValueError, match="n = 0"):
        IterationInterval(0)


def test_a_combined_schedule_restores_each_part():
    a = TimeInterval(0.1) | SpecifiedTimes(0.35, 0.8)
    for t in (0.0, 0.1, 0.2, 0.3, 0.35):
        a(_clock(t))
    b = TimeInterval(0.1) | SpecifiedTimes(0.35, 0.8)
    b.restore(a.state(), _clock(0.35), 1.0)
    assert b.next_time(_clock(0.35)) == a.next_time(_clock(0.35)) == pytest.approx(0.4)
    assert b.schedules[1].k == 1


def _box(end=0.05):
    dx = 0.05
    pa = Particles(x=lattice([0, 0], [1, 1], dx), v=0.0, m=1000 * dx**2, rho=1000.0, kind=0)
    sc = Scheme(dim=2, h=dx, c0=10.0, wall="dynamic", g=(0.0, 0.0))
    return Simulation(Model(pa, Domain([0, 0], [1, 1], [True, True]), sc), end)


def test_callbacks_run_by_name_land_on_specified_times_and_restore_by_name():
    sim = _box()
    seen = []
    name = sim.add_callback(lambda s: seen.append(s.t), SpecifiedTimes(0.013, 0.031))
    assert name == "lambda"
    assert sim.add_callback(lambda s: None, 0.01) == "lambda_2"
    sim.run()
    assert seen == [0.013, 0.031]  # the run landed on them exactly
    groups, attrs = sim.state()
    assert set(groups["schedules"]) == {"lambda", "lambda_2"}
    other = _box()
    other.add_callback(lambda s: None, 0.01, name="another")
    with pytest.raises(CheckpointError, match="schedules"):
        other.restore(groups, attrs)
