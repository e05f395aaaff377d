"""Scene files: your own case in TOML, without writing a solver.

A scene places fluid and walls on one lattice of spacing ``dx`` over the
domain, so that no fluid particle overlaps a wall particle::

    name = "sloshing tank"         # title of the run's figures
    dim = 2
    dx = 0.02                      # particle spacing [m]
    u_ref = 3.0                    # optional: the largest speed expected [m/s]; c0 = 10 u_ref
    up = "y"                       # the up axis: "x", "y" or "z"; gravity is run.g along -up
    gravity = [0.0, -9.81]         # or the body force itself [m/s^2]; a 3D scene must give
                                   # up or gravity (2D: y is up)
    lattice = "square"             # or "hexagonal" (2D, no [[refine]]): rows across up, area
                                   # dx^2 per particle; slow flows under pressure want it

    [domain]                       # particles leaving it stop the run
    lo = [-0.1, -0.1]
    hi = [2.1, 1.5]
    periodic = [false, false]      # a periodic axis must hold a whole number of dx

    [material]                     # rho0, mu, lam, viscosity, eos, gamma, c0, rheology, heat,
    mu = 1e-3                      # surface_tension, ...

    [materials.water]              # optional: several fluids (phases), each its own table of
    rho0 = 1000.0                  # rho0, mu, c0, gamma, guard_density and rheology keys (rheology,
    [materials.air]                # K, tau0, ...; [material]'s where not given; c0 = 0: the common
    rho0 = 1.0                     # sound speed); the first is phase 0, whose rho0 the walls take;
    mu = 1.8e-5                    # every [[fluid]] then names its phase

    [method]                       # kernel, h_factor, alpha, diffusion, wall, cfl, xsph, ...
    alpha = 0.02

    [run]                          # end_time, output_interval, g, checkpoint_steps, ...
    end_time = 2.0

    [guard]                        # guard_density, on_blowup, retries, ...

    [[fluid]]                      # box | circle (2D) | sphere (3D) | polygon (2D); optional velocity
    box = { lo = [0.0, 0.0], hi = [2.0, 0.5] }
    phase = "water"                # with [materials.NAME]: which fluid (a later shape takes the
                                   # lattice points it shares with an earlier one)

    [[wall]]                       # box | circle | sphere | polygon | polyline | plane; optional velocity
    polyline = { points = [[0, 1], [0, 0], [2, 0], [2, 1]] }    # a U-shaped container
    temperature = 350.0            # optional, with [material] heat = "cleary_monaghan": a wall held at
                                   # this temperature [K]; walls without one insulate
    velocity = [0.0, 0.0]          # a wall velocity: its particles carry it and stay in place (a lid),
    moving = false                 # or, with moving = true, move with it (a piston)
    name = "piston"                # optional: the fluid's force on this wall goes to forces.csv
    slip = "free_slip"             # optional: this wall's own slip condition (no_slip, free_slip;
                                   # default [method] slip), for boxes whose walls differ

    [[probe]]                      # pressure and velocity at a point
    name = "bottom"
    point = [1.0, 0.02]
    normal = [0.0, 1.0]            # optional, with diameter: a pressure sensor on a wall of
    diameter = 0.01                # this normal, reading the mean pressure over its face [m]

    [[gauge]]                      # water level along a line
    name = "left"
    start = [0.1, 0.0]
    end = [0.1, 1.0]

    [measure]
    interval = 0.01                # probe and gauge sampling [s]

    [[refine]]                     # finer particles in a zone: box | circle | sphere | polygon
    box = { lo = [1.6, 0.0], hi = [2.0, 0.5] }
    level = 1                      # spacing dx / 2^level (1 to 3), h and mass to match
    velocity = [0.0, 0.0]          # optional: the zone travels at this velocity (with a body)
    [[refine]]                     # or where the flow wants it: |curl u| above a threshold
    vorticity = 5.0                # [1/s]; particles merge again below half of it
    level = 1
    # max_particles = 50000        # top level, optional: no split beyond this particle count

The four tables of shared keys are those of
:data:`smoothflow.params.TABLES`; ``[numerics]`` takes any key of
``[method]``, ``[run]`` and ``[guard]`` (the layout of older scene files).

Shapes: ``box = {lo, hi}``, ``circle = {centre, radius}`` (``sphere`` in
3D), ``polygon = [[x, y], ...]`` (2D), ``polyline = {points, thickness}``
(2D: a wall band ``thickness`` deep, default ``wall_layers`` dx, on the
right-hand side of the line walked from its first point: list a
container's inner contour counter-clockwise and the fluid is on the left),
``plane = {point, normal, thickness}`` (a wall slab behind the plane, the
fluid side being the one the normal points to; the plane also stops
particles as a collision wall). Fluid takes the lattice points inside a
fluid shape and not inside a wall. With gravity, the fluid starts at
hydrostatic pressure below the top of its shape in the same lattice column.
With ``heat = "cleary_monaghan"`` in ``[material]`` (and its
``conductivity``, ``heat_capacity``, ``T0``, ``beta_T``, ``T_ref``), a
fluid shape may set its own initial ``temperature`` and a wall shape the
temperature it is held at.

With ``[materials.NAME]`` tables the run has several phases
(:mod:`smoothflow.phases`): each particle carries its phase's mass
``rho0 dx^dim`` and equation of state, the start is hydrostatic through the
layers above each point (the weight of every phase above it in its lattice
column), and the method takes the forms that hold across density jumps;
``viscosity = "morris"`` (or ``"none"``), Adami walls and Tait's equation of
state go with it, and a confined flow wants a ``p_background`` in
``[method]``. ``surface_tension`` in ``[material]`` adds the continuum
surface force at every interface and free surface
(:mod:`smoothflow.physics.tension`).

A ``[[refine]]`` zone splits each lattice cell whose centre it holds
into the ``2^(dim L)`` cells of spacing ``dx / 2^L`` (fluid and walls
alike, overlapping zones take the finest level): particles there carry
their own mass ``rho0 (dx / 2^L)^dim`` and smoothing length ``h / 2^L``,
pairs interact at ``h_ij = (h_i + h_j) / 2``, and the time step follows the
finest level. During the run, fluid particles split into ``2^dim`` where
they enter a finer zone and merge in mutually nearest pairs once they are
two coarse spacings beyond it (:func:`smoothflow.refinement.adapt`); a zone
with a ``velocity`` travels with it. A ``[[refine]]`` table with
``vorticity`` instead of a shape refines the fluid wherever ``|curl u|``
exceeds it (from the last evaluation; merging once it falls below half),
and ``max_particles`` caps the count: the splits that shaped zones want
come first, then those of the largest vorticity.

Every problem of a scene is reported at once, each naming its key
(``fluid[2].circle.radius``), before anything is built.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .cases.common import density_from_pressure, scheme_for, simulation_for
from .domain import Domain
from .geometry import hexagonal, lattice, refine
from .measure import Forces, Gauges, Probes
from .params import SLIPS, TABLES, ConfigError, MaterialParams, NumericsParams, make, table_of
from .particles import FLUID, WALL, Particles
from .phases import Phase
from .refinement import Vorticity, Zone, graded_h, relax
from .walls import Planes

TOP = (
    "name",
    "dim",
    "dx",
    "u_ref",
    "up",
    "gravity",
    "domain",
    "material",
    "materials",
    "method",
    "run",
    "guard",
    "numerics",
    "fluid",
    "wall",
    "probe",
    "gauge",
    "measure",
    "refine",
    "max_particles",
    "lattice",
)
#: the keys of each table of shared parameters (``[material]``, ``[method]``,
#: ``[run]``, ``[guard]``); ``[numerics]`` takes any of the last three
TABLE_KEYS = {t: tuple(f.name for f in fields(cls)) for t, cls in TABLES.items()}
FLUID_SHAPES = ("box", "circle", "sphere", "polygon")
WALL_SHAPES = FLUID_SHAPES + ("polyline", "plane")
#: the finest refinement level a ``[[refine]]`` zone may ask for (spacing dx / 2^3)
MAX_LEVEL = 3
#: keys ``--set`` changes at the top of a scene; the others go to [numerics]
TOP_SCALARS = ("name", "dx", "u_ref", "up", "lattice")
#: the arrangements of the starting particles (``lattice``)
LATTICES = ("square", "hexagonal")
#: the names of the axes, for ``up``
AXES = "xyz"


class _Check:
    """Collects the problems of a scene, each named by its key path."""

    def __init__(self):
        self.problems: list[str] = []

    def bad(self, key: str, value, what: str) -> None:
        self.problems.append(f"{key} = {value!r}: {what}")

    def table(self, name: str, table) -> dict:
        """A table of shared keys (``[material]``, ``[method]``, ...): a key
        of another table is named with the table it belongs in."""
        if not isinstance(table, dict):
            self.bad(name, table, "expected a table")
            return {}
        for k in table:
            home = table_of(k)
            if k == "dim":
                self.problems.append(f"unknown key '{name}.dim': a scene's dim is set at its top")
            elif home not in (None, name):
                self.problems.append(f"unknown key '{name}.{k}': it belongs in [{home}]")
        allowed = [f for f in TABLE_KEYS[name] if f != "dim"]
        self.keys(name, {k: v for k, v in table.items() if table_of(k) is None}, allowed)
        return {k: v for k, v in table.items() if table_of(k) == name and k != "dim"}

    def keys(self, where: str, table, allowed) -> dict:
        if not isinstance(table, dict):
            self.bad(where, table, "expected a table")
            return {}
        for k in table:
            if k not in allowed:
                near = difflib.get_close_matches(k, allowed, n=1)
                hint = (
                    f"; did you mean '{near[0]}'?" if near else f"; allowed: {', '.join(allowed)}"
                )
                self.problems.append(f"unknown key '{where + '.' if where else ''}{k}'{hint}")
        return table

    def number(self, key: str, value, positive: bool = False) -> float | None:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            self.bad(key, value, "expected a number")
            return None
        if positive and value <= 0:
            self.bad(key, value, "must be > 0")
            return None
        return float(value)

    def vector(self, key: str, value, n: int) -> np.ndarray | None:
        if (
            not isinstance(value, list)
            or len(value) != n
            or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                for v in value
            )
        ):
            self.bad(key, value, f"expected {n} numbers")
            return None
        return np.array(value, float)

    def points(self, key: str, value, dim: int, least: int) -> np.ndarray | None:
        if not isinstance(value, list) or len(value) < least:
            self.bad(key, value, f"expected a list of at least {least} points")
            return None
        pts = [self.vector(f"{key}[{k}]", v, dim) for k, v in enumerate(value)]
        return None if any(p is None for p in pts) else np.array(pts)


@dataclass
class Shape:
    """One fluid or wall shape: which lattice points it holds, and their velocity."""

    kind: str
    spec: dict
    velocity: np.ndarray
    moving: bool = False
    temperature: float | None = None
    #: a wall's name: the force of the fluid on it is measured (``forces.csv``)
    name: str = ""
    #: a fluid's phase: the name of its ``[materials.NAME]`` table ("": the one fluid)
    phase: str = ""
    #: a wall's own slip condition, ``no_slip`` or ``free_slip`` ("": the run's ``slip``)
    slip: str = ""

    def contains(self, x: np.ndarray) -> np.ndarray:
        s = self.spec
        if self.kind == "box":
            return np.all((x >= s["lo"]) & (x <= s["hi"]), axis=1)
        if self.kind in ("circle", "sphere"):
            return np.linalg.norm(x - s["centre"], axis=1) <= s["radius"]
        if self.kind == "polygon":
            from matplotlib.path import Path as Polygon

            return Polygon(s["points"]).contains_points(x)
        if self.kind == "polyline":
            return _right_of(s["points"], x, s["thickness"])
        depth = -(x - s["point"]) @ s["normal"]  # plane: the slab behind it
        return (depth > 0) & (depth <= s["thickness"])


def _right_of(p: np.ndarray, x: np.ndarray, thickness: float) -> np.ndarray:
    """Points within ``thickness`` of the polyline ``p`` on its right-hand
    side (walking from p[0]), judged against the nearest segment; near a
    vertex, against both of its segments, so that outer corners are filled
    square. Nothing beyond the two ends."""
    seg = p[1:] - p[:-1]
    normal = np.column_stack([seg[:, 1], -seg[:, 0]]) / np.linalg.norm(seg, axis=1)[:, None]
    t = np.clip(
        np.einsum("nkd,kd->nk", x[:, None] - p[None, :-1], seg) / (seg * seg).sum(1), 0.0, 1.0
    )
    foot = p[None, :-1] + t[..., None] * seg[None]
    rows = np.arange(len(x))
    k = np.argmin(np.linalg.norm(x[:, None] - foot, axis=2), axis=1)
    tk = t[rows, k]
    # the other segment at a vertex (the segment itself elsewhere)
    other = np.where(
        (tk == 0.0) & (k > 0), k - 1, np.where((tk == 1.0) & (k < len(seg) - 1), k + 1, k)
    )
    rel = x - foot[rows, k]
    depth = np.maximum(
        np.einsum("nd,nd->n", rel, normal[k]), np.einsum("nd,nd->n", rel, normal[other])
    )
    side = np.einsum("nd,nd->n", rel, normal[k] + normal[other])
    beyond_ends = ((tk == 0.0) & (k == 0)) | ((tk == 1.0) & (k == len(seg) - 1))
    return (side >= 0.0) & (depth <= thickness) & ~beyond_ends


@dataclass
class Scene:
    """A checked scene: everything :func:`build` needs."""

    data: dict
    name: str
    dx: float
    u_ref: float | None
    #: the body force [m/s^2] (``gravity``, or ``run.g`` along -``up``)
    gravity: np.ndarray
    domain: Domain
    params: NumericsParams
    fluid: list[Shape]
    walls: list[Shape]
    probes: dict
    gauges: dict
    interval: float | None
    sensors: dict = field(default_factory=dict)
    #: ``[[refine]]`` zones: (shape, level)
    refine: list = field(default_factory=list)
    #: ``[[refine]]`` criteria that follow the flow (:class:`~.refinement.Vorticity`)
    criteria: list = field(default_factory=list)
    #: the cap on the particle count of refinement events (0: none)
    max_particles: int = 0
    #: the up axis (0, 1, 2), along which the fluid starts hydrostatic; None
    #: without gravity
    up: int | None = 1
    #: the fluids of a multiphase scene (``[materials.NAME]``), phase 0 first
    phases: tuple = ()
    #: the arrangement of the starting particles (:data:`LATTICES`)
    lattice: str = "square"


def _shape(
    check: _Check,
    key: str,
    table: dict,
    allowed: tuple,
    dim: int,
    layers_dx: float,
    extra: tuple | None = None,
) -> Shape | None:
    """One shape table; ``extra`` are its keys besides the shape (default:
    those of a fluid or of a wall shape)."""
    present = [k for k in allowed if k in table]
    if extra is None:
        extra = (
            ("velocity", "temperature", "phase")
            if allowed == FLUID_SHAPES
            else ("velocity", "moving", "temperature", "name", "slip")
        )
    check.keys(key, table, allowed + extra)
    moving = table.get("moving", False)
    temperature = (
        check.number(f"{key}.temperature", table["temperature"]) if "temperature" in table else None
    )
    if temperature is not None and temperature < 0:
        check.bad(f"{key}.temperature", temperature, "must be >= 0 (kelvin)")
    if not isinstance(moving, bool):
        check.bad(f"{key}.moving", moving, "expected true or false")
    if len(present) != 1:
        check.problems.append(
            f"{key}: give exactly one shape of {', '.join(allowed)} (found "
            f"{', '.join(present) or 'none'})"
        )
        return None
    kind = present[0]
    raw = table[kind]
    velocity = check.vector(f"{key}.velocity", table.get("velocity", [0.0] * dim), dim)
    spec, k = {}, f"{key}.{kind}"
    if kind in ("circle", "sphere") and (kind == "circle") != (dim == 2):
        check.problems.append(
            f"{k}: a {kind} needs dim = {2 if kind == 'circle' else 3}; use "
            f"{'sphere' if kind == 'circle' else 'circle'}"
        )
        return None
    if kind in ("polygon", "polyline") and dim != 2:
        check.problems.append(f"{k}: {kind}s are 2D; use box or plane in 3D")
        return None
    if kind == "box":
        t = check.keys(k, raw, ("lo", "hi"))
        spec = {
            "lo": check.vector(f"{k}.lo", t.get("lo"), dim),
            "hi": check.vector(f"{k}.hi", t.get("hi"), dim),
        }
        if spec["lo"] is not None and spec["hi"] is not None and np.any(spec["hi"] <= spec["lo"]):
            check.bad(f"{k}.hi", t["hi"], f"must exceed lo = {t['lo']} on every axis")
    elif kind in ("circle", "sphere"):
        t = check.keys(k, raw, ("centre", "radius"))
        spec = {
            "centre": check.vector(f"{k}.centre", t.get("centre"), dim),
            "radius": check.number(f"{k}.radius", t.get("radius"), positive=True),
        }
    elif kind == "polygon":
        spec = {"points": check.points(k, raw, dim, 3)}
    elif kind == "polyline":
        t = check.keys(k, raw, ("points", "thickness"))
        spec = {
            "points": check.points(f"{k}.points", t.get("points"), dim, 2),
            "thickness": check.number(
                f"{k}.thickness", t.get("thickness", layers_dx), positive=True
            ),
        }
    else:
        t = check.keys(k, raw, ("point", "normal", "thickness"))
        spec = {
            "point": check.vector(f"{k}.point", t.get("point"), dim),
            "normal": check.vector(f"{k}.normal", t.get("normal"), dim),
            "thickness": check.number(
                f"{k}.thickness", t.get("thickness", layers_dx), positive=True
            ),
        }
        if spec["normal"] is not None:
            norm = np.linalg.norm(spec["normal"])
            if norm == 0:
                check.bad(f"{k}.normal", t["normal"], "must not be zero")
            else:
                spec["normal"] = spec["normal"] / norm
    if velocity is None or any(v is None for v in spec.values()):
        return None
    name = table.get("name", "")
    if not isinstance(name, str) or not (name == "" or name.isidentifier()):
        check.bad(f"{key}.name", name, "expected a name of letters, digits and _")
        name = ""
    phase = table.get("phase", "")
    if not isinstance(phase, str):
        check.bad(f"{key}.phase", phase, "expected the name of a [materials.NAME] table")
        phase = ""
    slip = table.get("slip", "")
    if "slip" in table and slip not in SLIPS:
        check.bad(f"{key}.slip", slip, f"expected one of {', '.join(map(repr, SLIPS))}")
        slip = ""
    return Shape(kind, spec, velocity, moving is True, temperature, name, phase, slip)


#: the viscosity-model keys of ``[material]`` that a ``[materials.NAME]`` table may set too
RHEOLOGY_KEYS = (
    "rheology",
    "K",
    "n_index",
    "mu0",
    "jump_number",
    "mu_inf",
    "tau0",
    "m_reg",
    "lambda_t",
    "mu_max",
    "regularisation",
)
#: the number keys of a ``[materials.NAME]`` table, its own constants (then its rheology's)
PHASE_NUMBERS = ("rho0", "mu", "c0", "gamma", "guard_density")
PHASE_KEYS = (*PHASE_NUMBERS, *RHEOLOGY_KEYS)


def _phase_rheology(check: _Check, key: str, t: dict, params):
    """A phase's viscosity model: ``[material]``'s, with the keys its table
    gives instead (checked as ``[material]``'s are); None if one is wrong."""
    given = {k: t[k] for k in RHEOLOGY_KEYS if k in t}
    if not given:
        return params.rheology_model()
    try:
        own = make(MaterialParams, {**{k: getattr(params, k) for k in RHEOLOGY_KEYS}, **given})
    except ConfigError as exc:
        check.problems += [f"{key}: {p}" for p in exc.problems]
        return None
    return own.rheology_model()


def _phases(check: _Check, data: dict, params, fluid: list) -> tuple[Phase, ...]:
    """The ``[materials.NAME]`` tables as phases (in the order given; the
    first is phase 0, the walls' reference density; a key not given takes
    ``[material]``'s value, c0 = 0 the common sound speed), and each fluid
    shape's ``phase`` checked against them."""
    materials = data.get("materials", {})
    if not isinstance(materials, dict):
        check.bad("materials", materials, "expected [materials.NAME] tables")
        materials = {}
    phases = []
    for name, t in materials.items():
        key = f"materials.{name}"
        if not isinstance(t, dict):
            check.bad(key, t, "expected a table of " + ", ".join(PHASE_KEYS))
            continue
        check.keys(key, t, PHASE_KEYS)
        values = {k: check.number(f"{key}.{k}", t[k]) for k in PHASE_NUMBERS if k in t}
        if params is None or None in values.values():
            continue
        rheology = _phase_rheology(check, key, t, params)
        if rheology is None:
            continue
        ph = Phase(
            name,
            values.get("rho0", params.rho0),
            values.get("c0", params.c0),
            values.get("gamma", params.gamma),
            values.get("mu", params.mu),
            rheology,
            values.get("guard_density", 0.0),
        )
        check.problems += ph.problems()
        phases.append(ph)
    names = [ph.name for ph in phases]
    for k, shape in enumerate(fluid):
        if shape is None:
            continue
        if materials and shape.phase not in names:
            check.bad(
                f"fluid[{k}].phase",
                shape.phase,
                f"each fluid takes the name of its material: one of {', '.join(names)}",
            )
        elif not materials and shape.phase:
            check.bad(f"fluid[{k}].phase", shape.phase, "needs a [materials.NAME] table")
    return tuple(phases)


def load(source, sets: list[str] | tuple = ()) -> Scene:
    """Read and check a scene (a path, TOML text, or an already parsed
    dictionary) with ``--set key=value`` overrides; raises
    :class:`~smoothflow.params.ConfigError` listing every problem."""
    if isinstance(source, dict):
        data = source
    else:
        text = source
        if isinstance(source, Path) or (
            isinstance(source, str) and "\n" not in source and source.endswith(".toml")
        ):
            try:
                text = Path(source).read_text()
            except OSError as exc:
                raise ConfigError(
                    [f"scene {source}: cannot read it ({exc.strerror or exc})"]
                ) from None
        try:
            data = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError([f"scene {source}: not valid TOML ({exc})"]) from None
    data = {k: v for k, v in data.items() if k != "case"}
    check = _Check()
    tables = {t: data.get(t, {}) for t in (*TABLES, "numerics")}
    tables = {t: dict(d) if isinstance(d, dict) else None for t, d in tables.items()}
    for item in sets:
        key, sep, value = item.partition("=")
        if not sep:
            check.problems.append(f"--set {item!r}: expected key=value")
            continue
        key, value = key.strip(), value.strip()
        if key in TOP_SCALARS:
            data[key] = value if key in ("name", "up", "lattice") else _number(value)
            continue
        # replaces the scene's own value, where it is; a new key goes to [numerics]
        where = next((t for t, d in tables.items() if d and key in d), "numerics")
        if tables[where] is None:
            tables[where] = {}
        tables[where][key] = value
    for t, d in tables.items():
        if d:
            data[t] = d
    check.keys("", data, TOP)
    dim = data.get("dim", 2)
    if dim not in (2, 3):
        check.bad("dim", dim, "one of 2, 3")
        raise ConfigError(check.problems)
    dx = check.number("dx", data.get("dx"), positive=True)
    u_ref = check.number("u_ref", data["u_ref"], positive=True) if "u_ref" in data else None
    gravity = check.vector("gravity", data["gravity"], dim) if "gravity" in data else None
    values, seen = {}, {}
    for t in (*TABLES, "numerics"):
        given = data.get(t, {})
        if t in TABLES:
            given = check.table(t, given)
        elif not isinstance(given, dict):
            check.bad(t, given, "expected a table")
            given = {}
        for key in given:
            if key in seen:
                check.problems.append(f"{key}: given in both [{seen[key]}] and [{t}]; keep one")
            seen[key] = t
        values.update(given)
    values["dim"] = dim
    try:
        params = make(NumericsParams, values)
    except ConfigError as exc:
        check.problems += [f"numerics: {p}" for p in exc.problems]
        params = None
    if params is not None:
        gravity, up = _gravity(check, data, dim, gravity, params.g)
    dom = check.keys("domain", data.get("domain"), ("lo", "hi", "periodic"))
    lo, hi = (
        check.vector("domain.lo", dom.get("lo"), dim),
        check.vector("domain.hi", dom.get("hi"), dim),
    )
    periodic = dom.get("periodic", [False] * dim)
    if not (
        isinstance(periodic, list)
        and len(periodic) == dim
        and all(isinstance(b, bool) for b in periodic)
    ):
        check.bad("domain.periodic", periodic, f"expected {dim} booleans")
        periodic = [False] * dim
    domain = None
    if lo is not None and hi is not None and dx is not None:
        if np.any(hi <= lo):
            check.bad("domain.hi", dom["hi"], f"must exceed domain.lo = {dom['lo']} on every axis")
        else:
            for d in range(dim):
                cells = (hi[d] - lo[d]) / dx
                if periodic[d] and abs(cells - round(cells)) > 1e-6:
                    check.bad(
                        "dx",
                        dx,
                        f"the periodic axis {d} is {hi[d] - lo[d]:g} long: it must hold a whole "
                        f"number of dx (it holds {cells:.4g})",
                    )
            domain = Domain(lo, hi, periodic)
    layers_dx = (params.wall_layers if params else 3) * (dx or 0.0)
    shapes = {}
    for group, allowed in (("fluid", FLUID_SHAPES), ("wall", WALL_SHAPES)):
        items = data.get(group, [])
        if not isinstance(items, list):
            check.bad(group, items, f"expected [[{group}]] tables")
            items = []
        shapes[group] = [
            _shape(check, f"{group}[{k}]", t, allowed, dim, layers_dx)
            if isinstance(t, dict)
            else check.bad(f"{group}[{k}]", t, "expected a table")
            for k, t in enumerate(items)
        ]
    named = [(k, sh.name) for k, sh in enumerate(shapes["wall"]) if sh is not None and sh.name]
    for k, name in named:
        if [n for _, n in named].count(name) > 1:
            check.bad(f"wall[{k}].name", name, "expected a name no other wall has")
    if not data.get("fluid"):
        check.problems.append("fluid: a scene needs at least one [[fluid]] shape")
    refine, criteria = [], []
    items = data.get("refine", [])
    if not isinstance(items, list):
        check.bad("refine", items, "expected [[refine]] tables")
        items = []
    for k, t in enumerate(items):
        key = f"refine[{k}]"
        if not isinstance(t, dict):
            check.bad(key, t, "expected a table")
            continue
        level = t.get("level")
        if "vorticity" in t:
            check.keys(key, t, ("vorticity", "level"))
            threshold = check.number(f"{key}.vorticity", t["vorticity"], positive=True)
            shape = Vorticity(threshold, level) if threshold is not None else None
        else:
            shape = _shape(check, key, t, FLUID_SHAPES, dim, layers_dx, ("level", "velocity"))
        if not (isinstance(level, int) and not isinstance(level, bool) and 1 <= level <= MAX_LEVEL):
            check.bad(
                f"{key}.level", level, f"an integer from 1 to {MAX_LEVEL} (spacing dx / 2^level)"
            )
        elif isinstance(shape, Vorticity):
            criteria.append(shape)
        elif shape is not None:
            refine.append((shape, level))
    cap = data.get("max_particles", 0)
    if not (isinstance(cap, int) and not isinstance(cap, bool) and cap >= 0):
        check.bad("max_particles", cap, "a whole number >= 0 (0: no cap)")
        cap = 0
    probes, sensors, gauges = {}, {}, {}
    for group, target in (("probe", probes), ("gauge", gauges)):
        items = data.get(group, [])
        for k, t in enumerate(items if isinstance(items, list) else []):
            key = f"{group}[{k}]"
            t = check.keys(
                key,
                t,
                ("name", "point", "normal", "diameter")
                if group == "probe"
                else ("name", "start", "end"),
            )
            name = t.get("name", f"{group}{k}")
            if not isinstance(name, str) or not name.isidentifier() or name in target:
                check.bad(f"{key}.name", name, "expected a unique name of letters, digits and _")
                continue
            if group == "probe":
                target[name] = check.vector(f"{key}.point", t.get("point"), dim)
                if ("normal" in t) != ("diameter" in t):
                    check.bad(key, t, "a sensor needs both 'normal' and 'diameter'")
                elif "normal" in t:
                    normal = check.vector(f"{key}.normal", t["normal"], dim)
                    if normal is not None and not np.linalg.norm(normal) > 0:
                        check.bad(f"{key}.normal", t["normal"], "expected a non-zero vector")
                    diameter = check.number(f"{key}.diameter", t["diameter"], positive=True)
                    sensors[name] = (normal, diameter)
            else:
                target[name] = (
                    check.vector(f"{key}.start", t.get("start"), dim),
                    check.vector(f"{key}.end", t.get("end"), dim),
                )
    if params is not None and params.heat == "none":
        for shape, key in [
            (sh, f"{g}[{k}]") for g in ("fluid", "wall") for k, sh in enumerate(shapes[g])
        ]:
            if shape is not None and shape.temperature is not None:
                check.bad(
                    f"{key}.temperature",
                    shape.temperature,
                    "needs heat = 'cleary_monaghan' in [material]",
                )
    if params is not None and params.wall != "adami":
        for k, shape in enumerate(shapes["wall"]):
            if shape is not None and shape.slip:
                check.bad(
                    f"wall[{k}].slip",
                    shape.slip,
                    "needs wall = 'adami' in [method] (a dynamic wall's particles take their"
                    " own velocity in the viscous terms: no-slip)",
                )
    phases = _phases(check, data, params, shapes["fluid"])
    if len(phases) > 1 and (refine or criteria):
        check.problems.append(
            "refine: [[refine]] zones and several [materials] do not go together yet (splits"
            " and merges of particles of two phases)"
        )
    measure = check.keys("measure", data.get("measure", {}), ("interval",))
    interval = (
        check.number("measure.interval", measure["interval"], positive=True)
        if "interval" in measure
        else None
    )
    lattice = data.get("lattice", "square")
    if lattice not in LATTICES:
        check.bad("lattice", lattice, f"one of {', '.join(map(repr, LATTICES))}")
    elif lattice == "hexagonal" and dim != 2:
        check.bad("lattice", lattice, "a 2D lattice; a 3D scene starts on the cubic one")
    elif lattice == "hexagonal" and (refine or criteria):
        check.bad("lattice", lattice, "not with [[refine]] zones (they split square cells)")
    if check.problems:
        raise ConfigError(check.problems)
    return Scene(
        data,
        str(data.get("name", "scene")),
        dx,
        u_ref,
        gravity,
        domain,
        params,
        shapes["fluid"],
        shapes["wall"],
        probes,
        gauges,
        interval,
        sensors,
        refine,
        criteria,
        cap,
        up,
        phases,
        lattice,
    )


def _gravity(check: _Check, data: dict, dim: int, gravity, g: float):
    """The scene's body force and up axis: ``gravity`` as given (up: the axis
    of its largest component, where that points down), or ``g`` along
    -``up``; a 3D scene must give one of them (y up, the 2D convention, is
    no safe guess in 3D: engineering scenes are often z up)."""
    up = data.get("up")
    if up is not None and (not isinstance(up, str) or up not in AXES[:dim]):
        check.bad("up", up, f"the up axis: one of {', '.join(map(repr, AXES[:dim]))}")
        return gravity, 1
    if up is None and "gravity" not in data and dim == 3:
        check.problems.append(
            'up: a 3D scene must say which way is up: up = "z" (or "y", "x"), with gravity '
            "run.g = 9.81 m/s^2 along -up, or gravity = [gx, gy, gz] [m/s^2]"
        )
        return gravity, 1
    if gravity is None:  # invalid (already named) or not given
        if "gravity" in data:
            return gravity, 1
        axis = AXES.index(up or "y")
        gravity = np.zeros(dim)
        gravity[axis] = -g
        return gravity, axis
    axis = int(np.argmax(np.abs(gravity)))
    down = gravity[axis] < 0  # else no up: a body force driving a flow, or none
    if up is not None and (not down or AXES.index(up) != axis):
        check.bad("gravity", data["gravity"], f"must point along -up, up = {up!r}: drop one")
    return gravity, axis if down else None


def _column_weight(column: np.ndarray, z: np.ndarray, rho_dz: np.ndarray, g: float):
    """The hydrostatic pressure of fluid points stacked in lattice columns:
    at each point, ``g`` times the mass per area of the points above it in
    its column (``rho_dz``: density times spacing) and half its own."""
    order = np.lexsort((-z, column))
    w = rho_dz[order]
    above = np.cumsum(w) - w  # everything before it in the sorted order...
    first = np.r_[0, np.flatnonzero(np.diff(column[order])) + 1]
    start = np.repeat(above[first], np.diff(np.r_[first, len(order)]))
    p = np.empty_like(w)
    p[order] = g * (above - start + 0.5 * w)  # ...less the columns before its own
    return p


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def build(scene: Scene, out=None):
    """The :class:`~smoothflow.simulation.Simulation` a scene describes."""
    dim, dx, p = scene.params.dim, scene.dx, scene.params
    up = 1 if scene.up is None else scene.up
    if scene.lattice == "hexagonal":
        grid, column, (a, b) = hexagonal(
            scene.domain.lo, scene.domain.hi, dx, up, scene.domain.periodic
        )
    else:
        grid = lattice(scene.domain.lo, scene.domain.hi, dx)
        # the lattice column of each point along up (for the hydrostatic start); the
        # points sit at lo + (k + 1/2) dx: floor, not rint (which rounds halves to even)
        across = np.delete(grid - scene.domain.lo, up, axis=1) / dx
        column = np.unique(np.floor(across), axis=0, return_inverse=True)[1].ravel()
    level = np.zeros(len(grid), np.int8)
    for shape, L in scene.refine:
        inside = shape.contains(grid)
        level[inside] = np.maximum(level[inside], L)
    # a refined lattice cell becomes the 2^(dim L) cells of its sub-lattice
    grid, parent = refine(grid, dx, level)
    column = column[parent]
    level = level[parent]
    # each point's layer thickness along up and its volume
    if scene.lattice == "hexagonal":  # never refined: a cell of a x b for every point
        layer, volume = np.full(len(grid), b), np.full(len(grid), a * b)
    else:
        layer = dx / 2.0**level
        volume = layer**dim
    in_wall = np.zeros(len(grid), bool)
    moves = np.zeros(len(grid), bool)
    slip = np.full(len(grid), p.slip == "free_slip", np.int8)  # 1 free-slip, 0 no-slip
    v = np.zeros_like(grid)
    T = np.full(len(grid), p.T0)
    k = np.zeros(len(grid))  # walls insulate unless held at a temperature
    for shape in scene.walls:
        inside = shape.contains(grid)
        in_wall |= inside
        moves[inside] = shape.moving
        v[inside] = shape.velocity
        if shape.slip:
            slip[inside] = shape.slip == "free_slip"
        if shape.temperature is not None:
            T[inside], k[inside] = shape.temperature, p.conductivity
    in_fluid = np.zeros(len(grid), bool)
    top = np.full(
        len(grid), -np.inf
    )  # the fluid surface above each point, for the hydrostatic start
    names = [ph.name for ph in scene.phases]
    phase = np.zeros(len(grid), np.int8)  # walls: phase 0
    for shape in scene.fluid:
        inside = shape.contains(grid) & ~in_wall
        in_fluid |= inside
        if names:
            phase[inside] = names.index(shape.phase)
        v[inside] = shape.velocity
        k[inside] = p.conductivity
        if shape.temperature is not None:
            T[inside] = shape.temperature
        surface = np.full(column.max() + 1, -np.inf)
        np.maximum.at(surface, column[inside], grid[inside, up] + 0.5 * layer[inside])
        top[inside] = surface[column[inside]]
    if not in_fluid.any():
        raise ValueError(
            "the fluid shapes hold no lattice point outside the walls: check fluid and dx"
        )
    g = scene.gravity
    xf = grid[in_fluid]
    u_ref = scene.u_ref or max(
        np.sqrt(2.0 * np.linalg.norm(g) * (np.ptp(xf[:, up]) + dx)),
        float(np.abs(v[in_fluid | in_wall]).max(initial=0.0)),
    )
    if not u_ref > 0:
        raise ValueError(
            "u_ref: no speed to size the sound speed by (no gravity, fluid and walls at rest): "
            "set u_ref, the largest speed you expect [m/s]"
        )
    # walls of different slip conditions: each particle carries its own
    slip_per_wall = bool(np.any(slip[in_wall] != slip[in_wall][:1]))
    scheme = scheme_for(p, dx, u_ref, g=tuple(g), phases=scene.phases, slip_per_wall=slip_per_wall)
    multi = scheme.multiphase
    mass = (scheme.phase_table[phase, 0] if multi else scheme.rho0) * volume
    h = np.full(len(grid), scheme.h)
    if scene.refine:  # graded smoothing lengths, and the level interfaces relaxed
        h = graded_h(grid, scheme.h / 2.0**level, scene.domain, scheme.h_slope)
        placed = in_fluid | in_wall
        grid[placed] = relax(
            grid[placed],
            h[placed],
            volume[placed],
            np.where(in_fluid, FLUID, WALL)[placed],
            scene.domain,
            scheme,
        )
        xf = grid[in_fluid]
    rho0 = scheme.phase_table[phase[in_fluid], 0] if multi else np.full(len(xf), scheme.rho0)
    rho = rho0.copy()
    if scene.up is not None and not scene.domain.periodic[up]:
        if multi:  # the weight of the layers above, phase by phase
            p_f = _column_weight(column[in_fluid], xf[:, up], rho0 * layer[in_fluid], -g[up])
        else:
            p_f = rho0 * -g[up] * (top[in_fluid] - xf[:, up])
        rho = density_from_pressure(scheme, p_f, phase[in_fluid])

    def optional(sel):
        """The optional fields: temperature, the phase of several, the slip
        condition of walls that differ, and the level and smoothing length of
        a refined lattice."""
        out = dict(T=T[sel], k=k[sel]) if scheme.heat is not None else {}
        if multi:
            out["phase"] = phase[sel]
        if slip_per_wall:
            out["slip"] = slip[sel]
        if scene.refine or scene.criteria:
            out.update(level=level[sel], h=h[sel])
        return out

    pa = Particles.concat(
        Particles(x=xf, v=v[in_fluid], m=mass[in_fluid], rho=rho, kind=FLUID, **optional(in_fluid)),
        Particles(
            x=grid[in_wall],
            v=v[in_wall],
            m=mass[in_wall],
            rho=scheme.rho0,
            kind=WALL,
            **optional(in_wall),
        ),
    )
    planes = [s.spec for s in scene.walls if s.kind == "plane"]
    walls = (
        Planes([s["point"] for s in planes], [s["normal"] for s in planes], p.restitution)
        if planes
        else None
    )
    wall_ids = pa.id[xf.shape[0] :]  # walls follow the fluid in the particle set
    moving = wall_ids[moves[in_wall]]
    zones = [Zone(shape, L) for shape, L in scene.refine] + scene.criteria
    sim = simulation_for(
        p,
        pa,
        scene.domain,
        scheme,
        out,
        scene.name,
        walls=walls,
        moving=moving,
        zones=zones,
        max_particles=scene.max_particles,
    )
    interval = scene.interval or (
        p.output_interval / 10 if p.output_interval > 0 else p.end_time / 200
    )
    if scene.probes:
        sim.record(Probes(sim, scene.probes, interval, scene.sensors))
    if scene.gauges:
        sim.record(Gauges(sim, scene.gauges, interval))
    bodies = {s.name: wall_ids[s.contains(grid[in_wall])] for s in scene.walls if s.name}
    if bodies:
        sim.record(Forces(sim, bodies, interval))
    return sim
