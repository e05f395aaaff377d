"""Dam break: a water column a wide and 2a high collapses in a tank 4a long.

The geometry of Martin & Moyce (1952), n^2 = 2. Writes ``front.csv`` (t and
the surge-front position) and ``front.png``: Z = x/a against
T = t sqrt(2 g / a) over both digitisations of the experiment, as computed
and shifted later by :data:`TIME_SHIFT`.

The experiment lags an ideal instantaneous release (the gate takes time to
open), so the raw comparison runs ahead early on; Lethe's comparison of the
same data adds a time correction of 0.175 to its simulation times, and we
show the curve shifted by the same amount in T, always beside the raw one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..diagnostics import front_position
from ..geometry import lattice
from ..measure import Table
from ..output import pyplot
from ..params import NumericsParams, default, param
from ..reference import martin_moyce
from .common import tank_run

SUMMARY = "water column collapse (Martin & Moyce 1952), surge front vs experiment"


@dataclass(frozen=True)
class Params(NumericsParams):
    a: float = param(1.0, "column width a", "m", lo=0.0, lo_open=True)
    resolution: int = param(50, "particles across the column width, a / dx", lo=4, hi=2000)
    column_ratio: float = param(2.0, "column height / a", lo=0.1, hi=10.0)
    tank_length: float = param(4.0, "tank length / a", lo=1.0, hi=100.0)
    tank_height: float = param(2.5, "height of the tank walls / a", lo=0.1, hi=100.0)
    depth: float = param(1.0, "tank and column depth / a (3D only)", lo=0.0, lo_open=True)
    front_interval: float = param(
        0.01, "sampling interval of the surge front", "s", lo=0.0, lo_open=True
    )


@dataclass(frozen=True)
class Params3D(Params):
    dim: int = default(Params, "dim", 3)
    resolution: int = default(Params, "resolution", 20)
    tank_height: float = default(Params, "tank_height", 2.0)
    end_time: float = default(Params, "end_time", 0.5)
    output_interval: float = default(Params, "output_interval", 0.1)


#: time shift in T = t sqrt(2g/a) applied to the shifted comparison (stated wherever used)
TIME_SHIFT = 0.175

EXPECTED_RUNTIME = {
    "dam_break": "about 1 min on 2 cores (6.4k particles to t = 1 s)",
    "dam_break_3d": "about 5 min on 2 cores (50k particles to t = 0.5 s)",
}


def build(p: Params, out=None):
    dx = p.a / p.resolution
    H = p.column_ratio * p.a
    tank = [p.tank_length * p.a, p.tank_height * p.a] + ([p.depth * p.a] if p.dim == 3 else [])
    block_hi = [p.a, H] + ([p.depth * p.a] if p.dim == 3 else [])
    fluid = lattice([0.0] * p.dim, block_hi, dx)
    u_ref = np.sqrt(2.0 * p.g * H)  # free-fall speed from the column top
    sim = tank_run(p, fluid, H, tank, p.tank_height * p.a, dx, u_ref, out, "dam break")
    sim.record(FrontRecorder(sim, p))
    return sim


class FrontRecorder(Table):
    """Samples the surge front into ``front.csv`` (t, x, and the
    dimensionless T = t sqrt(2g/a), Z = x/a) and plots it against Martin &
    Moyce at the end."""

    def __init__(self, sim, p: Params):
        super().__init__(sim, "front", ["t_s", "front_x_m", "T", "Z"], p.front_interval)
        self.p = p

    def sample(self, sim) -> None:
        x = front_position(sim.particles, sim.scheme.support)
        self.add([sim.t, x, sim.t * np.sqrt(2 * self.p.g / self.p.a), x / self.p.a])

    def TZ(self) -> np.ndarray:
        """Rows (T, Z) of the samples so far."""
        return self.array()[:, 2:4]

    def figure(self, sim, rows: np.ndarray):
        TZ = rows[:, 2:4]
        fig, ax = pyplot().subplots(figsize=(6, 4.5), dpi=120)
        ax.plot(TZ[:, 0], TZ[:, 1], "-", label=f"smoothflow, a/dx = {self.p.resolution}")
        ax.plot(
            TZ[:, 0] + TIME_SHIFT,
            TZ[:, 1],
            "--",
            label=f"same, shifted by $\\Delta T$ = {TIME_SHIFT}",
        )
        for which, mk in (("pysph", "o"), ("lethe", "s")):
            ref = martin_moyce(which)
            ax.plot(
                ref[:, 0],
                ref[:, 1],
                mk,
                mfc="none",
                label=f"Martin & Moyce 1952 ({which} digitisation)",
            )
        ax.set_xlim(0, TZ[-1, 0])
        ax.set_ylim(1, self.p.tank_length + 0.2)
        ax.set_xlabel(r"$T = t\sqrt{2g/a}$")
        ax.set_ylabel(r"$Z = x_{front}/a$")
        ax.set_title("Dam break surge front")
        ax.grid(alpha=0.3)
        ax.legend()
        return fig


def front_error(TZ: np.ndarray, which: str, T_range=(0.5, 2.5), shift: float = 0.0) -> np.ndarray:
    """Relative error ``|Z_sim - Z_exp| / Z_exp`` at the experimental points with
    T in ``T_range``, the simulation linearly interpolated in T and delayed
    by ``shift`` (0: raw comparison)."""
    ref = martin_moyce(which)
    sel = (ref[:, 0] >= T_range[0]) & (ref[:, 0] <= T_range[1])
    z_sim = np.interp(ref[sel, 0], TZ[:, 0] + shift, TZ[:, 1])
    return np.abs(z_sim - ref[sel, 1]) / ref[sel, 1]
