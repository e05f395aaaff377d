"""Checks before the first step: can the output be written, and is the set-up
physically sensible.

:func:`output_problems` returns errors (the run must not start);
:func:`warnings` returns doubts with their numbers (the run may go on).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .neighbours import CellList
from .particles import WALL
from .simulation import KEEP_CHECKPOINTS
from .timestep import CFL

#: h / dx ranges commonly used with each kernel: the cubic spline pairs
#: particles beyond about 1.5 (Monaghan 2005, Rep. Prog. Phys. 68); the
#: quintic spline is used at h = dx (Morris et al. 1997); the Wendland
#: kernels need more neighbours and do not pair (Dehnen & Aly 2012).
H_RANGE = {
    "cubic": (1.0, 1.5),
    "quintic": (0.9, 1.3),
    "wendland_c2": (1.2, 2.0),
    "wendland_c4": (1.3, 2.4),
}
#: fewer particles than this across the fluid's thinnest extent is too coarse
MIN_ACROSS = 10


def writable_folder(out: Path) -> str | None:
    """Create ``out`` and write a probe file there; the problem, or None."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".smoothflow-write-test"
        probe.write_bytes(b"x")
        probe.unlink()
    except OSError as exc:
        return f"--out {out}: cannot write there ({exc.strerror or exc})"
    return None


def output_bytes(sim) -> tuple[int, int, int]:
    """Estimated bytes of one snapshot (VTU + HDF5), of one checkpoint, and
    in all for the run's schedule (snapshots at every output interval and
    at the ends, the checkpoints kept plus the one being written)."""
    pa = sim.particles
    per_particle = (
        sum(a.itemsize * (a.size // max(pa.n, 1)) for a in pa.arrays().values()) + 8
    )  # + speed
    snapshot = 2 * pa.n * per_particle
    checkpoint = pa.n * (
        per_particle + 2 * 8 * pa.dim
    )  # + acceleration and neighbour-list positions
    count = (int(sim.t_end / sim.output_interval) if sim.output_interval > 0 else 0) + 2
    return snapshot, checkpoint, count * snapshot + (KEEP_CHECKPOINTS + 1) * checkpoint


def output_problems(sim) -> list[str]:
    """Errors about the run's output folder: not enough free disk for
    :func:`output_bytes`."""
    if sim.out is None:
        return []
    snapshot, ckpt, total = output_bytes(sim)
    free = shutil.disk_usage(sim.out).free
    if total > free:
        return [
            f"--out {sim.out}: the run needs about {total / 1e9:.3g} GB (snapshots of {snapshot / 1e6:.3g} MB, "
            f"checkpoints of {ckpt / 1e6:.3g} MB) but only {free / 1e9:.3g} GB is free; raise "
            f"output_interval or free some space"
        ]
    return []


def warnings(sim) -> list[str]:
    """Doubts about the set-up, each with its numbers: Mach number above
    0.1, h/dx outside the kernel's usual range, too few particles across the
    fluid, a fixed dt above the acoustic limit, fluid overlapping walls,
    gravity pointing at no wall or sideways in an open container, a
    refinement zone too narrow for its level."""
    sc, pa, out = sim.scheme, sim.particles, []
    if sc.u_ref > 0 and sc.u_ref / sc.c0 > 0.1:
        out.append(
            f"estimated Mach number {sc.u_ref / sc.c0:.3g} > 0.1 (expected top speed {sc.u_ref:.3g} m/s, "
            f"c0 = {sc.c0:.3g} m/s): density errors of order Mach^2 = {(sc.u_ref / sc.c0) ** 2:.1%}; "
            f"c0 >= {10 * sc.u_ref:.3g} m/s keeps them below 1 %"
        )
    dx = sc.dx
    if dx > 0:
        lo, hi = H_RANGE[sc.kernel]
        if not lo <= sc.h / dx <= hi:
            out.append(
                f"h / dx = {sc.h / dx:.3g} is outside {lo}..{hi}, the usual range of the {sc.kernel} kernel"
            )
        fluid = pa.x[pa.fluid]
        if fluid.shape[0]:
            extent = np.ptp(fluid, axis=0) + dx
            d = int(np.argmin(extent))
            if extent[d] / dx < MIN_ACROSS:
                out.append(
                    f"only {extent[d] / dx:.0f} particles across the fluid along axis {d} "
                    f"({extent[d]:.3g} m at dx = {dx:.3g} m); fewer than {MIN_ACROSS} resolve little"
                )
    pol = sim.policy
    if pol.dt_fixed > 0:
        limits = sim.step_limits(sc.u_ref, float(np.linalg.norm(sc.g)))
        name = min(limits, key=limits.get)
        stable = CFL * limits[name]
        if pol.dt_fixed > stable:
            out.append(
                f"fixed dt = {pol.dt_fixed:.3g} s is above the {name} stability limit "
                f"{CFL} x {limits[name]:.3g} = {stable:.3g} s"
            )
    if dx > 0:
        out += _overlaps(sim, dx)
        out += _up(pa, np.asarray(sc.g, float), dx, sim.domain.periodic)
    if "refine" in pa.groups:
        out += _graded(pa, sc.h, sc.h_slope)
    return out


def _closed(pa, dx: float) -> dict[tuple[int, int], float]:
    """For each axis direction (axis, sign): the fraction of the fluid's
    lattice columns along that axis with a wall particle beyond the fluid's
    last particle in that direction (1: the walls close that side)."""
    out = {}
    fluid, walls = pa.x[pa.fluid], pa.x[pa.kind == WALL]
    for axis in range(pa.dim):
        cells = np.rint(np.delete(np.vstack([fluid, walls]), axis, axis=1) / dx)
        column = np.unique(cells, axis=0, return_inverse=True)[1].ravel()
        wet = np.unique(column[: len(fluid)])
        for sign in (-1, 1):
            reach = np.full(column.max() + 1, -np.inf)
            np.maximum.at(reach, column[: len(fluid)], sign * fluid[:, axis])
            beyond = np.zeros(column.max() + 1, bool)
            beyond[column[len(fluid) :][sign * walls[:, axis] > reach[column[len(fluid) :]]]] = True
            out[axis, sign] = float(beyond[wet].mean())
    return out


def _up(pa, g: np.ndarray, dx: float, periodic) -> list[str]:
    """Gravity that points at no wall below most of the fluid (it falls out
    of the domain), or at a wall while the container is open on another side
    (its top: up is another axis, as for a z-up scene run with y up).
    Periodic axes are neither open nor closed."""
    if not (pa.fluid.any() and (pa.kind == WALL).any() and g.any()):
        return []
    axis = int(np.argmax(np.abs(g)))
    if periodic[axis]:
        return []
    down = (axis, int(np.sign(g[axis])))
    closed = _closed(pa, dx)
    name = "xyz"
    where = f"gravity [{', '.join(f'{c:g}' for c in g)}] m/s^2 points along {'-+'[down[1] > 0]}{name[axis]}"
    if closed[down] < 0.5:
        return [
            f"{where}, but there is no wall below {1 - closed[down]:.0%} of the fluid: it will fall out "
            'of the domain; is another axis up (up = "z" or gravity in a scene)?'
        ]
    open_sides = [
        f"{'-+'[s > 0]}{name[a]}" for (a, s), f in closed.items() if f < 0.5 and not periodic[a]
    ]
    if closed[axis, -down[1]] >= 0.5 and open_sides:
        return [
            f"{where}, but the walls close the fluid's container on every side except "
            f'{", ".join(open_sides)}: is {open_sides[0][1]} up (up = "{open_sides[0][1]}" in a scene)?'
        ]
    return []


def _graded(pa, h: float, slope: float) -> list[str]:
    """Refinement levels none of whose fluid particles reaches the level's
    own smoothing length ``h / 2^L``: the zone is narrower than twice the
    graded transition (:func:`smoothflow.refinement.graded_h`), so its
    particles have the finer spacing but hardly a finer kernel."""
    out = []
    for L in np.unique(pa.level[pa.fluid]):
        own = h / 2.0**L
        hs = pa.h[pa.fluid & (pa.level == L)]
        if L > 0 and hs.min() > own * (1 + 1e-9):
            out.append(
                f"no fluid particle of refinement level {L} reaches its smoothing length h / 2^{L} = "
                f"{own:.3g} m (theirs: {hs.min():.3g}..{hs.max():.3g} m): its zone is narrower "
                f"than twice the graded transition of {(h - own) / slope:.3g} m, so it gives the "
                f"finer spacing but hardly a finer kernel; make the zone larger or h_slope steeper"
            )
    return out


def _overlaps(sim, dx: float) -> list[str]:
    """Fluid particles closer than dx / 2 to a wall particle (half the finer
    of their spacings ``dx / 2^level`` at variable resolution), or on the
    far side of a collision plane."""
    pa, out = sim.particles, []
    walls = pa.kind == WALL
    if walls.any() and pa.fluid.any():
        near = CellList(sim.domain, 0.5 * dx)
        near.update(pa.x)
        i = np.repeat(np.arange(pa.n), np.diff(near.nbr_start))
        hit = pa.fluid[i] & near.halo.append("kind", walls)[near.nbr_j]
        if "refine" in pa.groups:
            spacing = near.halo.append("dx", dx / 2.0**pa.level)
            r = np.linalg.norm(pa.x[i] - near.halo.append("x", pa.x)[near.nbr_j], axis=1)
            hit &= r < 0.5 * np.minimum(spacing[i], spacing[near.nbr_j])
        if hit.any():
            ids = np.unique(pa.id[i[hit]])
            out.append(
                f"{ids.size} fluid particles lie closer than dx/2 = {0.5 * dx:.3g} m to a wall particle "
                f"(first ids {ids[:5].tolist()}): fluid placed overlapping a wall"
            )
    if sim.model.walls is not None:
        beyond = sim.model.walls.outside(pa.x[pa.fluid])
        if beyond.any():
            out.append(
                f"{int(beyond.sum())} fluid particles start beyond a wall plane "
                f"(first ids {pa.id[pa.fluid][beyond][:5].tolist()})"
            )
    return out
