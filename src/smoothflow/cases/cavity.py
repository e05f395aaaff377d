"""Lid-driven cavity: a closed unit square whose lid slides at U along +x.

Fluid fills ``[0, L]^2`` at rest; three wall layers surround it. The wall
particles above the lid (y > L, corners included, as in PySPH's and
jax-sph's set-ups) carry the velocity ``(U, 0)`` without moving: through
the Adami et al. (2012) ghost velocities the no-slip condition then holds
against a moving wall. ``Re = U L / nu``. The reference at steady state is
Ghia, Ghia & Shin (1982), see :func:`smoothflow.reference.ghia`.

Writes ``centrelines.csv``: u along x = L/2 and v along y = L/2 at the
end (``s`` the position along the line / L), by Shepard interpolation,
beside Ghia's values where they tabulate the Reynolds number.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..diagnostics import interpolate
from ..domain import Domain
from ..geometry import lattice
from ..output import atomic
from ..params import default, param
from ..particles import FLUID, WALL, Particles
from ..walls import Planes
from .common import ViscousFlowParams, scheme_for, simulation_for

SUMMARY = "lid-driven cavity, Re = U L / nu, centre-line velocities vs Ghia et al. 1982"
EXPECTED_RUNTIME = {"cavity": "about 14 min on 2 cores (100 x 100, Re = 100, to t = 15)"}


@dataclass(frozen=True)
class Params(ViscousFlowParams):
    U: float = param(1.0, "lid velocity", "m/s", lo=0.0, lo_open=True)
    L: float = param(1.0, "side of the cavity", "m", lo=0.0, lo_open=True)
    resolution: int = param(100, "particles along each side, L / dx", lo=8, hi=4000)
    end_time: float = default(ViscousFlowParams, "end_time", 15.0)
    output_interval: float = default(ViscousFlowParams, "output_interval", 1.0)


def build(p: Params, out=None):
    if p.dim != 2:
        raise ValueError(f"dim = {p.dim}: the cavity case is 2D")
    dx = p.L / p.resolution
    p = replace(p, mu=p.rho0 * p.U * p.L / p.Re)
    pad = p.wall_layers * dx
    fluid = lattice([0.0, 0.0], [p.L, p.L], dx)
    box = lattice([-pad, -pad], [p.L + pad, p.L + pad], dx)
    inside = np.all((box > 0.0) & (box < p.L), axis=1)
    wall = box[~inside]
    v_wall = np.zeros_like(wall)
    v_wall[wall[:, 1] > p.L, 0] = p.U
    mass = p.rho0 * dx**2
    pa = Particles.concat(
        Particles(x=fluid, v=0.0, m=mass, rho=p.rho0, kind=FLUID),
        Particles(x=wall, v=v_wall, m=mass, rho=p.rho0, kind=WALL),
    )
    scheme = scheme_for(p, dx, p.U, g=(0.0, -p.g))
    domain = Domain([-pad - dx, -pad - dx], [p.L + pad + dx, p.L + pad + dx], [False, False])
    faces = Planes(
        [[0.0, 0.0], [0.0, 0.0], [p.L, 0.0], [0.0, p.L]],
        [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]],
        p.restitution,
    )
    sim = simulation_for(
        p, pa, domain, scheme, out, f"lid-driven cavity, Re = {p.Re:g}", walls=faces
    )
    if sim.out is not None:
        sim.finals.append(lambda s: write_centrelines(s, p))
    return sim


def centrelines(sim, p: Params, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u(L/2, s L) / U and v(s L, L/2) / U for fractions ``s`` of the side,
    Shepard-interpolated from the fluid particles."""
    pa, h, k = sim.particles, sim.scheme.h, sim.scheme.W
    half = np.full_like(s, 0.5 * p.L)
    u = interpolate(pa, np.column_stack([half, s * p.L]), pa.v[:, 0], k, h) / p.U
    v = interpolate(pa, np.column_stack([s * p.L, half]), pa.v[:, 1], k, h) / p.U
    return u, v


def write_centrelines(sim, p: Params) -> None:
    from ..reference import ghia

    rows = []
    for col, line in enumerate(("u", "v")):
        try:
            s, ref = ghia(line, p.Re)
        except ValueError:  # an Re Ghia et al. did not tabulate: the profile alone
            s = np.linspace(0.0, 1.0, 41)[1:-1]
            ref = np.full_like(s, np.nan)
        rows += zip([line] * len(s), s, centrelines(sim, p, s)[col], ref)
    with atomic(Path(sim.out) / "centrelines.csv") as f:
        w = csv.writer(f)
        w.writerow(["component", "s", "sph_over_U", "ghia_over_U"])
        w.writerows(
            [(c, f"{a:.5g}", f"{b:.6g}", "" if np.isnan(r) else f"{r:.6g}") for c, a, b, r in rows]
        )
