"""Property-based tests (hypothesis): configuration parsing, geometry
generation, the Verlet neighbour list under motion (tier 1). The plain
neighbour search against brute force is in ``test_neighbours.py``."""

from dataclasses import fields

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smoothflow.cases import CASES
from smoothflow.domain import Domain
from smoothflow.geometry import lattice, tank_walls
from smoothflow.neighbours import BruteForce, CellList
from smoothflow.params import ConfigError, make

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


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 150),
    dim=st.integers(1, 3),
    skin=st.floats(0.01, 0.1),
    periodic=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_verlet_list_holds_every_close_pair_until_it_rebuilds(n, dim, skin, periodic, seed):
    """Reused while no particle has moved more than skin / 2, the list must
    still hold every pair closer than the radius."""
    rng = np.random.default_rng(seed)
    radius = 0.2
    domain = Domain([0.0] * dim, [1.0] * dim, [periodic] * dim)
    x = rng.uniform(0, 1, (n, dim))
    nbrs = CellList(domain, radius, skin)
    nbrs.update(x)
    for _ in range(5):
        step = rng.normal(size=x.shape)
        step *= rng.uniform(0, 0.49 * skin) / np.linalg.norm(step, axis=1, keepdims=True)
        x = x + step
        if periodic:
            x %= 1.0
        nbrs.update(x)
        exact = BruteForce(domain, radius)
        exact.update(x)
        for i in range(n):
            listed = set(nbrs.nbr_j[nbrs.nbr_start[i] : nbrs.nbr_start[i + 1]].tolist())
            assert set(exact.nbr_j[exact.nbr_start[i] : exact.nbr_start[i + 1]].tolist()) <= listed
