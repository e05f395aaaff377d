"""Each SPH term against the brute-force NumPy oracle, conservation and
consistency (tier 1). Tolerances are round-off: the core and the oracle
compute the same sums in a different order."""

import numpy as np
import pytest
import reference_sph as ref

from smoothflow._core import physics as core
from smoothflow.domain import Domain
from smoothflow.geometry import lattice
from smoothflow.neighbours import CellList
from smoothflow.particles import FLUID, WALL, Particles
from smoothflow.scheme import Scheme, Workspace

RTOL = 1e-11


def _random_set(dim, n=150, seed=0, walls=0):
    rng = np.random.default_rng(seed)
    dx = 0.1
    L = 1.2
    x = rng.uniform(0, L, (n, dim))
    v = rng.normal(size=(n, dim))
    rho = 1000 * (1 + 0.01 * rng.normal(size=n))
    kind = np.zeros(n, np.int8)
    kind[:walls] = WALL
    return Particles(x=x, v=v, m=1000 * dx**dim, rho=rho, kind=kind), dx, L


def _rates(pa, scheme, domain):
    """The scheme's two passes over ``pa``, with images across the periodic
    axes (the oracle takes the minimum image instead)."""
    nb = CellList(domain, scheme.support)
    nb.build(pa.x, pa.h if "refine" in pa.groups else None, scheme.W.kappa)
    work = Workspace(pa.n, pa.dim)
    scheme.density_rate(pa, nb, domain.period, work)
    scheme.acceleration(pa, nb, domain.period, work)
    return work


def _close(a, b):
    scale = np.abs(b).max()
    assert np.abs(a - b).max() <= RTOL * scale + 1e-300


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("kernel", ["cubic", "wendland_c2"])
def test_stress_formulation_matches_reference(dim, periodic, kernel):
    """Seed eqs. (12), (13), (15), (16) with Monaghan artificial viscosity."""
    pa, dx, L = _random_set(dim, seed=dim)
    domain = Domain([0.0] * dim, [L] * dim, [periodic] * dim)
    mu, alpha, beta, c0 = 0.7, 0.1, 0.2, 20.0
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=c0,
        kernel=kernel,
        viscosity="stress",
        mu=mu,
        alpha=alpha,
        beta=beta,
        diffusion="none",
        wall="dynamic",
        g=(0.0,) * dim,
    )
    x, v, m, rho = pa.x.copy(), pa.v.copy(), pa.m.copy(), pa.rho.copy()
    work = _rates(pa, s, domain)
    per = domain.period[:dim] if periodic else None
    gv = ref.velocity_gradient(x, v, m, rho, s.W, s.h, per)
    _close(work.grad_v, gv)
    _close(work.drho_dt, -rho * np.einsum("iaa->i", gv))
    D = 0.5 * (gv + gv.transpose(0, 2, 1))
    lam = -2 * mu / dim
    sig = lam * np.einsum("iaa->i", D)[:, None, None] * np.eye(dim) + 2 * mu * D
    _close(work.sigma, sig)
    p = 1000 * c0**2 / 7 * ((rho / 1000) ** 7 - 1)
    _close(pa.p, p)
    _close(work.dv_dt, ref.momentum(x, v, m, rho, p, sig, s.W, s.h, alpha, beta, c0, period=per))


def test_morris_viscosity_and_gravity_match_reference():
    pa, dx, L = _random_set(2, seed=5)
    domain = Domain([0.0, 0.0], [L, L], [False, False])
    s = Scheme(
        dim=2,
        h=1.3 * dx,
        c0=15.0,
        viscosity="morris",
        mu=0.3,
        eos="linear",
        diffusion="none",
        wall="dynamic",
        g=(0.0, -9.81),
        kernel="wendland_c2",
        alpha=0.0,
    )
    x, v, m, rho = pa.x.copy(), pa.v.copy(), pa.m.copy(), pa.rho.copy()
    work = _rates(pa, s, domain)
    p = 15.0**2 * (rho - 1000)
    want = ref.momentum(x, v, m, rho, p, None, s.W, s.h, 0, 0, 15.0, mu_morris=0.3) + np.array(
        [0, -9.81]
    )
    _close(work.dv_dt, want)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kind", ["molteni", "fourtakas"])
def test_density_diffusion_matches_reference(kind, dim):
    """delta-SPH terms over fluid-fluid pairs (Molteni & Colagrossi 2009;
    Fourtakas et al. 2019 with the first-order hydrostatic density)."""
    pa, dx, L = _random_set(dim, seed=7, walls=20)
    domain = Domain([0.0] * dim, [L] * dim, [False] * dim)
    g = (0.0, -9.81) + (0.0,) * (dim - 2)
    c0, delta = 30.0, 0.1
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=c0,
        viscosity="none",
        diffusion=kind,
        delta=delta,
        wall="dynamic",
        g=g,
        kernel="wendland_c2",
        alpha=0.0,
    )
    base = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=c0,
        viscosity="none",
        diffusion="none",
        wall="dynamic",
        g=g,
        kernel="wendland_c2",
        alpha=0.0,
    )
    x, rho = pa.x.copy(), pa.rho.copy()
    d_with = _rates(Particles(**{k: a.copy() for k, a in pa.arrays().items()}), s, domain).drho_dt
    d_without = _rates(pa, base, domain).drho_dt
    dxij, r, _, dW = ref.pairs(x, s.W, s.h)
    fluid = pa.kind == FLUID
    both = fluid[:, None] & fluid[None, :]
    drho = rho[None, :] - rho[:, None]  # rho_j - rho_i
    if kind == "fourtakas":
        drho = drho - 1000 * (-(dxij @ np.array(g))) / c0**2  # rho0 g . x_ji / c0^2
    eta2 = 0.01 * s.h**2
    psi_dW = 2 * drho * (-(dxij * dW).sum(-1)) / (r**2 + eta2)
    D = delta * s.h * c0 * np.where(both, psi_dW * (pa.m / rho)[None, :], 0).sum(1)
    _close(d_with - d_without, D)


@pytest.mark.parametrize("dim", [2, 3])
def test_two_phases_match_reference(dim):
    """Two phases (rho0 1000 and 10, c0 20 and 30 m/s, mu 0.5 and 0.05):
    each phase's EOS; continuity over neighbour volumes with density
    diffusion between particles of the same phase only; the momentum form
    of Hu & Adams (2006), -(V_i^2 + V_j^2) / m_i p~_ij grad W with p~_ij =
    (rho_j p_i + rho_i p_j) / (rho_i + rho_j) + p_b, the Morris term with
    the same factor and the harmonic mean of the viscosities, and Monaghan's
    viscosity; and the total momentum of the pair forces is conserved."""
    from smoothflow.phases import Phase

    pa, dx, L = _random_set(dim, seed=21 + dim)
    light = np.random.default_rng(dim).random(pa.n) < 0.5
    pa.add_group("phases", phase=light.astype(np.int8))
    pa.rho[light] /= 100.0
    pa.m[light] /= 100.0
    domain = Domain([0.0] * dim, [L] * dim, [False] * dim)
    alpha, delta, pb = 0.1, 0.1, 50.0
    phases = (Phase("heavy", 1000.0, 20.0, 7.0, 0.5), Phase("light", 10.0, 30.0, 1.4, 0.05))
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=30.0,
        kernel="wendland_c2",
        viscosity="morris",
        alpha=alpha,
        diffusion="molteni",
        delta=delta,
        g=(0.0,) * dim,
        phases=phases,
        p_background=pb,
    )
    x, v, m, rho = pa.x.copy(), pa.v.copy(), pa.m.copy(), pa.rho.copy()
    work = _rates(pa, s, domain)
    rho0, c0, gamma, mu = (
        np.array([getattr(ph, k) for ph in phases])[light * 1]
        for k in ("rho0", "c0", "gamma", "mu")
    )
    p = rho0 * c0**2 / gamma * ((rho / rho0) ** gamma - 1)
    _close(pa.p, p)
    gv = ref.velocity_gradient(x, v, m, rho, s.W, s.h)
    dxij, r, _, dW = ref.pairs(x, s.W, s.h)
    same = light[:, None] == light[None, :]
    eta2 = 0.01 * s.h**2
    psi_dW = 2 * (rho[None, :] - rho[:, None]) * (-(dxij * dW).sum(-1)) / (r**2 + eta2)
    D = delta * s.h * c0 * np.where(same, psi_dW * (m / rho)[None, :], 0).sum(1)
    _close(work.drho_dt, -rho * np.einsum("iaa->i", gv) + D)
    V = m / rho
    K = (V[:, None] ** 2 + V[None, :] ** 2) / m[:, None]
    pt = (rho[None, :] * p[:, None] + rho[:, None] * p[None, :]) / (rho[:, None] + rho[None, :])
    want = -np.einsum("ij,ijd->id", K * (pt + pb), dW)
    mu_ij = 2 * mu[:, None] * mu[None, :] / (mu[:, None] + mu[None, :])
    xdW = (dxij * dW).sum(-1)
    vij = v[:, None, :] - v[None, :, :]
    want += np.einsum("ij,ijd->id", K * mu_ij * xdW / (r**2 + eta2), vij)
    want += ref.momentum(x, v, m, rho, 0 * p, None, s.W, s.h, alpha, 0.0, 30.0)
    _close(work.dv_dt, want)
    total = (m[:, None] * work.dv_dt).sum(0)
    assert np.abs(total).max() <= 1e-10 * np.abs(m[:, None] * work.dv_dt).sum(0).max()


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("viscosity", ["stress", "morris"])
def test_variable_resolution_matches_reference(dim, periodic, viscosity):
    """Particles of two refinement levels (h and h/2, masses in the ratio
    2^dim): every pair term at h_ij = (h_i + h_j)/2, with density
    diffusion and Monaghan viscosity, against the oracle at h_ij."""
    pa, dx, L = _random_set(dim, seed=11 + dim)
    rng = np.random.default_rng(dim)
    level = rng.integers(0, 2, pa.n)
    h0 = 1.3 * dx
    pa.add_group("refine", h=h0 / 2.0**level, level=level)
    pa.m /= 2.0 ** (dim * level)
    domain = Domain([0.0] * dim, [L] * dim, [periodic] * dim)
    mu, alpha, beta, c0, delta = 0.7, 0.1, 0.2, 20.0, 0.1
    s = Scheme(
        dim=dim,
        h=h0,
        c0=c0,
        kernel="wendland_c2",
        viscosity=viscosity,
        mu=mu,
        alpha=alpha,
        beta=beta,
        diffusion="molteni",
        delta=delta,
        wall="dynamic",
        g=(0.0,) * dim,
    )
    x, v, m, rho, h = pa.x.copy(), pa.v.copy(), pa.m.copy(), pa.rho.copy(), pa.h.copy()
    work = _rates(pa, s, domain)
    per = domain.period[:dim] if periodic else None
    gv = ref.velocity_gradient(x, v, m, rho, s.W, h, per)
    _close(work.grad_v, gv)
    dxij, r, _, dW = ref.pairs(x, s.W, h, per)
    hij = ref.pair_h(h)
    psi_dW = 2 * (rho[None, :] - rho[:, None]) * (-(dxij * dW).sum(-1)) / (r**2 + 0.01 * hij**2)
    D = delta * c0 * (hij * psi_dW * (m / rho)[None, :]).sum(1)
    _close(work.drho_dt, -rho * np.einsum("iaa->i", gv) + D)
    p = 1000 * c0**2 / 7 * ((rho / 1000) ** 7 - 1)
    if viscosity == "stress":
        D = 0.5 * (gv + gv.transpose(0, 2, 1))
        sig = -2 * mu / dim * np.einsum("iaa->i", D)[:, None, None] * np.eye(dim) + 2 * mu * D
        want = ref.momentum(x, v, m, rho, p, sig, s.W, h, alpha, beta, c0, period=per)
    else:
        want = ref.momentum(
            x, v, m, rho, p, None, s.W, h, alpha, beta, c0, mu_morris=mu, period=per
        )
    _close(work.dv_dt, want)
    # Newton's third law across levels: the pair forces sum to zero
    total = (m[:, None] * work.dv_dt).sum(0)
    assert np.abs(total).max() < 1e-12 * (m[:, None] * np.abs(work.dv_dt)).sum(0).max()


def test_adami_wall_pressure_and_ghost_velocity():
    """Adami et al. (2012) eq. (27) and the no-slip ghost velocity, by brute force."""
    dx = 0.1
    fluid = lattice([0, 0], [1, 0.6], dx)
    wall = lattice([-0.3, -0.3], [1.3, 0.0], dx)
    rng = np.random.default_rng(2)
    n_f = len(fluid)
    x = np.concatenate([fluid + 0.01 * rng.normal(size=fluid.shape), wall])
    kind = np.r_[np.zeros(n_f, np.int8), np.ones(len(wall), np.int8)]
    v = np.zeros_like(x)
    v[:n_f] = rng.normal(size=(n_f, 2))
    v[n_f:, 0] = 0.5  # a wall sliding along x
    rho = np.r_[1000 * (1 + 0.005 * rng.normal(size=n_f)), np.full(len(wall), 1000.0)]
    pa = Particles(x=x, v=v, m=1000 * dx**2, rho=rho, kind=kind)
    g = (0.0, -9.81)
    s = Scheme(
        dim=2,
        h=1.3 * dx,
        c0=20.0,
        viscosity="stress",
        mu=1e-3,
        diffusion="none",
        wall="adami",
        g=g,
        kernel="wendland_c2",
        alpha=0.0,
    )
    domain = Domain([-0.3, -0.3], [1.3, 0.6], [False, False])
    work = _rates(pa, s, domain)
    p_f = 1000 * 400 / 7 * ((rho[:n_f] / 1000) ** 7 - 1)
    dxij, r, w, _ = ref.pairs(x, s.W, s.h)
    wf = w[n_f:, :n_f]
    sw = wf.sum(1)
    has = sw > 0
    pw = (
        wf @ p_f + np.einsum("wf,wf->w", wf * rho[None, :n_f], dxij[n_f:, :n_f] @ np.array(g))
    ) / np.where(has, sw, 1)
    pw = np.where(has, pw, 0.0)
    _close(pa.p[n_f:], pw)
    ut = (wf @ v[:n_f]) / np.where(has, sw, 1)[:, None]
    ghost = np.where(has[:, None], 2 * v[n_f:] - ut, v[n_f:])
    _close(work.v_visc[n_f:], ghost)
    assert np.all(work.dv_dt[n_f:] == 0) and np.all(work.drho_dt[n_f:] == 0)
    # fluid accelerations: stress form among fluid, Morris traction from the walls
    p_all = np.r_[p_f, pw]
    rho_all = pa.rho.copy()  # wall densities from the inverse EOS of p_w
    v_visc = np.where((kind == WALL)[:, None], work.v_visc, v)
    gv = ref.velocity_gradient(x, v_visc, pa.m, rho_all, s.W, s.h)
    D = 0.5 * (gv + gv.transpose(0, 2, 1))
    sig = -s.mu * np.einsum("iaa->i", D)[:, None, None] * np.eye(2) + 2 * s.mu * D
    want = ref.momentum(
        x,
        v,
        pa.m,
        rho_all,
        p_all,
        sig,
        s.W,
        s.h,
        0,
        0,
        20.0,
        mu_morris=s.mu,
        wall=kind == WALL,
        v_wall=work.v_visc,
    ) + np.where((kind == WALL)[:, None], 0, g)
    _close(work.dv_dt, want)
    assert has.sum() > len(wall) // 2


def test_fluid_neighbours_first_is_a_stable_partition():
    """Each wall particle's row keeps its neighbours, the fluid ones first
    and each part in its old order, and counts them; fluid rows stay as
    they are."""
    rng = np.random.default_rng(5)
    n = 60
    kind = np.where(rng.random(n) < 0.5, FLUID, WALL).astype(np.int8)
    start = np.r_[0, np.cumsum(rng.integers(0, 12, n))].astype(np.int64)
    nbr = rng.integers(0, n, start[-1]).astype(np.int32)
    before = nbr.copy()
    count = np.full(n, -1, np.int32)
    core.fluid_neighbours_first(kind, start, nbr, count)
    for i in range(n):
        row, old = nbr[start[i] : start[i + 1]], before[start[i] : start[i + 1]]
        if kind[i] == FLUID:
            assert count[i] == 0 and np.array_equal(row, old)
        else:
            fluid = old[kind[old] == FLUID]
            assert count[i] == len(fluid)
            assert np.array_equal(row, np.r_[fluid, old[kind[old] != FLUID]])
    assert (count[kind == WALL] > 0).any()


def test_pair_forces_conserve_linear_momentum():
    """Periodic box, no walls, no body force: sum_i m_i dv_i/dt = 0 to
    round-off (symmetric pressure, stress and viscosity terms)."""
    for visc in ("stress", "morris"):
        pa, dx, L = _random_set(2, n=300, seed=11)
        domain = Domain([0.0, 0.0], [L, L], [True, True])
        s = Scheme(
            dim=2,
            h=1.3 * dx,
            c0=20.0,
            viscosity=visc,
            mu=0.5,
            alpha=0.1,
            beta=0.1,
            diffusion="molteni",
            wall="dynamic",
            g=(0.0, 0.0),
            kernel="wendland_c2",
        )
        work = _rates(pa, s, domain)
        total = (pa.m[:, None] * work.dv_dt).sum(0)
        scale = np.abs(pa.m[:, None] * work.dv_dt).sum()
        assert np.abs(total).max() < 1e-13 * scale


@pytest.mark.parametrize("dim", [2, 3])
def test_velocity_gradient_exact_for_linear_field(dim):
    """<grad u> of u = A x is A in the lattice interior (first-order
    consistency of the antisymmetric form on a symmetric stencil)."""
    dx = 0.1
    L = 1.2
    x = lattice([0.0] * dim, [L] * dim, dx)
    rng = np.random.default_rng(dim)
    A = rng.normal(size=(dim, dim))
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=10.0,
        viscosity="stress",
        diffusion="none",
        wall="dynamic",
        g=(0.0,) * dim,
        kernel="quintic",
        alpha=0.0,
    )
    pa = Particles(x=x, v=x @ A.T, m=1000 * dx**dim, rho=1000.0, kind=FLUID)
    work = _rates(pa, s, Domain([0.0] * dim, [L] * dim, [False] * dim))
    interior = np.all((x > s.support) & (x < L - s.support), axis=1)
    assert interior.sum() > 10
    # the lattice sum of x (x) grad W is I up to the kernel's lattice error (< 1e-3 for the quintic)
    assert np.abs(work.grad_v[interior] - A).max() < 1e-3 * np.abs(A).max()
    spread = work.grad_v[interior] - work.grad_v[interior][0]
    assert np.abs(spread).max() < 1e-12 * np.abs(A).max()


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("visc", ["stress", "morris"])
def test_passes_with_walls_match_reference(dim, visc):
    """The fused passes of each dimension with Adami walls, periodic x,
    artificial viscosity and either viscous term: the velocity gradient of
    fluid rows (walls seen with their ghost velocities) and the
    accelerations against the oracle."""
    pa, dx, L = _random_set(dim, n=200, seed=13, walls=40)
    period = [L] + [0.0] * (dim - 1)
    domain = Domain([0.0] * dim, [L] * dim, [True] + [False] * (dim - 1))
    g = (0.0, -9.81) + (0.0,) * (dim - 2)
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=20.0,
        viscosity=visc,
        mu=0.4,
        alpha=0.1,
        beta=0.1,
        diffusion="none",
        wall="adami",
        g=g,
        kernel="wendland_c2",
    )
    work = _rates(pa, s, domain)
    fluid, wall = pa.kind == FLUID, pa.kind == WALL
    seen = np.where(wall[:, None], work.v_visc, pa.v)
    want = ref.velocity_gradient(pa.x, seen, pa.m, pa.rho, s.W, s.h, period)
    _close(work.grad_v[fluid], want[fluid])
    want = ref.momentum(
        pa.x,
        pa.v,
        pa.m,
        pa.rho,
        pa.p,
        work.sigma if visc == "stress" else None,
        s.W,
        s.h,
        s.alpha,
        s.beta,
        s.c0,
        mu_morris=s.mu,
        period=period,
        wall=wall,
        v_wall=work.v_visc,
    )
    want[fluid] += np.array(g)
    _close(work.dv_dt, want)


def test_pressure_balances_the_body_force_only_along_walled_axes():
    """A force along a periodic axis (a channel's drive) is not balanced by
    pressure: the wall pressure and Fourtakas' correction see only the
    components along non-periodic axes; momentum keeps the whole force."""
    from smoothflow.scheme import Scheme

    sc = Scheme(dim=2, h=0.01, c0=10.0, g=(1.0, -9.81), kernel="wendland_c2", alpha=0.0)
    np.testing.assert_array_equal(sc.hydrostatic_g(np.array([0.5, 0.0, 0.0])), [0.0, -9.81, 0.0])
    np.testing.assert_array_equal(sc.hydrostatic_g(np.zeros(3)), [1.0, -9.81, 0.0])
    np.testing.assert_array_equal(sc.g3, [1.0, -9.81, 0.0])


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_normals_point_into_the_tank(dim):
    """wall_normals on the walls of a tank, against the colour gradient by
    brute force; on the faces away from corners and edges the normal is the
    face's own to round-off (the wall lattice is symmetric along a face),
    in a corner it points into the tank."""
    from smoothflow.geometry import tank_walls

    dx = 0.1
    size = [1.2, 1.0, 0.8][:dim]
    xw = tank_walls(size, 0.8, dx, 3)
    n = len(xw)
    pa = Particles(x=xw, m=1000 * dx**dim, rho=1000.0, kind=np.ones(n, np.int8))
    g = (0.0, -9.81, 0.0)[:dim]
    s = Scheme(dim=dim, h=1.3 * dx, c0=20.0, kernel="wendland_c2", wall_av="mirror", g=g)
    lo, hi = xw.min(0) - dx, xw.max(0) + dx
    domain = Domain(lo, hi, [False] * dim)
    work = _rates(pa, s, domain)
    _, r, _, dW = ref.pairs(xw, s.W, s.h)
    col = -np.einsum("j,ijd->id", pa.m / pa.rho, dW)
    size_of = np.linalg.norm(col, axis=1)
    scale = np.einsum("j,ij->i", pa.m / pa.rho, np.linalg.norm(dW, axis=-1))
    has = size_of > 0.05 * scale
    own = np.where(has[:, None], col / np.where(has, size_of, 1.0)[:, None], 0.0)
    np.testing.assert_allclose(work.n_wall[has], own[has], atol=1e-12)
    # the others: the normal of the nearest wall neighbour that has one
    within = (r < s.support) & (r > 0) & has[None, :]
    for i in np.flatnonzero(~has):
        k = np.flatnonzero(within[i])
        nearest = k[np.isclose(r[i, k], r[i, k].min(), rtol=1e-12)] if len(k) else []
        wants = [own[j] for j in nearest] if len(k) else [np.zeros(dim)]
        assert any(np.allclose(work.n_wall[i], w, rtol=0, atol=1e-12) for w in wants)
    assert (~has).sum() > 3 and np.all(np.abs(work.n_wall).sum(1) > 0)
    # the floor's first row, away from the sides by more than the support
    side = [d for d in range(dim) if d != 1]
    far = np.all(
        (xw[:, side] > s.support) & (xw[:, side] < np.array(size)[side] - s.support), axis=1
    )
    floor = far & np.isclose(xw[:, 1], -0.5 * dx)
    up = np.eye(dim)[1]
    assert floor.sum() > 3
    np.testing.assert_allclose(
        work.n_wall[floor], np.broadcast_to(up, (floor.sum(), dim)), atol=1e-12
    )
    # the corner particle nearest the tank's origin points into the tank
    corner = np.argmin(np.linalg.norm(xw, axis=1))
    assert np.all(work.n_wall[corner] > 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_mirror_wall_viscosity_matches_reference(dim):
    """Monaghan's viscosity against walls with the mirror of the fluid
    particle (u_ij = 2 ((u_i - u_j) . n_j) n_j), brute force."""
    pa, dx, L = _random_set(dim, seed=13, walls=40)
    domain = Domain([0.0] * dim, [L] * dim, [False] * dim)
    alpha, beta, c0 = 0.3, 0.2, 25.0
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=c0,
        viscosity="none",
        alpha=alpha,
        beta=beta,
        diffusion="none",
        wall="dynamic",
        wall_av="mirror",
        g=(0.0,) * dim,
        kernel="wendland_c2",
    )
    x, v, m, rho = pa.x.copy(), pa.v.copy(), pa.m.copy(), pa.rho.copy()
    work = _rates(pa, s, domain)
    wall = pa.kind == WALL
    assert np.count_nonzero(np.abs(work.n_wall[wall]).sum(1)) > 20
    p = 1000 * c0**2 / 7 * ((rho / 1000) ** 7 - 1)
    want = ref.momentum(
        x, v, m, rho, p, None, s.W, s.h, alpha, beta, c0, wall=wall, n_wall=work.n_wall
    )
    _close(work.dv_dt, want)


@pytest.mark.parametrize("wall_av", ["wall_velocity", "mirror"])
def test_wall_viscosity_along_and_towards_a_wall(wall_av):
    """One fluid particle over a flat wall, at rest density (no pressure):
    sliding along the wall, the artificial viscosity brakes it with the wall's
    velocity and leaves it alone with the mirror (no wall friction); moving
    towards the wall, both push it back."""
    from smoothflow.geometry import lattice

    dx = 0.1
    xw = lattice([-1.0, -0.3], [1.0, 0.0], dx)
    x = np.r_[[[0.03, 0.07]], xw]
    kind = np.r_[[FLUID], np.ones(len(xw), np.int8)]
    s = Scheme(
        dim=2,
        h=1.3 * dx,
        c0=20.0,
        eos="linear",
        viscosity="none",
        alpha=0.1,
        diffusion="none",
        wall="dynamic",
        wall_av=wall_av,
        g=(0.0, 0.0),
        kernel="wendland_c2",
    )
    domain = Domain([-1.1, -0.4], [1.1, 0.4], [False, False])
    acc = {}
    for name, u in (("along", [1.0, 0.0]), ("towards", [0.0, -1.0])):
        v = np.zeros_like(x)
        v[0] = u
        pa = Particles(x=x, v=v, m=1000 * dx**2, rho=1000.0, kind=kind)
        acc[name] = _rates(pa, s, domain).dv_dt[0]
    assert acc["towards"][1] > 1.0  # pushed back out of the wall
    if wall_av == "mirror":
        assert np.all(np.abs(acc["along"]) < 1e-12 * np.abs(acc["towards"]).max())
    else:
        assert acc["along"][0] < -0.1  # braked: the wall friction


@pytest.mark.parametrize("wall_av", ["auto", "wall_velocity"])
def test_free_slip_plug_flow_feels_no_wall(wall_av):
    """A channel with free-slip walls driven by a body force F accelerates
    as a plug, u = F t everywhere (no wall shear: an exact solution of the
    Navier-Stokes equations). With the artificial viscosity against the
    mirror image (``auto`` for free slip) the SPH plug keeps it to 1e-7
    (round-off over 64 steps); with the wall's velocity in it (a friction of
    viscosity alpha h c0 / 8, here 20 times the fluid's) the rows next to the
    walls lag by more than 1 %."""
    from smoothflow.cases import CASES
    from smoothflow.params import make

    module, cls = CASES["channel"]
    p = make(
        cls,
        dict(
            slip="free_slip",
            wall_av=wall_av,
            alpha=0.5,
            mu=1e-4,
            resolution=10,
            length=8,
            end_time=0.2,
            output_interval=0.0,
            sample_times="0.2",
        ),
    )
    sim = module.build(p)
    sim.run()
    pa = sim.particles
    u = pa.v[pa.fluid, 0] / (p.F * sim.t)
    near_wall = np.minimum(pa.x[pa.fluid, 1], p.L - pa.x[pa.fluid, 1]) < 0.1 * p.L
    if wall_av == "auto":
        assert np.abs(u - 1).max() < 1e-7
    else:
        assert u[near_wall].mean() < 0.99


@pytest.mark.parametrize("dim", [2, 3])
def test_tension_bulk_matches_reference(dim):
    """``tension = bulk`` against the oracle: the kernel sums of the fluid
    particles, their pressures clipped at 0 where the sum is under
    SURFACE_W_SUM, and the accelerations with fluid-wall pairs seeing
    max(p, 0) (random set, dynamic walls, densities 1000 +- 1 %: pressures
    of both signs, masses that put kernel sums on both sides of the
    threshold)."""
    from smoothflow.scheme import SURFACE_W_SUM

    pa, dx, L = _random_set(dim, seed=5, walls=40)
    domain = Domain([0.0] * dim, [L] * dim, [False] * dim)
    c0 = 25.0
    s = Scheme(
        dim=dim,
        h=1.3 * dx,
        c0=c0,
        viscosity="none",
        alpha=0.0,
        diffusion="none",
        wall="dynamic",
        tension="bulk",
        g=(0.0,) * dim,
        kernel="wendland_c2",
    )
    # masses that put half the kernel sums under the threshold
    rest = np.full(pa.n, s.rho0)  # the sums take the rest volumes m / rho0
    pa.m *= SURFACE_W_SUM / np.median(ref.kernel_sum(pa.x, pa.m, rest, s.W, s.h))
    x, m, rho = pa.x.copy(), pa.m.copy(), pa.rho.copy()
    work = _rates(pa, s, domain)
    fluid, wall = pa.kind == FLUID, pa.kind == WALL
    w_sum = ref.kernel_sum(x, m, rest, s.W, s.h)
    _close(work.w_sum[fluid], w_sum[fluid])
    p = 1000 * c0**2 / 7 * ((rho / 1000) ** 7 - 1)
    surface = fluid & (w_sum < SURFACE_W_SUM)
    assert (
        5 < np.count_nonzero(surface & (p < 0)) and np.count_nonzero(~surface & fluid & (p < 0)) > 5
    )
    p = np.where(surface, np.maximum(p, 0.0), p)
    _close(pa.p, p)
    want = ref.momentum(x, pa.v, m, rho, p, None, s.W, s.h, 0, 0, c0, wall=wall, wall_tension=False)
    _close(work.dv_dt, want)


def test_a_wall_pushes_but_does_not_pull_with_tension_bulk():
    """One fluid particle over a flat wall, expanded (rho 0.99 rho0, so p < 0)
    and at rest: with tension everywhere the wall pulls it in (the suction
    of a particle leaving a wall); with ``tension = bulk`` it feels nothing,
    and compressed (p > 0) the same push either way."""
    dx = 0.1
    xw = lattice([-1.0, -0.3], [1.0, 0.0], dx)
    x = np.r_[[[0.03, 0.07]], xw]
    kind = np.r_[[FLUID], np.ones(len(xw), np.int8)]
    domain = Domain([-1.1, -0.4], [1.1, 0.4], [False, False])
    acc = {}
    for tension in ("full", "bulk"):
        s = Scheme(
            dim=2,
            h=1.3 * dx,
            c0=20.0,
            viscosity="none",
            alpha=0.0,
            diffusion="none",
            wall="dynamic",
            tension=tension,
            g=(0.0, 0.0),
            kernel="wendland_c2",
        )
        for rho in (990.0, 1010.0):
            pa = Particles(x=x, v=np.zeros_like(x), m=1000 * dx**2, rho=1000.0, kind=kind)
            pa.rho[0] = rho
            acc[tension, rho] = _rates(pa, s, domain).dv_dt[0]
    assert acc["full", 990.0][1] < -1.0  # pulled into the wall
    assert np.all(acc["bulk", 990.0] == 0.0)
    assert acc["full", 1010.0][1] > 1.0
    assert np.array_equal(acc["full", 1010.0], acc["bulk", 1010.0])


def test_density_error_judges_expansion_in_the_bulk_only_with_tension_bulk():
    """The guard's density error: compression everywhere; expansion only
    where the kernel sum is that of the bulk with ``tension = bulk`` (the
    free-surface particles carry no pressure), everywhere with ``full``;
    the core's extremes and the scheme's rule agree."""
    from smoothflow._core.update import fluid_extremes

    rho = np.array([900.0, 900.0, 1050.0, 1050.0, 980.0])
    w_sum = np.array([0.5, 1.0, 0.5, 1.0, 0.9])
    fluid = np.ones(5, np.bool_)
    zeros = np.zeros((5, 2))
    want = {"full": [0.1, 0.1, 0.05, 0.05, 0.02], "bulk": [0.0, 0.1, 0.05, 0.05, 0.02]}
    for tension, e in want.items():
        s = Scheme(dim=2, h=0.1, c0=10.0, tension=tension)
        np.testing.assert_allclose(s.density_error(rho, w_sum), e, rtol=1e-12)
        rows = np.zeros((5, 4))
        err = fluid_extremes(
            zeros,
            zeros,
            zeros,
            np.ones(5),
            rho,
            fluid,
            1000.0,
            w_sum,
            s.expansion_w_sum,
            np.full(2, -1.0),
            np.full(2, 1.0),
            rows,
        )[2]
        np.testing.assert_allclose(rows[:, 2], e, rtol=1e-12)
        assert err == pytest.approx(max(e))
