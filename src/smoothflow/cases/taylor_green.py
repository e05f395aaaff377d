"""Taylor-Green vortex in the unit periodic box, 2D and 3D.

2D: u = -U e^{bt} cos 2 pi x sin 2 pi y, v = U e^{bt} sin 2 pi x cos 2 pi y,
p = -(rho U^2 / 4) e^{2bt} (cos 4 pi x + cos 4 pi y), b = -8 pi^2 / Re, an
exact solution. The particles start on a lattice with the exact velocity
and with the density of the exact pressure through the EOS. No walls, no
body force. With ``band_level = L``, the band :data:`BAND` across the box
has particles of spacing dx / 2^L (graded h, relaxed interfaces; they split
and merge as the flow crosses its edges: :mod:`smoothflow.refinement`).

3D (``taylor_green_3d``, Brachet et al. 1983, J. Fluid Mech. 130, 411, on
the unit box): u = U sin 2 pi x cos 2 pi y cos 2 pi z, v = -U cos 2 pi x
sin 2 pi y cos 2 pi z, w = 0, p = (rho U^2 / 16) (cos 4 pi x + cos 4 pi y)
(cos 4 pi z + 2): no exact solution; its kinetic energy decays at first
at the linear (Stokes) rate 2 nu k^2 = 24 pi^2 / Re (k^2 = 3 (2 pi)^2), then faster as the
vortices stretch (:func:`smoothflow.validation.analytic.taylor_green_3d_energy`
computes it spectrally).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..domain import Domain
from ..geometry import lattice, refine
from ..params import default, param
from ..particles import FLUID, Particles
from .common import ViscousFlowParams, density_from_pressure, scheme_for, simulation_for

SUMMARY = (
    "Taylor-Green vortex, periodic unit box: 2D decay against the exact solution, 3D energy decay"
)
EXPECTED_RUNTIME = {
    "taylor_green": "about 1 min on 2 cores (100 x 100 to t = 1)",
    "taylor_green_3d": "about 2 min on 2 cores (24^3 to t = 1)",
}
#: the refined band ``lo < y < hi`` of ``band_level``: its edges lie where the
#: flow crosses them (the vortex cells meet at y = 1/4 and 3/4, where v = 0)
BAND = (0.2, 0.7)


@dataclass(frozen=True)
class Params(ViscousFlowParams):
    U: float = param(1.0, "velocity amplitude", "m/s", lo=0.0, lo_open=True)
    resolution: int = param(100, "particles along each side of the unit box", lo=8, hi=4000)
    band_level: int = param(
        0, "refinement level of the band 0.2 < y < 0.7 (0: uniform resolution)", lo=0, hi=3
    )
    end_time: float = default(ViscousFlowParams, "end_time", 1.0)
    output_interval: float = default(ViscousFlowParams, "output_interval", 0.25)


@dataclass(frozen=True)
class Params3D(Params):
    dim: int = default(Params, "dim", 3)
    resolution: int = default(Params, "resolution", 24)


def velocity_3d(x: np.ndarray, U: float) -> np.ndarray:
    """The 3D Taylor-Green start at positions x (N, 3)."""
    X, Y, Z = (2 * np.pi * x[:, i] for i in range(3))
    return U * np.column_stack(
        [np.sin(X) * np.cos(Y) * np.cos(Z), -np.cos(X) * np.sin(Y) * np.cos(Z), 0.0 * X]
    )


def exact_velocity(x: np.ndarray, t: float, U: float, Re: float) -> np.ndarray:
    """The Taylor-Green velocity field at positions x (N, 2)."""
    b = -8.0 * np.pi**2 / Re
    e = U * np.exp(b * t)
    X, Y = 2 * np.pi * x[:, 0], 2 * np.pi * x[:, 1]
    return np.column_stack([-e * np.cos(X) * np.sin(Y), e * np.sin(X) * np.cos(Y)])


def build(p: Params, out=None):
    if p.dim == 3:
        return _build_3d(p, out)
    dx = 1.0 / p.resolution
    mu = p.rho0 * p.U / p.Re  # nu = U L / Re, L = 1
    p = replace(p, mu=mu)
    x = lattice([0.0, 0.0], [1.0, 1.0], dx)
    scheme = scheme_for(p, dx, p.U, g=(0.0, 0.0))
    domain = Domain([0.0, 0.0], [1.0, 1.0], [True, True])
    zones, refined = [], {}
    if p.band_level:
        from ..refinement import Zone, graded_h, relax
        from ..scene import Shape

        band = Shape("box", {"lo": np.array([-1.0, BAND[0]]), "hi": np.array([2.0, BAND[1]])}, 0.0)
        level = np.where(band.contains(x), p.band_level, 0)
        x, parent = refine(x, dx, level)
        level = level[parent].astype(float)
        h = graded_h(x, scheme.h * 2.0**-level, domain, scheme.h_slope)
        x = relax(x, h, (dx * 2.0**-level) ** 2, np.full(len(x), FLUID), domain, scheme)
        zones, refined = [Zone(band, p.band_level)], dict(h=h, level=level)
    m = p.rho0 * (dx * 2.0 ** -refined.get("level", 0.0)) ** 2
    pressure = -p.rho0 * p.U**2 / 4 * (np.cos(4 * np.pi * x[:, 0]) + np.cos(4 * np.pi * x[:, 1]))
    rho = density_from_pressure(scheme, pressure)
    pa = Particles(x=x, v=exact_velocity(x, 0.0, p.U, p.Re), m=m, rho=rho, kind=FLUID, **refined)
    return simulation_for(p, pa, domain, scheme, out, "Taylor-Green vortex", zones=zones)


def _build_3d(p: Params, out=None):
    if p.band_level:
        raise ValueError(f"band_level = {p.band_level}: the refined band is 2D only; use 0")
    dx = 1.0 / p.resolution
    p = replace(p, mu=p.rho0 * p.U / p.Re)
    x = lattice([0.0] * 3, [1.0] * 3, dx)
    scheme = scheme_for(p, dx, p.U, g=(0.0, 0.0, 0.0))
    X, Y, Z = (4 * np.pi * x[:, i] for i in range(3))
    pressure = p.rho0 * p.U**2 / 16 * (np.cos(X) + np.cos(Y)) * (np.cos(Z) + 2)
    pa = Particles(
        x=x,
        v=velocity_3d(x, p.U),
        m=p.rho0 * dx**3,
        rho=density_from_pressure(scheme, pressure),
        kind=FLUID,
    )
    domain = Domain([0.0] * 3, [1.0] * 3, [True] * 3)
    return simulation_for(p, pa, domain, scheme, out, "3D Taylor-Green vortex")
