"""Channel flows between parallel plates, periodic along x.

``flow = "poiseuille"``: plates at rest at y = 0 and y = L, the fluid driven
by a body force F along x. ``flow = "couette"``: no body force, the plate at
y = L moves with V0 along x from t = 0. The fluid starts at rest; the
analytic transient solutions are those of Morris, Fox & Zhu (1997), see
:mod:`smoothflow.validation.analytic`. The defaults are Morris et al.'s:
L = 1 mm, nu = 1e-6 m^2/s, F = 1e-4 m/s^2 (u_max = 1.25e-5 m/s, Re = 0.0125)
and V0 = 1.25e-5 m/s.

Writes ``profiles.csv`` (y and u at each sampling time, with the analytic
value) at the times in ``sample_times``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..domain import Domain
from ..geometry import lattice
from ..output import atomic
from ..params import NumericsParams, default, param
from ..particles import FLUID, WALL, Particles
from ..schedules import TimeInterval
from ..walls import Planes
from .common import scheme_for, simulation_for

SUMMARY = "Poiseuille or Couette flow between plates, periodic in x (Morris et al. 1997)"
EXPECTED_RUNTIME = {"channel": "about 20 s on 2 cores (L/dx = 40 to t = 1 s)"}


@dataclass(frozen=True)
class Params(NumericsParams):
    flow: str = param(
        "poiseuille",
        "driven by a body force or by the moving upper plate",
        choices=("poiseuille", "couette"),
    )
    L: float = param(1.0e-3, "distance between the plates", "m", lo=0.0, lo_open=True)
    resolution: int = param(40, "particles across the channel, L / dx", lo=4, hi=2000)
    length: int = param(12, "periodic length of the channel in particle spacings", lo=4, hi=10000)
    F: float = param(1.0e-4, "body force per unit mass along x (Poiseuille)", "m/s^2", lo=0.0)
    V0: float = param(1.25e-5, "velocity of the upper plate (Couette)", "m/s", lo=0.0)
    mu: float = default(NumericsParams, "mu", 1.0e-3, lo_open=True)
    alpha: float = default(NumericsParams, "alpha", 0.0)
    g: float = default(NumericsParams, "g", 0.0)
    end_time: float = default(NumericsParams, "end_time", 1.0)
    output_interval: float = default(NumericsParams, "output_interval", 0.25)
    sample_times: str = param(
        "0.0225,0.045,0.1125,1.0", "comma-separated times of the velocity profiles", "s"
    )


def sample_times(p: Params) -> list[float]:
    """The profile times of ``p`` that fall within the run."""
    try:
        times = sorted(float(t) for t in p.sample_times.split(",") if t.strip())
    except ValueError:
        raise ValueError(
            f"sample_times = {p.sample_times!r}: expected comma-separated numbers"
        ) from None
    return [t for t in times if 0 < t <= p.end_time + 1e-12]


def u_max(p: Params) -> float:
    """The velocity scale: steady centre-line speed F L^2 / (8 nu), or V0."""
    nu = p.mu / p.rho0
    return p.F * p.L**2 / (8 * nu) if p.flow == "poiseuille" else p.V0


def build(p: Params, out=None):
    if p.dim != 2:
        raise ValueError(f"dim = {p.dim}: the channel case is 2D")
    dx = p.L / p.resolution
    Lx = p.length * dx
    fluid = lattice([0.0, 0.0], [Lx, p.L], dx)
    pad = p.wall_layers * dx
    below = lattice([0.0, -pad], [Lx, 0.0], dx)
    above = lattice([0.0, p.L], [Lx, p.L + pad], dx)
    U = u_max(p)
    scheme = scheme_for(p, dx, U, g=(p.F if p.flow == "poiseuille" else 0.0, -p.g))
    v_top = np.array([p.V0 if p.flow == "couette" else 0.0, 0.0])
    mass = p.rho0 * dx**2
    pa = Particles.concat(
        Particles(x=fluid, v=0.0, m=mass, rho=p.rho0, kind=FLUID),
        Particles(x=below, v=0.0, m=mass, rho=p.rho0, kind=WALL),
        Particles(x=above, v=v_top, m=mass, rho=p.rho0, kind=WALL),
    )
    domain = Domain([0.0, -pad - dx], [Lx, p.L + pad + dx], [True, False])
    walls = Planes([[0.0, 0.0], [0.0, p.L]], [[0.0, 1.0], [0.0, -1.0]], p.restitution)
    sim = simulation_for(p, pa, domain, scheme, out, f"{p.flow} flow", walls=walls)
    sim.record(ProfileRecorder(sim, p))
    return sim


class ProfileRecorder:
    """Fluid velocity u_x(y) at the sampling times, with the analytic value."""

    name = "profiles"

    def __init__(self, sim, p: Params):
        self.sim, self.p = sim, p
        self.times = sample_times(p)
        self.profiles: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def attach(self) -> None:
        for t in self.times:
            self.sim.add_callback(self._at(t), TimeInterval(np.inf, start=t), name=f"profile_{t:g}")
        self.sim.finals.append(self.write)

    def _at(self, t):
        def sample(sim):
            pa = sim.particles
            f = pa.fluid
            self.profiles[t] = (pa.x[f, 1].copy(), pa.v[f, 0].copy())

        return sample

    def state(self) -> dict[str, np.ndarray]:
        """The profiles sampled so far, for checkpoints."""
        out = {"t": np.array(list(self.profiles), float)}
        for k, (y, u) in enumerate(self.profiles.values()):
            out[f"y{k}"], out[f"u{k}"] = y, u
        return out

    def restore(self, state: dict) -> None:
        self.profiles = {
            float(t): (state[f"y{k}"], state[f"u{k}"]) for k, t in enumerate(state["t"])
        }

    def exact(self, y, t):
        from ..validation.analytic import couette, poiseuille

        p = self.p
        nu = p.mu / p.rho0
        if p.flow == "poiseuille":
            return poiseuille(y, t, F=p.F, nu=nu, L=p.L)
        return couette(y, t, V0=p.V0, nu=nu, L=p.L)

    def errors(self) -> dict[float, float]:
        """``max_i |u_i - u_exact(y_i, t)| / u_max`` at each sampled time."""
        U = u_max(self.p)
        return {
            t: float(np.abs(u - self.exact(y, t)).max() / U) for t, (y, u) in self.profiles.items()
        }

    def write(self, sim) -> None:
        if sim.out is None:
            return
        with atomic(Path(sim.out) / "profiles.csv") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "y_m", "u_sph_m_s", "u_exact_m_s"])
            for t, (y, u) in self.profiles.items():
                order = np.argsort(y)
                for yk, uk, ek in zip(y[order], u[order], self.exact(y[order], t)):
                    w.writerow([f"{t:.6g}", f"{yk:.6g}", f"{uk:.6g}", f"{ek:.6g}"])
