"""Property-based tests (hypothesis): configuration parsing, geometry
generation, the Verlet neighbour list under motion (tier 1). The plain
neighbour search against brute force is in ``test_neighbours.py``."""

from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smoothflow.cases import CASES
from smoothflow.domain import Domain
from smoothflow.geometry import hexagonal, lattice, tank_walls
from smoothflow.model import Model
from smoothflow.neighbours import BruteForce
from smoothflow.params import ConfigError, make
from smoothflow.particles import Particles
from smoothflow.scheme import Scheme

PARAMS = CASES["dam_break"][1]
KNOWN = [f.name for f in fields(PARAMS)]

values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True),
    st.text(max_size=8),
    st.sampled_from(["quintic", "stress", "1e-3", "inf", "none", "20"]),
)


@settings(max_examples=300, deadline=None)
@given(
    st.dictionaries(
        st.one_of(st.sampled_from(KNOWN), st.text(min_size=1, max_size=10)), values, max_size=6
    )
)
def test_configuration_is_accepted_or_every_problem_named(config):
    """Any mapping of keys to values either builds parameters that hold the
    given values, or raises ConfigError whose every problem names one of
    the given keys; nothing else escapes."""
    try:
        p = make(PARAMS, config)
    except ConfigError as exc:
        assert exc.problems
        for problem in exc.problems:
            assert any(f"'{k}'" in problem or f"{k} =" in problem for k in config), problem
        return
    for key, raw in config.items():
        value = getattr(p, key)
        if isinstance(raw, (int, float)) and not isinstance(raw, bool) and value is not None:
            assert float(value) == float(raw)
        if isinstance(value, float):
            assert np.isfinite(value)


@settings(max_examples=200, deadline=None)
@given(
    dim=st.integers(1, 3),
    lo=st.floats(-5, 5),
    size=st.lists(st.floats(0.05, 2.0), min_size=3, max_size=3),
    dx=st.floats(0.02, 0.3),
)
def test_lattice_fills_its_box_at_spacing_dx(dim, lo, size, dx):
    size = np.array(size[:dim])
    counts = np.rint(((lo + size) - lo) / dx).astype(
        int
    )  # round(L / dx), with L as the box gives it
    if (counts < 1).any():
        return
    x = lattice([lo] * dim, lo + size, dx)
    assert x.shape == (counts.prod(), dim)
    assert (x >= lo).all() and (x <= lo + size + 1e-9).all()
    if x.shape[0] > 1 and x.shape[0] < 3000:
        d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        assert np.allclose(d.min(), dx)


@settings(max_examples=100, deadline=None)
@given(
    size=st.lists(st.floats(0.3, 2.0), min_size=2, max_size=2),
    dx=st.floats(0.03, 0.1),
    up=st.integers(0, 1),
    periodic=st.lists(st.booleans(), min_size=2, max_size=2),
)
def test_hexagonal_lattice_holds_one_point_per_dx_squared(size, dx, up, periodic):
    """Rows across ``up``, neighbours a apart along a row and sqrt((a/2)^2 +
    b^2) across rows (a, exact triangles, unless a periodic axis stretched
    it by at most half a spacing in L), the area per point a b = dx^2 unless
    both axes are periodic, the points inside the box (at most a quarter
    spacing beyond it along an open axis), an even number of rows along a
    periodic up axis and the columns each a row's point index."""
    x, column, (a, b) = hexagonal([0.0, 0.0], size, dx, up, periodic)
    along = 1 - up
    rows = np.unique(np.round(x[:, up] / b, 6))
    n = len(x) // len(rows)
    assert len(x) == n * len(rows) and np.array_equal(column, np.tile(np.arange(n), len(rows)))
    if not all(periodic):
        assert a * b == pytest.approx(dx * dx, rel=1e-12)
    if not any(periodic):
        assert a == pytest.approx(dx * (2 / np.sqrt(3)) ** 0.5, rel=1e-12)
    if periodic[up]:
        assert len(rows) % 2 == 0 and len(rows) * b == pytest.approx(size[up], rel=1e-12)
    if periodic[along]:
        assert n * a == pytest.approx(size[along], rel=1e-12)
    assert (x[:, up] > 0).all() and (x[:, up] < size[up]).all()
    assert (x[:, along] > 0).all() and (x[:, along] < size[along] + 0.25 * a + 1e-12).all()
    same_row = x[1:n, along] - x[: n - 1, along]
    assert np.allclose(same_row, a)
    if len(rows) > 1 and n > 1:
        assert np.allclose(np.linalg.norm(x[n] - x[0]), np.hypot(a / 2, b))


@settings(max_examples=60, deadline=None)
@given(
    dim=st.integers(2, 3),
    width=st.integers(2, 12),
    height=st.integers(2, 10),
    layers=st.integers(1, 4),
)
def test_tank_walls_surround_the_fluid_without_overlap(dim, width, height, layers):
    dx = 0.1
    size = [width * dx, height * dx] + ([width * dx] if dim == 3 else [])
    walls = tank_walls(size, height * dx, dx, layers)
    fluid = lattice([0.0] * dim, size, dx)
    side = [d for d in range(dim) if d != 1]
    # no wall particle inside the open box, none further out than the layers
    inside = (walls[:, 1] > 0) & np.all(
        (walls[:, side] > 0) & (walls[:, side] < np.array(size)[side]), axis=1
    )
    assert not inside.any()
    assert (walls.min(axis=0) > -layers * dx).all()
    # every fluid particle is at least dx from every wall particle, and the
    # layers below the floor are complete
    d = np.sqrt(((fluid[:, None] - walls[None]) ** 2).sum(-1))
    assert d.min() >= dx - 1e-12
    assert len(np.unique(np.round(walls[walls[:, 1] < 0, 1] / dx, 6))) == layers


@settings(max_examples=60, deadline=None)
@given(
    dim=st.integers(2, 3),
    cells=st.floats(4.0, 60.0),
    layers=st.integers(1, 4),
)
def test_tank_walls_sit_half_a_spacing_behind_every_face(dim, cells, layers):
    """A tank whose length is not a whole number of spacings (the Buchner
    tank, 5.366 H) still has each wall's first row dx / 2 behind its face
    and ``layers`` rows, so fluid meets the particles at the face where the
    collision plane and the pressure sensors are."""
    dx = 0.1
    size = [cells * dx, 1.0] + ([0.7 * cells * dx] if dim == 3 else [])
    walls = tank_walls(size, 1.0, dx, layers)
    for d in [d for d in range(dim) if d != 1]:
        far = np.unique(np.round((walls[walls[:, d] > size[d], d] - size[d]) / dx, 9))
        near = np.unique(np.round(-walls[walls[:, d] < 0, d] / dx, 9))
        assert far.tolist() == near.tolist() == [k + 0.5 for k in range(layers)]


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 150),
    dim=st.integers(2, 3),
    skin=st.floats(0.01, 0.1),
    periodic=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_verlet_list_holds_every_close_pair_until_it_rebuilds(n, dim, skin, periodic, seed):
    """The model's list, reused while no particle has moved more than skin / 2
    (positions wrapped and images chosen only at rebuilds, the images
    following their particles across periodic faces in between), must hold
    every pair closer than the support, each with its minimum-image
    separation."""
    rng = np.random.default_rng(seed)
    scheme = Scheme(dim=dim, h=0.2 / 3, c0=10.0, g=(0.0,) * dim)  # quintic: support 0.2
    domain = Domain([0.0] * dim, [1.0] * dim, [periodic] * dim)
    pa = Particles(x=rng.uniform(0, 1, (n, dim)), m=1.0, rho=1000.0, kind=0)
    model = Model(pa, domain, scheme, skin=skin / scheme.support, reorder_every=0)
    for _ in range(6):
        model.update_neighbours()
        nbrs = model.neighbours
        (xe,) = model.extended(pa, "x")
        owner = np.concatenate([np.arange(n), model.neighbours.halo.sources])
        exact = BruteForce(domain, scheme.support)
        exact.update(pa.x)
        for i in range(n):
            js = nbrs.nbr_j[nbrs.nbr_start[i] : nbrs.nbr_start[i + 1]]
            listed = dict(zip(owner[js].tolist(), pa.x[i] - xe[js]))
            for j in exact.nbr_j[exact.nbr_start[i] : exact.nbr_start[i + 1]]:
                assert j in listed
                want = domain.min_image(pa.x[i] - pa.x[j])
                np.testing.assert_allclose(listed[j], want, atol=1e-12)
        step = rng.normal(size=pa.x.shape)
        step *= rng.uniform(0, 0.45 * skin) / np.linalg.norm(step, axis=1, keepdims=True)
        pa.x += step
