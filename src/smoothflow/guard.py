"""The blow-up guard: cheap checks after every step, and the diagnosis when
one fails.

SPH runs that go unstable ("numerical explosions", seed section 4) show it
first in a few particles: a density far from rho0, a jump of kinetic
energy, a time step collapsing under a huge acceleration, a particle through
a wall, and at last non-finite values. :meth:`Guard.check` looks at the
extremes the time-step rule computes anyway (one extra sum for the kinetic
energy) and raises :class:`BlowUp` with what failed, where, when, which
time-step limit was active, and what to change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .timestep import CFL

#: what usually causes each failed check, and what to change
CAUSES = {
    "non-finite": "the time step is above the stability limit (lower cfl, or dt if fixed), or the sound speed c0 "
    "is too low for the flow (raise c0: Mach = |u|max / c0 should stay below 0.1)",
    "outside domain": "particles went through a wall: lower cfl, add wall_layers, or check that no fluid starts "
    "inside or beyond a wall",
    "density": "the flow is more compressed than weak compressibility allows: raise c0 (Mach below 0.1), lower "
    "cfl, or add density diffusion (diffusion = fourtakas) and artificial viscosity (alpha); if a violent "
    "impact really compresses the fluid this much, raise guard_density",
    "energy jump": "an instability is growing: lower cfl (or a fixed dt), raise alpha, or check the initial "
    "state for overlapping particles",
    "pressure solve": "the incompressible pressure solve did not reach ppe_tol within ppe_max_iter sweeps: "
    "raise ppe_max_iter or ppe_tol, or lower cfl (a shorter step changes the pressure less per step)",
    "dt floor": "a few particles feel a huge force (usually particles pushed almost onto each other or into a "
    "wall): check the initial spacing and wall distance; lower cfl",
}


class BlowUp(RuntimeError):
    """The run went unstable.

    Attributes
    ----------
    check : str
        Which check failed (a key of :data:`CAUSES`).
    t, step : float, int
        Simulated time and step number of the state that failed.
    ids : list of int
        Permanent ids of the offending particles (at most 5).
    files : list of str
        What was written for the diagnosis (set by the simulation).
    """

    def __init__(self, message: str, check: str = "", t: float = np.nan, step: int = -1, ids=()):
        super().__init__(message)
        self.check, self.t, self.step, self.ids = check, t, step, list(ids)
        self.files: list[str] = []

    def __str__(self) -> str:
        text = super().__str__()
        return text + (
            f"\nwritten for the diagnosis: {', '.join(self.files)}" if self.files else ""
        )


@dataclass(frozen=True)
class Guard:
    """Thresholds of the blow-up checks (0 switches a check off).

    Parameters
    ----------
    density : float
        Largest allowed ``|rho / rho0 - 1|`` over the fluid (with the
        scheme's ``tension = bulk``, expansions in the bulk only: the
        free-surface particles then carry no pressure); a phase's own
        ``guard_density`` replaces it for its particles.
    energy_jump : float
        Largest allowed kinetic-energy gain in one step, as a fraction of
        ``max(E_k, E_ref)`` with ``E_ref = M (c0 / 10)^2 / 2``, the energy of
        the whole fluid mass M at the Mach-0.1 speed the sound speed is built
        for.
    dt_floor : float
        Smallest allowed adaptive step, as a fraction of the first one.
    """

    density: float = 0.1
    energy_jump: float = 1.0
    dt_floor: float = 1e-3

    def check(self, sim, err: float, ke: float, ke_before: float) -> None:
        """Raise :class:`BlowUp` if the state of ``sim`` fails a check;
        ``err`` is ``max |rho/rho0 - 1|`` and ``ke``, ``ke_before`` the kinetic
        energy now and one step before."""
        pa = sim.particles
        limits = [ph.guard_density or self.density for ph in sim.scheme.phases]
        if self.density > 0 and err > min([self.density, *limits]):
            e = sim.model.extremes_rows[:, 2]
            limit = np.array(limits)[pa.phase] if limits else self.density
            over = pa.fluid & (e > limit)
            if over.any():
                worst = int(np.argmax(np.where(over, e, -1.0)))
                bound = np.broadcast_to(limit, e.shape)[worst]
                where = " (expansion in the bulk only: tension = bulk)" * (
                    sim.scheme.tension == "bulk"
                )
                if limits:
                    where = f" (phase {sim.scheme.phases[pa.phase[worst]].name!r})"
                raise sim.blow_up(
                    "density",
                    f"|rho/rho0 - 1| = {e[worst]:.3g} > {bound:g}{where}",
                    over,
                    e,
                    "|rho/rho0 - 1|",
                )
        gain = ke - ke_before
        if self.energy_jump <= 0 or sim.step_count == 0 or gain <= self.energy_jump * ke_before:
            return
        mass = pa.m[pa.fluid].sum()  # only now: it costs a pass
        par = sim.model.parallel
        e_ref = 0.5 * (mass if par is None else par.sum(mass)) * (0.1 * sim.scheme.c0) ** 2
        if gain > self.energy_jump * max(ke_before, e_ref):
            speed = np.linalg.norm(pa.v, axis=1)
            fast = _largest(speed, pa.fluid)
            raise sim.blow_up(
                "energy jump",
                f"kinetic energy {ke_before:.4g} -> {ke:.4g} J in one step "
                f"(allowed gain {self.energy_jump:g} x {max(ke_before, e_ref):.4g} J)",
                fast,
                speed,
                "|u| [m/s]",
            )

    def check_dt(self, sim, dt: float, dt_first: float) -> None:
        """Raise :class:`BlowUp` if the adaptive step fell below the floor."""
        if self.dt_floor > 0 and dt < self.dt_floor * dt_first:
            pa = sim.particles
            acc = np.linalg.norm(sim.model.work.dv_dt, axis=1)
            worst = _largest(acc, pa.fluid)
            raise sim.blow_up(
                "dt floor",
                f"dt = {dt:.3g} s < {self.dt_floor:g} x the first step {dt_first:.3g} s",
                worst,
                acc,
                "|a| [m/s^2]",
            )


def _largest(value: np.ndarray, mask: np.ndarray, k: int = 5) -> np.ndarray:
    """Mask of the (about) ``k`` rows of ``mask`` with the largest ``value``."""
    return mask & (value >= np.sort(value[mask])[-min(k, int(mask.sum()))])


def describe(
    check: str, what: str, sim, bad: np.ndarray, value: np.ndarray | None, label: str
) -> BlowUp:
    """The :class:`BlowUp` for a failed check, with the offending particles
    (ids, positions, neighbour counts, the value that failed), the time-step
    limit in force and the likely causes."""
    pa = sim.particles
    rows = np.flatnonzero(bad)
    if value is not None and rows.size:
        finite = np.where(np.isfinite(value[rows]), value[rows], np.inf)
        rows = rows[np.argsort(-finite, kind="stable")]
    rows = rows[:5]
    nbrs = sim.model.neighbours
    counts = np.diff(nbrs.nbr_start) if nbrs.nbr_start.shape[0] == pa.n + 1 else np.full(pa.n, -1)
    lines = [
        f"{check}: {what}",
        f"at t = {sim.t:.6g} s, step {sim.step_count}; {int(bad.sum())} particles; "
        f"last dt = {sim.dt:.3g} s limited by '{sim.dt_limit}'",
    ]
    for i in rows:
        val = f", {label} = {value[i]:.4g}" if value is not None else ""
        lines.append(
            f"  particle id {pa.id[i]} at {np.array2string(pa.x[i], precision=4)}, "
            f"{counts[i]} neighbours{val}"
        )
    pol = sim.policy
    limit = CFL * sim.scheme.step_limits(0.0, 0.0)["acoustic"]
    if pol.dt_fixed > limit:
        lines.append(
            f"first suspect: the fixed dt = {pol.dt_fixed:.3g} s is {pol.dt_fixed / limit:.3g} x the acoustic "
            f"limit {CFL} h / c0 = {limit:.3g} s; lower dt, or set dt = 0 for the adaptive step"
        )
    lines.append(f"likely causes: {CAUSES[check]}")
    return BlowUp("\n".join(lines), check, sim.t, sim.step_count, pa.id[rows].tolist())
