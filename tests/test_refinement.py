"""Variable resolution: refined lattices, graded smoothing lengths, the
relaxation of level interfaces and refined scenes (tier 1)."""

import numpy as np
import pytest
import reference_sph as ref

from smoothflow import preflight, render, scene
from smoothflow.checkpoint import read
from smoothflow.domain import Domain
from smoothflow.geometry import lattice, refine
from smoothflow.kernels import Kernel
from smoothflow.particles import FLUID
from smoothflow.refinement import graded_h, relax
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
