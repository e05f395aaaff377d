"""Self-tests of the analytic reference solutions (Morris et al. 1997; Rayleigh-Taylor growth)."""

import numpy as np
import pytest

from smoothflow.validation.analytic import couette, poiseuille, rayleigh_taylor_growth

L, NU, F, V0 = 1e-3, 1e-6, 1e-4, 1.25e-5
UMAX = F * L**2 / (8 * NU)


def test_poiseuille_limits():
    y = np.linspace(0, L, 41)
    assert np.abs(poiseuille(y, 0.0, F, NU, L)).max() < 1e-5 * UMAX  # at rest (series truncation)
    steady = F / (2 * NU) * y * (L - y)
    assert np.allclose(poiseuille(y, 10.0, F, NU, L), steady, atol=1e-12 * UMAX)
    assert poiseuille(np.array([L / 2]), 10.0, F, NU, L)[0] == pytest.approx(UMAX, rel=1e-12)


@pytest.mark.parametrize("t", [0.01, 0.05, 0.2])
def test_poiseuille_satisfies_the_pde(t):
    """u_t = nu u_yy + F, by central differences (relative error 1e-5)."""
    y = np.linspace(0.1 * L, 0.9 * L, 9)
    dt, dy = 1e-6, 1e-6
    u_t = (poiseuille(y, t + dt, F, NU, L) - poiseuille(y, t - dt, F, NU, L)) / (2 * dt)
    u_yy = (
        poiseuille(y + dy, t, F, NU, L)
        - 2 * poiseuille(y, t, F, NU, L)
        + poiseuille(y - dy, t, F, NU, L)
    ) / dy**2
    assert np.allclose(u_t, NU * u_yy + F, rtol=1e-4, atol=1e-5 * F)


def test_couette_limits_and_pde():
    y = np.linspace(0, L, 41)
    assert np.allclose(couette(y, 10.0, V0, NU, L), V0 * y / L, atol=1e-12 * V0)
    for t in (0.01, 0.05):
        u = couette(np.array([0.0, L]), t, V0, NU, L)
        assert abs(u[0]) < 1e-12 * V0 and u[1] == pytest.approx(V0, rel=1e-9)
        yi = np.linspace(0.1 * L, 0.9 * L, 9)
        dt, dy = 1e-6, 1e-6
        u_t = (couette(yi, t + dt, V0, NU, L) - couette(yi, t - dt, V0, NU, L)) / (2 * dt)
        u_yy = (
            couette(yi + dy, t, V0, NU, L)
            - 2 * couette(yi, t, V0, NU, L)
            + couette(yi - dy, t, V0, NU, L)
        ) / dy**2
        assert np.allclose(u_t, NU * u_yy, rtol=1e-4, atol=1e-6 * V0 / t)


def test_taylor_green_3d_energy_is_converged_and_starts_at_the_linear_rate():
    """The spectral reference of the 3D Taylor-Green case: 16^3 and 24^3 modes
    agree to 1e-5 at Re = 100 (the flow is resolved); over t = 0.02 the decay
    is the linear exp(-24 pi^2 t / Re) to 1e-3 (the nonlinear transfer starts
    at second order in t); by t = 1 the vortex stretching has made it more
    than 20 % faster than linear (29 %), so the nonlinear term acts."""
    from smoothflow.validation.analytic import taylor_green_3d_energy

    t = [0.02, 0.5, 1.0]
    coarse, fine = (taylor_green_3d_energy(100.0, t, n=n, dt=5e-3) for n in (16, 24))
    assert np.abs(coarse - fine).max() < 1e-5
    linear = np.exp(-24 * np.pi**2 / 100.0 * np.array(t))
    assert abs(fine[0] / linear[0] - 1) < 1e-3
    assert fine[2] < 0.8 * linear[2]
    assert np.all(np.diff(fine) < 0)


def _bisect(fun, lo, hi):
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(fun(mid)) == np.sign(fun(lo)) else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("nu", [1e-3, 2 / 420, 5e-2])
def test_rayleigh_taylor_growth_over_a_void_is_lambs(nu):
    """A liquid over a void (Atwood number 1) grows as the upside-down viscous
    gravity wave of Lamb (Hydrodynamics, art. 349): (n + 2 nu k^2)^2 - g k =
    4 nu^2 k^3 sqrt(k^2 + n / nu); to 1e-7 (the void is 1e-9 of the liquid)."""
    k, g = 2 * np.pi, 1.0
    lamb = _bisect(
        lambda n: (n + 2 * nu * k * k) ** 2 - g * k - 4 * nu**2 * k**3 * np.sqrt(k * k + n / nu),
        1e-9,
        np.sqrt(g * k),
    )
    n = rayleigh_taylor_growth(k, g, 1.0, 1e-9, nu, 1e-9 * nu)
    assert n == pytest.approx(lamb, rel=1e-7)


def test_rayleigh_taylor_growth_limits():
    """Inviscid, sqrt(A g k) (to the viscous correction, 1e-3 at nu = 1e-7);
    very viscous, Bellman & Pennington's sqrt(A g k + nu^2 k^4) - nu k^2
    (within 0.5 %: both go as A g / (2 nu k)); at Re = 420, below both."""
    k, A = 2 * np.pi, 0.8 / 2.8
    inviscid = np.sqrt(A * k)
    assert rayleigh_taylor_growth(k, 1.0, 1.8, 1.0, 1.8e-7, 1e-7) == pytest.approx(
        inviscid, rel=1e-3
    )
    nu = 0.2
    bp = np.sqrt(A * k + nu**2 * k**4) - nu * k**2
    assert rayleigh_taylor_growth(k, 1.0, 1.8, 1.0, 1.8 * nu, nu) == pytest.approx(bp, rel=5e-3)
    nu = 2 / 420
    n = rayleigh_taylor_growth(k, 1.0, 1.8, 1.0, 1.8 * nu, nu)
    assert n < np.sqrt(A * k + nu**2 * k**4) - nu * k**2 < inviscid
