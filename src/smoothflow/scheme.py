"""The numerical method: which term fills each physical slot, and its stages.

A :class:`Scheme` is a frozen description (kernel, EOS, viscosity, density
diffusion, wall model, body force). :meth:`Scheme.density_rate` and
:meth:`Scheme.acceleration` run its stages in order over a particle set and
write the rates into a :class:`Workspace`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core import physics as core
from ._core import physics2d, physics3d
from .heat import Heat
from .kernels import Kernel
from .particles import Particles
from .rheology import Rheology
from .timing import Stopwatch

#: the pair passes written out per dimension (the generic ones serve 1D)
PASSES = {2: physics2d, 3: physics3d}

#: the default clock of the stage methods: times into a dict nobody reads
NO_CLOCK = Stopwatch()
#: the temperatures passed to the core when there are none
NO_T = np.zeros(0)

EOS = {"tait": core.TAIT, "linear": core.LINEAR}
#: viscous term -> what the explicit passes compute (``implicit``: none; the
#: Morris term is solved after each kick instead, :meth:`Scheme.viscous_step`)
VISCOSITY = {
    "stress": core.VISC_STRESS,
    "morris": core.VISC_MORRIS,
    "implicit": core.VISC_NONE,
    "none": core.VISC_NONE,
}
#: tolerance (relative residual) and iteration cap of the implicit viscous solve
IMPLICIT_TOL, IMPLICIT_MAX_ITER = 1e-8, 2000
DIFFUSION = {"none": core.DIFF_NONE, "molteni": core.DIFF_MOLTENI, "fourtakas": core.DIFF_FOURTAKAS}
WALLS = ("adami", "dynamic")
SHIFTING = ("none", "sun2017")


@dataclass(frozen=True)
class Scheme:
    """Weakly compressible SPH of seed section 4.3, with named options.

    Parameters
    ----------
    dim : int
        Spatial dimension.
    h : float
        Smoothing length [m]; the support radius is ``kappa h``.
    c0 : float
        Artificial sound speed [m/s].
    rho0 : float
        Reference density [kg/m^3].
    kernel : str
        ``cubic``, ``quintic``, ``wendland_c2`` or ``wendland_c4``.
    eos : str
        ``tait`` (gamma, B = rho0 c0^2 / gamma) or ``linear``.
    gamma : float
        Tait exponent.
    viscosity : str
        ``stress`` (seed eq. 15-16), ``morris`` (Morris et al. 1997) or ``none``.
    mu : float
        Dynamic viscosity [Pa s].
    lam : float or None
        Second (Lame) viscosity [Pa s]; None gives ``-2 mu / dim`` (zero bulk
        viscosity, Stokes' hypothesis; ``-2 mu / 3`` in 3D).
    alpha, beta : float
        Monaghan artificial viscosity coefficients (0 switches it off).
    diffusion : str
        Density diffusion: ``none``, ``molteni`` or ``fourtakas``.
    delta : float
        Density diffusion coefficient.
    wall : str
        ``adami`` (Adami et al. 2012) or ``dynamic`` (Crespo et al. 2007).
    no_slip : bool
        No-slip (True) or free-slip (False) walls for the viscous terms.
    g : tuple of float
        Body force per unit mass [m/s^2], length ``dim``.
    shifting : str
        Particle regularisation after each step: ``none`` or ``sun2017``
        (for flows without a free surface).
    shift_coef : float
        CFL * Mach of the shifting law (Sun et al. 2017).
    dx : float
        Particle spacing [m] (the shifting law's W(dx)).
    u_ref : float
        The largest speed expected [m/s], that ``c0`` was chosen for (0:
        not known); the pre-run checks estimate the Mach number from it.
    rheology : Rheology
        The viscosity model; Newtonian (``mu``) by default, otherwise
        ``mu(gamma_dot)`` per particle with lambda = -2 mu / dim.
    heat : Heat or None
        Heat conduction (the particles then carry ``T`` and ``k``) and the
        temperature dependence of the viscosity; None: no temperature.
    """

    dim: int
    h: float
    c0: float
    rho0: float = 1000.0
    kernel: str = "wendland_c2"
    eos: str = "tait"
    gamma: float = 7.0
    viscosity: str = "stress"
    mu: float = 1e-3
    lam: float | None = None
    alpha: float = 0.0
    beta: float = 0.0
    diffusion: str = "fourtakas"
    delta: float = 0.1
    wall: str = "adami"
    no_slip: bool = True
    g: tuple = (0.0, -9.81)
    shifting: str = "none"
    shift_coef: float = 0.025
    dx: float = 0.0
    u_ref: float = 0.0
    rheology: Rheology = Rheology()
    heat: Heat | None = None

    def __post_init__(self):
        for key, value, allowed in (
            ("eos", self.eos, EOS),
            ("viscosity", self.viscosity, VISCOSITY),
            ("diffusion", self.diffusion, DIFFUSION),
            ("wall", self.wall, WALLS),
            ("shifting", self.shifting, SHIFTING),
        ):
            if value not in allowed:
                raise ValueError(f"{key}: unknown {value!r}; allowed: {', '.join(allowed)}")
        if len(self.g) != self.dim:
            raise ValueError(f"g: needs {self.dim} components, got {self.g}")
        Kernel(self.kernel, self.dim)  # validates the name
        problems = self.rheology.problems()
        if problems:
            raise ValueError("; ".join(problems))
        if self.variable_mu and self.viscosity not in ("stress", "implicit"):
            what = (
                f"rheology {self.rheology.model!r}"
                if self.rheology.model != "newtonian"
                else "a temperature-dependent viscosity (beta_T != 0)"
            )
            raise ValueError(f"{what} needs viscosity = stress or implicit")

    @property
    def variable_mu(self) -> bool:
        """Whether the viscosity differs between particles (a non-Newtonian
        fluid, or one whose viscosity depends on the temperature)."""
        return self.rheology.model != "newtonian" or (
            self.heat is not None and self.heat.beta_T != 0.0
        )

    @property
    def W(self) -> Kernel:
        return Kernel(self.kernel, self.dim)

    @property
    def support(self) -> float:
        """Kernel support radius kappa h [m]."""
        return self.W.kappa * self.h

    @property
    def lam_value(self) -> float:
        return -2.0 * self.mu / self.dim if self.lam is None else self.lam

    @property
    def g3(self) -> np.ndarray:
        out = np.zeros(3)
        out[: self.dim] = self.g
        return out

    @property
    def evolved(self) -> dict:
        """State field <- its rate; a rate naming a particle field is a
        drift. With heat conduction the temperature is advanced like the
        density."""
        out = {"x": "v", "rho": "drho_dt", "v": "dv_dt"}
        if self.heat is not None:
            out["T"] = "dT_dt"
        return out

    def hydrostatic_g(self, period: np.ndarray) -> np.ndarray:
        """The part of the body force a pressure gradient balances at rest:
        ``g`` without its components along periodic axes. A periodic
        pressure has no mean gradient, so a force along a periodic axis (a
        channel's driving force) is balanced by viscous stresses; the wall
        pressure of Adami et al. and the hydrostatic correction of
        Fourtakas et al., which assume the balance ``grad p = rho g``, take
        only this part (with the whole force, a channel's walls get
        pressures ``rho F dx`` that are far above ``rho0 c0^2`` at low
        Mach number, and wrong wall volumes)."""
        return np.where(np.asarray(period)[:3] > 0, 0.0, self.g3)

    #: fields advanced by kicks (their rates depend on the positions and on
    #: the drift-type fields); the others are drift-type
    kicked = ("v",)

    def _pressure_and_walls(self, pa: Particles, nbrs, period, work, v=None) -> None:
        """EOS (seed eq. 14), then the wall model's pressure and ghost
        velocity, from the velocities ``v`` (default ``pa.v``)."""
        v = pa.v if v is None else v
        W = self.W
        eos = EOS[self.eos]
        core.pressure(pa.rho, eos, self.rho0, self.c0, self.gamma, pa.p)
        if self.wall == "adami":
            if work.near_fluid_build != (id(nbrs), nbrs.builds):
                core.walls_near_fluid(pa.kind, nbrs.nbr_start, nbrs.nbr_j, work.near_fluid)
                work.near_fluid_build = (id(nbrs), nbrs.builds)
            core.adami_wall(
                pa.x,
                v,
                pa.m,
                pa.rho,
                pa.kind,
                nbrs.nbr_start,
                nbrs.nbr_j,
                period,
                self.h,
                W.id,
                W.sigma,
                self.hydrostatic_g(period),
                self.no_slip,
                eos,
                self.rho0,
                self.c0,
                self.gamma,
                pa.p,
                pa.rho,
                work.v_visc,
                work.near_fluid,
            )
        else:
            work.v_visc[:] = v

    def density_rate(
        self, pa: Particles, nbrs, period: np.ndarray, work: Workspace, clock=NO_CLOCK
    ) -> None:
        """Stages EOS, wall model, velocity gradient (and heat conduction):
        writes ``drho_dt``, ``grad_v``, ``sigma`` (seed eqs. 12, 13, 15),
        ``mu`` and ``dT_dt``. ``clock`` (a
        :class:`~smoothflow.timing.Stopwatch`) times each stage."""
        with clock("eos_walls"):
            self._pressure_and_walls(pa, nbrs, period, work)
        W = self.W
        with clock("velocity_gradient"):
            PASSES.get(self.dim, core).velocity_gradient(
                pa.x,
                pa.v,
                work.v_visc,
                pa.m,
                pa.rho,
                pa.kind,
                nbrs.nbr_start,
                nbrs.nbr_j,
                period,
                self.h,
                W.id,
                W.sigma,
                VISCOSITY[self.viscosity],
                self.mu,
                self.lam_value,
                DIFFUSION[self.diffusion],
                self.delta,
                self.c0,
                self.rho0,
                self.hydrostatic_g(period),
                self.wall == "dynamic",
                work.grad_v,
                work.sigma,
                work.drho_dt,
            )
            if self.variable_mu:
                rheology = (
                    self.rheology if self.rheology.model != "newtonian" else Rheology(mu0=self.mu)
                )
                T, beta_T, T_ref = (
                    (pa.T, self.heat.beta_T, self.heat.T_ref) if self.heat else (NO_T, 0.0, 0.0)
                )
                core.generalised_stress(
                    work.grad_v, pa.kind, *rheology.args(), T, beta_T, T_ref, work.sigma, work.mu
                )
            elif work.mu_value != self.mu:
                work.mu[:] = self.mu
                work.mu_value = self.mu
        if self.heat is not None:
            with clock("heat"):
                args = (pa.x, pa.m, pa.rho)
                core.wall_temperature(
                    *args,
                    pa.T,
                    pa.k,
                    pa.kind,
                    nbrs.nbr_start,
                    nbrs.nbr_j,
                    period,
                    self.h,
                    W.id,
                    W.sigma,
                    work.T_seen,
                )
                core.heat_conduction(
                    *args,
                    work.T_seen,
                    pa.k,
                    pa.kind,
                    nbrs.nbr_start,
                    nbrs.nbr_j,
                    period,
                    self.h,
                    W.id,
                    W.sigma,
                    self.heat.c_p,
                    work.dT_dt,
                )

    def acceleration(
        self, pa: Particles, nbrs, period: np.ndarray, work: Workspace, clock=NO_CLOCK
    ) -> None:
        """Stages EOS, wall model, momentum: writes ``dv_dt`` (seed eq. 16),
        using the ``sigma`` of the last :meth:`density_rate`."""
        with clock("eos_walls"):
            self._pressure_and_walls(pa, nbrs, period, work)
        W = self.W
        with clock("momentum"):
            PASSES.get(self.dim, core).momentum(
                pa.x,
                pa.v,
                work.v_visc,
                pa.m,
                pa.rho,
                pa.p,
                work.sigma,
                pa.kind,
                nbrs.nbr_start,
                nbrs.nbr_j,
                period,
                self.h,
                W.id,
                W.sigma,
                VISCOSITY[self.viscosity],
                work.mu,
                self.alpha,
                self.beta,
                self.c0,
                self.g3,
                work.dv_dt,
            )

    def viscous_step(
        self,
        pa: Particles,
        nbrs,
        period: np.ndarray,
        work: Workspace,
        dt: float,
        v_before: np.ndarray,
    ) -> tuple:
        """``viscosity = implicit``: advance the fluid velocities by the
        viscous term over ``dt``, backward Euler
        (:func:`~smoothflow._core.physics.implicit_viscosity`), with the
        viscosities of the last evaluation; needs a neighbour list valid for
        ``pa.x``. The walls' ghost velocities come from the velocities
        before the kick, ``v_before``: from the kicked ones they would lead
        the solution by the kick (F dt) and leave a channel's steady profile
        off by as much (16 % low, measured); from ``v_before`` the steady
        state is exact. Returns (CG iterations, residual)."""
        W = self.W
        self._pressure_and_walls(pa, nbrs, period, work, v=v_before)
        return core.implicit_viscosity(
            pa.x,
            pa.m,
            pa.rho,
            pa.kind,
            nbrs.nbr_start,
            nbrs.nbr_j,
            period,
            self.h,
            W.id,
            W.sigma,
            work.mu,
            work.v_visc,
            dt,
            pa.v.copy(),
            pa.v,
            IMPLICIT_TOL,
            IMPLICIT_MAX_ITER,
        )

    def shift(self, pa: Particles, nbrs, period: np.ndarray, work: Workspace) -> None:
        """Particle shifting (``shifting = sun2017``): writes ``work.dr``;
        the caller moves the fluid by it. Needs a neighbour list valid for
        ``pa.x``."""
        W = self.W
        w_dx = W(np.array([self.dx]), self.h)[0][0]
        core.shifting(
            pa.x,
            pa.m,
            pa.rho,
            pa.kind,
            nbrs.nbr_start,
            nbrs.nbr_j,
            period,
            self.h,
            W.id,
            W.sigma,
            w_dx,
            self.shift_coef,
            0.1 * self.dx,
            work.dr,
        )


class Workspace:
    """Rate and scratch arrays, allocated once for N particles.

    Attributes
    ----------
    dv_dt : (N, dim)   acceleration [m/s^2]
    drho_dt : (N,)     density rate [kg/m^3/s]
    grad_v : (N, dim, dim)  <grad u>, ``grad_v[i, a, b] = du_a/dx_b`` [1/s]
    sigma : (N, dim, dim)   viscous stress [Pa]
    v_visc : (N, dim)  velocity seen by viscous terms (ghost velocity on walls)
    dr : (N, dim)      particle shift of the last :meth:`Scheme.shift` [m]
    near_fluid : (N,)  wall particles with a fluid neighbour, for the neighbour
                       list build ``near_fluid_build`` (list id, build count)
    mu : (N,)          viscosity of each fluid particle [Pa s] (the constant
                       ``mu_value`` for a Newtonian fluid)
    dT_dt : (N,)       temperature rate [K/s] (heat conduction)
    T_seen : (N,)      temperature the heat equation sees (ghost values on
                       walls held at a temperature) [K]
    """

    def __init__(self, n: int, dim: int):
        self.dv_dt = np.zeros((n, dim))
        self.drho_dt = np.zeros(n)
        self.grad_v = np.zeros((n, dim, dim))
        self.sigma = np.zeros((n, dim, dim))
        self.v_visc = np.zeros((n, dim))
        self.dr = np.zeros((n, dim))
        self.near_fluid = np.ones(n, np.bool_)
        self.near_fluid_build = None
        self.mu = np.zeros(n)
        self.mu_value = None
        self.dT_dt = np.zeros(n)
        self.T_seen = np.zeros(n)

    def rates(self) -> dict[str, np.ndarray]:
        """The rate arrays by the names used in :attr:`Scheme.evolved`."""
        return {"dv_dt": self.dv_dt, "drho_dt": self.drho_dt, "dT_dt": self.dT_dt}

    def permute(self, order: np.ndarray) -> None:
        for name, a in vars(self).items():
            if isinstance(a, np.ndarray):
                setattr(self, name, np.ascontiguousarray(a[order]))
        self.near_fluid_build = None
