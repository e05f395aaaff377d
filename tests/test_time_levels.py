"""Time levels of a variable-resolution run: particles of larger h take
longer steps (power-of-two multiples of the finest), pair forces across
levels act at the coarser level's kicks (tier 1)."""

import math

import numpy as np
import pytest
from restart import assert_same_particles, run_and_restart, steps

from smoothflow import scene
from smoothflow._core.neighbours import level_lists
from smoothflow._core.update import limit_levels
from smoothflow.cases import CASES
from smoothflow.params import make
from smoothflow.timestep import time_levels

#: a tank at rest with a static refined zone (level 1) in its middle, wide
#: enough for its particles to reach the fine level's h
TANK = """
name = "tank with a refined zone"
dim = 2
dx = 0.05
[domain]
lo = [-0.15, -0.15]
hi = [2.15, 1.3]
[numerics]
end_time = 0.05
time_levels = 1
h_slope = 0.1
[[fluid]]
box = { lo = [0.0, 0.0], hi = [2.0, 1.0] }
[[wall]]
box = { lo = [-0.15, -0.15], hi = [2.15, 0.0] }
[[wall]]
box = { lo = [-0.15, 0.0], hi = [0.0, 1.3] }
[[wall]]
box = { lo = [2.0, 0.0], hi = [2.15, 1.3] }
[[refine]]
circle = { centre = [1.0, 0.5], radius = 0.45 }
level = 1
"""


def _taylor_green(**kw):
    """The Taylor-Green vortices with a refined band (periodic, no walls)."""
    module, cls = CASES["taylor_green"]
    base = dict(resolution=40, band_level=1, viscosity="morris", c0=20.0, end_time=0.05)
    return module.build(make(cls, {**base, **kw}))


def test_levels_from_each_particles_h_powers_of_two_up_to_the_cap():
    """The acoustic limit grows like h, the viscous like h^2: a particle of
    twice the finest h may take twice the finest step when the acoustic
    limit is the smallest and four times when the viscous one is (up to
    2^levels), one of 1.9 times only the finest."""
    h = np.array([1.0, 1.9, 2.0, 4.0, 8.0])
    acoustic = time_levels({"acoustic": 1.0, "viscous": 50.0}, h, 1.0, 2)
    assert acoustic.tolist() == [1, 1, 2, 4, 4]
    viscous = time_levels({"acoustic": 50.0, "viscous": 1.0}, h, 1.0, 3)
    assert viscous.tolist() == [1, 2, 4, 8, 8]


def test_the_limiter_keeps_neighbours_within_a_factor_two():
    """A chain 0-1-2-3-4 (spacing 1, h = 1, support 2) with levels 4 4 1 4
    4: after the limiter the neighbours of the fine particle take 2, the
    next ones 4 again; listed pairs beyond their support (a Verlet list's
    skin: 0-2 and 2-4 at 2, or 3-4 with particle 4 moved away) limit nothing."""
    fluid = np.ones(5, np.bool_)
    start = np.array([0, 2, 4, 8, 10, 12])
    nbr = np.array([1, 2, 0, 2, 0, 1, 3, 4, 2, 4, 2, 3])
    h = np.ones(5)
    x = np.arange(5.0)[:, None]
    tau, out = np.array([4.0, 4.0, 1.0, 4.0, 4.0]), np.empty(5)
    while limit_levels(tau, fluid, x, h, 2.0, start, nbr, out):
        tau = out.copy()
    assert out.tolist() == [4.0, 2.0, 1.0, 2.0, 4.0]
    x[4] = 6.5
    tau = np.array([4.0, 4.0, 4.0, 1.0, 4.0])  # the fine particle 3: 4 beyond its support
    while limit_levels(tau, fluid, x, h, 2.0, start, nbr, out):
        tau = out.copy()
    assert out.tolist() == [4.0, 4.0, 2.0, 1.0, 4.0]


def _level_lists(w, start, nbr):
    n = len(start)
    start_now, j_now, start_coarser, unit = (
        np.empty(n, np.int64),
        np.empty(len(nbr), np.int64),
        np.empty(n, np.int64),
        np.empty(n - 1),
    )
    used, coarser = level_lists(
        np.asarray(w, float), start, nbr, start_now, j_now, start_coarser, unit
    )
    now = [j_now[start_now[i] : start_now[i + 1]].tolist() for i in range(n - 1)]
    more = [coarser[start_coarser[i] : start_coarser[i + 1]].tolist() for i in range(n - 1)]
    return used, now, more, unit


def test_level_lists_pairs_kicked_now_and_the_coarser_weights():
    """Rows 0 and 1 kicked (tau 1 and 2), row 2 between its kicks: the
    pairs kicked now leave out row 2; row 0's coarser neighbour 1 appears
    (tau_1 - tau_0) / unit = 1 time with unit 1, row 3 (tau 1) sees row 1
    once; rows without coarser neighbours have unit 0."""
    start = np.array([0, 2, 4, 5, 6])
    nbr = np.array([1, 2, 0, 3, 0, 1])
    used, now, more, unit = _level_lists([1.0, 2.0, 0.0, 1.0], start, nbr)
    assert now == [[1], [0, 3], [], [1]]
    assert used == 4
    assert more == [[1], [], [], [1]]
    assert unit.tolist() == [1, 0, 0, 1]


def test_level_lists_give_every_pair_the_larger_weight():
    """Weights 1, 3, 7 (what is left of steps 1, 4 and 8 when a step on
    levels ends early): w_i times the pairs kicked now plus unit_i times
    the coarser list weighs each pair with max(w_i, w_j), also where w_j /
    w_i is not a whole number; and with levels 1, 2, 4, 8 no pair is
    repeated more than tau_j / tau_i - 1 times."""
    start = np.array([0, 2, 4, 6])
    nbr = np.array([1, 2, 0, 2, 0, 1])
    for w in ([1.0, 3.0, 7.0], [1.0, 2.0, 4.0], [2.0, 8.0, 4.0]):
        _, now, more, unit = _level_lists(w, start, nbr)
        for i in range(3):
            weight = {j: w[i] for j in now[i]}
            for j in more[i]:
                weight[j] += unit[i]
            assert weight == {j: max(w[i], w[j]) for j in nbr[start[i] : start[i + 1]]}
            assert all(more[i].count(j) <= w[j] / w[i] - 1 for j in more[i])


def test_momentum_is_conserved_to_round_off_across_levels():
    """Taylor-Green vortices (periodic, zero total momentum) with a refined
    band on two time levels: pair forces across the levels act at the
    coarse kicks on both particles, so the total momentum stays at round-off
    (1e-14 of M U; it is 1e-16 here) while the coarse particles take half
    as many kicks."""
    sim = _taylor_green(time_levels=1)
    assert sim.model.time_levels(sim.step_limits(1.0, 0.0), 1) is not None
    m, U = sim.particles.m.sum(), 1.0
    while sim.t < sim.t_end:
        sim.step()
        pa = sim.particles
        assert np.abs((pa.m[:, None] * pa.v).sum(0)).max() < 1e-14 * m * U
    assert sim.stats.substeps == 2 * sim.step_count


def test_levels_decay_the_vortices_as_one_global_step_does():
    """The kinetic energy at t = 0.05 on time levels agrees with one global
    step to 0.1 % (its analytic decay over this time is 8 %; the two runs
    differ by the coarse particles' longer steps, second order in dt)."""
    ke = []
    for levels in (0, 1):
        sim = _taylor_green(time_levels=levels)
        sim.run()
        pa = sim.particles
        ke.append(0.5 * (pa.m * (pa.v**2).sum(1)).sum())
    assert abs(ke[1] / ke[0] - 1.0) < 1e-3


def test_a_tank_at_rest_on_levels_keeps_mass_and_stays_at_rest():
    """The tank with a refined zone on two time levels stays at rest about
    as on one step, with the mass exact; its coarse particles take half the
    steps. The largest speed at t = 0.1 s within 30 % of one step's and below
    1 % of c0 (measured: 0.028 against 0.024 m/s; both grow alike to 0.1 m/s
    at 0.5 s, the currents of the steep h_slope = 0.1 interface; the levels
    add a start-up transient: a fine particle beside coarse ones gets their
    pair forces only at the coarse kicks, 0.026 against 0.014 m/s at 0.05 s)."""
    umax = []
    for levels in (0, 1):
        text = TANK.replace("time_levels = 1", f"time_levels = {levels}")
        sim = scene.build(scene.load(text.replace("end_time = 0.05", "end_time = 0.1")))
        pa = sim.particles
        mass = math.fsum(pa.m[pa.fluid])
        sim.run()
        pa = sim.particles
        assert math.fsum(pa.m[pa.fluid]) == mass
        umax.append(np.linalg.norm(pa.v[pa.fluid], axis=1).max())
        if levels:
            assert sim.stats.substeps == 2 * sim.step_count
    assert umax[1] < 1.3 * umax[0] and umax[1] < 0.01 * sim.scheme.c0


def test_restart_on_levels_is_bit_identical():
    """Stopped and continued from its state, a run on time levels ends
    exactly where an uninterrupted one does."""
    ref, again = run_and_restart(lambda: scene.build(scene.load(TANK)), lambda sim: steps(sim, 7))
    assert again.step_count == ref.step_count and ref.stats.substeps
    assert_same_particles(ref, again)


@pytest.mark.parametrize(
    "change, why",
    [
        (
            "[[refine]]\ncircle = { centre = [1.0, 0.5], radius = 0.45 }\nlevel = 1\n",
            "uniform resolution",
        ),
        ("time_levels = 1", "integrator = 'pc'"),
    ],
)
def test_time_levels_errors_name_the_key_and_the_cause(change, why):
    text = TANK.replace(change, "" if "refine" in change else change + '\nintegrator = "pc"')
    with pytest.raises(ValueError, match="time_levels = 1") as err:
        scene.build(scene.load(text))
    assert why in str(err.value)


def test_a_step_woken_early_ends_for_all_and_keeps_momentum():
    """Levels 1, 2 and 4 (a band of level 2, h_slope 0.2 so that its
    particles reach the fine h), every step woken before its last finest
    time: each particle ends its own step after 3, 1 or 1 finest steps
    (what is left of it), the pair weights max(w_i, w_j) are then not
    powers of two, and still the total momentum stays at round-off and the
    time advances by 3 of the 4 finest steps."""
    sim = _taylor_green(time_levels=2, band_level=2, h_slope=0.2, end_time=0.02)
    tau = sim.model.time_levels(sim.step_limits(1.0, 0.0), 2)
    assert tau is not None and set(np.unique(tau)) == {1.0, 2.0, 4.0}
    sim.model.wake = lambda *args: lambda s: s == 3
    m, U = sim.particles.m.sum(), 1.0
    for _ in range(5):
        sim.step()
        pa = sim.particles
        assert np.abs((pa.m[:, None] * pa.v).sum(0)).max() < 1e-14 * m * U
    assert sim.stats.wakeups == 5 and sim.stats.substeps == 15


def test_a_fast_particle_wakes_the_step_on_levels():
    """The wake-up test of a step on levels in the tank at rest: no wake-up
    at rest or when one particle's speed shortens the acoustic limit h /
    (c0 + |u|) by less than the factor WAKE, a wake-up when by more."""
    from smoothflow.model import WAKE

    sim = scene.build(scene.load(TANK))
    u, a = sim.diagnose()
    limits = sim.step_limits(u, a)
    dt, _ = sim.policy(limits)
    tau = sim.model.time_levels(limits, 1)
    assert tau is not None and dt == sim.policy.cfl * limits["acoustic"]
    c0 = sim.scheme.c0
    k = np.nonzero(sim.particles.fluid)[0][0]
    for speed, woken in (
        (0.0, False),
        (0.5 * (WAKE - 1) * c0, False),
        (1.5 * (WAKE - 1) * c0, True),
    ):
        wake = sim.model.wake(u, a, dt, tau, sim.policy.cfl)
        sim.particles.v[k] = [speed, 0.0]
        assert wake(1) is woken
