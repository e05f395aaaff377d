"""Cell-linked list with periodic images against brute force with the
minimum image (tier 1)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smoothflow._core.neighbours import extent
from smoothflow.domain import Domain
from smoothflow.geometry import lattice
from smoothflow.neighbours import BruteForce, CellList


def _sets(nbrs, n, owner=None):
    """Each particle's neighbours, as the owned rows they are (or copy)."""
    j = nbrs.nbr_j if owner is None else owner[nbrs.nbr_j]
    return [set(j[nbrs.nbr_start[i] : nbrs.nbr_start[i + 1]].tolist()) for i in range(n)]


def _search(x, domain, radius):
    """The cell list over x and its images, and each row's owned particle."""
    cl = CellList(domain, radius)
    cl.update(x)
    return cl, np.concatenate([np.arange(len(x)), cl.halo.sources])


def _compare(x, domain, radius):
    cl, owner = _search(x, domain, radius)
    bf = BruteForce(domain, radius)
    bf.update(x)
    got, want = _sets(cl, len(x), owner), _sets(bf, len(x))
    assert got == want
    assert cl.nbr_start[-1] == bf.nbr_start[-1]  # no duplicates
    assert sorted(cl.order.tolist()) == list(range(len(x)))
    return sum(len(s) for s in want)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic", [False, True])
def test_random_points(dim, periodic):
    rng = np.random.default_rng(dim + 10 * periodic)
    L = np.array([1.0, 0.7, 0.55][:dim])
    x = rng.uniform(0, 1, (400, dim)) * L
    domain = Domain([0.0] * dim, L, [periodic] * dim)
    pairs = _compare(x, domain, 0.21)
    assert pairs > 0


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic", [False, True])
def test_variable_smoothing_lengths(dim, periodic):
    """Two refinement levels (h and h/2) with a Verlet skin: each pair is
    kept within its own reach kappa h_ij + skin, h_ij = (h_i + h_j) / 2
    (brute force with the minimum image), and the list's smoothing
    lengths follow the image rows."""
    rng = np.random.default_rng(3 * dim + periodic)
    L = np.array([1.0, 0.7, 0.55][:dim])
    x = rng.uniform(0, 1, (400, dim)) * L
    h0, kappa, skin = 0.07, 3.0, 0.03
    h = h0 / 2.0 ** rng.integers(0, 2, len(x))
    domain = Domain([0.0] * dim, L, [periodic] * dim)
    cl = CellList(domain, kappa * h0, skin)
    cl.build(x, h, kappa)
    owner = np.concatenate([np.arange(len(x)), cl.halo.sources])
    r = np.linalg.norm(domain.min_image(x[:, None, :] - x[None, :, :]), axis=-1)
    close = r < kappa * 0.5 * (h[:, None] + h[None, :]) + skin
    np.fill_diagonal(close, False)
    want = [set(np.nonzero(row)[0].tolist()) for row in close]
    assert _sets(cl, len(x), owner) == want
    assert cl.nbr_start[-1] == close.sum()  # no duplicates
    assert 0 < close.sum() < (r < kappa * h0 + skin).sum() - len(x)  # h_ij cut pairs
    np.testing.assert_array_equal(cl.h, h[owner])
    with pytest.raises(ValueError, match="beyond the neighbour search radius"):
        cl.build(x, 2 * h, kappa)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", [False, True])
def test_wall_rows_list_only_their_fluid_neighbours(dim, periodic):
    """With the particles' kinds, a wall row lists exactly its fluid
    neighbours, in the order of the full list (the wall passes then add the
    same terms in the same order), and a fluid row lists every neighbour,
    as without; with two refinement levels too."""
    from types import SimpleNamespace

    rng = np.random.default_rng(7 * dim + periodic)
    L = np.array([1.0, 0.7, 0.55][:dim])
    x = rng.uniform(0, 1, (500, dim)) * L
    kind = (rng.uniform(size=len(x)) < 0.6).astype(np.int8)  # 60 % walls
    h = 0.07 / 2.0 ** rng.integers(0, 2, len(x))
    domain = Domain([0.0] * dim, L, [periodic] * dim)
    for hv in (None, h):
        full, walls_fluid = CellList(domain, 0.21, 0.03), CellList(domain, 0.21, 0.03)
        full.build(x, hv, 3.0)
        walls_fluid.build(x, hv, 3.0, SimpleNamespace(kind=kind.copy()))
        kinds = full.halo.append("kind", kind)
        for i in range(len(x)):
            row = full.nbr_j[full.nbr_start[i] : full.nbr_start[i + 1]]
            want = row[kinds[row] == 0] if kind[i] else row
            got = walls_fluid.nbr_j[walls_fluid.nbr_start[i] : walls_fluid.nbr_start[i + 1]]
            np.testing.assert_array_equal(got, want)
        wall_rows = np.repeat(kind == 1, np.diff(full.nbr_start))
        assert (kinds[full.nbr_j][wall_rows] == 1).sum() > 0  # there were wall pairs to drop


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize(
    "periodic", [(False, False, False), (True, False, True), (True, True, True)]
)
def test_lattice_points(dim, periodic):
    """A lattice puts many pairs exactly at spacing multiples; radius 2.6 dx
    (h = 1.3 dx, kappa = 2) keeps them away from the cut-off."""
    dx = 0.1
    L = [1.0, 0.8, 0.6][:dim]
    x = lattice([0.0] * dim, L, dx)
    domain = Domain([0.0] * dim, L, periodic[:dim])
    _compare(x, domain, 2.6 * dx)
    if all(periodic[:dim]):
        cl, _ = _search(x, domain, 2.6 * dx)
        counts = np.diff(cl.nbr_start)
        assert np.all(counts == counts[0])  # every lattice site alike


def test_periodic_two_or_three_cells():
    """Periodic axes only 2 and 3 cells long: each cell visited once."""
    rng = np.random.default_rng(3)
    for L in (0.45, 0.65):
        x = rng.uniform(0, L, (150, 2))
        _compare(x, Domain([0, 0], [L, L], [True, True]), 0.21)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_extent_is_the_coordinate_range(dim):
    """The grid's one-pass extent equals NumPy's min and max per axis."""
    x = np.random.default_rng(dim).normal(size=(257, dim)) * [3.0, 0.5, 20.0][:dim] - 1.0
    lo, hi = extent(x)
    assert np.array_equal(lo, x.min(0)) and np.array_equal(hi, x.max(0))


def test_periodic_box_too_small_is_a_clear_error():
    with pytest.raises(ValueError, match="at least twice the kernel support"):
        CellList(Domain([0, 0], [0.3, 1], [True, False]), 0.2)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 120),
    dim=st.integers(1, 3),
    radius=st.floats(0.05, 0.4),
    periodic=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_property_matches_brute_force(n, dim, radius, periodic, seed):
    rng = np.random.default_rng(seed)
    L = 1.0
    x = rng.uniform(0, L, (n, dim))
    domain = Domain([0.0] * dim, [L] * dim, [periodic and L >= 2 * radius] * dim)
    _compare(x, domain, radius)
