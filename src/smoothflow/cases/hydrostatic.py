"""Hydrostatic tank: water at rest under gravity; p(y) = rho0 g (H - y).

Writes ``pressure.csv`` and ``pressure.png``: the kernel-interpolated
pressure along the vertical centre line at the end, against rho0 g (H - y).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..diagnostics import interpolate
from ..geometry import lattice
from ..output import atomic, pyplot, save_figure
from ..params import NumericsParams, default, param
from ..particles import FLUID, WALL
from .common import tank_run

SUMMARY = "water at rest in a tank; pressure profile vs rho g (H - y)"
EXPECTED_RUNTIME = {
    "hydrostatic": "about 15 s on 2 cores (2.2k particles to t = 2 s)",
    "hydrostatic_3d": "about 1 min on 2 cores (10k particles to t = 1 s)",
}


@dataclass(frozen=True)
class Params(NumericsParams):
    H: float = param(1.0, "water depth", "m", lo=0.0, lo_open=True)
    resolution: int = param(40, "particles across the depth, H / dx", lo=4, hi=2000)
    width: float = param(1.0, "tank width / H", lo=0.1, hi=100.0)
    tank_height: float = param(1.2, "height of the tank walls / H", lo=1.0, hi=100.0)
    end_time: float = default(NumericsParams, "end_time", 2.0)
    output_interval: float = default(NumericsParams, "output_interval", 0.5)


@dataclass(frozen=True)
class Params3D(Params):
    dim: int = default(Params, "dim", 3)
    resolution: int = default(Params, "resolution", 16)
    end_time: float = default(Params, "end_time", 1.0)


def build(p: Params, out=None):
    dx = p.H / p.resolution
    W = p.width * p.H
    tank = [W, p.tank_height * p.H] + ([W] if p.dim == 3 else [])
    fluid = lattice([0.0] * p.dim, [W, p.H] + ([W] if p.dim == 3 else []), dx)
    u_ref = np.sqrt(2.0 * p.g * p.H)
    sim = tank_run(p, fluid, p.H, tank, p.tank_height * p.H, dx, u_ref, out, "hydrostatic tank")
    if sim.out is not None:
        sim.finals.append(lambda s: write_profile(s, p))
    return sim


def profile(sim, p: Params, n: int = 41) -> tuple[np.ndarray, np.ndarray]:
    """Pressure on the vertical centre line, y from 0 to H, interpolated
    from fluid and wall particles (wall pressures come from the wall model)."""
    dim = p.dim
    y = np.linspace(0.0, p.H, n)
    pts = np.zeros((n, dim))
    pts[:, 0] = 0.5 * p.width * p.H
    pts[:, 1] = y
    if dim == 3:
        pts[:, 2] = 0.5 * p.width * p.H
    pa = sim.particles
    return y, interpolate(pa, pts, pa.p, sim.scheme.W, sim.scheme.h, kinds=(FLUID, WALL))


def write_profile(sim, p: Params) -> None:
    plt = pyplot()

    y, pr = profile(sim, p)
    exact = p.rho0 * p.g * (p.H - y)
    path = Path(sim.out) / "pressure.csv"
    with atomic(path) as f:
        w = csv.writer(f)
        w.writerow(["y_m", "p_sph_Pa", "p_exact_Pa"])
        w.writerows(zip(y, pr, exact))
    fig, ax = plt.subplots(figsize=(4.5, 5), dpi=120)
    ax.plot(exact, y, "k-", label=r"$\rho_0 g (H - y)$")
    ax.plot(pr, y, "o", mfc="none", ms=4, label=f"smoothflow, t = {sim.t:.2f} s")
    ax.set_xlabel("p [Pa]")
    ax.set_ylabel("y [m]")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path.with_suffix(".png"))
    plt.close(fig)
