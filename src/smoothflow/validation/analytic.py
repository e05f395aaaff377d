"""Analytic solutions used as references, each with its citation."""

from __future__ import annotations

import numpy as np


def poiseuille(y, t, F: float, nu: float, L: float, terms: int = 200):
    """Start-up plane Poiseuille flow between plates at y = 0 and y = L.

    Fluid at rest at t = 0, driven by a body force F per unit mass along x::

        u(y, t) = F/(2 nu) y (L - y)
                  - sum_{n>=0} 4 F L^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi y / L)
                                 exp(-(2n+1)^2 pi^2 nu t / L^2)

    Steady centre-line speed F L^2 / (8 nu).

    References
    ----------
    J. P. Morris, P. J. Fox, Y. Zhu, "Modeling low Reynolds number
    incompressible flows using SPH", J. Comput. Phys. 136 (1997) 214, eq. (21).
    """
    y = np.asarray(y, float)
    k = (2 * np.arange(terms) + 1)[:, None]
    series = (4 * F * L**2 / (nu * np.pi**3 * k**3) * np.sin(k * np.pi * y[None] / L)
              * np.exp(-(k**2) * np.pi**2 * nu * t / L**2)).sum(0)
    return F / (2 * nu) * y * (L - y) - series


def couette(y, t, V0: float, nu: float, L: float, terms: int = 400):
    """Start-up plane Couette flow: the plate at y = L moves with V0 from t = 0::

        u(y, t) = V0 y / L + sum_{n>=1} 2 V0 / (n pi) (-1)^n sin(n pi y / L) exp(-nu n^2 pi^2 t / L^2)

    References
    ----------
    Morris, Fox & Zhu (1997), eq. (22).
    """
    y = np.asarray(y, float)
    n = np.arange(1, terms + 1)[:, None]
    series = (2 * V0 / (n * np.pi) * (-1.0) ** n * np.sin(n * np.pi * y[None] / L)
              * np.exp(-nu * n**2 * np.pi**2 * t / L**2)).sum(0)
    return V0 * y / L + series
