"""The halo layer: periodic images as particles (tier 1)."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from smoothflow.domain import Domain
from smoothflow.halo import Halo, PeriodicImages


def _expected_images(x, domain, width):
    """Every copy x + k L (k in {-1, 0, 1} per periodic axis, not all 0) that
    lies within ``width`` of the box on every axis, as (owned row, shift)."""
    dim = domain.dim
    L = np.array([hi - lo for lo, hi in zip(domain.lo, domain.hi)])
    lo, hi = np.array(domain.lo), np.array(domain.hi)
    choices = [(-1, 0, 1) if p else (0,) for p in domain.periodic]
    want = set()
    for k in itertools.product(*choices):
        if not any(k):
            continue
        shift = np.array(k) * L
        y = x + shift
        inside = np.all((y >= lo - width) & (y < hi + width), axis=1)
        for i in np.flatnonzero(inside):
            want.add((int(i), tuple(np.round(shift, 12))))
    assert dim == x.shape[1]
    return want


@pytest.mark.parametrize(
    "periodic", [(True, False), (False, True), (True, True), (True, False, True), (True,) * 3]
)
def test_images_are_every_copy_within_reach_once(periodic):
    """Images of images at corners included, each copy once, at its place."""
    dim = len(periodic)
    rng = np.random.default_rng(dim)
    L = np.array([1.0, 0.8, 0.6][:dim])
    domain = Domain([0.0] * dim, L, periodic)
    x = rng.uniform(0, 1, (500, dim)) * L
    width = 0.2
    halo = PeriodicImages(domain, width)
    halo.select(x)
    xe = halo.append("x", x)
    n = len(x)
    got = [(int(s), tuple(np.round(xe[n + k] - x[s], 12))) for k, s in enumerate(halo.sources)]
    assert len(got) == len(set(got))  # no copy twice
    assert set(got) == _expected_images(x, domain, width)
    assert halo.n_images == len(got) > 0


def test_fields_other_than_positions_are_copied_unshifted():
    domain = Domain([0.0, 0.0], [1.0, 1.0], (True, True))
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (200, 2))
    halo = PeriodicImages(domain, 0.15)
    halo.select(x)
    v = rng.normal(size=(200, 2))
    ve = halo.append("v", v)
    np.testing.assert_array_equal(ve[:200], v)
    np.testing.assert_array_equal(ve[200:], v[halo.sources])


def test_extended_fields_are_views_written_in_place_and_recopied_when_rebound():
    """The owner's array becomes the first N rows of the buffer (a pass writes
    owned rows in place); a field rebound since (a reorder) is copied in."""
    domain = Domain([0.0, 0.0], [1.0, 1.0], (True, False))
    x = np.array([[0.05, 0.5], [0.5, 0.5], [0.97, 0.2]])
    owner = SimpleNamespace(x=x.copy(), p=np.array([1.0, 2.0, 3.0]))
    halo = PeriodicImages(domain, 0.1)
    halo.select(owner.x)
    assert halo.n_images == 2  # rows 0 and 2, across x = 0 and x = 1
    (p,) = halo.extended(owner, "p")
    assert p.shape == (5,) and owner.p.base is p
    p[1] = 20.0  # a pass writing an owned row
    assert owner.p[1] == 20.0
    owner.p[0] = 10.0  # the owner changes an owned row: the next call refreshes the image
    (p,) = halo.extended(owner, "p")
    assert p[3] == 10.0 and p[4] == 3.0
    owner.p = np.array([7.0, 8.0, 9.0])  # rebound
    (p,) = halo.extended(owner, "p")
    np.testing.assert_array_equal(p, [7.0, 8.0, 9.0, 7.0, 9.0])
    (xe,) = halo.extended(owner, "x")
    np.testing.assert_allclose(xe[3:], [[1.05, 0.5], [-0.03, 0.2]])


def test_held_fields_are_filled_once_until_released():
    """Between hold and release a held field's images are those of its
    first use (its owned rows do not change in between: the model holds the
    positions and velocities from the density rate to the acceleration);
    the others are filled at every use; after the release the next use
    fills again."""
    domain = Domain([0.0, 0.0], [1.0, 1.0], (True, False))
    owner = SimpleNamespace(v=np.array([1.0, 2.0, 3.0]), p=np.array([1.0, 2.0, 3.0]))
    halo = PeriodicImages(domain, 0.1)
    halo.select(np.array([[0.05, 0.5], [0.5, 0.5], [0.97, 0.2]]))
    halo.hold(("v",))
    halo.extended(owner, "v", "p")
    owner.v[0] = owner.p[0] = 10.0
    v, p = halo.extended(owner, "v", "p")
    assert v[3] == 1.0 and p[3] == 10.0  # held, filled
    halo.release()
    (v,) = halo.extended(owner, "v")
    assert v[3] == 10.0


def test_the_model_releases_what_it_holds_after_the_acceleration():
    """After the rates, a velocity changed by the integrator reaches the
    images at its next use (a periodic Taylor-Green run, whose every
    particle near a face has an image)."""
    from smoothflow.cases import CASES
    from smoothflow.params import make

    module, cls = CASES["taylor_green"]
    sim = module.build(make(cls, {"resolution": 16, "output_interval": 0.0}))
    model = sim.model
    model.rhs()
    halo = model.neighbours.halo
    assert halo.n_images > 0
    model.particles.v[:] += 1.0
    (v,) = halo.extended(model.particles, "v")
    np.testing.assert_array_equal(v[model.particles.n :], model.particles.v[halo.sources])


def test_no_images_means_the_owned_arrays_themselves():
    owner = SimpleNamespace(v=np.ones((4, 2)))
    (v,) = Halo().extended(owner, "v")
    assert v is owner.v
    assert Halo().append("v", owner.v) is owner.v


def test_a_field_of_the_wrong_length_is_a_clear_error():
    halo = PeriodicImages(Domain([0.0, 0.0], [1.0, 1.0], (True, True)), 0.2)
    halo.select(np.array([[0.1, 0.1], [0.5, 0.5]]))
    with pytest.raises(ValueError, match="'rho' has 4 rows; the halo serves 2 owned"):
        halo.fill("rho", np.zeros(4))
