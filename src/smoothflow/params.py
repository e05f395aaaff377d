"""Case parameters: frozen dataclasses whose fields carry help, unit and the
allowed values; the command line and the TOML configuration come from them.
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from dataclasses import MISSING, dataclass, field, fields, make_dataclass, replace

from .integrators import INTEGRATORS
from .kernels import KERNELS
from .physics import TERMS
from .physics.heat import Heat
from .rheology import MODELS, REGULARISATIONS, Rheology
from .scheme import (
    DIFFUSION,
    EOS,
    H_SLOPE,
    METHODS,
    SHIFTING,
    TENSION,
    VISCOSITY,
    WALL_AV,
    WALLS,
    Scheme,
)
from .timestep import CFL

#: heat conduction models (``heat`` key)
HEAT = ("none", "cleary_monaghan")
#: the walls' slip conditions (``slip``, and a scene's ``[[wall]] slip``)
SLIPS = ("no_slip", "free_slip")


class ConfigError(ValueError):
    """One or more bad configuration values; ``problems`` lists them all."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


def param(default, help: str, unit: str = "", choices=None, lo=None, hi=None, lo_open=False):
    """A parameter field with its help text, unit and allowed values."""
    return field(
        default=default,
        metadata=dict(help=help, unit=unit, choices=choices, lo=lo, hi=hi, lo_open=lo_open),
    )


def default(base, name: str, value, **metadata):
    """The field ``name`` of the parameter class ``base`` with another
    default: a case that changes a shared default keeps its help, unit and
    allowed values (``metadata`` replaces some of them)."""
    f = {f.name: f for f in fields(base)}[name]
    return field(default=value, metadata={**f.metadata, **metadata})


#: the library's defaults of the method (:class:`~smoothflow.scheme.Scheme`):
#: the keys below take theirs from here, so that the command line, scene
#: files and ``Scheme()`` agree
SCHEME = {f.name: f.default for f in fields(Scheme)}


@dataclass(frozen=True)
class MaterialParams:
    """The fluid: density, viscosity and its model, equation of state, heat.

    A scene's ``[material]`` table."""

    rho0: float = param(SCHEME["rho0"], "reference density", "kg/m^3", lo=0.0, lo_open=True)
    mu: float = param(SCHEME["mu"], "dynamic viscosity", "Pa s", lo=0.0)
    lam: float | None = param(
        SCHEME["lam"],
        "second viscosity lambda; none means -2 mu / dim (zero bulk viscosity)",
        "Pa s",
    )
    viscosity: str = param(
        SCHEME["viscosity"],
        "viscous term: the seed's Newtonian stress (eq. 15-16), Morris 1997 "
        "laminar viscosity, the Morris term solved implicitly after each kick (no viscous "
        "time-step limit), or none",
        choices=tuple(VISCOSITY),
    )
    eos: str = param(
        SCHEME["eos"], "equation of state p = f(rho) (seed eq. 14)", choices=tuple(EOS)
    )
    gamma: float = param(SCHEME["gamma"], "Tait exponent", lo=1.0, hi=10.0)
    c0: float = param(
        0.0, "sound speed; 0 derives it from the expected maximum speed at Mach 0.1", "m/s", lo=0.0
    )
    surface_tension: float = param(
        0.0,
        "surface tension sigma of every interface between phases and of free surfaces"
        " (continuum surface force; 0: none)",
        "N/m",
        lo=0.0,
    )
    rheology: str = param(
        "newtonian",
        "viscosity model: newtonian (mu), or mu(shear rate) of a generalised "
        "Newtonian fluid (mu then sets a floor to the viscous time-step limit)",
        choices=tuple(MODELS),
    )
    K: float = param(
        0.0,
        "consistency (power law, Herschel-Bulkley, Mendes-Dutra; Pa s^n), plastic viscosity "
        "(Bingham; Pa s) or time constant (Cross; s)",
        lo=0.0,
    )
    n_index: float = param(1.0, "flow index n (1 for Bingham)", lo=0.0, lo_open=True, hi=5.0)
    mu0: float = param(0.0, "zero-shear viscosity (Cross, Carreau, Mendes-Dutra)", "Pa s", lo=0.0)
    jump_number: float = param(
        0.0, "Mendes-Dutra jump number J; > 0 sets mu0 = (J + 1) tau0 / (tau0 / K)^(1/n)", lo=0.0
    )
    mu_inf: float = param(0.0, "infinite-shear viscosity (Cross, Carreau)", "Pa s", lo=0.0)
    tau0: float = param(0.0, "yield stress (Bingham, Herschel-Bulkley, Mendes-Dutra)", "Pa", lo=0.0)
    m_reg: float = param(0.0, "Papanastasiou exponent m of the yield-stress models", "s", lo=0.0)
    lambda_t: float = param(0.0, "Carreau time constant", "s", lo=0.0)
    mu_max: float = param(
        0.0,
        "upper bound of a non-Newtonian viscosity (0: none; the regularisation with "
        "regularisation = cap)",
        "Pa s",
        lo=0.0,
    )
    regularisation: str = param(
        "papanastasiou",
        "of the yield stress: Papanastasiou (1987) or the mu_max cap",
        choices=tuple(REGULARISATIONS),
    )
    heat: str = param(
        "none",
        "heat conduction: none, or the SPH heat equation of Cleary & Monaghan 1999 "
        "(the particles then carry a temperature)",
        choices=HEAT,
    )
    conductivity: float = param(
        0.6,
        "thermal conductivity k of the fluid (heat = cleary_monaghan)",
        "W/(m K)",
        lo=0.0,
        lo_open=True,
    )
    heat_capacity: float = param(
        4186.0,
        "specific heat capacity c_p (heat = cleary_monaghan)",
        "J/(kg K)",
        lo=0.0,
        lo_open=True,
    )
    T0: float = param(
        293.15, "initial temperature of the fluid (and of insulating walls)", "K", lo=0.0
    )
    beta_T: float = param(
        0.0,
        "temperature coefficient of the viscosity: mu(T) = exp(-beta_T (T - T_ref)) "
        "mu(T_ref), for every viscosity parameter and the yield stress (0: none)",
        "1/K",
        lo=-1.0,
        hi=1.0,
    )
    T_ref: float = param(293.15, "temperature at which the viscosity parameters hold", "K", lo=0.0)

    def heat_model(self) -> Heat | None:
        """The heat conduction these parameters describe, or None."""
        if self.heat == "none":
            return None
        return Heat(self.conductivity, self.heat_capacity, self.beta_T, self.T_ref)

    def rheology_model(self) -> Rheology:
        """The viscosity model these parameters describe."""
        if (
            self.rheology == "mendes_dutra"
            and self.jump_number > 0
            and self.tau0 > 0
            and self.K > 0
        ):
            return Rheology.mendes_dutra(
                self.tau0, self.K, self.n_index, self.jump_number, mu_max=self.mu_max
            )
        return Rheology(
            self.rheology,
            self.K,
            self.n_index,
            self.mu0,
            self.mu_inf,
            self.tau0,
            self.m_reg,
            self.lambda_t,
            self.mu_max,
            self.regularisation,
        )


@dataclass(frozen=True)
class MethodParams:
    """The numerical method: kernel, artificial viscosity, density diffusion,
    walls, shifting, integrator and time step, neighbour list, and the keys
    of the physics terms.

    A scene's ``[method]`` table."""

    scheme: str = param(
        SCHEME["method"],
        "how the pressure is found: the equation of state (weakly compressible, the time step"
        " from the sound speed) or a pressure projection each step (incompressible, the time"
        " step from the flow; no density diffusion)",
        choices=METHODS,
    )
    ppe_tol: float = param(
        SCHEME["ppe_tol"],
        "incompressible: the pressure solve stops when its mean residual leaves at most this"
        " density error per step",
        lo=0.0,
        hi=0.1,
        lo_open=True,
    )
    ppe_max_iter: int = param(
        SCHEME["ppe_max_iter"],
        "incompressible: sweeps of the pressure solve allowed before the run stops with the"
        " residual",
        lo=1,
    )
    kernel: str = param(SCHEME["kernel"], "smoothing kernel", choices=tuple(KERNELS))
    h_factor: float = param(1.0, "smoothing length h / dx", lo=0.8, hi=3.0)
    alpha: float = param(
        SCHEME["alpha"], "Monaghan artificial viscosity alpha (0: off)", lo=0.0, hi=2.0
    )
    beta: float = param(SCHEME["beta"], "Monaghan artificial viscosity beta", lo=0.0, hi=4.0)
    diffusion: str = param(
        SCHEME["diffusion"], "density diffusion (delta-SPH)", choices=tuple(DIFFUSION)
    )
    delta: float = param(SCHEME["delta"], "density diffusion coefficient", lo=0.0, hi=1.0)
    shifting: str = param(
        SCHEME["shifting"],
        "particle shifting after each step (Sun et al. 2017; no free surface)",
        choices=SHIFTING,
    )
    wall: str = param(
        SCHEME["wall"], "wall model: Adami et al. 2012 or dynamic boundary particles", choices=WALLS
    )
    slip: str = param(
        "no_slip" if SCHEME["no_slip"] else "free_slip",
        "wall condition for the viscous terms",
        choices=SLIPS,
    )
    wall_av: str = param(
        SCHEME["wall_av"],
        "what the artificial viscosity sees of a wall: its velocity (also a wall friction), the"
        " fluid particle's mirror image (the normal approach only), or auto (the mirror for"
        " free-slip walls)",
        choices=tuple(WALL_AV),
    )
    tension: str = param(
        SCHEME["tension"],
        "where a negative pressure acts: everywhere, or in the bulk only (no pull across"
        " fluid-wall pairs, none at free-surface particles: the wall does not suck fluid in)",
        choices=TENSION,
    )
    p_background: float = param(
        0.0,
        "background pressure of the multiphase momentum form (confined flows: it keeps the"
        " light phase out of tension; 0 with a free surface)",
        "Pa",
        lo=0.0,
    )
    one_way_ratio: float = param(
        0.0,
        "density ratio from which a heavy phase leaves a light one out of its continuity sum"
        " (its density then evolves as at a free surface; both still feel each other's"
        " pressure; 0: none does)",
        lo=0.0,
    )
    wall_layers: int = param(3, "layers of wall particles", lo=1, hi=8)
    restitution: float = param(
        0.0, "restitution coefficient of particle-wall collisions", lo=0.0, hi=1.0
    )
    integrator: str = param(
        "kdk",
        "time integrator: symplectic kick-drift-kick or predictor-corrector",
        choices=tuple(INTEGRATORS),
    )
    cfl: float = param(CFL, "time-step safety factor C", lo=0.0, hi=1.0, lo_open=True)
    dt: float = param(0.0, "fixed time step; 0 means adaptive", "s", lo=0.0)
    h_slope: float = param(
        H_SLOPE,
        "largest gradient of the smoothing length at refinement level interfaces (steeper:"
        " finer kernels in small zones, a larger interface error)",
        lo=0.0,
        hi=0.5,
        lo_open=True,
    )
    time_levels: int = param(
        0,
        "time levels of a variable-resolution run: coarse particles step up to 2^N times"
        " the finest step (0: one step for all)",
        lo=0,
        hi=4,
    )
    skin: float = param(
        0.05,
        "Verlet skin of the neighbour list / support radius (0: rebuild every step)",
        lo=0.0,
        hi=1.0,
    )
    reorder_every: int = param(25, "sort particles by cell every N steps (0: never)", lo=0)


def _with_term_keys(base):
    """``base`` with one field per configuration key a physics term declares
    (:attr:`smoothflow.physics.term.Term.params`): a term brings its keys
    with it, and every case, the CLI, scene files and the docs take them."""
    extra = []
    taken = {f.name for f in fields(base)}
    for T in TERMS:
        for key, spec in T.params.items():
            if key in taken:
                raise ValueError(f"the physics term {T.name!r} declares the key {key!r} again")
            taken.add(key)
            extra.append((key, type(spec["default"]), param(**spec)))
    if not extra:
        return base
    namespace = {"__doc__": base.__doc__, "__module__": base.__module__}
    return make_dataclass(base.__name__, extra, bases=(base,), frozen=True, namespace=namespace)


MethodParams = _with_term_keys(MethodParams)


@dataclass(frozen=True)
class RunParams:
    """Run control: dimension, end time, outputs, gravity, checkpoints.

    A scene's ``[run]`` table (its ``dim`` is the scene's top-level one)."""

    dim: int = param(2, "spatial dimension", choices=(2, 3))
    end_time: float = param(1.0, "simulated time", "s", lo=0.0, lo_open=True)
    output_interval: float = param(
        0.05, "interval between snapshots; 0 writes first and last only", "s", lo=0.0
    )
    g: float = param(-SCHEME["g"][1], "gravity magnitude, along -y", "m/s^2", lo=0.0)
    checkpoint_steps: int = param(
        0,
        "checkpoint every N steps (0: off; one is always written at the start, "
        "the end and on interrupt)",
        lo=0,
    )
    checkpoint_seconds: float = param(
        60.0, "checkpoint every this many wall-clock seconds (0: off)", "s", lo=0.0
    )


@dataclass(frozen=True)
class GuardParams:
    """The blow-up checks and what to do when one fails.

    A scene's ``[guard]`` table."""

    guard_density: float = param(
        0.1, "blow-up check: largest |rho/rho0 - 1| over the fluid (0: off)", lo=0.0
    )
    guard_energy_jump: float = param(
        1.0,
        "blow-up check: largest kinetic-energy gain in one step, over "
        "max(E_k, M (c0/10)^2 / 2) (0: off)",
        lo=0.0,
    )
    guard_dt_floor: float = param(
        1e-3, "blow-up check: smallest adaptive dt over the first one (0: off)", lo=0.0, hi=1.0
    )
    on_blowup: str = param(
        "stop",
        "when a blow-up check fails: stop (exit code 3), or rollback to the last "
        "checkpoint with half the cfl (and half a fixed dt)",
        choices=("stop", "rollback"),
    )
    retries: int = param(3, "rollbacks allowed before giving up", lo=0, hi=20)


@dataclass(frozen=True)
class NumericsParams(GuardParams, RunParams, MethodParams, MaterialParams):
    """The numerical method and run control, shared by every case.

    The keys of the four :data:`TABLES` in one flat set: ``--set key=value``
    and a config file's ``key = value`` lines take any of them."""

    def problems(self) -> list[str]:
        """Values that are each allowed but do not make sense together."""
        out = []
        if self.dt >= self.end_time:
            out.append(f"dt = {self.dt!r} s: must be smaller than end_time = {self.end_time!r} s")
        if self.on_blowup == "rollback" and self.retries == 0:
            out.append("retries = 0: on_blowup = 'rollback' needs at least one")
        if self.beta_T != 0.0 and self.heat == "none":
            out.append(
                f"beta_T = {self.beta_T!r}: a temperature-dependent viscosity needs heat = cleary_monaghan"
            )
        if self.rheology != "newtonian":
            out += self.rheology_model().problems()
        # a viscosity that differs between particles: the same two limits, whatever makes it differ
        what = (
            "a non-Newtonian fluid"
            if self.rheology != "newtonian"
            else "a temperature-dependent viscosity (beta_T != 0)"
            if self.beta_T != 0.0
            else None
        )
        if what and self.viscosity not in ("stress", "implicit"):
            out.append(
                f"viscosity = {self.viscosity!r}: {what} needs stress or implicit (the explicit Morris form "
                f"would pair unequal viscosities unsymmetrically)"
            )
        if what and self.lam is not None:
            out.append(f"lam = {self.lam!r}: {what} takes lambda = -2 mu / dim; leave lam unset")
        return out


#: the tables of the shared keys, as a scene file names them
TABLES = {
    "material": MaterialParams,
    "method": MethodParams,
    "run": RunParams,
    "guard": GuardParams,
}


def table_of(key: str) -> str | None:
    """The table a shared key belongs to (None: not a shared key)."""
    return next((t for t, cls in TABLES.items() if key in {f.name for f in fields(cls)}), None)


def _base_type(tp):
    """The concrete type of an annotation, and whether None is allowed."""
    args = typing.get_args(tp)
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        inner = [a for a in args if a is not type(None)]
        return inner[0], True
    return tp, False


def describe(f) -> str:
    """What values a field accepts, in words."""
    md = f.metadata
    if md.get("choices"):
        return "one of " + ", ".join(str(c) for c in md["choices"])
    lo, hi = md.get("lo"), md.get("hi")
    parts = []
    if lo is not None:
        parts.append(f"{'>' if md.get('lo_open') else '>='} {lo}")
    if hi is not None:
        parts.append(f"<= {hi}")
    return " and ".join(parts) if parts else "any"


def _coerce(raw, tp, optional):
    if optional and (raw is None or (isinstance(raw, str) and raw.lower() in ("none", "auto", ""))):
        return None
    if tp is bool:
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, str) and raw.lower() in ("true", "false", "1", "0", "yes", "no"):
            return raw.lower() in ("true", "1", "yes")
        raise TypeError
    if tp is int:
        if isinstance(raw, bool):
            raise TypeError
        if isinstance(raw, int):
            return raw
        if isinstance(raw, float) and raw.is_integer():
            return int(raw)
        return int(str(raw))
    if tp is float:
        if isinstance(raw, bool):
            raise TypeError
        value = float(raw)
        if not math.isfinite(value):
            raise ValueError
        return value
    if tp is str:
        if not isinstance(raw, str):
            raise TypeError
        return raw
    return raw


def make(cls, overrides: dict | None = None):
    """Build ``cls`` from defaults and ``overrides`` (strings or TOML values).

    Every problem is collected and raised together as :class:`ConfigError`:
    unknown keys (with the nearest valid key), values of the wrong type,
    values out of range or not among the choices, and valid values that
    clash (the class's ``problems()``).
    """
    overrides = dict(overrides or {})
    problems = []
    known = {f.name: f for f in fields(cls)}
    hints = typing.get_type_hints(cls)
    values = {}
    for key, raw in overrides.items():
        if key not in known:
            near = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean '{near[0]}'?" if near else f"; valid keys: {', '.join(known)}"
            problems.append(f"unknown key '{key}'{hint}")
            continue
        f = known[key]
        tp, optional = _base_type(hints[key])
        try:
            value = _coerce(raw, tp, optional)
        except (TypeError, ValueError, OverflowError):
            problems.append(
                f"{key} = {raw!r}: expected {'none or ' if optional else ''}{tp.__name__} ({describe(f)})"
            )
            continue
        values[key] = value
    for key, f in known.items():
        value = values.get(key, f.default if f.default is not MISSING else None)
        problem = _check(f, value)
        if problem:
            problems.append(problem)
            values.pop(key, None)
    # values that are each fine but clash, judged on the valid ones
    params = replace(cls(), **values)
    problems += params.problems() if hasattr(params, "problems") else []
    if problems:
        raise ConfigError(problems)
    return params


def _check(f, value):
    md = f.metadata
    if value is None:
        return None
    if md.get("choices") and value not in md["choices"]:
        near = difflib.get_close_matches(str(value), [str(c) for c in md["choices"]], n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        return f"{f.name} = {value!r}: not allowed; {describe(f)}{hint}"
    lo, hi = md.get("lo"), md.get("hi")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        bad_lo = lo is not None and (value <= lo if md.get("lo_open") else value < lo)
        bad_hi = hi is not None and value > hi
        if bad_lo or bad_hi:
            return f"{f.name} = {value!r}: out of range; must be {describe(f)}"
    return None


def as_dict(params) -> dict:
    """Plain dictionary of a parameter set (None values dropped, for TOML)."""
    return {
        f.name: getattr(params, f.name)
        for f in fields(params)
        if getattr(params, f.name) is not None
    }


def help_table(cls) -> str:
    """Every parameter with its default, unit and allowed values."""
    rows = []
    for f in fields(cls):
        unit = f" [{f.metadata.get('unit')}]" if f.metadata.get("unit") else ""
        rows.append(
            f"  {f.name:<16} {str(f.default):<12} {f.metadata.get('help', '')}{unit}; {describe(f)}"
        )
    return "\n".join(rows)
