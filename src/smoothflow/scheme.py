"""The numerical method: which term fills each physical slot, and its stages.

A :class:`Scheme` is a frozen description (kernel, EOS, viscosity, density
diffusion, wall model, body force). :meth:`Scheme.density_rate` and
:meth:`Scheme.acceleration` run its stages in order over a particle set and
write the rates into a :class:`Workspace`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ._core import physics as core
from ._core import physics2d, physics3d
from .fields import evolved, of_role
from .kernels import Kernel
from .particles import Particles
from .phases import Phase
from .physics.heat import Heat
from .rheology import Rheology
from .timestep import CFL
from .timing import Stopwatch

#: the fused pair passes, one implementation per dimension
PASSES = {2: physics2d, 3: physics3d}

#: the default clock of the stage methods: times into a dict nobody reads
NO_CLOCK = Stopwatch()
#: the temperatures passed to the core when there are none
NO_T = np.zeros(0)
#: the time levels passed to the core when every particle takes every step
NO_TAU = np.zeros(0)
#: the slip conditions passed to the core when one serves every wall
NO_SLIP_ROWS = np.zeros(0, np.int8)
#: no body force (the time levels' extra pair terms)
ZERO3 = np.zeros(3)

EOS = {"tait": core.TAIT, "linear": core.LINEAR}
#: how the pressure is found: from the density by the equation of state (seed
#: eq. 14), or by a projection that keeps the flow incompressible
#: (:mod:`smoothflow.incompressible`)
METHODS = ("weakly_compressible", "incompressible")
#: viscous term -> what the explicit passes compute (``implicit``: none; the
#: Morris term is solved after each kick instead, :class:`~smoothflow.physics.ImplicitViscosity`)
VISCOSITY = {
    "stress": core.VISC_STRESS,
    "morris": core.VISC_MORRIS,
    "implicit": core.VISC_NONE,
    "none": core.VISC_NONE,
}
DIFFUSION = ("none", "molteni", "fourtakas")
WALLS = ("adami", "dynamic")
#: what the artificial viscosity sees of a wall neighbour
WALL_AV = {"auto": None, "wall_velocity": core.WALL_AV_VELOCITY, "mirror": core.WALL_AV_MIRROR}
SHIFTING = ("none", "sun2017")
#: the Mach number of Sun et al.'s shifting law, whose per-step coefficient
#: is C * Ma: with Ma fixed, the shift per unit time does not depend on the
#: time step
SHIFT_MACH = 0.1
#: where the fluid may be in tension (negative pressure): everywhere, or in the bulk only
TENSION = ("full", "bulk")
#: the default largest gradient of h at refinement level interfaces
#: (:func:`~smoothflow.refinement.graded_h`). Measured on a 1 m x 0.5 m tank at
#: rest, dx = 0.025, a static level-1 circle of radius 0.15 m, to t = 0.3 s
#: (largest fluid speed): 0.021 m/s at 0.05, 0.027 at 0.1, 0.17 at 0.2, 0.25 at
#: 0.3; the refined Taylor-Green band (40^2, t = 0.25) has an L2 velocity error of
#: 1.9 % at 0.05 and 1.3 % at 0.1, and an error near the band edges 1.28 and
#: 1.68 times that elsewhere. At 0.05 h reaches the fine level's own value only
#: 20 fine h inside a zone
H_SLOPE = 0.05
#: the kernel sum below which a fluid particle counts as at the free surface
#: (``tension = bulk``): 1 with a full support, about 0.5 at a flat surface
SURFACE_W_SUM = 0.85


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
    slip_per_wall : bool
        The particles carry each wall's own condition (field ``slip``; a
        scene whose walls differ): ``no_slip`` is then only the default.
    wall_av : str
        What the artificial viscosity sees of a wall neighbour:
        ``wall_velocity`` (the wall particle's own velocity: the normal
        approach is damped, and tangential flow along the wall feels a
        friction of viscosity about alpha h c0 / 8), ``mirror`` (the
        fluid particle's mirror image across the wall, along the wall
        particle's normal: the normal approach only, no friction) or
        ``auto``: the mirror for free-slip walls (no friction from the
        artificial viscosity there) and for walls of both kinds (the
        slip condition then comes from the viscous terms alone), the wall
        velocity for no-slip ones.
    tension : str
        Where a negative pressure acts: ``full`` (everywhere) or ``bulk``:
        not across fluid-wall pairs (a wall pushes but never pulls) and not
        at free-surface particles (kernel sum ``sum_j (m_j / rho0) W_ij`` under
        :data:`SURFACE_W_SUM`, whose pressure is clipped at 0). A particle
        leaving a wall or the bulk loses part of its continuity sum, its
        density falls and, with ``full``, the pressure pulls it back (into
        the wall); the blow-up guard then judges expansion in the bulk only.
        Made for free-surface flows (gauge pressure above an atmosphere at
        0); in a confined flow a negative pressure at a wall can be physical.
    g : tuple of float
        Body force per unit mass [m/s^2], length ``dim``.
    shifting : str
        Particle regularisation after each step: ``none`` or ``sun2017``
        (for flows without a free surface).
    shift_coef : float
        CFL * Mach of the shifting law (Sun et al. 2017), the run's safety
        factor C times :data:`SHIFT_MACH`.
    dx : float
        Particle spacing [m] (the shifting law's W(dx)).
    u_ref : float
        The largest speed expected [m/s], that ``c0`` was chosen for (0:
        not known); the pre-run checks estimate the Mach number from it.
    h_slope : float
        The largest gradient of the smoothing length at refinement level
        interfaces (:func:`~smoothflow.refinement.graded_h`): steeper gives
        small zones their finer kernel (and lets their surroundings take
        longer time steps) at the cost of a larger error at the interface.
    rheology : Rheology
        The viscosity model; Newtonian (``mu``) by default, otherwise
        ``mu(gamma_dot)`` per particle with lambda = -2 mu / dim.
    heat : Heat or None
        Heat conduction (the particles then carry ``T`` and ``k``) and the
        temperature dependence of the viscosity; None: no temperature.
    phases : tuple of Phase
        Several fluids (:mod:`smoothflow.phases`; the particles then carry
        ``phase``): ``rho0`` is phase 0's (the walls' reference), ``c0``
        the largest (the time step's), ``mu`` unused. Empty: one fluid.
    p_background : float
        Background pressure of the multiphase momentum form [Pa].
    one_way_ratio : float
        With phases: a phase at least this many times denser than another
        leaves it out of its continuity sum (:attr:`coupling`); 0: none does.
    method : str
        ``weakly_compressible`` (the pressure from the equation of state,
        seed eq. 14; the time step from the sound speed ``c0``) or
        ``incompressible`` (a pressure projection each step,
        :mod:`smoothflow.incompressible`; the time step from the flow, no
        density diffusion; ``c0`` then only sets the wall particles'
        density from their pressure).
    ppe_tol : float
        The incompressible scheme's solve tolerance: the mean density error
        its residual leaves per step.
    ppe_max_iter : int
        Its sweeps allowed before the run stops with the residual.
    """

    dim: int
    h: float
    c0: float
    rho0: float = 1000.0
    kernel: str = "quintic"
    eos: str = "tait"
    gamma: float = 7.0
    viscosity: str = "stress"
    mu: float = 1e-3
    lam: float | None = None
    alpha: float = 0.02
    beta: float = 0.0
    diffusion: str = "fourtakas"
    delta: float = 0.1
    wall: str = "adami"
    no_slip: bool = True
    slip_per_wall: bool = False
    wall_av: str = "auto"
    tension: str = "full"
    g: tuple = (0.0, -9.81)
    shifting: str = "none"
    shift_coef: float = CFL * SHIFT_MACH
    dx: float = 0.0
    u_ref: float = 0.0
    h_slope: float = H_SLOPE
    rheology: Rheology = Rheology()
    heat: Heat | None = None
    phases: tuple[Phase, ...] = ()
    p_background: float = 0.0
    one_way_ratio: float = 0.0
    method: str = "weakly_compressible"
    ppe_tol: float = 1e-4
    ppe_max_iter: int = 1000

    def __post_init__(self):
        for key, value, allowed in (
            ("eos", self.eos, EOS),
            ("viscosity", self.viscosity, VISCOSITY),
            ("diffusion", self.diffusion, DIFFUSION),
            ("wall", self.wall, WALLS),
            ("wall_av", self.wall_av, WALL_AV),
            ("tension", self.tension, TENSION),
            ("shifting", self.shifting, SHIFTING),
            ("method", self.method, METHODS),
        ):
            if value not in allowed:
                raise ValueError(f"{key}: unknown {value!r}; allowed: {', '.join(allowed)}")
        if self.dim not in PASSES:
            raise ValueError(f"dim = {self.dim!r}: allowed 2 or 3")
        if not 0.0 < self.h_slope <= 0.5:
            raise ValueError(f"h_slope = {self.h_slope!r}: allowed 0 < h_slope <= 0.5")
        if len(self.g) != self.dim:
            raise ValueError(f"g: needs {self.dim} components, got {self.g}")
        Kernel(self.kernel, self.dim)  # validates the name
        problems = self.rheology.problems()
        if problems:
            raise ValueError("; ".join(problems))
        if (
            self.variable_mu
            and not self.multiphase
            and self.viscosity not in ("stress", "implicit")
        ):
            what = (
                f"rheology {self.rheology.model!r}"
                if self.rheology.model != "newtonian"
                else "a temperature-dependent viscosity (beta_T != 0)"
            )
            raise ValueError(f"{what} needs viscosity = stress or implicit")
        if self.phases:
            self._check_phases()
        if self.incompressible:
            self._check_incompressible()

    def _check_incompressible(self) -> None:
        """The parts of the method the projection works with."""
        problems = []
        if self.multiphase:
            problems.append("several phases: allowed with method = 'weakly_compressible' only")
        if self.wall != "adami":
            problems.append(
                f"wall = {self.wall!r}: method = 'incompressible' takes wall = 'adami' (the wall "
                "pressure is extrapolated inside the solve)"
            )
        if not self.ppe_tol > 0.0:
            problems.append(f"ppe_tol = {self.ppe_tol!r}; allowed: > 0")
        if not self.ppe_max_iter >= 1:
            problems.append(f"ppe_max_iter = {self.ppe_max_iter!r}; allowed: >= 1")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def incompressible(self) -> bool:
        """Whether the pressure comes from a projection (:mod:`smoothflow.incompressible`)."""
        return self.method == "incompressible"

    def _check_phases(self) -> None:
        """Phases go with the parts of the method that know them."""
        problems = [q for ph in self.phases for q in ph.problems()]
        if self.rho0 != self.phases[0].rho0:
            problems.append(f"rho0 = {self.rho0!r}: must be phase 0's, {self.phases[0].rho0!r}")
        problems += [
            f"phase {ph.name!r}: c0 = {ph.c0!r}; allowed: > 0"
            for ph in self.phases
            if not ph.c0 > 0
        ]
        c_max = max(ph.c0 for ph in self.phases)
        if self.c0 != c_max:
            problems.append(f"c0 = {self.c0!r}: must be the phases' largest, {c_max!r}")
        for key, value, allowed in (
            ("viscosity", self.viscosity, ("morris", "none")),
            ("wall", self.wall, ("adami",)),
            ("tension", self.tension, ("full",)),
            ("rheology (each phase has its own)", self.rheology.model, ("newtonian",)),
            ("eos", self.eos, ("tait",)),
        ):
            if value not in allowed:
                problems.append(
                    f"{key} = {value!r}: with several phases allowed {', '.join(allowed)}"
                )
        if self.heat is not None and self.heat.beta_T != 0.0:
            problems.append(
                f"beta_T = {self.heat.beta_T!r}: a temperature-dependent viscosity and several "
                "phases do not go together yet; allowed: 0"
            )
        if not self.one_way_ratio >= 0.0:
            problems.append(f"one_way_ratio = {self.one_way_ratio!r}; allowed: >= 0")
        if not self.p_background >= 0.0:
            problems.append(f"p_background = {self.p_background!r}; allowed: >= 0")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def multiphase(self) -> bool:
        """Whether the run has several phases (:mod:`smoothflow.phases`)."""
        return len(self.phases) > 1

    def sound_speed(self, pa: Particles) -> float:
        """The sound speed of the acoustic step limit: ``c0`` with one phase;
        with several, the largest of ``c0`` and every fluid particle's own at
        its density (:func:`~smoothflow._core.physics.sound_speed_max`). A
        weakly compressible phase keeps ``c`` within ``1.1^3 c0`` under the
        10 % guard, which the safety factor covers; a light phase that a
        heavy one squeezes (the air of an impact corner, compressed to 1.63
        rho0 at the air-water dam break's impact, ``c = 4.3 c0``) does not:
        with ``c0`` alone the step was 4 times too long there and the air's
        compression grew without bound (a/dx = 50: 3.0 rho0 at t = 0.72 s);
        with its own sound speed, from the same state at t = 0.66 s, it
        peaked at 1.63 rho0 and was back within 9 % of rho0 by t = 0.77 s."""
        if not self.multiphase:
            return self.c0
        c = core.sound_speed_max(pa.rho, pa.phase, pa.fluid, self.phase_table)
        return max(self.c0, float(c))

    @cached_property
    def phase_table(self) -> np.ndarray:
        """Per phase: ``rho0, c0, gamma, mu`` (the EOS's constants, then the
        viscosity)."""
        return np.array([[ph.rho0, ph.c0, ph.gamma, ph.mu] for ph in self.phases], float)

    @cached_property
    def diffusion_table(self) -> np.ndarray:
        """Per phase (one row with one phase): Fourtakas' hydrostatic factor
        ``rho0 / c0^2`` and the diffusion coefficient ``delta h c0`` (the
        first columns of :attr:`pass_table`)."""
        if self.multiphase:
            rho0, c0 = self.phase_table[:, 0], self.phase_table[:, 1]
        else:
            rho0, c0 = np.array([self.rho0]), np.array([self.c0])
        # (the incompressible scheme's density records the compression its solve corrects)
        fourtakas = self.diffusion == "fourtakas"
        on = self.diffusion != "none" and not self.incompressible
        return np.column_stack([fourtakas * rho0 / c0**2, on * self.delta * self.h * c0])

    @cached_property
    def coupling(self) -> np.ndarray:
        """``w[k, l]``: 1.0 if the continuity (and velocity-gradient) sums of
        phase k take phase l's particles, 0.0 if they leave them out
        (``rho0_k >= one_way_ratio rho0_l``). With water and air (ratio 1000)
        and ``one_way_ratio`` up to 1000 the water's density then evolves as
        at a free surface, as in SPHinXsys's two-phase dam break (Rezavand et
        al. 2020), whose water's density and pressure relaxation run over its
        own neighbours and the walls. The momentum terms keep both phases
        (the water feels the air's pressure: trapped air pushes back, and
        momentum is conserved). Two-way, the air's fast velocity differences
        in the water's continuity sum pull its first rows apart (the dam
        break stopped on the density guard, measured). One phase: ``[[1.0]]``."""
        if not self.multiphase:
            return np.ones((1, 1))
        rho0 = self.phase_table[:, 0]
        ratio = rho0[:, None] / rho0[None, :]
        return np.where((self.one_way_ratio > 0) & (ratio >= self.one_way_ratio), 0.0, 1.0)

    @cached_property
    def pass_table(self) -> np.ndarray:
        """The pair passes' ``ptab``: per phase, :attr:`diffusion_table`'s
        two columns and the row of :attr:`coupling`."""
        return np.column_stack([self.diffusion_table, self.coupling])

    def reference_density(self, pa: Particles) -> np.ndarray | float:
        """Each particle's rho0 (its phase's), or the scheme's one."""
        return self.phase_table[pa.phase, 0] if self.multiphase else self.rho0

    @property
    def variable_mu(self) -> bool:
        """Whether the viscosity differs between particles (a non-Newtonian
        fluid, or one whose viscosity depends on the temperature)."""
        if any(ph.variable_mu for ph in self.phases):
            return True
        return self.rheology.model != "newtonian" or (
            self.heat is not None and self.heat.beta_T != 0.0
        )

    @property
    def expansion_w_sum(self) -> float:
        """The kernel sum from which a fluid particle's expansion is a
        density error (:func:`~smoothflow._core.update.fluid_extremes`): 0
        (everywhere) with ``tension = full``; with ``bulk``, free-surface
        particles carry no pressure, so their expansion is no error."""
        return SURFACE_W_SUM if self.tension == "bulk" else 0.0

    def density_error(self, rho: np.ndarray, w_sum: np.ndarray, rho0=None) -> np.ndarray:
        """``|rho/rho0 - 1|``, expansions counted from the kernel sum
        :attr:`expansion_w_sum` on (the rule of the blow-up guard); ``rho0``
        per particle with several phases (default the scheme's)."""
        rho0 = self.rho0 if rho0 is None else rho0
        e = rho / rho0 - 1.0
        return np.abs(np.where((e < 0.0) & (w_sum < self.expansion_w_sum), 0.0, e))

    @property
    def wall_av_used(self) -> str:
        """``wall_av`` with ``auto`` resolved by the slip condition."""
        if self.wall_av != "auto":
            return self.wall_av
        return "wall_velocity" if self.no_slip and not self.slip_per_wall else "mirror"

    @property
    def walls_list_walls(self) -> bool:
        """Whether a wall particle's neighbour row needs its wall neighbours:
        for the continuity of dynamic walls (a moving wall's particles
        compress against a fixed one's) and the wall normals of the mirror
        viscosity; otherwise the wall passes read its fluid neighbours only."""
        return self.wall == "dynamic" or self.wall_av_used == "mirror"

    @cached_property
    def W(self) -> Kernel:
        """The kernel (made once: every stage of every step asks for it)."""
        return Kernel(self.kernel, self.dim)

    @property
    def support(self) -> float:
        """Kernel support radius kappa h [m]."""
        return self.W.kappa * self.h

    @property
    def lam_value(self) -> float:
        return -2.0 * self.mu / self.dim if self.lam is None else self.lam

    @cached_property
    def g3(self) -> np.ndarray:
        """``g`` padded to three components (read-only; made once)."""
        out = np.zeros(3)
        out[: self.dim] = self.g
        out.setflags(write=False)
        return out

    @property
    def evolved(self) -> dict:
        """State field <- its rate (declared in :mod:`smoothflow.fields`); a
        rate naming a particle field is a drift. With heat conduction the
        temperature is advanced like the density."""
        return evolved(("heat",) if self.heat is not None else ())

    @cached_property
    def pair_params(self) -> core.PairParams:
        """The scalars of the fused pair passes in their record, with the
        types numba compiled them for (made once; the scheme is frozen)."""
        W = self.W
        return core.PairParams(
            h=float(self.h),
            kid=int(W.id),
            sigma_k=float(W.sigma),
            visc=int(VISCOSITY[self.viscosity]),
            mu=float(self.mu),
            lam=float(self.lam_value),
            c0=float(self.c0),
            alpha=float(self.alpha),
            beta=float(self.beta),
            wall_continuity=self.wall == "dynamic",
            wall_av=WALL_AV[self.wall_av_used],
            p_background=float(self.p_background),
        )

    def step_limits(
        self, u_max: float, a_max: float, h: float | None = None, c_max: float | None = None
    ) -> dict[str, float]:
        """The core's time-step limits [s], before the safety factor C: the
        acoustic (CFL) limit ``h / (c + |u|max)`` of Monaghan (1992), with
        ``c = c_max`` (default ``c0``; :meth:`sound_speed`), and the force
        limit ``sqrt(h / |a|max)``, at ``h`` (default the scheme's; the
        finest level's at variable resolution); the terms add theirs
        (:mod:`smoothflow.physics`)."""
        h = self.h if h is None else h
        c = self.c0 if c_max is None else c_max
        return {
            "acoustic": h / (c + u_max),
            "force": np.sqrt(h / a_max) if a_max > 0 else np.inf,
        }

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
        key = np.asarray(period).tobytes()
        g = self._hydrostatic_g.get(key)
        if g is None:  # made once per box (each stage of each step asks)
            g = self._hydrostatic_g[key] = np.where(np.asarray(period)[:3] > 0, 0.0, self.g3)
        return g

    @cached_property
    def _hydrostatic_g(self) -> dict:
        return {}

    #: fields advanced by kicks (their rates depend on the positions and on
    #: the drift-type fields); the others are drift-type
    kicked = ("v",)

    def pair_lists(self, nbrs) -> tuple:
        """``(nbr_start, nbr_j, h, hv, kernel id, kernel sigma)``: the
        neighbour list and kernel arguments a pair pass takes after its
        particle arrays; ``hv`` are the per-particle smoothing lengths of a
        variable-resolution run, image rows included (None: ``h`` everywhere;
        :func:`~smoothflow._core.kernels.pair_h`)."""
        W = self.W
        return nbrs.nbr_start, nbrs.nbr_j, self.h, nbrs.h, W.id, W.sigma

    def pressure_and_walls(self, pa: Particles, nbrs, period, work, v=None, momentum=False) -> None:
        """EOS (seed eq. 14; the incompressible scheme keeps the pressure of
        its last solve), then the wall model's pressure and ghost velocity,
        from the velocities ``v`` (default ``pa.v``). For the ``momentum``
        equation with ``tension = bulk``, free-surface particles get no
        tension (:func:`~smoothflow._core.physics.surface_pressure`)."""
        eos = EOS[self.eos]
        if self.incompressible:
            pass
        elif self.multiphase:
            core.pressure_phases(pa.rho, pa.phase, self.phase_table, eos, pa.p)
        else:
            core.pressure(pa.rho, eos, self.rho0, self.c0, self.gamma, pa.p)
        adami, mirror = self.wall == "adami", self.wall_av_used == "mirror"
        surface = momentum and self.tension == "bulk"
        halo = nbrs.halo
        if surface:
            x, m, kind = halo.extended(pa, "x", "m", "kind")
            core.surface_pressure(
                x, m, kind, *self.pair_lists(nbrs), self.rho0, SURFACE_W_SUM, pa.p, work.w_sum
            )
        if adami or mirror:  # what the wall model reads, in one fill
            read = ("x", "m", "rho", "kind") + (("p",) + ("v",) * (v is None) if adami else ())
            x, m, rho, kind, *pv = halo.extended(pa, *read)
            if work.wall_geometry_build != (id(nbrs), nbrs.builds):  # a new neighbour list
                self._wall_geometry(x, m, rho, kind, nbrs, work)
        if adami:
            p, v = pv if v is None else (pv[0], halo.append("v", v))
            core.adami_wall(
                x,
                v,
                m,
                rho,
                kind,
                *self.pair_lists(nbrs),
                self.hydrostatic_g(period),
                self.no_slip,
                pa.slip if self.slip_per_wall else NO_SLIP_ROWS,
                eos,
                *self.wall_eos,
                p,
                rho,
                work.v_visc,
                work.fluid_neighbours,
            )
        else:
            work.v_visc[:] = pa.v if v is None else v

    def phase_rows(self, pa: Particles, nbrs) -> np.ndarray | None:
        """The phases of the rows a pair pass reads (images included), or
        None with one phase (the passes are then compiled without one)."""
        return nbrs.halo.extended(pa, "phase")[0] if self.multiphase else None

    @property
    def wall_eos(self) -> tuple[float, float, float]:
        """``rho0, c0, gamma`` of a wall particle's density from its pressure
        (Adami et al.): the scheme's, phase 0's with several phases."""
        if self.multiphase:
            ph = self.phases[0]
            return ph.rho0, ph.c0, ph.gamma
        return self.rho0, self.c0, self.gamma

    def _wall_geometry(self, x, m, rho, kind, nbrs, work) -> None:
        """What the wall stages need of each neighbour list: each wall
        particle's fluid neighbours, first in its row (Adami walls), and the
        wall normals (the mirror form of the artificial viscosity)."""
        if self.wall == "adami":
            core.fluid_neighbours_first(kind, nbrs.nbr_start, nbrs.nbr_j, work.fluid_neighbours)
        if self.wall_av_used == "mirror":
            core.wall_normals(x, m, rho, kind, *self.pair_lists(nbrs), work.n_wall)
            (n_wall,) = nbrs.halo.extended(work, "n_wall")
            core.fill_wall_normals(x, kind, nbrs.nbr_start, nbrs.nbr_j, n_wall)
        work.wall_geometry_build = (id(nbrs), nbrs.builds)

    def density_rate(
        self,
        pa: Particles,
        nbrs,
        period: np.ndarray,
        work: Workspace,
        clock=NO_CLOCK,
        tau: np.ndarray = NO_TAU,
    ) -> None:
        """Stages EOS, wall model, velocity gradient: writes ``drho_dt``,
        ``grad_v``, ``sigma`` (seed eqs. 12, 13, 15) and ``mu``. ``clock`` (a
        :class:`~smoothflow.timing.Stopwatch`) times each stage; the
        neighbours' rows come from ``nbrs.halo`` (:mod:`smoothflow.halo`) and
        ``period`` gives the periodic axes (for :meth:`hydrostatic_g`). With
        time levels ``tau`` (per row; 0: between its kicks) only the rows
        being kicked are computed."""
        with clock("eos_walls"):
            self.pressure_and_walls(pa, nbrs, period, work)
        with clock("velocity_gradient"):
            x, v, m, rho, kind, v_visc = nbrs.halo.extended_groups(
                (pa, ("x", "v", "m", "rho", "kind")), (work, ("v_visc",))
            )
            PASSES[self.dim].velocity_gradient(
                x,
                v,
                v_visc,
                m,
                rho,
                kind,
                nbrs.nbr_start,
                nbrs.nbr_j,
                nbrs.h,
                self.hydrostatic_g(period),
                self.pair_params,
                nbrs.halo.append("tau", tau) if tau.size else tau,
                self.phase_rows(pa, nbrs),
                self.pass_table,
                work.grad_v,
                work.sigma,
                work.drho_dt,
            )
            if self.multiphase:  # each phase's viscosity (the Morris term's)
                work.mu[:] = self.phase_table[pa.phase, 3]
                work.mu_value = None
                for k, ph in enumerate(self.phases):
                    if ph.variable_mu:  # from the shear rates (sigma: scratch, Morris reads none)
                        mu = work.mu.copy()
                        self._apparent_viscosity(pa, work, ph.rheology, mu)
                        np.copyto(work.mu, mu, where=pa.phase == k)
            elif self.variable_mu:
                rheology = (
                    self.rheology if self.rheology.model != "newtonian" else Rheology(mu0=self.mu)
                )
                self._apparent_viscosity(pa, work, rheology, work.mu)
            elif work.mu_value != self.mu:
                work.mu[:] = self.mu
                work.mu_value = self.mu

    def _apparent_viscosity(self, pa: Particles, work: Workspace, rheology, mu) -> None:
        """``mu`` of the fluid rows from their shear rates (and temperatures)
        and the stress ``work.sigma`` (:func:`.physics.generalised_stress`)."""
        T, beta_T, T_ref = (
            (pa.T, self.heat.beta_T, self.heat.T_ref) if self.heat else (NO_T, 0.0, 0.0)
        )
        core.generalised_stress(
            work.grad_v, pa.kind, *rheology.args(), T, beta_T, T_ref, work.sigma, mu
        )

    def acceleration(
        self,
        pa: Particles,
        nbrs,
        period: np.ndarray,
        work: Workspace,
        clock=NO_CLOCK,
        levels: tuple | None = None,
    ) -> None:
        """Stages EOS, wall model, momentum: writes ``dv_dt`` (seed eq. 16),
        using the ``sigma`` of the last :meth:`density_rate`. On time levels,
        ``levels`` are the lists of the pairs kicked now and of their coarser
        pairs (:func:`~smoothflow._core.neighbours.level_lists`): the
        momentum pass runs over the first, and over the second into
        ``dv_level`` (without the body force)."""
        with clock("eos_walls"):
            self.pressure_and_walls(pa, nbrs, period, work, momentum=True)
        with clock("momentum"):
            now = (nbrs.nbr_start, nbrs.nbr_j) if levels is None else levels[:2]
            self.pair_accelerations(pa, nbrs, work, now, work.dv_dt, self.g3)
            if levels is not None:
                self.pair_accelerations(pa, nbrs, work, levels[2:], work.dv_level)

    def pair_accelerations(self, pa, nbrs, work, lists, out, g=ZERO3) -> None:
        """The momentum stage's pair terms over the pairs of ``lists``
        (``nbr_start, nbr_j``: the neighbour list or a part of it), plus
        ``g``, into ``out``: the momentum pass, then with ``tension =
        bulk`` the fluid-wall pairs' tension taken out and with ``wall_av =
        mirror`` the mirror viscosity. It uses the pressures, ghost
        velocities and stresses of the last evaluation; over the pairs of
        fluid particles with a wall body it gives the force on the body
        (:class:`~smoothflow.measure.Forces`)."""
        mirror = self.wall_av_used == "mirror"
        x, v, m, rho, p, kind, v_visc, sigma, mu, *n_wall = nbrs.halo.extended_groups(
            (pa, ("x", "v", "m", "rho", "p", "kind")),
            (work, ("v_visc", "sigma", "mu") + ("n_wall",) * mirror),
        )
        phase = self.phase_rows(pa, nbrs)
        PASSES[self.dim].momentum(
            x,
            v,
            v_visc,
            m,
            rho,
            p,
            sigma,
            kind,
            phase,
            *lists,
            nbrs.h,
            mu,
            g,
            self.pair_params,
            out,
        )
        if self.tension == "bulk":
            kernel_args = self.pair_lists(nbrs)[2:]
            core.wall_pairs_without_tension(x, m, rho, p, kind, *lists, *kernel_args, out)
        if mirror:
            core.mirror_wall_viscosity(
                x, v, m, rho, kind, *lists, nbrs.h, *n_wall, self.pair_params, out
            )


class Workspace:
    """Rate and scratch arrays for N particles: one attribute per ``work``
    field of :mod:`smoothflow.fields` (``dv_dt``, ``drho_dt``, ``dT_dt``,
    ``grad_v``, ``sigma``, ``mu``, ``v_visc``, ``w_sum``, ``dr``, ``n_wall``,
    ``fluid_neighbours``, ``T_seen``), allocated once.

    Besides the fields, ``wall_geometry_build`` is the neighbour-list build
    (list id, build count) that ``fluid_neighbours`` and ``n_wall`` belong to, and ``mu_value``
    the constant viscosity ``mu`` holds for a Newtonian fluid.
    """

    def __init__(self, n: int, dim: int):
        for f in of_role("work"):
            setattr(self, f.name, f.make(None, n, dim))
        self.wall_geometry_build = None
        self.mu_value = None
        # the rates' names, once (every evaluation of the rates asks)
        self._rate_names = [r for r in evolved(("heat",)).values() if hasattr(self, r)]

    def rates(self) -> dict[str, np.ndarray]:
        """The rate arrays by the names the state fields declare, and the
        time levels' ``dv_level``."""
        out = {r: getattr(self, r) for r in self._rate_names}
        out["dv_level"] = self.dv_level
        return out

    def arrays(self, flag: str) -> dict[str, np.ndarray]:
        """The work fields declared ``flag`` (``checkpoint``, ``permute``)."""
        return {f.name: getattr(self, f.name) for f in of_role("work") if getattr(f, flag)}

    def permute(self, order: np.ndarray) -> None:
        for name, a in self.arrays("permute").items():
            setattr(self, name, np.ascontiguousarray(a[order]))
        self.wall_geometry_build = None
