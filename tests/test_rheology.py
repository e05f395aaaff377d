"""Generalised Newtonian viscosity: the model formulas, the stress pass and
the finite-difference reference (tier 1)."""

import numpy as np
import pytest

from smoothflow._core import physics as core
from smoothflow.cases import CASES
from smoothflow.params import ConfigError, make
from smoothflow.rheology import Rheology
from smoothflow.validation.analytic import channel_fd, poiseuille

G = np.array([1e-3, 0.1, 1.0, 10.0])


@pytest.mark.parametrize(
    "model, expected",
    [
        (Rheology("power_law", K=2.0, n=0.5, mu_max=1e9), 2.0 * G**-0.5),
        (Rheology("cross", mu0=1.0, mu_inf=0.1, K=3.0, n=0.7), 0.1 + 0.9 / (1 + (3.0 * G) ** 0.7)),
        (
            Rheology("carreau", mu0=1.0, mu_inf=0.1, lambda_t=3.0, n=0.5),
            0.1 + 0.9 * (1 + (3.0 * G) ** 2) ** -0.25,
        ),
        (Rheology("bingham", K=0.01, tau0=2.0, m=100.0), 0.01 + 2.0 * (1 - np.exp(-100.0 * G)) / G),
        (
            Rheology("herschel_bulkley", K=0.5, n=0.6, tau0=2.0, regularisation="cap", mu_max=50.0),
            np.minimum(0.5 * G**-0.4 + 2.0 / G, 50.0),
        ),
        (
            Rheology("mendes_dutra", mu0=100.0, tau0=2.0, K=0.5, n=0.6),
            (1 - np.exp(-100.0 * G / 2.0)) * (2.0 / G + 0.5 * G**-0.4),
        ),
    ],
)
def test_each_model_is_its_formula(model, expected):
    """The formulas as written in the models' references, at shear rates
    over four decades (and the limits at rest are finite)."""
    assert model.problems() == []
    np.testing.assert_allclose(model(G), expected, rtol=1e-12)
    assert np.isfinite(model(0.0)) and model(0.0) > 0


def test_papanastasiou_tends_to_mu_p_plus_m_tau0_at_rest():
    r = Rheology("bingham", K=0.01, tau0=2.0, m=100.0)
    assert r(0.0) == pytest.approx(0.01 + 2.0 * 100.0, rel=1e-9)


def test_generalised_stress_of_a_simple_shear():
    """u = (gamma y, 0): D has gamma/2 off the diagonal, gamma_dot = gamma,
    sigma_xy = mu(gamma) gamma, no normal stress."""
    gamma = 0.3
    grad_v = np.zeros((4, 2, 2))
    grad_v[:, 0, 1] = gamma
    kind = np.array([0, 0, 0, 1], np.int8)
    sigma, mu = np.zeros((4, 2, 2)), np.zeros(4)
    r = Rheology("power_law", K=2.0, n=1.5)
    core.generalised_stress(grad_v, kind, *r.args(), np.zeros(0), 0.0, 0.0, sigma, mu)
    assert mu[:3] == pytest.approx(2.0 * gamma**0.5)
    assert sigma[0, 0, 1] == sigma[0, 1, 0] == pytest.approx(2.0 * gamma**1.5)
    assert sigma[0, 0, 0] == 0.0 and sigma[0, 1, 1] == 0.0
    assert mu[3] == 0.0 and not sigma[3].any()  # wall rows untouched


def test_finite_difference_reference_on_the_newtonian_limit():
    """The 1D reference reproduces the start-up Poiseuille series (Morris
    et al. 1997) within 0.2 % of u_max at 50 cells, in the transient and
    near steady state, explicit and with 2000 backward-Euler steps
    (measured: 0.04 % both)."""
    for t in (0.05, 0.5):
        for steps in (0, 2000):
            y, u = channel_fd(
                Rheology("cross", mu0=1e-3, mu_inf=1e-3, K=1.0, n=1.0),
                0.1,
                1000.0,
                1e-3,
                t,
                cells=50,
                steps=steps,
            )
            exact = poiseuille(y, t, F=1e-4, nu=1e-6, L=1e-3)
            assert np.abs(u - exact).max() / 1.25e-5 < 0.002


def test_rheology_parameters_are_checked():
    cls = CASES["channel"][1]
    with pytest.raises(ConfigError) as exc:
        make(cls, {"rheology": "bingham", "K": 1e-3, "lam": 0.1})
    text = str(exc.value)
    assert "tau0 = 0.0: rheology = 'bingham' needs tau0 > 0" in text
    assert "m_reg = 0.0: the Papanastasiou regularisation needs m_reg > 0" in text
    assert "lam = 0.1: a non-Newtonian fluid takes lambda = -2 mu / dim" in text
    with pytest.raises(ConfigError, match="needs mu_max > 0"):
        make(cls, {"rheology": "power_law", "K": 1e-3, "n_index": 0.5})
    p = make(
        cls, {"rheology": "carreau", "mu0": 2e-3, "mu_inf": 2e-4, "lambda_t": 60, "n_index": 0.5}
    )
    assert p.rheology_model()(0.0) == pytest.approx(2e-3)


def test_mendes_dutra_jump_number_round_trip():
    r = Rheology.mendes_dutra(tau0=2.0, K=0.5, n=0.6, J=50.0)
    assert r.jump_number() == pytest.approx(50.0)
    # the plateau: mu -> mu0 at rest; past the yield the power law takes over
    assert r(1e-9) == pytest.approx(r.mu0, rel=1e-6)
    gd1 = (2.0 / 0.5) ** (1 / 0.6)
    assert r(100 * gd1) == pytest.approx(2.0 / (100 * gd1) + 0.5 * (100 * gd1) ** -0.4, rel=1e-9)
    p = make(
        CASES["channel"][1],
        {"rheology": "mendes_dutra", "tau0": 2.0, "K": 0.5, "n_index": 0.6, "jump_number": 50.0},
    )
    assert p.rheology_model().mu0 == pytest.approx(r.mu0)


def test_implicit_viscous_step_matches_the_explicit_morris_term():
    """For a small step, (u_new - u) / dt of the backward-Euler solve equals
    the explicit Morris acceleration of the same state (within 1e-3: the
    O(dt) difference of backward Euler); for a large one it damps a mode by
    about 1 / (1 + lambda dt) instead of amplifying it."""
    module, cls = CASES["channel"]
    sim = module.build(make(cls, {"flow": "poiseuille", "viscosity": "morris", "resolution": 20}))
    pa = sim.particles
    f = pa.fluid
    pa.v[f, 0] = 1e-5 * np.sin(np.pi * pa.x[f, 1] / 1e-3)
    sim.model.integrator.rates = sim.model.rhs()
    a = sim.model.work.dv_dt[:, 0] - 1e-4  # minus the body force
    for dt, tol in ((1e-6, 1e-3), (1e-2, 0.12)):
        v = pa.v.copy()
        model = sim.model
        it, res = core.implicit_viscosity(
            *model.extended(pa, "x", "m", "rho", "kind"),
            *model.pair_lists(),
            *model.extended(model.work, "mu", "v_visc"),
            dt,
            pa.v.copy(),
            v,
            1e-10,
            2000,
            model.neighbours.halo.sources,
        )
        assert res < 1e-10
        rate = (v[f, 0] - pa.v[f, 0]) / dt
        assert np.abs(rate - a[f]).max() / np.abs(a[f]).max() < tol
    # lambda dt ~ 0.1 for the sine mode (nu pi^2 / L^2 = 9.9 1/s): decays, by about 9 %
    assert 0.85 < np.abs(v[f, 0]).max() / np.abs(pa.v[f, 0]).max() < 0.95
