"""A run stopped in memory and continued from its state, against an
uninterrupted one (the bit-identical restart tests)."""

import numpy as np


def steps(sim, n: int) -> None:
    """``n`` steps, each with the callbacks then due, as ``run()`` takes them."""
    for _ in range(n):
        sim.step()
        sim._run_due()


def run_and_restart(build, advance):
    """``build()`` run to its end, and another ``build()`` advanced by
    ``advance(sim)``, its state restored into a third and run to the end:
    (uninterrupted, continued)."""
    ref = build()
    ref.run()
    sim = build()
    advance(sim)
    groups, attrs = sim.state()
    again = build()
    again.restore(groups, attrs)
    again.run()
    return ref, again


def assert_same_particles(ref, again) -> None:
    for k, a in ref.particles.arrays().items():
        assert np.array_equal(a, again.particles.arrays()[k]), k
