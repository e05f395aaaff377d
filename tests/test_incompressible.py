"""The incompressible scheme (:mod:`smoothflow.incompressible`): its passes
against the NumPy oracle, the projection's density condition, restarts, 3D
and periodic runs, its refusals and diagnoses. (Its hydrostatic tank and
dam-break front are the weakly compressible scheme's tests in test_cases.py,
run with both schemes.)"""

import numpy as np
import pytest
import reference_sph as ref
from restart import assert_same_particles, run_and_restart, steps

from smoothflow._core import physics as core
from smoothflow._core.projection import (
    divergence,
    ppe_product,
    ppe_system,
    pressure_acceleration,
)
from smoothflow.cases import CASES
from smoothflow.domain import Domain
from smoothflow.guard import BlowUp
from smoothflow.incompressible import PEAK
from smoothflow.model import Model
from smoothflow.neighbours import CellList
from smoothflow.params import ConfigError, make
from smoothflow.particles import FLUID, WALL, Particles
from smoothflow.scheme import Scheme
from smoothflow.simulation import Simulation

#: round-off: the core and the oracle add the same terms in another order
RTOL = 1e-11


def _build(name, **kw):
    module, cls = CASES[name]
    return module.build(make(cls, {"scheme": "incompressible", **kw}))


def _random_set(dim, n=150, walls=30, seed=1):
    rng = np.random.default_rng(seed)
    dx, L = 0.1, 1.2
    x = rng.uniform(0, L, (n, dim))
    kind = np.zeros(n, np.int8)
    kind[:walls] = WALL
    pa = Particles(
        x=x,
        v=rng.normal(size=(n, dim)),
        m=1000 * dx**dim,
        rho=1000 * (1 + 0.01 * rng.normal(size=n)),
        kind=kind,
    )
    pa.p[:] = 1e3 * rng.normal(size=n)
    return pa, dx, L


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", [False, True])
def test_projection_passes_match_reference(dim, periodic):
    """ppe_system, divergence, pressure_acceleration and ppe_product against
    their docstrings' formulas, O(N^2) with the minimum image."""
    pa, dx, L = _random_set(dim)
    domain = Domain([0.0] * dim, [L] * dim, [periodic] * dim)
    sc = Scheme(dim=dim, h=1.3 * dx, c0=20.0, kernel="wendland_c2", g=(0.0, -9.81, 0.0)[:dim])
    nb = CellList(domain, sc.support)
    nb.build(pa.x, None, sc.W.kappa)
    halo, n = nb.halo, pa.n
    x, m, rho, kind, v, p = (
        halo.append(k, getattr(pa, k)) for k in ("x", "m", "rho", "kind", "v", "p")
    )
    n_fluid = np.zeros(n, np.int32)
    core.fluid_neighbours_first(kind, nb.nbr_start, nb.nbr_j, n_fluid)
    pairs = nb.nbr_j.shape[0]
    a, dW, diag, c, w_sum = np.empty(pairs), np.empty((pairs, dim)), *np.empty((3, n))
    g = sc.g3
    ppe_system(x, m, rho, kind, *sc.pair_lists(nb), n_fluid, g, 1000.0, a, dW, diag, c, w_sum)

    xij, r, W, dW_ref = ref.pairs(pa.x, sc.W, sc.h, domain.period[:dim] if periodic else None)
    fluid = pa.kind == FLUID
    V = pa.m / pa.rho
    S = np.einsum("j,ija->ia", pa.m, dW_ref)
    T = np.einsum("j,ija->ia", V, dW_ref)
    q = np.einsum("j,ij->i", V * fluid, (dW_ref**2).sum(-1))
    diag_ref = (pa.m * q + (S * T).sum(1)) / pa.rho**2
    w_self = sc.W(np.zeros(1), sc.h)[0][0]
    w_sum_ref = (W @ pa.m + pa.m * w_self) / 1000.0
    assert np.allclose(diag[fluid], diag_ref[fluid], rtol=RTOL, atol=0)
    assert np.allclose(w_sum[fluid], w_sum_ref[fluid], rtol=RTOL, atol=0)

    div = np.empty(n)
    divergence(v, m, rho, kind, nb.nbr_start, nb.nbr_j, dW, div)
    div_ref = np.einsum("j,ija,ija->i", V, pa.v[None, :, :] - pa.v[:, None, :], dW_ref)
    assert np.allclose(div[fluid], div_ref[fluid], rtol=RTOL, atol=RTOL * np.abs(div_ref).max())

    acc = np.zeros((n + halo.n_images, dim))
    pressure_acceleration(m, rho, p, kind, nb.nbr_start, nb.nbr_j, dW, acc)
    k = pa.p / pa.rho**2
    acc_ref = -np.einsum("j,ij,ija->ia", pa.m, k[:, None] + k[None, :], dW_ref) * fluid[:, None]
    assert np.abs(acc[:n] - acc_ref).max() <= RTOL * np.abs(acc_ref).max()

    halo.fill("acc", acc)
    free = np.zeros(n, np.bool_)
    free[fluid.nonzero()[0][:5]] = True
    out = np.empty(n)
    ppe_product(nb.nbr_start, nb.nbr_j, a, dW, m, rho, kind, free, diag, p, acc, out)
    wall = ~fluid
    # walls: p_w - (sum_f p_f W_wf) / sum_f W_wf, over fluid neighbours
    Wf = W[wall][:, fluid]
    p_wall = Wf @ pa.p[fluid] / np.where(Wf.sum(1) > 0, Wf.sum(1), 1.0)
    c_ref = (Wf * (xij[wall][:, fluid] @ g[:dim]) * pa.rho[fluid]).sum(1) / np.where(
        Wf.sum(1) > 0, Wf.sum(1), 1.0
    )
    assert np.allclose(out[wall], pa.p[wall] - p_wall, rtol=1e-9, atol=1e-9 * np.abs(pa.p).max())
    assert np.allclose(c[wall], c_ref, rtol=1e-9, atol=1e-9 * np.abs(c_ref).max())
    div_acc = np.einsum("j,ija,ija->i", V, acc_ref[None, :, :] - acc_ref[:, None, :], dW_ref)
    solved = fluid & ~free & (diag_ref > 0)  # (a random set has lone particles)
    want = div_acc[solved] / diag_ref[solved]
    assert np.abs(out[solved] - want).max() <= 1e-9 * np.abs(want).max()
    assert np.array_equal(out[free], pa.p[free])


def test_pressure_pair_forces_obey_newtons_third_law():
    """Fluid only, periodic: the pressure forces sum to zero (round-off)."""
    pa, dx, L = _random_set(2, walls=0)
    domain = Domain([0.0, 0.0], [L, L], [True, True])
    sc = Scheme(dim=2, h=1.3 * dx, c0=20.0, kernel="wendland_c2")
    nb = CellList(domain, sc.support)
    nb.build(pa.x, None, sc.W.kappa)
    x, m, rho, kind, p = (nb.halo.append(k, getattr(pa, k)) for k in ("x", "m", "rho", "kind", "p"))
    pairs, n = nb.nbr_j.shape[0], pa.n
    a, dW, diag, c, w_sum = np.empty(pairs), np.empty((pairs, 2)), *np.empty((3, n))
    n_fluid = np.zeros(n, np.int32)
    ppe_system(x, m, rho, kind, *sc.pair_lists(nb), n_fluid, sc.g3, 1000.0, a, dW, diag, c, w_sum)
    acc = np.zeros((n + nb.halo.n_images, 2))
    pressure_acceleration(m, rho, p, kind, nb.nbr_start, nb.nbr_j, dW, acc)
    force = (pa.m[:, None] * acc[:n]).sum(0)
    scale = (pa.m[:, None] * np.abs(acc[:n])).sum(0)
    assert np.all(np.abs(force) <= 1e-12 * scale)


def _periodic_box(dim=2, res=16, tol=1e-5, noise=0.0):
    """A periodic box of fluid under no force, given a velocity field with
    divergence: u = U sin(2 pi x / L) along x, plus ``noise`` U random."""
    L = 1.0
    dx = L / res
    g1 = (np.arange(res) + 0.5) * dx
    x = np.stack(np.meshgrid(*[g1] * dim, indexing="ij"), -1).reshape(-1, dim)
    v = np.zeros_like(x)
    v[:, 0] = 0.1 * np.sin(2 * np.pi * x[:, 0] / L)
    v += 0.1 * noise * np.random.default_rng(3).normal(size=v.shape)
    pa = Particles(x=x, v=v, m=1000 * dx**dim, rho=1000.0, kind=FLUID)
    sc = Scheme(
        dim=dim,
        h=dx,
        c0=1.0,
        g=(0.0,) * dim,
        alpha=0.0,
        viscosity="none",
        method="incompressible",
        ppe_tol=tol,
    )
    return Model(pa, Domain([0.0] * dim, [L] * dim, [True] * dim), sc), dx


def test_step_leaves_the_density_at_rho0():
    """The projection is exact: after a step, the continuity equation's
    density change over the step (from the divergence of the new velocities
    at the old positions) is the solve's residual: mean below ``ppe_tol``
    and none above PEAK times it, where the velocity given would have
    changed it by 1.5 % in that step."""
    model, dx = _periodic_box()
    pa = model.particles
    x0, m, rho0 = pa.x.copy(), pa.m.copy(), pa.rho.copy()
    dt = 0.3 * dx / 0.1
    before = np.abs(
        dt
        * np.trace(
            ref.velocity_gradient(x0, pa.v, m, rho0, model.scheme.W, dx, [1, 1]), axis1=1, axis2=2
        )
    )
    model.step(dt)
    after = np.abs(
        dt
        * np.trace(
            ref.velocity_gradient(x0, pa.v, m, rho0, model.scheme.W, dx, [1, 1]), axis1=1, axis2=2
        )
    )
    assert before.max() > 0.01
    assert after.mean() <= 1e-5 and after.max() <= PEAK * 1e-5
    assert np.abs(pa.rho / 1000.0 - 1.0).max() <= PEAK * 1e-5
    # the velocity field is projected: its divergent part is gone, the mean flow kept
    assert np.abs(pa.v[:, 0]).max() < 0.01 * 0.1
    assert abs(pa.v.mean(0)).max() < 1e-12


def test_restart_is_bit_identical():
    """A checkpointed state continued gives the uninterrupted run's particles
    (the advanced run starts as ``run()`` does: the initial rates, then the
    measurements due at t = 0, whose schedules clip the steps)."""

    def advance(sim):
        sim.model.rates()
        sim._run_due()
        steps(sim, 12)

    ref_, again = run_and_restart(lambda: _build("dam_break", resolution=8, end_time=0.3), advance)
    assert_same_particles(ref_, again)


def test_3d_and_periodic_runs():
    """The 3D tank and the periodic Taylor-Green vortex take the scheme; the
    vortex's velocity stays divergence-free, its kinetic energy decays."""
    sim = _build("hydrostatic_3d", resolution=6, end_time=0.2)
    sim.run(progress=False)
    assert np.isfinite(sim.particles.p).all() and sim.particles.p.max() > 0
    tg = _build("taylor_green", resolution=16, end_time=0.05)
    ke0 = 0.5 * (tg.particles.m[:, None] * tg.particles.v**2).sum()
    tg.run(progress=False)
    ke = 0.5 * (tg.particles.m[:, None] * tg.particles.v**2).sum()
    assert 0.0 < ke < ke0
    assert tg.stats.max_density_error < 0.01


def test_what_the_scheme_does_not_take_is_refused():
    with pytest.raises(ValueError, match="wall = 'dynamic'"):
        Scheme(dim=2, h=0.1, c0=10.0, wall="dynamic", method="incompressible")
    with pytest.raises(ValueError, match="method"):
        Scheme(dim=2, h=0.1, c0=10.0, method="implicit")
    with pytest.raises(ConfigError, match="scheme"):
        make(CASES["dam_break"][1], {"scheme": "dfsph"})
    with pytest.raises(ConfigError, match="ppe_tol"):
        make(CASES["dam_break"][1], {"scheme": "incompressible", "ppe_tol": 0.0})
    from smoothflow import scene

    table = {
        "dim": 2,
        "dx": 0.05,
        "domain": {"lo": [-0.2, -0.2], "hi": [1.2, 1.2]},
        "method": {"scheme": "incompressible"},
        "fluid": [{"box": {"lo": [0.0, 0.0], "hi": [0.5, 0.5]}}],
        "wall": [{"polyline": {"points": [[0, 1], [0, 0], [1, 0], [1, 1]], "thickness": 0.15}}],
        "refine": [{"box": {"lo": [0.5, -0.2], "hi": [1.2, 0.3]}, "level": 1}],
    }
    with pytest.raises(ValueError, match="variable resolution"):
        scene.build(scene.load(table))


def test_a_solve_that_does_not_converge_stops_with_its_residual():
    model, dx = _periodic_box(tol=1e-14, noise=1.0)
    model.projection.max_iter = 2
    sim = Simulation(model, 1.0)
    with pytest.raises(BlowUp, match="pressure solve") as info:
        sim.step()
    assert "density error" in str(info.value) and "ppe_tol" in str(info.value)
