"""Physics terms around the fused core passes, one file each.

:data:`TERMS` registers them, in the order their hooks run (the protocol is
:class:`~smoothflow.physics.term.Term`). A run takes the terms its scheme's
options call for (:meth:`Term.from_scheme`), those its case's parameters call
for (:func:`from_params`) and any it is given.
"""

from .heat import Heat, HeatConduction
from .moving_walls import MovingWalls
from .refine import Refine
from .shifting import Shifting
from .tension import SurfaceTension
from .term import Term
from .viscosity import ImplicitViscosity, ViscousLimit
from .xsph import XSPH

#: every term class, in the order their hooks run
TERMS: tuple[type[Term], ...] = (
    ViscousLimit,
    ImplicitViscosity,
    HeatConduction,
    SurfaceTension,
    MovingWalls,
    XSPH,
    Shifting,
    Refine,
)


def terms_for(scheme, extra=()) -> list[Term]:
    """The terms of a run: those ``scheme``'s options call for and
    ``extra``, in :data:`TERMS` order (terms of other classes last)."""
    found = [t for t in (T.from_scheme(scheme) for T in TERMS) if t is not None] + list(extra)
    names = [t.name for t in found]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"physics term(s) {twice} given twice")
    rank = {T: k for k, T in enumerate(TERMS)}
    return sorted(found, key=lambda t: rank.get(type(t), len(TERMS)))


def from_params(params) -> list[Term]:
    """The terms a case's parameters call for (:meth:`Term.from_params`)."""
    return [t for t in (T.from_params(params) for T in TERMS) if t is not None]


__all__ = [
    "TERMS",
    "Term",
    "terms_for",
    "from_params",
    "Heat",
    "HeatConduction",
    "ImplicitViscosity",
    "MovingWalls",
    "Refine",
    "Shifting",
    "SurfaceTension",
    "ViscousLimit",
    "XSPH",
]
