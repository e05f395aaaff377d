"""Generalised Newtonian fluids: a viscosity that depends on the shear rate.

The stress keeps the seed's tensor form, sigma = lambda tr(D) I + 2 mu D
(seed eq. 15), with ``mu = mu(gamma_dot)``, ``gamma_dot = sqrt(2 D:D)``
from the same velocity-gradient pass; the formulas are in
:func:`smoothflow._core.physics.apparent_viscosity`. This is how Paiva et
al. (2006, 2009) animate viscoplastic material with SPH.

References
----------
T. C. Papanastasiou, J. Rheol. 31 (1987) 385 (regularised yield stress).
P. R. de Souza Mendes, E. S. S. Dutra, Appl. Rheol. 14 (2004) 296.
P. R. de Souza Mendes, J. Non-Newtonian Fluid Mech. 147 (2007) 109 (the jump number).
A. Paiva, F. Petronetto, T. Lewiner, G. Tavares, Comput. Graph. Forum 28 (2009) 1265.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core import physics as core

MODELS = {
    "newtonian": core.NEWTONIAN,
    "power_law": core.POWER_LAW,
    "cross": core.CROSS,
    "carreau": core.CARREAU,
    "bingham": core.BINGHAM,
    "herschel_bulkley": core.HERSCHEL_BULKLEY,
    "mendes_dutra": core.MENDES_DUTRA,
}
REGULARISATIONS = {"papanastasiou": core.PAPANASTASIOU, "cap": core.CAP}
#: the parameters each model needs strictly positive
NEEDS = {
    "newtonian": (),
    "power_law": ("K", "n"),
    "cross": ("mu0", "K", "n"),
    "carreau": ("mu0", "lambda_t", "n"),
    "bingham": ("K", "tau0"),
    "herschel_bulkley": ("K", "n", "tau0"),
    "mendes_dutra": ("mu0", "tau0", "K", "n"),
}


@dataclass(frozen=True)
class Rheology:
    """A viscosity model and its parameters (SI units).

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    K : float
        Consistency [Pa s^n] (power law, Herschel-Bulkley, Mendes-Dutra),
        plastic viscosity mu_p [Pa s] (Bingham), time constant [s] (Cross).
    n : float
        Flow index (Bingham: 1).
    mu0, mu_inf : float
        Zero- and infinite-shear viscosities [Pa s].
    tau0 : float
        Yield stress [Pa].
    m : float
        Papanastasiou exponent [s].
    lambda_t : float
        Carreau time constant [s].
    mu_max : float
        Upper bound of the viscosity [Pa s] (0: none); with
        ``regularisation = cap`` it is the regularisation.
    regularisation : str
        ``papanastasiou`` or ``cap`` (yield-stress models).
    """

    model: str = "newtonian"
    K: float = 0.0
    n: float = 1.0
    mu0: float = 0.0
    mu_inf: float = 0.0
    tau0: float = 0.0
    m: float = 0.0
    lambda_t: float = 0.0
    mu_max: float = 0.0
    regularisation: str = "papanastasiou"

    def problems(self) -> list[str]:
        """What is missing or inconsistent, one message per problem."""
        if self.model not in MODELS:
            return [f"rheology = {self.model!r}: not allowed; one of {', '.join(MODELS)}"]
        out = [
            f"{key} = {getattr(self, key)!r}: rheology = {self.model!r} needs {key} > 0"
            for key in NEEDS[self.model]
            if not getattr(self, key) > 0
        ]
        if self.model == "bingham" and self.n != 1.0:
            out.append(f"n = {self.n!r}: a Bingham fluid has n = 1 (use herschel_bulkley)")
        if self.model in ("bingham", "herschel_bulkley"):
            if self.regularisation == "papanastasiou" and not self.m > 0:
                out.append(f"m_reg = {self.m!r}: the Papanastasiou regularisation needs m_reg > 0")
            if self.regularisation == "cap" and not self.mu_max > 0:
                out.append(f"mu_max = {self.mu_max!r}: the cap regularisation needs mu_max > 0")
        if self.model == "power_law" and self.n < 1.0 and not self.mu_max > 0:
            out.append(
                f"mu_max = {self.mu_max!r}: a shear-thinning power law (n < 1) needs mu_max > 0 "
                f"(its viscosity is unbounded at rest)"
            )
        return out

    def jump_number(self) -> float:
        """Mendes & Dutra's jump number ``J = gd_1 / gd_0 - 1``: the jump of
        the shear rate across the yield stress, from the end of the plateau
        ``gd_0 = tau0 / mu0`` to where the power law alone reaches tau0,
        ``gd_1 = (tau0 / K)^(1/n)`` (de Souza Mendes 2007)."""
        return self.mu0 / self.tau0 * (self.tau0 / self.K) ** (1.0 / self.n) - 1.0

    @classmethod
    def mendes_dutra(cls, tau0: float, K: float, n: float, J: float, **kw) -> Rheology:
        """The Mendes-Dutra fluid with jump number ``J`` (which sets mu0),
        as Paiva et al. (2009) give it."""
        return cls(
            "mendes_dutra",
            K=K,
            n=n,
            tau0=tau0,
            mu0=(J + 1.0) * tau0 / (tau0 / K) ** (1.0 / n),
            **kw,
        )

    def args(self) -> tuple:
        """The model's arguments of the compute core, in order."""
        return (
            MODELS[self.model],
            REGULARISATIONS[self.regularisation],
            self.K,
            self.n,
            self.mu0,
            self.mu_inf,
            self.tau0,
            self.m,
            self.lambda_t,
            self.mu_max,
        )

    def __call__(self, gamma_dot):
        """The viscosity [Pa s] at the shear rates ``gamma_dot`` (a number or an array)."""
        gd = np.atleast_1d(np.asarray(gamma_dot, np.float64)).ravel()
        out = np.empty_like(gd)
        core.viscosities(gd, *self.args(), out)
        return out.reshape(np.shape(gamma_dot)) if np.ndim(gamma_dot) else float(out[0])
