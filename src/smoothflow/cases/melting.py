"""Melting: a stiff viscoplastic block on a heated floor slumps as it warms.

A square block (side ``a``) of a Mendes & Dutra (2004) fluid, cold and
stiff, stands in the middle of a long floor held at ``T_floor``; the side
walls insulate. Heat conducts up into it (Cleary & Monaghan 1999), and the
temperature-dependent viscosity ``exp(-beta_T (T - T_ref))`` (which scales
the yield stress and the consistency alike) lets the warm base yield: the
block sags from below and spreads over the hot floor, as in the melting
animations of Paiva et al. (2006). The cold plug (up to ``mu0`` = 1e5 Pa s)
is integrated with ``viscosity = implicit``. Writes ``slump.csv`` and
``slump.png`` (height, spread and mean temperature against time); render
the movie with ``smoothflow render RUN_DIR --field temperature``.

The thermal diffusivity, 5e-4 m^2/s, is chosen for a demonstration (some
5,000 times a paraffin wax's, about 1e-7 m^2/s), so the block warms in
seconds of simulated time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import lattice
from ..measure import Table
from ..output import pyplot
from ..params import NumericsParams, default, param
from ..particles import WALL
from .common import tank_run

SUMMARY = "a stiff viscoplastic block melting on a heated floor (heat conduction, viscosity falling with T)"
EXPECTED_RUNTIME = {"melting": "about 2 min on one core (400 fluid particles to t = 3 s)"}


@dataclass(frozen=True)
class Params(NumericsParams):
    a: float = param(0.1, "block side a", "m", lo=0.0, lo_open=True)
    resolution: int = param(20, "particles across the block, a / dx", lo=4, hi=1000)
    floor_length: float = param(
        8.0, "floor length / a (the block stands in the middle)", lo=1.0, hi=100.0
    )
    T_floor: float = param(373.15, "temperature the floor is held at", "K", lo=0.0)
    heat: str = default(NumericsParams, "heat", "cleary_monaghan")
    conductivity: float = default(NumericsParams, "conductivity", 500.0)
    heat_capacity: float = default(NumericsParams, "heat_capacity", 1000.0)
    T0: float = default(
        NumericsParams,
        "T0",
        273.15,
        help="initial temperature of the block (and of insulating walls)",
    )
    T_ref: float = default(NumericsParams, "T_ref", 273.15)
    beta_T: float = default(NumericsParams, "beta_T", 0.05)
    rheology: str = default(NumericsParams, "rheology", "mendes_dutra")
    tau0: float = default(NumericsParams, "tau0", 1000.0)
    K: float = default(NumericsParams, "K", 10.0)
    jump_number: float = default(NumericsParams, "jump_number", 1e4)
    viscosity: str = default(NumericsParams, "viscosity", "implicit")
    alpha: float = default(NumericsParams, "alpha", 0.0)
    end_time: float = default(NumericsParams, "end_time", 3.0)
    output_interval: float = default(NumericsParams, "output_interval", 0.05)
    shape_interval: float = param(
        0.02, "sampling interval of the block's height and spread", "s", lo=0.0, lo_open=True
    )


def build(p: Params, out=None):
    if p.dim != 2:
        raise ValueError(f"dim = {p.dim}: the melting case is 2D")
    dx = p.a / p.resolution
    L = p.floor_length * p.a
    x0 = 0.5 * (L - p.a)
    fluid = lattice([x0, 0.0], [x0 + p.a, p.a], dx)
    u_ref = np.sqrt(2.0 * p.g * p.a)
    sim = tank_run(p, fluid, p.a, [L, 2.0 * p.a], 2.0 * p.a, dx, u_ref, out, "melting block")
    if sim.scheme.heat is not None:
        pa = sim.particles
        floor = (pa.kind == WALL) & (pa.x[:, 1] < 0.0)
        pa.T[floor], pa.k[floor] = p.T_floor, p.conductivity
    sim.record(SlumpRecorder(sim, p, dx))
    return sim


class SlumpRecorder(Table):
    """The block's height (top of the highest fluid particle), its spread
    along the floor (x extent), the fluid's mean temperature and its
    largest speed, into ``slump.csv``; ``slump.png`` at the end."""

    def __init__(self, sim, p: Params, dx: float):
        super().__init__(
            sim,
            "slump",
            ["t_s", "height_m", "spread_m", "mean_T_K", "max_speed_m_s"],
            p.shape_interval,
        )
        self.p, self.dx = p, dx

    def sample(self, sim) -> None:
        pa = sim.particles
        f = pa.fluid
        x = pa.x[f]
        mean_T = pa.T[f].mean() if pa.T is not None else np.nan
        self.add(
            [
                sim.t,
                x[:, 1].max() + 0.5 * self.dx,
                np.ptp(x[:, 0]) + self.dx,
                mean_T,
                np.linalg.norm(pa.v[f], axis=1).max(),
            ]
        )

    def figure(self, sim, rows: np.ndarray):
        fig, (ax, ax_T) = pyplot().subplots(2, 1, figsize=(7, 6), dpi=110, sharex=True)
        ax.plot(rows[:, 0], rows[:, 1] / self.p.a, label="height / a")
        ax.plot(rows[:, 0], rows[:, 2] / self.p.a, label="spread / a")
        ax.set_ylabel("size / a")
        ax.legend()
        ax_T.plot(rows[:, 0], rows[:, 3], label="mean fluid temperature")
        ax_T.axhline(self.p.T_floor, color="k", ls="--", lw=1, label="floor")
        ax_T.set_ylabel("T [K]")
        ax_T.set_xlabel("t [s]")
        ax_T.legend()
        for a in (ax, ax_T):
            a.grid(alpha=0.3)
        ax.set_title(f"Melting block, a/dx = {self.p.resolution}")
        return fig
