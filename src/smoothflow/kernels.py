"""Smoothing kernels by name; the formulas live in :mod:`smoothflow._core.kernels`."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from ._core import kernels as core

#: kernel name -> integer id used by the compute core
KERNELS = {
    "cubic": core.CUBIC,
    "quintic": core.QUINTIC,
    "wendland_c2": core.WENDLAND_C2,
    "wendland_c4": core.WENDLAND_C4,
}


@nb.njit(cache=True)
def _evaluate(r, h, kid, dim, sigma, w, f):
    for k in range(r.shape[0]):
        w[k], f[k] = core.kernel(r[k], h, kid, dim, sigma)


@dataclass(frozen=True)
class Kernel:
    """A named kernel in ``dim`` dimensions.

    Attributes
    ----------
    name : str
        One of :data:`KERNELS`.
    dim : int
        1, 2 or 3.
    """

    name: str
    dim: int

    def __post_init__(self):
        if self.name not in KERNELS:
            raise ValueError(f"kernel: unknown {self.name!r}; allowed: {', '.join(KERNELS)}")
        if self.dim not in (1, 2, 3):
            raise ValueError(f"kernel: dim must be 1, 2 or 3, got {self.dim}")

    @property
    def id(self) -> int:
        return KERNELS[self.name]

    @property
    def kappa(self) -> float:
        """Support radius in units of h."""
        return float(core.KAPPA[self.id])

    @property
    def sigma(self) -> float:
        """Normalisation constant sigma_d (W = sigma_d / h^d w(r/h))."""
        return float(core.SIGMA[self.id, self.dim - 1])

    def __call__(self, r, h):
        """``(W, F)`` at distances ``r``: the kernel and ``(dW/dr)/r``; ``h``
        a number or one per distance (``W = W_1(r/h) / h^dim``, ``F =
        F_1(r/h) / h^(dim+2)`` from the kernel at h = 1)."""
        r = np.ascontiguousarray(np.atleast_1d(r), dtype=np.float64).ravel()
        if np.ndim(h) > 0:
            h = np.asarray(h, float).ravel()
            w, f = self(r / h, 1.0)
            return w / h**self.dim, f / h ** (self.dim + 2)
        w = np.empty_like(r)
        f = np.empty_like(r)
        _evaluate(r, float(h), self.id, self.dim, self.sigma, w, f)
        return w, f
