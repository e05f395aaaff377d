"""What every case shares: turning the numerical parameters into a run."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..domain import Domain
from ..geometry import tank_walls
from ..guard import Guard
from ..model import Model
from ..params import NumericsParams, default, param
from ..particles import FLUID, WALL, Particles
from ..physics import MovingWalls, Refine, from_params
from ..rheology import Rheology
from ..schedules import AnyOf, IterationInterval, WallTimeInterval
from ..scheme import SHIFT_MACH, Scheme
from ..simulation import Simulation
from ..timestep import TimeStepPolicy
from ..walls import Planes


@dataclass(frozen=True)
class ViscousFlowParams(NumericsParams):
    """Defaults of the viscous flows set by a Reynolds number (mu = rho0 U L
    / Re): no artificial viscosity, no gravity, particle shifting (no free
    surface to keep)."""

    Re: float = param(100.0, "Reynolds number U L / nu", lo=0.0, lo_open=True)
    alpha: float = default(NumericsParams, "alpha", 0.0)
    g: float = default(NumericsParams, "g", 0.0)
    shifting: str = default(NumericsParams, "shifting", "sun2017")


def sound_speed(params, u_ref: float) -> float:
    """``c0`` as given, or ten times the expected maximum speed (Mach 0.1)."""
    return params.c0 if params.c0 > 0 else 10.0 * u_ref


def gravity(params) -> tuple:
    g = [0.0] * params.dim
    g[1] = -params.g
    return tuple(g)


def scheme_for(
    params,
    dx: float,
    u_ref: float,
    g: tuple | None = None,
    phases: tuple = (),
    slip_per_wall: bool = False,
) -> Scheme:
    """The scheme the numerical parameters describe; ``g`` replaces gravity
    as the body force. ``phases`` (:class:`~smoothflow.phases.Phase`, c0 = 0:
    the common sound speed) make a multiphase scheme: rho0 is phase 0's,
    c0 the largest. ``slip_per_wall``: the wall particles carry their own
    slip condition (field ``slip``)."""
    c0 = sound_speed(params, u_ref)
    phases = tuple(replace(ph, c0=ph.c0 or c0) for ph in phases)
    # with several phases each has its own viscosity model, the scheme none
    rheology = Rheology() if phases else params.rheology_model()
    if len(phases) == 1:  # one named material: the scheme's own constants
        (ph,) = phases
        params = replace(params, rho0=ph.rho0, mu=ph.mu, gamma=ph.gamma)
        c0, phases, rheology = ph.c0, (), ph.rheology
    return Scheme(
        dim=params.dim,
        h=params.h_factor * dx,
        c0=max(ph.c0 for ph in phases) if phases else c0,
        rho0=phases[0].rho0 if phases else params.rho0,
        kernel=params.kernel,
        eos=params.eos,
        gamma=params.gamma,
        viscosity=params.viscosity,
        mu=params.mu,
        lam=params.lam,
        alpha=params.alpha,
        beta=params.beta,
        diffusion=params.diffusion,
        delta=params.delta,
        wall=params.wall,
        no_slip=params.slip == "no_slip",
        slip_per_wall=slip_per_wall,
        wall_av=params.wall_av,
        tension=params.tension,
        g=gravity(params) if g is None else g,
        shifting=params.shifting,
        shift_coef=params.cfl * SHIFT_MACH,
        dx=dx,
        u_ref=u_ref,
        h_slope=params.h_slope,
        rheology=rheology,
        heat=params.heat_model(),
        phases=phases,
        p_background=params.p_background,
        one_way_ratio=params.one_way_ratio,
        method=params.scheme,
        ppe_tol=params.ppe_tol,
        ppe_max_iter=params.ppe_max_iter,
    )


def density_from_pressure(scheme: Scheme, p: np.ndarray, phase=None) -> np.ndarray:
    """rho such that the scheme's EOS gives pressure ``p`` (that of each
    particle's ``phase`` with several phases)."""
    from .._core.physics import eos_rho
    from ..scheme import EOS

    if phase is None or not scheme.multiphase:
        return np.array(
            [eos_rho(pk, EOS[scheme.eos], scheme.rho0, scheme.c0, scheme.gamma) for pk in p]
        )
    t = scheme.phase_table
    return np.array([eos_rho(pk, EOS[scheme.eos], *t[k, :3]) for pk, k in zip(p, phase)])


def hydrostatic_density(scheme: Scheme, y: np.ndarray, surface: float) -> np.ndarray:
    """rho from p = rho0 g (surface - y), so a column starts near equilibrium."""
    return density_from_pressure(
        scheme, scheme.rho0 * -scheme.g[1] * np.clip(surface - y, 0.0, None)
    )


def tank_run(
    params,
    fluid_x: np.ndarray,
    surface: float,
    tank: list,
    tank_height: float,
    dx: float,
    u_ref: float,
    out,
    name: str,
) -> Simulation:
    """A fluid block in an open box tank ``[0, tank]`` with wall particles and
    collision planes on its inner faces."""
    scheme = scheme_for(params, dx, u_ref)
    wall_x = tank_walls(tank, tank_height, dx, params.wall_layers)
    mass = params.rho0 * dx**params.dim
    fluid = Particles(
        x=fluid_x,
        v=0.0,
        m=mass,
        rho=hydrostatic_density(scheme, fluid_x[:, 1], surface),
        kind=FLUID,
    )
    walls = Particles(x=wall_x, v=0.0, m=mass, rho=params.rho0, kind=WALL)
    pad = (params.wall_layers + 1) * dx
    lo = [-pad] * params.dim
    hi = [t + pad for t in tank]
    hi[1] = max(tank_height, surface) + 4.0 * surface  # room for splashes above the walls
    domain = Domain(lo, hi, [False] * params.dim)
    return simulation_for(
        params,
        Particles.concat(fluid, walls),
        domain,
        scheme,
        out,
        name,
        walls=Planes.open_box(tank, params.restitution),
    )


def simulation_for(
    params,
    particles: Particles,
    domain: Domain,
    scheme: Scheme,
    out,
    name: str,
    walls: Planes | None = None,
    moving=(),
    zones=(),
    max_particles: int = 0,
) -> Simulation:
    """The run the numerical parameters describe: time-step policy, physics
    terms (those the parameters call for, and moving walls: the wall
    particle ids ``moving``; refinement events for the ``zones``, a
    scene's ``[[refine]]`` tables, up to ``max_particles``), integrator, outputs and neighbour-list
    settings. With heat conduction, particles without a
    temperature get ``T0`` (fluid with the fluid's conductivity, walls
    insulating)."""
    if scheme.heat is not None and particles.T is None:
        particles.add_group(
            "heat", T=params.T0, k=np.where(particles.kind == FLUID, params.conductivity, 0.0)
        )
    policy = TimeStepPolicy(cfl=params.cfl, dt_fixed=params.dt, levels=params.time_levels)
    guard = Guard(
        density=params.guard_density,
        energy_jump=params.guard_energy_jump,
        dt_floor=params.guard_dt_floor,
    )
    model = Model(
        particles,
        domain,
        scheme,
        integrator=params.integrator,
        walls=walls,
        skin=params.skin,
        reorder_every=params.reorder_every,
        terms=from_params(params)
        + ([MovingWalls(moving)] if len(moving) else [])
        + ([Refine(zones, cap=max_particles)] if zones else []),
    )
    checkpoints = [IterationInterval(params.checkpoint_steps)] if params.checkpoint_steps else []
    if params.checkpoint_seconds > 0:
        checkpoints.append(WallTimeInterval(params.checkpoint_seconds))
    return Simulation(
        model,
        params.end_time,
        policy,
        out=out,
        output_interval=params.output_interval,
        name=name,
        guard=guard,
        checkpoints=AnyOf(*checkpoints),
        on_blowup=params.on_blowup,
        retries=params.retries,
    )
