"""Variable resolution: refined lattices, graded smoothing lengths, the
relaxation of level interfaces and refined scenes (tier 1)."""

import math

import numpy as np
import pytest
import reference_sph as ref
from restart import assert_same_particles, run_and_restart, steps

from smoothflow import preflight, render, scene
from smoothflow.checkpoint import read
from smoothflow.domain import Domain
from smoothflow.geometry import lattice, refine
from smoothflow.kernels import Kernel
from smoothflow.particles import FLUID, Particles
from smoothflow.refinement import (
    Zone,
    adapt,
    at_surface,
    graded_h,
    merge,
    merge_pairs,
    relax,
    split,
    vorticity,
)
from smoothflow.scene import Shape
from smoothflow.scheme import Scheme

TANK = """
name = "refined tank"
dim = 2
dx = 0.05
[domain]
lo = [-0.15, -0.15]
hi = [1.15, 0.8]
[run]
end_time = 0.05
output_interval = 0.05
[[fluid]]
box = { lo = [0.0, 0.0], hi = [1.0, 0.5] }
[[wall]]
polyline = { points = [[0.0, 0.8], [0.0, 0.0], [1.0, 0.0], [1.0, 0.8]], thickness = 0.15 }
[[refine]]
box = { lo = [0.3, 0.1], hi = [0.7, 0.3] }
level = 1
"""


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("level", [1, 2])
def test_refined_cells_tile_their_parents(dim, level):
    """Each refined point becomes the 2^(dim L) centres of its sub-cells:
    their mean is the parent, and they sit on the lattice of spacing
    dx / 2^L that fills the parent's cell."""
    dx = 0.1
    x = lattice([0.0] * dim, [0.4] * dim, dx)
    lev = np.where(x[:, 0] > 0.2, level, 0)
    y, parent = refine(x, dx, lev)
    k = 2**level
    assert len(y) == (lev == 0).sum() + (lev > 0).sum() * k**dim
    for i in np.nonzero(lev)[0][:3]:
        kids = y[parent == i]
        np.testing.assert_allclose(kids.mean(0), x[i], atol=1e-15)
        want = lattice(x[i] - 0.5 * dx, x[i] + 0.5 * dx, dx / k)
        np.testing.assert_allclose(np.sort(kids, axis=0), np.sort(want, axis=0), atol=1e-15)
    np.testing.assert_array_equal(y[lev[parent] == 0], x[lev == 0])


def test_graded_smoothing_lengths_change_at_most_by_the_slope():
    """h* >= the level's h, |h*_i - h*_j| <= slope |x_ij| for every pair,
    the coarse particles keep theirs, and the fine ones follow the ramp
    h_c - slope d (d from the nearest coarse particle) down to their own h."""
    dx, slope = 0.05, 0.2
    x = lattice([0, 0], [2, 1], dx)
    lev = (x[:, 0] > 1.0).astype(int)
    x, parent = refine(x, dx, lev)
    lev = lev[parent]
    h0 = dx / 2.0**lev
    h = graded_h(x, h0, Domain([0, 0], [2, 1], [False, False]), slope)
    assert np.all(h >= h0)
    r = np.linalg.norm(x[:, None] - x[None], axis=-1)
    assert np.all(np.abs(h[:, None] - h[None]) <= slope * r + 1e-15)
    np.testing.assert_array_equal(h[lev == 0], h0[lev == 0])
    d = r[:, lev == 0].min(1)  # to the nearest coarse particle
    ramp = dx - slope * d
    np.testing.assert_allclose(h[lev == 1], np.maximum(ramp, h0)[lev == 1], rtol=1e-14)
    assert np.any(ramp[lev == 1] > h0[lev == 1]) and np.any(ramp[lev == 1] < h0[lev == 1])


def test_relaxation_removes_the_kernel_gradient_error_at_a_level_interface():
    """A band of level 1 across a periodic box (no surface, no walls): the
    zeroth moment E_i = sum_j V_j grad W_ij, 0 on a uniform lattice, is
    O(1/dx) at the interfaces of the refined lattice; relaxation brings its
    largest value down at least tenfold, and particles far from the band
    do not move."""
    dx, L = 0.05, 1.5
    x = lattice([0, 0], [L, L], dx)
    lev = ((x[:, 1] > 0.5) & (x[:, 1] < 1.0)).astype(int)
    x, parent = refine(x, dx, lev)
    lev = lev[parent]
    dxi = dx / 2.0**lev
    V = dxi**2
    domain = Domain([0, 0], [L, L], [True, True])
    h = graded_h(x, dxi, domain, 0.1)
    W = Kernel("quintic", 2)
    scheme = Scheme(dim=2, h=dx, c0=10.0, kernel="quintic", dx=dx)

    def error(y):
        _, _, _, dW = ref.pairs(y, W, h, period=[L, L])
        return np.linalg.norm(np.einsum("j,ijd->id", V, dW), axis=1)

    before = error(x)
    y = relax(x, h, V, np.full(len(x), FLUID), domain, scheme)
    after = error(y)
    assert before.max() * dx > 0.01  # the error the relaxation is for
    assert after.max() < 0.1 * before.max()
    far = np.abs(x[:, 1] - 0.75) > 0.25 + 4 * 3 * dx  # beyond two supports of the band
    np.testing.assert_array_equal(y[far], x[far])


def test_refined_scene_particles_and_their_outputs(tmp_path):
    """A refined zone: level-1 particles have a quarter of the mass, the
    fluid mass is the unrefined scene's to round-off (sub-cells tile their
    parents), h and level reach the snapshots, a checkpoint keeps them,
    and a render by level draws the fine particles at half the size."""
    sim = scene.build(scene.load(TANK), out=tmp_path)
    pa = sim.particles
    plain = scene.build(scene.load(TANK.split("[[refine]]")[0]))
    f, fp = pa.fluid, plain.particles.fluid
    assert set(np.unique(pa.level[f])) == {0, 1}
    np.testing.assert_allclose(pa.m[pa.level == 1], 1000 * 0.025**2)
    assert pa.m[f].sum() == pytest.approx(plain.particles.m[fp].sum(), rel=1e-12)
    assert f.sum() == fp.sum() + 3 * (pa.level[f] == 1).sum() // 4
    assert np.all(pa.h >= sim.scheme.h / 2) and np.all(pa.h <= sim.scheme.h)
    sim.run()
    import h5py

    with h5py.File(sorted((tmp_path / "h5").glob("*.h5"))[-1]) as snap:
        names = set(snap.keys()) | set(snap.get("particles", {}).keys())
    assert {"h", "level"} <= names
    saved = read(sorted((tmp_path / "checkpoints").glob("*.h5"))[-1])[0]["particles"]
    np.testing.assert_array_equal(np.sort(saved["h"]), np.sort(sim.particles.h))
    frame = render.load_frames(render.snapshots(tmp_path), "level")[0][-1]
    assert set(np.unique(frame.values)) == {0, 1}
    np.testing.assert_array_equal(frame.fluid_scale, 0.5**frame.values)


def test_a_zone_narrower_than_its_graded_transition_is_warned_about():
    """The test tank's zone (8 x 4 coarse spacings) is narrower than twice
    the transition (10 dx): no level-1 particle reaches h / 2, and the
    pre-run checks say so; a zone 43 spacings wide in a 3 m tank does
    not warn."""
    narrow = preflight.warnings(scene.build(scene.load(TANK)))
    assert any("refinement level 1" in w and "make the zone larger" in w for w in narrow)
    wide = TANK.replace("hi = [1.15, 0.8]", "hi = [3.15, 0.8]").replace(
        "box = { lo = [0.0, 0.0], hi = [1.0, 0.5] }", "box = { lo = [0.0, 0.0], hi = [3.0, 0.5] }"
    )
    wide = wide.replace("[1.0, 0.8], [1.0, 0.0]", "[3.0, 0.8], [3.0, 0.0]").replace(
        "box = { lo = [0.3, 0.1], hi = [0.7, 0.3] }",
        "box = { lo = [-0.15, -0.15], hi = [2.0, 0.8] }",
    )
    sim = scene.build(scene.load(wide))
    pa = sim.particles
    assert np.any(pa.level[pa.fluid] == 0)
    assert np.isclose(pa.h[pa.fluid].min(), sim.scheme.h / 2)
    assert not any("refinement level" in w for w in preflight.warnings(sim))


def test_refine_zone_errors_name_the_key():
    bad = TANK.replace("level = 1", "level = 4").replace("[[refine]]", "[[refine]]\nspeed = 1")
    with pytest.raises(Exception) as exc:
        scene.load(bad)
    text = str(exc.value)
    assert "refine[0].level" in text and "1 to 3" in text and "speed" in text


def _disordered(dim, dx=0.1, seed=0):
    """Fluid particles on a jittered lattice with random velocities, densities,
    temperatures and levels 0 and 1."""
    rng = np.random.default_rng(seed)
    x = lattice([0.0] * dim, [0.6] * dim, dx)
    level = rng.integers(0, 2, len(x))
    x, parent = refine(x, dx, level)
    level = level[parent].astype(float)
    x += rng.uniform(-0.1, 0.1, x.shape) * (dx / 2**level)[:, None]
    return Particles(
        x=x,
        v=rng.normal(size=x.shape),
        m=1000 * (dx / 2**level) ** dim,
        rho=rng.uniform(990, 1010, len(x)),
        kind=FLUID,
        T=rng.uniform(280, 320, len(x)),
        k=0.6,
        h=1.3 * dx / 2**level,
        level=level,
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_a_split_conserves_mass_and_momentum_exactly_and_tiles_its_parent(dim):
    """Each split particle becomes 2^dim daughters at the centres of its
    sub-cells (mean: the parent; offsets +-s/4), with a 2^dim-th of its mass
    and its velocity: the exactly rounded sums of mass and momentum are
    bit-identical before and after; ids stay unique."""
    pa = _disordered(dim)
    rows = np.arange(0, pa.n, 3)
    out = split(pa, rows, 0.1)
    k = 2**dim
    assert out.n == pa.n + (k - 1) * len(rows)
    kids = out.n - k * len(rows)  # the daughters follow the kept particles
    for r, parent in enumerate(rows):
        d = slice(kids + k * r, kids + k * (r + 1))
        np.testing.assert_allclose(out.x[d].mean(0), pa.x[parent], atol=1e-15)
        s = 0.1 / 2 ** pa.level[parent]
        np.testing.assert_allclose(np.abs(out.x[d] - pa.x[parent]), s / 4, rtol=1e-12)
        assert math.fsum(out.m[d]) == pa.m[parent]
        assert np.all(out.level[d] == pa.level[parent] + 1)
        assert np.all(out.rho[d] == pa.rho[parent]) and np.all(out.T[d] == pa.T[parent])
    assert math.fsum(out.m) == math.fsum(pa.m)
    for a in range(dim):
        assert math.fsum(out.m * out.v[:, a]) == math.fsum(pa.m * pa.v[:, a])
    assert len(np.unique(out.id)) == out.n and set(pa.id[rows]) <= set(out.id)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_merge_conserves_mass_exactly_momentum_to_round_off_and_volume(dim):
    """Mutually nearest pairs of equal mass merge at their centre of mass
    with their mass (exact), momentum (round-off), volume and heat; the
    level falls by 1/dim and the smaller id stays."""
    pa = _disordered(dim, seed=1)
    domain = Domain([0.0] * dim, [0.6] * dim, [False] * dim)
    i, j, d = merge_pairs(pa, pa.level == 1, domain)
    assert len(i) > 3 and len(np.unique(np.r_[i, j])) == 2 * len(i)
    assert np.all(pa.m[i] == pa.m[j])
    out = merge(pa, i, j, d)
    assert out.n == pa.n - len(i)
    new = slice(out.n - len(i), out.n)
    m = pa.m[i] + pa.m[j]
    assert np.all(out.m[new] == m)
    np.testing.assert_allclose(out.x[new], (pa.x[i] + pa.x[j]) / 2, atol=1e-15)
    np.testing.assert_allclose(
        out.m[new, None] * out.v[new],
        (pa.m * pa.v.T).T[i] + (pa.m * pa.v.T).T[j],
        rtol=1e-14,
        atol=1e-16,
    )
    np.testing.assert_allclose(
        out.m[new] / out.rho[new], pa.m[i] / pa.rho[i] + pa.m[j] / pa.rho[j], rtol=1e-14
    )
    np.testing.assert_allclose(out.T[new], (pa.T[i] + pa.T[j]) / 2, rtol=1e-14)
    np.testing.assert_allclose(out.level[new], 1 - 1 / dim)
    np.testing.assert_array_equal(out.id[new], np.minimum(pa.id[i], pa.id[j]))
    assert math.fsum(out.m) == math.fsum(pa.m)
    p0 = [math.fsum(pa.m * pa.v[:, a]) for a in range(dim)]
    p1 = [math.fsum(out.m * out.v[:, a]) for a in range(dim)]
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-13 * math.fsum(pa.m * np.abs(pa.v).sum(1)))


@pytest.mark.parametrize("dim", [2, 3])
def test_a_merged_particle_back_in_its_zone_becomes_its_pair_again(dim, monkeypatch):
    """Merged particles (level 1 - 1/dim, twice the level-1 mass) split as
    ``pairs``: two daughters of level 1 with half the mass, one level-1
    spacing apart on the first axis around the parent, its velocity and
    density; mass and momentum exactly rounded as before. In ``adapt`` a
    merged particle in a level-1 zone splits into its pair, not into 2^dim
    particles of level 2 - 1/dim (finer than the zone and its time step)."""
    pa = _disordered(dim, seed=1)
    domain = Domain([0.0] * dim, [0.6] * dim, [False] * dim)
    merged = merge(pa, *merge_pairs(pa, pa.level == 1, domain))
    rows = np.nonzero(np.isclose(merged.level, 1 - 1 / dim))[0]
    out = split(merged, np.zeros(0, np.int64), 0.1, rows)
    kids = slice(out.n - 2 * len(rows), out.n)
    assert np.all(out.level[kids] == 1.0) and np.all(
        out.m[kids] == np.repeat(merged.m[rows] / 2, 2)
    )
    gap = out.x[kids][1::2] - out.x[kids][::2]
    np.testing.assert_allclose(gap[:, 0], 0.1 / 2, rtol=1e-12)
    np.testing.assert_allclose(
        (out.x[kids][1::2] + out.x[kids][::2]) / 2, merged.x[rows], atol=1e-15
    )
    assert np.all(out.rho[kids] == np.repeat(merged.rho[rows], 2))
    assert math.fsum(out.m) == math.fsum(merged.m)
    for a in range(dim):
        assert math.fsum(out.m * out.v[:, a]) == math.fsum(merged.m * merged.v[:, a])
    assert len(np.unique(out.id)) == out.n

    class Method:  # what adapt reads of a scheme
        dx, h, h_slope, support = 0.1, 0.13, 0.05, 0.26

    everywhere = Zone(Shape("box", {"lo": np.full(dim, -1.0), "hi": np.full(dim, 2.0)}, 0.0), 1)
    monkeypatch.setattr(
        "smoothflow.refinement.at_surface", lambda pa, rows, *a: np.zeros(len(rows), bool)
    )
    monkeypatch.setattr("smoothflow.refinement.relax", lambda x, *a, **k: x)
    after, splits, _ = adapt(merged, [everywhere], 0.0, Method, domain)
    assert splits == int(np.sum(merged.level < 1 - 1e-9))
    assert after.level.max() == 1.0 and math.fsum(after.m) == math.fsum(merged.m)


def test_merge_pairs_are_mutually_nearest_and_meet_across_a_periodic_face():
    """a-b are each other's nearest (a pair); c's nearest is b, taken: c
    stays single; d and e sit at opposite faces of a periodic axis and
    pair through it, merging on the face."""
    x = np.array([[0.50, 0.5], [0.56, 0.5], [0.625, 0.5], [0.01, 0.2], [0.97, 0.2]])
    pa = Particles(x=x, m=2.5, rho=1000.0, kind=FLUID, h=0.04, level=1.0)  # spacing 0.05
    domain = Domain([0.0, 0.0], [1.0, 1.0], [True, False])
    i, j, d = merge_pairs(pa, np.ones(5, bool), domain)
    assert sorted(map(sorted, zip(i.tolist(), j.tolist()))) == [[0, 1], [3, 4]]
    out = merge(pa, i, j, d)
    at = out.x[-2:] if i[0] == 0 else out.x[-2:][::-1]
    np.testing.assert_allclose(at[0], [0.53, 0.5])
    np.testing.assert_allclose(np.mod(at[1, 0] + 0.5, 1.0) - 0.5, -0.01, atol=1e-12)


def test_graded_h_across_a_periodic_face():
    """The envelope reaches across a periodic face: a coarse particle at
    x = 0.02 raises the fine one at x = 0.98 (0.04 away through the face)."""
    x = np.array([[0.02, 0.5], [0.98, 0.5], [0.5, 0.5]])
    h = np.array([0.1, 0.05, 0.05])
    out = graded_h(x, h, Domain([0, 0], [1, 1], [True, False]), 0.5)
    np.testing.assert_allclose(out, [0.1, 0.1 - 0.5 * 0.04, 0.05])


MOVING = (
    TANK.replace("end_time = 0.05", "end_time = 0.15")
    .replace(
        "box = { lo = [0.3, 0.1], hi = [0.7, 0.3] }",
        "circle = { centre = [0.3, 0.25], radius = 0.15 }",
    )
    .replace("level = 1", "level = 1\nvelocity = [2.0, 0.0]")
)


def test_a_moving_zone_splits_ahead_merges_behind_and_keeps_mass_exact():
    """A zone crossing a tank at rest: particles split as it arrives and
    merge behind it; the exactly rounded fluid mass is the same after every
    event, momentum changes by the wall forces only (here: the fluid is at
    rest, the change stays far below the hydrostatic weight's impulse), the
    fluid a coarse spacing inside the zone is fine after each event, and the fine particles
    do not pile up behind it."""
    assert MOVING != TANK
    sim = scene.build(scene.load(MOVING))
    pa = sim.particles
    mass = math.fsum(pa.m[pa.fluid])
    fine0 = (pa.fluid & (pa.level > 0)).sum()
    while sim.t < sim.t_end:
        n_events = sim.stats.splits + sim.stats.merges
        sim.step()
        pa = sim.particles
        if sim.stats.splits + sim.stats.merges > n_events:
            assert math.fsum(pa.m[pa.fluid]) == mass
            # (relaxation moves particles by up to one coarse dx: a coarse particle
            # beside the zone may move in)
            centre = np.array([0.3, 0.25]) + [2.0 * sim.model.terms[-1].t, 0.0]
            inside = pa.fluid & (np.linalg.norm(pa.x - centre, axis=1) < 0.15 - 0.05)
            assert np.all(pa.level[inside] >= 1)
    assert sim.stats.splits > 20 and sim.stats.merges > 20
    assert (pa.fluid & (pa.level > 0)).sum() < 1.5 * fine0
    assert len(np.unique(pa.id)) == pa.n
    weight = mass * 9.81 * sim.t
    momentum = np.abs((pa.m[pa.fluid, None] * pa.v[pa.fluid]).sum(0))
    assert momentum.max() < 0.05 * weight


def test_restart_after_refinement_events_is_bit_identical():
    """Stopped after split and merge events and continued from its state,
    a run with a moving zone ends exactly where an uninterrupted one does."""
    text = MOVING.replace("end_time = 0.15", "end_time = 0.06")

    def advance(sim):
        while sim.stats.merges == 0:
            steps(sim, 1)
        steps(sim, 5)

    ref, again = run_and_restart(lambda: scene.build(scene.load(text)), advance)
    assert again.step_count == ref.step_count and ref.stats.splits and ref.stats.merges
    assert_same_particles(ref, again)


def test_vorticity_of_solid_body_rotation_and_of_shear():
    """|curl u| of u = Omega x r is 2 |Omega| (2D and 3D); of u = (s y, 0), s."""
    Om = 3.0
    g2 = np.array([[[0.0, -Om], [Om, 0.0]]])  # du_a/dx_b of (-Om y, Om x)
    np.testing.assert_allclose(vorticity(g2), [2 * Om])
    W = np.array([0.0, 0.0, Om])  # Omega x r: grad = [W]_x
    g3 = np.array([[[0.0, -W[2], W[1]], [W[2], 0.0, -W[0]], [-W[1], W[0], 0.0]]])
    np.testing.assert_allclose(vorticity(g3), [2 * Om])
    np.testing.assert_allclose(vorticity(np.array([[[0.0, 1.5], [0.0, 0.0]]])), [1.5])


CAVITY = """
name = "cavity refined where it shears"
dim = 2
dx = 0.05
u_ref = 1.0
gravity = [0.0, 0.0]
[domain]
lo = [-0.15, -0.15]
hi = [1.15, 1.15]
[material]
mu = 10.0
[numerics]
alpha = 0.0
shifting = "sun2017"
end_time = 0.15
[[fluid]]
box = { lo = [0.0, 0.0], hi = [1.0, 1.0] }
[[wall]]
polyline = { points = [[0.0, 1.15], [0.0, 0.0], [1.0, 0.0], [1.0, 1.15]], thickness = 0.15 }
[[wall]]
box = { lo = [-0.15, 1.0], hi = [1.15, 1.15] }
velocity = [1.0, 0.0]
[[refine]]
vorticity = 4.0
level = 1
"""


def test_a_vorticity_criterion_refines_under_the_lid_and_the_cap_holds():
    """In a lid-driven cavity the criterion |curl u| > 4/s refines the
    sheared layer under the lid and nothing near the floor (the fluid
    there barely moves by t = 0.15 s); with ``max_particles`` the count
    never exceeds the cap, and fewer particles split."""
    runs = {}
    n0 = scene.build(scene.load(CAVITY)).particles.n
    for cap in (0, n0 + 45):  # room for 15 splits
        text = CAVITY if not cap else f"max_particles = {cap}\n" + CAVITY
        sim = scene.build(scene.load(text))
        most = sim.particles.n
        while sim.t < sim.t_end:
            sim.step()
            most = max(most, sim.particles.n)
        runs[cap] = (sim, most)
    sim, _ = runs[0]
    pa = sim.particles
    fine = pa.fluid & (pa.level > 0)
    assert sim.stats.splits > 20
    assert pa.x[fine, 1].min() > 0.5 and pa.x[fine, 1].mean() > 0.8
    capped, most = runs[n0 + 45]
    assert most <= n0 + 45 < runs[0][1]
    assert 0 < capped.stats.splits < sim.stats.splits


def test_refinement_criteria_errors_name_the_key():
    bad = CAVITY.replace("vorticity = 4.0", "vorticity = -4.0").replace(
        'name = "cavity', 'max_particles = -3\nname = "cavity'
    )
    with pytest.raises(Exception) as exc:
        scene.load(bad)
    text = str(exc.value)
    assert "refine[0].vorticity" in text and "max_particles" in text and ">= 0" in text


def test_particles_at_the_free_surface_are_found_and_walls_count_as_fluid():
    """In the tank at rest the top layer of fluid is at the free surface
    (kernel sum at the coarse h below 0.9) and the layer on the bottom wall
    and the middle are not (the wall fills their support), so splits wait
    at the surface only."""
    sim = scene.build(scene.load(TANK))
    pa = sim.particles
    rows = np.nonzero(pa.fluid)[0]
    surface = at_surface(pa, rows, sim.scheme, sim.domain)
    y = pa.x[rows, 1]
    assert surface[y > y.max() - 1e-9].all()
    assert not surface[y < y.min() + 1e-9].any()
    assert not surface[np.abs(y - 0.25) < 0.026].any()
