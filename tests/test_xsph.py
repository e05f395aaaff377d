"""XSPH velocity smoothing (Monaghan 1989): the term, its key and its effect.

The known effect: on a lattice with spacing dx carrying a shear wave
``u = U sin(k y)``, the XSPH correction is exactly ``dv = eps (S(k) - S(0)) u``
with the lattice sum ``S(k) = sum_j dx^2 W(r_ij) cos(k (y_j - y_i))`` (the
velocity difference against a symmetric weight picks out the wave's
component), so every particle drifts at ``1 + eps (S(k) - S(0))`` times its
velocity. The wave is a steady inviscid solution (parallel flow, no
pressure gradient), so a run keeps it and the drift can be measured.
"""

import numpy as np
import pytest

from smoothflow import Domain, Model, Particles, Scheme, Simulation
from smoothflow.cases import CASES
from smoothflow.geometry import lattice
from smoothflow.kernels import Kernel
from smoothflow.neighbours import CellList
from smoothflow.params import ConfigError, make
from smoothflow.physics import XSPH
from smoothflow.physics.xsph import xsph_velocity
from smoothflow.timestep import TimeStepPolicy

L, N, U = 1.0, 40, 0.01  # box [m], particles across, wave amplitude [m/s]
DX = L / N
H = 1.3 * DX
MODES = 4  # k L / 2 pi: k h = 0.82, where XSPH smooths the wave noticeably


def lattice_sum(k: float, kernel: str = "quintic") -> float:
    """S(k) over the lattice offsets within the support (NumPy, independent
    of the numba pass)."""
    W = Kernel(kernel, 2)
    n = int(np.ceil(W.kappa * H / DX)) + 1
    off = np.arange(-n, n + 1) * DX
    ox, oy = np.meshgrid(off, off, indexing="ij")
    w, _ = W(np.hypot(ox, oy).ravel(), H)
    return float((DX**2 * w * np.cos(k * oy.ravel())).sum())


def _wave(eps: float, end: float):
    x = lattice([0.0, 0.0], [L, L], DX)
    k = 2 * np.pi * MODES / L
    v = np.zeros_like(x)
    v[:, 0] = U * np.sin(k * x[:, 1])
    pa = Particles(x=x, v=v, m=1000.0 * DX**2, rho=1000.0, kind=0)
    scheme = Scheme(
        dim=2,
        h=H,
        c0=1.0,
        kernel="quintic",
        viscosity="none",
        alpha=0.0,
        diffusion="none",
        wall="dynamic",
        g=(0.0, 0.0),
    )
    domain = Domain([0.0, 0.0], [L, L], [True, True])
    terms = [XSPH(eps)] if eps > 0 else []
    return Simulation(Model(pa, domain, scheme, terms=terms), end, TimeStepPolicy()), k


def test_the_correction_is_the_lattice_filter_of_the_wave():
    """Exact on the lattice (round-off), for every particle."""
    sim, k = _wave(0.5, 1.0)
    pa = sim.particles
    model = sim.model
    model.update_neighbours()
    dv = np.zeros_like(pa.v)
    xsph_velocity(*model.extended(pa, "x", "v", "m", "rho", "kind"), *model.pair_lists(), 0.5, dv)
    factor = 0.5 * (lattice_sum(k) - lattice_sum(0.0))
    assert -0.1 < factor < -0.05  # a clear effect at this k h (-0.075)
    np.testing.assert_allclose(dv[:, 0], factor * pa.v[:, 0], atol=1e-12 * U)
    assert np.abs(dv[:, 1]).max() < 1e-12 * U


def test_xsph_moves_no_centre_of_mass():
    """sum_i m_i dv_i = 0 for any state (symmetric weight, antisymmetric
    velocity difference), with unequal masses and densities."""
    rng = np.random.default_rng(3)
    x = lattice([0.0, 0.0], [L, L], DX) + 0.2 * DX * rng.normal(size=(N * N, 2))
    pa = Particles(
        x=x % L,
        v=rng.normal(size=x.shape),
        m=1000.0 * DX**2 * rng.uniform(0.5, 1.5, N * N),
        rho=rng.uniform(900.0, 1100.0, N * N),
        kind=0,
    )
    W = Kernel("quintic", 2)
    nbrs = CellList(Domain([0.0, 0.0], [L, L], [True, True]), W.kappa * H)
    nbrs.update(pa.x)
    dv = np.zeros_like(pa.v)
    arrays = [nbrs.halo.append(k, getattr(pa, k)) for k in ("x", "v", "m", "rho", "kind")]
    xsph_velocity(*arrays, nbrs.nbr_start, nbrs.nbr_j, H, None, W.id, W.sigma, 1.0, dv)
    scale = np.abs(pa.m[:, None] * dv).sum(axis=0)
    assert np.all(np.abs((pa.m[:, None] * dv).sum(axis=0)) < 1e-12 * scale)


@pytest.mark.parametrize("eps", [0.0, 0.5])
def test_a_shear_wave_drifts_at_the_predicted_speed(eps):
    """Run to t = 0.5 s (the wave moves particles about 0.2 dx): every
    particle's x displacement over its velocity is 1 + eps (S(k) - S(0))
    (0.925228 for eps = 0.5) within 1e-4: the sheared lattice's small
    density and pressure noise is all that perturbs the steady wave
    (measured: within 1.4e-6 for both eps); the flow stays parallel."""
    end = 0.5
    sim, k = _wave(eps, end)
    x0 = sim.particles.x.copy()
    v0 = sim.particles.v[:, 0].copy()
    sim.run()
    pa = sim.particles
    order = np.argsort(pa.id)
    dx_run = (pa.x[order, 0] - x0[:, 0] + 0.5 * L) % L - 0.5 * L
    fast = np.abs(v0) > 0.5 * U
    ratio = dx_run[fast] / (end * v0[fast])
    expected = 1.0 + eps * (lattice_sum(k) - lattice_sum(0.0))
    assert np.abs(ratio - expected).max() < 1e-4
    assert np.abs(pa.x[order, 1] - x0[:, 1]).max() < 1e-3 * DX


def test_the_key_switches_the_term_on_and_is_checked():
    module, cls = CASES["hydrostatic"]
    on = module.build(make(cls, {"xsph": "0.5", "resolution": 10, "end_time": 0.01}))
    off = module.build(make(cls, {"resolution": 10, "end_time": 0.01}))
    assert [t.eps for t in on.model.terms if t.name == "xsph"] == [0.5]
    assert "xsph" not in [t.name for t in off.model.terms]
    on.run()
    assert on.clock.seconds["xsph"] > 0  # its hook ran
    with pytest.raises(ConfigError, match="xsph = 1.5"):
        make(cls, {"xsph": "1.5"})
