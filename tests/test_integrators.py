"""Observed order of the time integrators on a 0-D problem (tier 1)."""

from types import SimpleNamespace

import numpy as np
import pytest

from smoothflow.integrators import INTEGRATORS
from smoothflow.physics import ViscousLimit
from smoothflow.scheme import Scheme
from smoothflow.timestep import TimeStepPolicy, clip_to

OMEGA = 3.0
EVOLVED = {"x": "v", "rho": "drho_dt", "v": "dv_dt"}


class Oscillator:
    """rho' = v, v' = -omega^2 (rho - 1), x' = v: the acoustic pair of WCSPH
    in 0-D. Exact: rho - 1 = q0 cos(omega t), x - x0 = rho - 1 - q0."""

    def __init__(self, q0=0.1):
        self.x = np.zeros((1, 1))
        self.v = np.zeros((1, 1))
        self.rho = np.array([1.0 + q0])
        self.fluid = np.ones(1, np.bool_)
        self.q0 = q0
        self.evaluations = 0

    def rhs(self, names):
        self.evaluations += 1
        return {"drho_dt": self.v[:, 0].copy(), "dv_dt": (-(OMEGA**2) * (self.rho - 1.0))[:, None]}

    def error(self, t):
        q = self.q0 * np.cos(OMEGA * t)
        v = -self.q0 * OMEGA * np.sin(OMEGA * t)
        return max(
            abs(self.rho[0] - 1 - q), abs(self.v[0, 0] - v), abs(self.x[0, 0] - (q - self.q0))
        )


def _run(name, dt, t_end=2.0):
    s = Oscillator()
    integ = INTEGRATORS[name](EVOLVED, ("v",))
    t = 0.0
    while t < t_end - 1e-12:
        integ.step(s, s.rhs, lambda: None, dt)
        t += dt
    return s.error(t)


@pytest.mark.parametrize("name", list(INTEGRATORS))
def test_second_order(name):
    """Halving dt divides the error by 4: observed order within 0.15 of 2
    (dt from 0.02 to 0.005, omega dt <= 0.06, well in the asymptotic range)."""
    errs = [_run(name, dt) for dt in (0.02, 0.01, 0.005)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), orders


def test_kick_drift_kick_is_stable_for_the_acoustic_pair():
    """Symplectic: the oscillation amplitude neither grows nor decays over
    1000 periods at omega dt = 0.5 (energy error bounded, below 15 %)."""
    s = Oscillator()
    integ = INTEGRATORS["kdk"](EVOLVED, ("v",))
    dt = 0.5 / OMEGA
    amp = 0.0
    for _ in range(int(1000 * 2 * np.pi / OMEGA / dt)):
        integ.step(s, s.rhs, lambda: None, dt)
        amp = max(amp, np.hypot(s.rho[0] - 1, s.v[0, 0] / OMEGA))
    assert amp < 0.1 * 1.15


def test_time_step_policy_and_clipping():
    scheme = Scheme(dim=2, h=0.01, c0=10.0)
    pol = TimeStepPolicy(cfl=0.25)
    dt, which = pol(scheme.step_limits(u_max=1.0, a_max=9.81))
    assert which == "acoustic" and dt == pytest.approx(0.25 * 0.01 / 11.0)
    limits = scheme.step_limits(0.0, 0.0) | ViscousLimit(nu=1.0, variable=False).limits(
        SimpleNamespace(scheme=scheme, particles=None, h_min=scheme.h)
    )
    dt, which = pol(limits)
    assert which == "viscous" and dt == pytest.approx(0.25 * 0.125 * 1e-4)
    assert TimeStepPolicy(dt_fixed=1e-3)(limits) == (1e-3, "fixed")
    assert clip_to(0.0, 0.3, 0.25) == 0.25
    assert clip_to(0.0, 0.2, 0.25) == 0.125  # two equal steps, no sliver
    assert clip_to(0.0, 0.1, 0.25) == 0.1
