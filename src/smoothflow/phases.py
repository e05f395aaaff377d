"""Phases: several fluids in one run, each with its own reference density,
sound speed, Tait exponent and viscosity.

Every particle carries a ``phase`` (the index of its :class:`Phase` in the
scheme's ``phases``; walls take phase 0's reference density). The pair
passes then take the forms that hold across a density jump (Colagrossi &
Landrini 2003): the continuity sum over neighbour volumes ``m_j / rho_j``,
the pressure and stress terms ``m_j (p_i + p_j + 2 p_b) / (rho_i rho_j)``
with an optional background pressure ``p_b``, density diffusion between
particles of the same phase only, and the harmonic mean of the viscosities
across an interface (Hu & Adams 2006).

Each phase has its own viscosity model (:class:`~smoothflow.rheology.Rheology`:
Newtonian, or a generalised Newtonian fluid such as a Bingham plastic): its
particles' viscosity comes from their own shear rate, and the Morris term
takes the pair's harmonic mean, so a Bingham drop can fall through water.

The equation of state of phase k is Tait's (seed eq. 14) with its own
constants, ``p = rho0_k c0_k^2 / gamma_k ((rho / rho0_k)^gamma_k - 1)``. All
phases take the same sound speed unless a phase sets its own (as in the
air-water runs of SPHinXsys and of Rezavand et al. 2020): the light phase
is then far more compressible than the heavy one, which keeps the time step
of the heavy phase; the interface stays sharp because no term mixes the
densities of two phases.

References
----------
A. Colagrossi, M. Landrini, J. Comput. Phys. 191 (2003) 448.
X. Y. Hu, N. A. Adams, J. Comput. Phys. 213 (2006) 844.
M. Rezavand, C. Zhang, X. Hu, J. Comput. Phys. 402 (2020) 109092.
"""

from __future__ import annotations

from dataclasses import dataclass

from .rheology import Rheology


@dataclass(frozen=True)
class Phase:
    """One fluid of a multiphase run.

    Parameters
    ----------
    name : str
        Its name (the scene's ``[materials.NAME]``).
    rho0 : float
        Reference density [kg/m^3].
    c0 : float
        Sound speed [m/s]; 0 in a scene: the run's common one.
    gamma : float
        Tait exponent.
    mu : float
        Dynamic viscosity [Pa s] (with a non-Newtonian ``rheology``: a floor
        of the viscous time-step limit, as the scheme's ``mu``).
    rheology : Rheology
        Its viscosity model (default Newtonian, ``mu``).
    guard_density : float
        The largest ``|rho / rho0 - 1|`` the blow-up guard allows its
        particles (0: the run's ``guard_density``): a light phase that a
        heavy one squeezes may be given more room.
    """

    name: str
    rho0: float
    c0: float
    gamma: float = 7.0
    mu: float = 1e-3
    rheology: Rheology = Rheology()
    guard_density: float = 0.0

    def problems(self) -> list[str]:
        """What is wrong with it (empty: nothing)."""
        checks = (
            ("rho0", self.rho0 > 0.0, "> 0"),
            ("c0", self.c0 >= 0.0, ">= 0"),
            ("gamma", self.gamma >= 1.0, ">= 1"),
            ("mu", self.mu >= 0.0, ">= 0"),
            ("guard_density", self.guard_density >= 0.0, ">= 0"),
        )
        return [
            f"materials.{self.name}.{key} = {getattr(self, key)!r}; allowed: {allowed}"
            for key, ok, allowed in checks
            if not ok
        ] + [f"materials.{self.name}: {q}" for q in self.rheology.problems()]

    @property
    def variable_mu(self) -> bool:
        """Whether its viscosity depends on the shear rate."""
        return self.rheology.model != "newtonian"
