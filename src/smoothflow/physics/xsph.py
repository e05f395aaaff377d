"""XSPH: fluid particles move with a velocity smoothed over their neighbours.

The worked example of a physics term (docs: "Adding a physics term"): the
numba pass, the term with its key, time-step hook and state, in one file.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._core._fast import FAST
from .._core.kernels import kernel, pair_h
from .._core.physics import FLUID, separation
from .._core.update import axpy
from .term import Term


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def xsph_velocity(x, v, m, rho, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, eps, dv):
    """The XSPH correction of the drift velocity, for fluid rows::

        dv_i = eps sum_j m_j / rho_ij (v_j - v_i) W_ij,   rho_ij = (rho_i + rho_j) / 2

    over fluid neighbours j (Monaghan 1989, eq. 2.6); wall rows get 0. The
    rows ``i`` are the owned particles (``nbr_start``); the arrays read of
    ``j`` have the images after them (:meth:`Model.extended`). The
    pair weight is symmetric and the velocity difference antisymmetric, so
    ``sum_i m_i dv_i = 0``: the correction moves no centre of mass.

    References
    ----------
    J. J. Monaghan, "On the problem of penetration in particle methods",
    J. Comput. Phys. 82 (1989) 1.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        s0 = s1 = s2 = 0.0
        if kind[i] == FLUID:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                if kind[j] != FLUID or j == i:
                    continue
                _, _, _, r2 = separation(x, i, j)
                hij = pair_h(h, hv, i, j)
                w, _ = kernel(np.sqrt(r2), hij, kid, dim, sigma_k)
                c = w * 2.0 * m[j] / (rho[i] + rho[j])
                s0 += c * (v[j, 0] - v[i, 0])
                if dim > 1:
                    s1 += c * (v[j, 1] - v[i, 1])
                if dim > 2:
                    s2 += c * (v[j, 2] - v[i, 2])
        dv[i, 0] = eps * s0
        if dim > 1:
            dv[i, 1] = eps * s1
        if dim > 2:
            dv[i, 2] = eps * s2


class XSPH(Term):
    """``xsph = eps`` (0 < eps <= 1): after each step the fluid moves by
    ``dt dv`` besides its velocity, ``dx_i/dt = v_i + dv_i`` with the XSPH
    correction ``dv`` of :func:`xsph_velocity` at the step's end; the
    velocities themselves are not changed. It keeps particles from
    interpenetrating and orders them in violent flows; eps = 0.5 is the
    usual choice (Monaghan 1989; PySPH's WCSPH scheme). No time-step limit
    of its own: ``|dv| <= eps |v_j - v_i|``."""

    name = "xsph"
    params = {
        "xsph": dict(
            default=0.0,
            help="XSPH velocity smoothing eps of the drift (Monaghan 1989); 0: off",
            lo=0.0,
            hi=1.0,
        )
    }

    def __init__(self, eps: float):
        if not 0.0 < eps <= 1.0:
            raise ValueError(f"xsph = {eps!r}: allowed 0 < eps <= 1 (0 switches it off)")
        self.eps = float(eps)
        self.dv = None

    @classmethod
    def from_params(cls, params):
        return cls(params.xsph) if params.xsph > 0 else None

    def reset(self) -> None:
        self.dv = None

    def after_step(self, model, dt: float) -> None:
        pa = model.particles
        if self.dv is None or self.dv.shape != pa.v.shape:
            self.dv = np.zeros_like(pa.v)
        with model.clock(self.name):
            model.update_neighbours()
            arrays = model.extended(pa, "x", "v", "m", "rho", "kind")
            xsph_velocity(*arrays, *model.pair_lists(), self.eps, self.dv)
            axpy(pa.x, dt, self.dv, pa.fluid)
        model.constrain()
