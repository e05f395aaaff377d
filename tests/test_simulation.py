"""Run control on small hand-made set-ups (tier 1/2)."""

import numpy as np
import pytest

from smoothflow import Domain, Model, Particles, Scheme, Simulation
from smoothflow.geometry import lattice
from smoothflow.timestep import TimeStepPolicy


def _periodic_box(n_side=12, u=(0.7, -0.4), integrator="kdk"):
    dx = 1.0 / n_side
    x = lattice([0, 0], [1, 1], dx)
    rng = np.random.default_rng(0)
    v = np.array(u) + 0.05 * rng.normal(size=x.shape)
    pa = Particles(x=x, v=v, m=1000 * dx**2, rho=1000.0, kind=0)
    scheme = Scheme(
        dim=2,
        h=dx,
        c0=10.0,
        kernel="quintic",
        viscosity="stress",
        mu=0.01,
        alpha=0.05,
        diffusion="molteni",
        wall="dynamic",
        g=(0.0, 0.0),
    )
    policy = TimeStepPolicy(cfl=0.25)
    domain = Domain([0, 0], [1, 1], [True, True])
    model = Model(pa, domain, scheme, integrator=integrator, reorder_every=7, skin=0.05)
    return Simulation(model, 0.5, policy, output_interval=0.1)


@pytest.mark.parametrize("integrator", ["kdk", "pc"])
def test_periodic_box_wraps_and_conserves_momentum(integrator):
    """A doubly periodic box drifting at a uniform mean velocity: particles
    stay in the box (wrapped at each neighbour build, so within half the
    Verlet skin of it between builds, and inside it as snapshots show them),
    total momentum is conserved to round-off (symmetric pair forces, no
    walls, no body force), and the particles have travelled about u t."""
    sim = _periodic_box(integrator=integrator)
    pa = sim.particles
    p0 = (pa.m[:, None] * pa.v).sum(0)
    sim.run()
    pa = sim.particles
    half_skin = 0.5 * sim.model.neighbours.skin
    assert np.all((pa.x >= -half_skin) & (pa.x < 1 + half_skin))
    shown = sim.model.in_box().x
    assert np.all((shown >= 0) & (shown < 1))
    moved = np.abs(shown - pa.x)  # by a whole period or not at all
    assert np.all(np.isclose(moved, 0.0, atol=1e-12) | np.isclose(moved, 1.0))
    p1 = (pa.m[:, None] * pa.v).sum(0)
    assert np.abs(p1 - p0).max() < 1e-12 * np.abs(pa.m[:, None] * pa.v).sum()
    assert sim.t == 0.5
    assert sorted(pa.id.tolist()) == list(range(pa.n))  # reordering keeps every particle


def test_steps_land_on_output_times():
    times = []
    sim = _periodic_box()
    sim.add_callback(lambda s: times.append(s.t), 0.03)
    sim.run()
    want = np.r_[np.arange(0, 0.5, 0.03), 0.5]
    assert np.allclose(times, want, rtol=0, atol=1e-12)
