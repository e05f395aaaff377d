"""The per-particle fields, each declared once.

A :class:`Field` says what a per-particle array is (name, shape per
dimension, dtype, default, unit) and what the run does with it: whether an
integrator evolves it and by which rate, whether checkpoints keep it, whether
snapshots write it, whether a reorder permutes it. :class:`~.particles.Particles`
(the state, ``role = "state"``) and :class:`~.scheme.Workspace` (rates and
scratch, ``role = "work"``) are built from these declarations, and the
writers, checkpoints, restarts and integrators enumerate them. Adding a field
is one :func:`declare`.

Fields with a ``group`` exist only together and only in runs that use them
(``heat``: ``T`` and ``k``; ``refine``: ``h`` and ``level``, variable
resolution; ``phases``: ``phase``; ``slip``: ``slip``, walls of different
slip conditions); the others are always there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Field:
    """One per-particle array.

    Parameters
    ----------
    name : str
        The physics symbol (``x``, ``rho``, ``dv_dt``); the attribute name.
    help : str
        What it is, one line.
    unit : str
        SI unit ("" for counts and tags).
    shape : tuple of str
        Per-particle shape in units of the dimension: ``()`` scalar,
        ``("dim",)`` vector, ``("dim", "dim")`` tensor.
    dtype : numpy dtype
    default : float, callable or None
        The value of a field not given (a number broadcast, or ``f(n)``);
        None: it must be given.
    role : str
        ``state`` (a :class:`~.particles.Particles` array) or ``work``
        (a :class:`~.scheme.Workspace` array).
    rate : str or None
        The rate an integrator advances it with: a field name (``x <- v``,
        a drift) or a rate of the workspace (``v <- dv_dt``).
    checkpoint, snapshot, permute : bool
        Kept in checkpoints; written to VTU/HDF5 snapshots; reordered with
        the particles.
    vtk : str
        Its name in ParaView files ("" : ``name``).
    group : str
        Optional fields present only together ("" : always present).
    """

    name: str
    help: str
    unit: str = ""
    shape: tuple = ()
    dtype: type = np.float64
    default: float | Callable | None = 0.0
    role: str = "state"
    rate: str | None = None
    checkpoint: bool = True
    snapshot: bool = True
    permute: bool = True
    vtk: str = ""
    group: str = ""

    def dims(self, n: int, dim: int) -> tuple:
        """The array shape for ``n`` particles in ``dim`` dimensions."""
        return (n, *(dim for _ in self.shape))

    def make(self, value, n: int, dim: int) -> np.ndarray:
        """``value`` (or the default where it is None) as this field's array:
        broadcast to its shape, a fresh contiguous copy."""
        if value is None:
            if self.default is None:
                raise ValueError(f"particle field {self.name!r} ({self.help}) must be given")
            value = self.default(n) if callable(self.default) else self.default
        return np.array(np.broadcast_to(value, self.dims(n, dim)), dtype=self.dtype)

    @property
    def label(self) -> str:
        """``density [kg/m^3]``: its ParaView name with the unit."""
        name = self.vtk or self.name
        return f"{name} [{self.unit}]" if self.unit and self.dtype is np.float64 else name


#: every declared field by name, in declaration order
FIELDS: dict[str, Field] = {}


def declare(*fields: Field) -> None:
    """Register fields (a name may be declared once)."""
    for f in fields:
        if f.name in FIELDS:
            raise ValueError(f"particle field {f.name!r} is declared twice")
        if f.role not in ("state", "work"):
            raise ValueError(f"field {f.name!r}: role {f.role!r}; allowed: state, work")
        FIELDS[f.name] = f


def of_role(role: str, groups=()) -> list[Field]:
    """The fields of ``role`` (``state`` or ``work``) present with the
    optional ``groups``."""
    return [f for f in FIELDS.values() if f.role == role and (not f.group or f.group in groups)]


def evolved(groups=()) -> dict[str, str]:
    """State field -> the rate that advances it, for the optional ``groups``."""
    return {f.name: f.rate for f in of_role("state", groups) if f.rate}


declare(
    # the state: what a restart needs, what a snapshot shows
    Field("x", "position", "m", ("dim",), default=None, rate="v", vtk="position"),
    Field(
        "v",
        "velocity; for walls the prescribed wall velocity",
        "m/s",
        ("dim",),
        rate="dv_dt",
        vtk="velocity",
    ),
    Field(
        "m",
        "mass (per unit depth in 2D)",
        "kg (per unit depth in 2D: kg/m)",
        default=None,
        vtk="mass",
    ),
    Field("rho", "density", "kg/m^3", default=None, rate="drho_dt", vtk="density"),
    Field("kind", "0 fluid, 1 wall", "0 fluid, 1 wall", dtype=np.int8, default=None),
    Field(
        "id",
        "permanent particle number, unchanged by reordering",
        dtype=np.int64,
        default=lambda n: np.arange(n),
    ),
    Field("p", "pressure, from the equation of state (derived each step)", "Pa", vtk="pressure"),
    Field(
        "phase",
        "phase: the index of the particle's fluid in the run's phases (walls 0)",
        dtype=np.int8,
        group="phases",
    ),
    Field(
        "slip",
        "a wall particle's slip condition, 1 free-slip, 0 no-slip (scenes whose walls differ)",
        dtype=np.int8,
        group="slip",
    ),
    Field("T", "temperature", "K", rate="dT_dt", vtk="temperature", group="heat"),
    Field(
        "k",
        "thermal conductivity; a wall with k > 0 holds its temperature, k = 0 insulates",
        "W/(m K)",
        vtk="conductivity",
        group="heat",
    ),
    Field(
        "h",
        "smoothing length of a variable-resolution run (pairs use h_ij = (h_i + h_j) / 2)",
        "m",
        default=None,
        vtk="smoothing_length",
        group="refine",
    ),
    Field(
        "level",
        "refinement level L: mass m0 / 2^(dim L), spacing dx / 2^L (a pair merge lowers L by 1 / dim)",
        default=0.0,
        group="refine",
    ),
    # the workspace: rates and scratch of the physics stages
    Field("dv_dt", "acceleration", "m/s^2", ("dim",), role="work", snapshot=False),
    Field(
        "dv_level",
        "acceleration the pairs with a coarser time level add to a kick (time levels)",
        "m/s^2",
        ("dim",),
        role="work",
        snapshot=False,
    ),
    Field("drho_dt", "density rate", "kg/m^3/s", role="work", checkpoint=False, snapshot=False),
    Field("dT_dt", "temperature rate", "K/s", role="work", checkpoint=False, snapshot=False),
    Field(
        "grad_v",
        "<grad u>, grad_v[i, a, b] = du_a/dx_b",
        "1/s",
        ("dim", "dim"),
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
    Field(
        "sigma",
        "viscous stress (seed eq. 15)",
        "Pa",
        ("dim", "dim"),
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
    Field("mu", "viscosity of each fluid particle", "Pa s", role="work", snapshot=False),
    Field(
        "v_visc",
        "velocity the viscous terms see (ghost velocity on walls)",
        "m/s",
        ("dim",),
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
    Field(
        "w_sum",
        "kernel sum sum_j (m_j / rho0) W_ij, itself included (1 inside, about 0.5 at a surface)",
        default=1.0,
        role="work",
        snapshot=False,
    ),
    Field(
        "dr",
        "particle shift of the last shifting step",
        "m",
        ("dim",),
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
    Field(
        "n_wall",
        "unit normal of a wall particle into the fluid (0: none; with wall_av = mirror)",
        "",
        ("dim",),
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
    Field(
        "fluid_neighbours",
        "how many of a wall particle's neighbours are fluid (they come first in its list)",
        dtype=np.int32,
        default=0,
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
    Field(
        "T_seen",
        "temperature the heat equation sees (ghost values on held walls)",
        "K",
        role="work",
        checkpoint=False,
        snapshot=False,
    ),
)
