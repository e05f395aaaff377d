"""The physics-term protocol (tier 1): hooks, limits, state by name, checks."""

import numpy as np
import pytest

from smoothflow import Domain, Model, Particles, Scheme, Simulation
from smoothflow.geometry import lattice
from smoothflow.physics import TERMS, Term, terms_for
from smoothflow.timestep import CFL


class Counter(Term):
    """Counts the steps it has seen; its count is checkpoint state."""

    name = "counter"

    def __init__(self, limit: float = np.inf):
        self.count = np.zeros(1, np.int64)
        self.limit = limit

    def limits(self, model):
        return {"counter": self.limit}

    def after_step(self, model, dt):
        self.count += 1

    def state(self):
        return {"count": self.count.copy()}

    def restore(self, state):
        self.count = np.array(state.get("count", [0]), np.int64)


def _box(terms=(), integrator="kdk", **scheme):
    dx = 0.05
    pa = Particles(x=lattice([0, 0], [1, 1], dx), v=0.0, m=1000 * dx**2, rho=1000.0, kind=0)
    sc = Scheme(dim=2, h=dx, c0=10.0, wall="dynamic", g=(0.0, 0.0), **scheme)
    domain = Domain([0, 0], [1, 1], [True, True])
    return Simulation(Model(pa, domain, sc, integrator=integrator, terms=terms), 0.05)


def test_a_term_hooks_into_every_step_and_keeps_its_state_by_name():
    sim = _box([Counter()])
    sim.run()
    assert sim.model.terms[-1].count[0] == sim.stats.steps > 0
    groups, attrs = sim.state()
    assert groups["term_counter"]["count"][0] == sim.stats.steps
    again = _box([Counter()])
    again.restore(groups, attrs)
    assert again.model.terms[-1].count[0] == sim.stats.steps


def test_a_term_limit_sets_the_step_and_is_named():
    sim = _box([Counter(limit=1e-4)])
    sim.run()
    assert set(sim.stats.limit_counts) == {"counter"}
    assert sim.stats.dt_max == pytest.approx(CFL * 1e-4)


def test_the_scheme_options_bring_their_terms_in_registration_order():
    sc = Scheme(dim=2, h=0.05, c0=10.0, viscosity="implicit", shifting="sun2017", dx=0.05)
    names = [t.name for t in terms_for(sc, extra=[Counter()])]
    assert names == ["implicit_viscosity", "shifting", "counter"]
    assert [T.name for T in TERMS][:2] == ["viscous", "implicit_viscosity"]
    with pytest.raises(ValueError, match=r"physics term\(s\) \['counter'\] given twice"):
        terms_for(sc, extra=[Counter(), Counter()])


def test_a_term_that_needs_absent_fields_or_another_integrator_is_refused():
    from smoothflow.physics import Heat

    with pytest.raises(ValueError, match="'heat' needs the particle fields T and k"):
        _box(heat=Heat())
    with pytest.raises(ValueError, match="'implicit_viscosity' act after each kick"):
        _box(viscosity="implicit", integrator="pc")
