"""Variable resolution: particles of refinement level L have the spacing
``dx / 2^L`` and the mass ``rho0 (dx / 2^L)^dim``; their smoothing lengths
are graded so that h changes smoothly where the spacing jumps. During a run
particles split where they enter a finer zone and merge in pairs where they
have left it (:func:`adapt`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core import physics as core
from ._core.update import wrap_periodic
from .domain import Domain
from .geometry import lattice
from .neighbours import CellList
from .particles import FLUID, Particles


def graded_h(x: np.ndarray, h: np.ndarray, domain: Domain, slope: float) -> np.ndarray:
    """The smallest smoothing lengths ``>= h`` whose gradient is at most
    ``slope``: the upper envelope ``h*_i = max_j (h_j - slope |x_ij|)``
    (j over all particles, i itself included), by one nearest-neighbour
    query per distinct value of ``h`` (the levels' few).

    A level's own ``h / 2^L`` at an abrupt interface leaves the fine
    particles next to it with supports that sample their coarse neighbours
    (spacing ``2 dx_f``) too sparsely: the kernel gradients' zeroth moment
    ``sum_j V_j grad W_ij`` is then far from 0 there, and a tank at rest
    develops interface currents (measured: 0.3 m/s in a 0.5 m tank at dx =
    0.025, against 0.002 m/s at uniform resolution). With the envelope, the
    fine particles near the interface keep a support close to the coarse
    one, which they sample densely, and h falls to the fine level's over
    ``(h_c - h_f) / slope`` (Vacondio et al. 2013 keep the parent's support
    for split particles for the same reason).

    References
    ----------
    R. Vacondio, B. D. Rogers, P. K. Stansby, P. Mignosa, J. Feldman,
    Comput. Methods Appl. Mech. Eng. 256 (2013) 132.
    """
    h = np.asarray(h, float)
    out = h.copy()
    y, period = _in_box(x, domain)
    # max_j (h_j - slope r_ij) = max over the values h_l of (h_l - slope * (distance
    # to the nearest particle of h_l)): one nearest-neighbour query per value
    for hl in np.unique(h)[1:]:
        target = h < hl
        tree = _tree(y[h == hl], period)
        r, _ = tree.query(y[target], distance_upper_bound=(hl - h.min()) / slope)
        out[target] = np.maximum(out[target], hl - slope * r)
    return out


#: iterations of :func:`relax` and its step (the shifting law's coefficient)
RELAX_ITERATIONS = 200
RELAX_COEF = 0.05
#: the Verlet skin of its neighbour list [dx]: rebuilt every 5 iterations or so
RELAX_SKIN = 0.5
#: the kernel sum (at the coarsest h) below which a fluid particle is at a free
#: surface (about 0.5 on the surface, 1 a support below it)
SURFACE_SUM = 0.9


def relax(
    x: np.ndarray,
    h: np.ndarray,
    volume: np.ndarray,
    kind: np.ndarray,
    domain: Domain,
    scheme,
    iterations: int = RELAX_ITERATIONS,
    around: np.ndarray | None = None,
) -> np.ndarray:
    """Positions with the fluid particles around each level interface
    relaxed until the zeroth moment of the kernel gradients vanishes::

        E_i = sum_j V_j grad_i W(x_ij, h_ij),   x_i <- x_i - 4 c h_i^2 E_i

    (the shifting law of :func:`~smoothflow._core.physics.shifting`
    without its anti-clumping term, c = :data:`RELAX_COEF`, each move at
    most 0.05 dx_i) for ``iterations``. Where the spacing jumps, a lattice that tiles space
    exactly is still a poor quadrature of ``int grad W = 0`` (the midpoint
    rule's error changes with the spacing), and in the symmetric pressure
    term a field of uniform p then pushes with ``2 p E_i / rho``: a tank at
    rest accelerates at up to several g there. Relaxing the particles the
    way SPH codes pack complex geometries (Zhu et al. 2021 in
    SPHinXsys; Colagrossi et al. 2012) removes it before the run, and
    around the particles that split or merged during it. Only fluid
    particles within two supports of one of ``around`` move (default:
    those with a neighbour of another h), and none within a coarse support of a free surface (a fluid particle
    whose kernel sum at the coarsest h is below :data:`SURFACE_SUM`): their
    supports are cut by the surface, E points out of the fluid there, and
    relaxing it would push particles out through the surface. Walls stay.

    References
    ----------
    Y. Zhu, C. Zhang, Y. Yu, X. Hu, J. Hydrodyn. 33 (2021) 195.
    A. Colagrossi, B. Bouscasse, M. Antuono, S. Marrone, Comput. Phys.
    Commun. 183 (2012) 1641.
    """
    x = np.array(x, float)
    level_h = np.asarray(h, float)
    nbrs = CellList(domain, scheme.support)
    kappa = scheme.W.kappa
    fluid = kind == FLUID
    n = len(x)

    def extended(lst):
        halo = lst.halo
        return halo.append("x", x), halo.append("V", volume), halo.append("kind", kind)

    def with_neighbours(mask):
        """``mask`` or a neighbour in the current list marked."""
        rows, j = pairs(nbrs, n)
        out = mask.copy()
        np.logical_or.at(out, rows, mask[j])
        return out

    # the transition band: a neighbour of another h, or a neighbour of such a particle
    nbrs.build(x, level_h, kappa)
    if around is None:
        rows, j = pairs(nbrs, n)
        around = np.zeros(n, bool)
        np.logical_or.at(around, rows, level_h[j] != level_h[rows])
    band = with_neighbours(around)
    # free-surface particles (kernel sum at the coarse h below SURFACE_SUM) and
    # their neighbours at the coarse h stay: their supports are cut by the surface
    nbrs.build(x, None)
    xe, Ve, ke = extended(nbrs)
    w_sum = np.empty(n)
    core.surface_pressure(  # w_sum = sum_j V_j W_ij (rho0 = 1; p untouched)
        xe, Ve, ke, *scheme.pair_lists(nbrs), 1.0, -1.0, np.zeros(len(xe)), w_sum
    )
    movable = fluid & band & ~with_neighbours(fluid & (w_sum < SURFACE_SUM))
    if not movable.any():
        return x
    dr = np.zeros_like(x)
    lo, period = np.asarray(domain.lo, float), np.asarray(domain.period, float)[: x.shape[1]]
    verlet = CellList(domain, scheme.support, RELAX_SKIN * scheme.dx)  # moves <= 0.05 dx each
    for _ in range(iterations):
        if not verlet.valid(x):
            verlet.build(x, level_h, kappa)
        xe, Ve, ke = extended(verlet)
        core.shifting(  # w_dx = inf: no anti-clumping term
            xe,
            Ve,
            np.ones(len(xe)),
            ke,
            *scheme.pair_lists(verlet),
            np.inf,
            RELAX_COEF,
            0.05 * scheme.dx,
            dr,
        )
        x[movable] += dr[movable]
        wrap_periodic(x, lo, period)
    return x


def pairs(nbrs: CellList, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(i, j)`` of every pair in a list over ``n`` particles, ``j`` the
    owned particle of each neighbour row (an image's source)."""
    owner = np.concatenate([np.arange(n), nbrs.halo.sources]).astype(np.int64)
    return np.repeat(np.arange(n), np.diff(nbrs.nbr_start)), owner[nbrs.nbr_j]


@dataclass(frozen=True)
class Zone:
    """A region that wants particles of refinement level ``level`` (a
    scene's ``[[refine]]`` table): ``shape`` (a box, circle, sphere or
    polygon :class:`~smoothflow.scene.Shape`) travels with its velocity
    from where it is at t = 0."""

    shape: object
    level: int

    def holds(self, x: np.ndarray, t: float, grow: float = 0.0, omega=None) -> np.ndarray:
        """Which points the zone holds at time ``t``; with ``grow``, the
        points within ``grow`` of it (``omega`` is for :class:`Vorticity`)."""
        y = x - t * np.asarray(self.shape.velocity, float)
        inside = self.shape.contains(y)
        if grow > 0:
            inside |= self._distance(y) <= grow
        return inside

    def _distance(self, y: np.ndarray) -> np.ndarray:
        """Distance of points outside the zone's shape to it (box, circle or
        sphere, polygon)."""
        kind, s = self.shape.kind, self.shape.spec
        if kind == "box":
            return np.linalg.norm(np.maximum(0.0, np.maximum(s["lo"] - y, y - s["hi"])), axis=1)
        if kind in ("circle", "sphere"):
            return np.linalg.norm(y - s["centre"], axis=1) - s["radius"]
        a = np.asarray(s["points"], float)  # polygon: to the nearest edge
        b = np.roll(a, -1, axis=0)
        e = b - a
        t = np.clip(np.einsum("nkd,kd->nk", y[:, None] - a, e) / (e * e).sum(1), 0.0, 1.0)
        return np.linalg.norm(y[:, None] - (a + t[..., None] * e), axis=2).min(1)


@dataclass(frozen=True)
class Vorticity:
    """Wants particles of refinement level ``level`` where the vorticity
    magnitude ``|curl u|`` exceeds ``threshold`` [1/s] (a scene's
    ``[[refine]]`` table with ``vorticity``): a criterion that follows the
    flow. Particles there merge again once it has fallen below half of it."""

    threshold: float
    level: int

    def holds(self, x: np.ndarray, t: float, grow: float = 0.0, omega=None) -> np.ndarray:
        """Which particles (vorticity ``omega``) it wants refined; with
        ``grow``, those it does not yet let merge."""
        if omega is None:
            return np.zeros(len(x), bool)
        return omega > (0.5 if grow else 1.0) * self.threshold


def vorticity(grad_v: np.ndarray) -> np.ndarray:
    """``|curl u|`` from ``grad_v[i, a, b] = du_a/dx_b`` (1D: zero)."""
    g = grad_v
    if g.shape[1] == 2:
        return np.abs(g[:, 1, 0] - g[:, 0, 1])
    if g.shape[1] == 3:
        w = np.stack([g[:, 2, 1] - g[:, 1, 2], g[:, 0, 2] - g[:, 2, 0], g[:, 1, 0] - g[:, 0, 1]])
        return np.sqrt((w * w).sum(0))
    return np.zeros(len(g))


def target_level(zones, x: np.ndarray, t: float, grow: float = 0.0, omega=None) -> np.ndarray:
    """The finest level of the zones holding each point (0 outside all);
    ``omega``, the points' vorticity, for :class:`Vorticity` criteria."""
    level = np.zeros(len(x))
    for z in zones:
        inside = z.holds(x, t, grow, omega)
        level[inside] = np.maximum(level[inside], z.level)
    return level


#: how far beyond its zone [coarse spacings dx] a particle must be before it
#: merges: a gap between where particles split and where they merge, so that
#: one crossing the edge to and fro does not split and merge each time
MERGE_MARGIN = 2.0
#: the farthest partner of a merge [the particles' own spacing]
MERGE_REACH = 1.5
#: relaxation iterations around the particles of each event (:func:`relax`)
EVENT_RELAX = 20


def split(pa: Particles, rows: np.ndarray, dx: float, pairs: np.ndarray | None = None) -> Particles:
    """The particles with each of ``rows`` replaced by ``2^dim`` daughters
    at the centres of its sub-cells, ``x_k = x +- s/4`` on each axis (``s =
    dx / 2^L`` its spacing): the pattern of the static zones
    (:func:`~smoothflow.geometry.refine`), which tiles the parent's cell.
    Each daughter has the mass ``m / 2^dim``, level ``L + 1`` and every
    other field of its parent (velocity, density, temperature), so mass
    and momentum are conserved exactly (a power-of-two division), and with
    the density carried by the continuity equation the pressure is
    unchanged by the split (Vacondio et al. 2013 keep the parent's density
    for the same reason). The particles of ``pairs`` (merged ones, level
    ``L - 1 / dim``: :func:`merge`) become the pair they were instead, two
    daughters of level ``L`` a spacing ``dx / 2^L`` apart on the first axis,
    so that none ends finer than its zone. The first daughter keeps the
    parent's id, the others take new ones after the largest; the daughters
    follow the kept rows, those of ``rows`` first. Smoothing lengths are
    left to the caller."""
    dim = pa.dim
    pairs = np.zeros(0, np.int64) if pairs is None else pairs
    keep = np.ones(pa.n, bool)
    keep[rows] = keep[pairs] = False
    # daughters at offsets in units of their spacing: the sub-cell centres +-1/2 on each
    # axis, or for a pair +-1/2 on the first
    cells = 2 * lattice([-0.5] * dim, [0.5] * dim, 0.5)
    two = np.zeros((2, dim))
    two[:, 0] = (-0.5, 0.5)
    parts, next_id = [], pa.id.max(initial=-1) + 1
    for parents, offsets, up in ((rows, cells, 1.0), (pairs, two, 1.0 / dim)):
        k = len(offsets)
        s = dx * 2.0 ** -(pa.level[parents] + up)  # the daughters' spacing
        kids = {name: np.repeat(a[parents], k, axis=0) for name, a in pa.arrays().items()}
        kids["x"] = (pa.x[parents, None, :] + s[:, None, None] * offsets[None]).reshape(-1, dim)
        kids["m"] = kids["m"] / k
        kids["level"] = kids["level"] + up
        ids = kids["id"].reshape(len(parents), k)
        ids[:, 1:] = np.arange(next_id, next_id + len(parents) * (k - 1)).reshape(-1, k - 1)
        next_id += len(parents) * (k - 1)
        parts.append(kids)
    new = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return _joined(pa, keep, new)


def merge(pa: Particles, i: np.ndarray, j: np.ndarray, d: np.ndarray) -> Particles:
    """The particles with each pair ``(i, j)`` (equal masses, ``d`` the
    separation ``x_j - x_i``, across a periodic face the nearest image)
    merged into one at their centre of mass, with their mass, their
    momentum (the mass-weighted velocity), their volume (the density
    ``m / (V_i + V_j)``) and their heat (the mass-weighted temperature):
    mass exactly (a sum of equal powers-of-two fractions) and momentum to
    round-off. The level falls by ``1 / dim`` (twice the mass). This is the
    merging of Muta & Ramachandran (2022), of mutually nearest pairs, who
    find it the least disruptive choice; the merged particle keeps the
    smaller id.

    References
    ----------
    A. Muta, P. Ramachandran, Comput. Methods Appl. Mech. Eng. 395 (2022)
    115019.
    """
    keep = np.ones(pa.n, bool)
    keep[i] = keep[j] = False
    new = {name: a[i].copy() for name, a in pa.arrays().items()}
    mi, mj = pa.m[i], pa.m[j]
    m = mi + mj
    w = (mj / m)[:, None]
    new["x"] = pa.x[i] + w * d
    new["v"] = pa.v[i] + w * (pa.v[j] - pa.v[i])
    new["m"] = m
    new["rho"] = m / (mi / pa.rho[i] + mj / pa.rho[j])
    if pa.T is not None:
        new["T"] = (mi * pa.T[i] + mj * pa.T[j]) / m
    new["level"] = pa.level[i] - 1.0 / pa.dim
    new["id"] = np.minimum(pa.id[i], pa.id[j])
    return _joined(pa, keep, new)


def _joined(pa: Particles, keep: np.ndarray, new: dict) -> Particles:
    """The kept rows of ``pa`` followed by the ``new`` rows."""
    return Particles(
        **{name: np.concatenate([a[keep], new[name]]) for name, a in pa.arrays().items()}
    )


def merge_pairs(
    pa: Particles, candidate: np.ndarray, domain: Domain
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mutually nearest pairs among the ``candidate`` particles of
    equal mass within :data:`MERGE_REACH` of their spacing: ``(i, j, x_j -
    x_i)``, each particle in at most one pair."""
    rows = np.nonzero(candidate)[0]
    if len(rows) < 2:
        return (np.zeros(0, np.int64),) * 2 + (np.zeros((0, pa.dim)),)
    x = pa.x[rows]
    spacing = (pa.m[rows] / pa.rho[rows]) ** (1.0 / pa.dim)
    nbrs = CellList(domain, MERGE_REACH * spacing.max())
    nbrs.build(x)
    a, b = pairs(nbrs, len(rows))
    d = nbrs.halo.append("x", x)[nbrs.nbr_j] - x[a]
    r = np.linalg.norm(d, axis=1)
    ok = (pa.m[rows][a] == pa.m[rows][b]) & (r < MERGE_REACH * spacing[a])
    a, b, d, r = a[ok], b[ok], d[ok], r[ok]
    # each one's nearest partner: the first of its rows by distance
    order = np.lexsort((r, a))
    first = np.ones(len(order), bool)
    first[1:] = a[order][1:] != a[order][:-1]
    best = order[first]
    nearest = np.full(len(rows), -1)
    nearest[a[best]] = b[best]
    mutual = best[(nearest[b[best]] == a[best]) & (a[best] < b[best])]
    return rows[a[mutual]], rows[b[mutual]], d[mutual]


def adapt(
    pa: Particles,
    zones,
    t: float,
    scheme,
    domain: Domain,
    omega: np.ndarray | None = None,
    cap: int = 0,
) -> tuple[Particles, int, int]:
    """Split the fluid particles coarser than the zones want where they
    are, unless at a free surface (:func:`split`, :func:`at_surface`),
    merge pairs of those finer than wanted within
    :data:`MERGE_MARGIN` coarse spacings of where they are
    (:func:`merge`, :func:`merge_pairs`), and grade the smoothing lengths
    anew (:func:`graded_h`). ``omega`` is the particles' vorticity (for
    :class:`Vorticity` criteria); with ``cap``, splits stop at ``cap``
    particles, those the shaped zones want first, then by vorticity.
    Returns the particles (``pa`` itself when nothing changed), the number
    of splits and of merges."""
    fluid = pa.fluid
    want = target_level(zones, pa.x, t, omega=omega)
    coarse = fluid & (pa.level < want - 1e-9)
    if coarse.any():  # a particle at a free surface splits once it is inside the fluid
        coarse[coarse] = ~at_surface(pa, np.nonzero(coarse)[0], scheme, domain)
    if cap and coarse.any():
        room = max(0, (cap - pa.n) // (2**pa.dim - 1))
        if coarse.sum() > room:
            shaped = [z for z in zones if not isinstance(z, Vorticity)]
            first = pa.level < target_level(shaped, pa.x, t) - 1e-9
            rank = np.where(first, np.inf, omega if omega is not None else 0.0)
            rows = np.nonzero(coarse)[0]
            coarse[:] = False
            coarse[rows[np.argsort(-rank[rows], kind="stable")[:room]]] = True
    if coarse.any():
        # a merged particle (level L - 1/dim) in a zone of level L becomes its pair again
        pair = coarse & (pa.level + 1.0 > want + 1e-9)
        whole, pair = np.nonzero(coarse & ~pair)[0], np.nonzero(pair)[0]
        kept = np.nonzero(~coarse)[0]
        pa = split(pa, whole, scheme.dx, pair)
        if omega is not None:  # the daughters take their parent's
            omega = np.concatenate(
                [omega[kept], np.repeat(omega[whole], 2**pa.dim), np.repeat(omega[pair], 2)]
            )
        fluid = pa.fluid
    fine = fluid & (pa.level > 0)
    fine[fine] = (
        pa.level[fine] - 1.0 / pa.dim
        >= target_level(
            zones, pa.x[fine], t, MERGE_MARGIN * scheme.dx, None if omega is None else omega[fine]
        )
        - 1e-9
    )
    i, j, d = merge_pairs(pa, fine, domain)
    if len(i):
        pa = merge(pa, i, j, d)
    splits, merges = int(coarse.sum()), len(i)
    if splits or merges:
        pa.h = graded_h(pa.x, scheme.h * 2.0**-pa.level, domain, scheme.h_slope)
        new = np.zeros(pa.n, bool)
        born = len(whole) * 2**pa.dim + 2 * len(pair) if splits else 0
        new[pa.n - born - merges :] = True  # split and merge append their rows
        # relax within two supports of the new particles, with the neighbours' neighbours
        # (and their surface test) around them: a subset within four supports
        near = _within(pa.x, pa.x[new], 4 * scheme.support, domain)
        pa.x[near] = relax(
            pa.x[near],
            pa.h[near],
            (pa.m / pa.rho)[near],
            pa.kind[near],
            domain,
            scheme,
            EVENT_RELAX,
            around=new[near],
        )
    return pa, splits, merges


def at_surface(pa: Particles, rows: np.ndarray, scheme, domain: Domain) -> np.ndarray:
    """Which of the fluid ``rows`` are at a free surface: their kernel sum
    over the fluid and the walls (which fill a support as fluid would) at
    the scheme's (coarsest) h, ``sum_j V_j W(x_ij, h)``, below
    :data:`SURFACE_SUM`.

    :func:`adapt` does not split them. Measured on the Buchner dam break
    (H/dx = 20 with a level-1 zone 0.6 H square at the impact wall, P1 at
    0.2 H): splitting every particle the zone holds, the pressure plateau
    was 0.388 against 0.547 measured (uniform H/dx = 40: 0.531) and the
    impact time 1.9 % off; splitting only those inside the fluid, 0.466 and
    0.5 % (uniform H/dx = 20: 0.509 and 0.6 %). Daughters of a surface
    particle make a new surface of finer spacing whose continuity density
    falls as it spreads. (Counting the fluid alone, so that particles beside
    a wall do not split either, gave 0.509, but then no boundary layer
    refines.)"""
    (y, period), (q, _) = _in_box(pa.x, domain), _in_box(pa.x[rows], domain)
    near = _tree(q, period).sparse_distance_matrix(
        _tree(y, period), scheme.support, output_type="ndarray"
    )
    w, _ = scheme.W(near["v"], scheme.h)
    volume = (pa.m / pa.rho)[near["j"]]
    return np.bincount(near["i"], w * volume, minlength=len(rows)) < SURFACE_SUM


def _within(x: np.ndarray, y: np.ndarray, r: float, domain: Domain) -> np.ndarray:
    """Which points ``x`` lie within ``r`` of a point ``y`` (across periodic
    faces too)."""
    (xb, period), (yb, _) = _in_box(x, domain), _in_box(y, domain)
    return np.isfinite(_tree(yb, period).query(xb, distance_upper_bound=r)[0])


def _tree(points: np.ndarray, period):
    """A :class:`scipy.spatial.cKDTree` of ``points`` with the ``boxsize``
    ``period`` (scipy.spatial is imported here, at the first refined run:
    0.4 s that every other process would pay at start)."""
    from scipy.spatial import cKDTree

    return cKDTree(points, boxsize=period)


def _in_box(x: np.ndarray, domain: Domain):
    """Positions from the box's lower corner, wrapped into ``[0, period)``
    on periodic axes, and the ``boxsize`` of a periodic :class:`cKDTree`
    (None without periodic axes)."""
    period = np.asarray(domain.period, float)[: x.shape[1]]
    y = x - np.asarray(domain.lo, float)[: x.shape[1]]
    wrap = period > 0
    y[:, wrap] = np.mod(y[:, wrap], period[wrap])
    y[:, wrap] = np.where(y[:, wrap] >= period[wrap], 0.0, y[:, wrap])
    return y, (period if wrap.any() else None)
