"""Registered cases: each module has a frozen ``Params`` dataclass, a
``build(params, out)`` returning a :class:`~smoothflow.simulation.Simulation`,
and a one-line ``SUMMARY``."""

from . import cavity, channel, dam_break, hydrostatic, melting, taylor_green

#: case name -> (module, Params class)
CASES = {
    "dam_break": (dam_break, dam_break.Params),
    "dam_break_3d": (dam_break, dam_break.Params3D),
    "hydrostatic": (hydrostatic, hydrostatic.Params),
    "hydrostatic_3d": (hydrostatic, hydrostatic.Params3D),
    "channel": (channel, channel.Params),
    "taylor_green": (taylor_green, taylor_green.Params),
    "taylor_green_3d": (taylor_green, taylor_green.Params3D),
    "cavity": (cavity, cavity.Params),
    "melting": (melting, melting.Params),
}
