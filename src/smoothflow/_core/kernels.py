"""Smoothing kernels W(r, h) and their radial derivative, chosen by integer id.

Each kernel is written as ``W = sigma_d / h**d * w(q)`` with ``q = r / h`` and
compact support ``q < kappa``. The id is a compile-time-friendly integer so
that hot loops call one inlined function instead of receiving a function.

====  ===================  =====  =========================================
id    kernel               kappa  reference
====  ===================  =====  =========================================
0     cubic spline (M4)    2      Monaghan & Lattanzio, A&A 149 (1985)
1     quintic spline (M6)  3      Morris, Fox & Zhu, JCP 136 (1997)
2     Wendland C2          2      Wendland, Adv. Comput. Math. 4 (1995);
                                  Dehnen & Aly, MNRAS 425 (2012), table 1
3     Wendland C4          2      same
====  ===================  =====  =========================================

In 1D the Wendland functions are the 1D members of the family
(``(1-q/2)^3 (1 + 3q/2)`` and ``(1-q/2)^5 (1 + 5q/2 + 2q^2)``), as in Dehnen &
Aly (2012); in 2D and 3D they are the usual ``(1-q/2)^4 (1+2q)`` and
``(1-q/2)^6 (1 + 3q + 35q^2/12)``.
"""

import math

import numba as nb
import numpy as np

from ._fast import FAST

CUBIC, QUINTIC, WENDLAND_C2, WENDLAND_C4 = 0, 1, 2, 3

#: support radius in units of h, indexed by kernel id
KAPPA = np.array([2.0, 3.0, 2.0, 2.0])

#: normalisation sigma_d, indexed [kernel id, dim - 1]
SIGMA = np.array(
    [
        [2.0 / 3.0, 10.0 / (7.0 * math.pi), 1.0 / math.pi],
        [1.0 / 120.0, 7.0 / (478.0 * math.pi), 1.0 / (120.0 * math.pi)],
        [5.0 / 8.0, 7.0 / (4.0 * math.pi), 21.0 / (16.0 * math.pi)],
        [3.0 / 4.0, 9.0 / (4.0 * math.pi), 495.0 / (256.0 * math.pi)],
    ]
)


@nb.njit(cache=True, inline="always", fastmath=FAST)
def _w_and_dw(q, kid, dim):
    """Dimensionless w(q) and dw/dq (without normalisation)."""
    if kid == CUBIC:
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
        if q < 2.0:
            t = 2.0 - q
            return 0.25 * t * t * t, -0.75 * t * t
        return 0.0, 0.0
    if kid == QUINTIC:
        # branch-free: (3-q)_+^5 - 6 (2-q)_+^5 + 15 (1-q)_+^5
        t3 = max(3.0 - q, 0.0)
        t2 = max(2.0 - q, 0.0)
        t1 = max(1.0 - q, 0.0)
        s3 = t3 * t3
        s3 *= s3
        s2 = t2 * t2
        s2 *= s2
        s1 = t1 * t1
        s1 *= s1
        return s3 * t3 - 6.0 * s2 * t2 + 15.0 * s1 * t1, -5.0 * s3 + 30.0 * s2 - 75.0 * s1
    if q >= 2.0:
        return 0.0, 0.0
    t = 1.0 - 0.5 * q
    if kid == WENDLAND_C2:
        t3 = t * t * t
        if dim == 1:
            # (1-q/2)^3 (1 + 3q/2)
            return t3 * (1.0 + 1.5 * q), -3.0 * q * t * t
        # (1-q/2)^4 (1 + 2q)
        return t3 * t * (1.0 + 2.0 * q), -5.0 * q * t3
    # Wendland C4
    t2 = t * t
    t4 = t2 * t2
    if dim == 1:
        # (1-q/2)^5 (1 + 5q/2 + 2q^2)
        return t4 * t * (1.0 + 2.5 * q + 2.0 * q * q), -3.5 * q * t4 * (1.0 + 2.0 * q)
    # (1-q/2)^6 (1 + 3q + 35q^2/12)
    return t4 * t2 * (1.0 + 3.0 * q + 35.0 / 12.0 * q * q), -(14.0 / 3.0) * q * t4 * t * (
        1.0 + 2.5 * q
    )


@nb.njit(cache=True, inline="always", fastmath=FAST)
def kernel(r, h, kid, dim, sigma):
    """Return ``(W, F)`` at distance ``r``: the kernel and ``(dW/dr)/r``.

    ``sigma`` is ``SIGMA[kid, dim-1]``, passed in so that the table lookup is
    hoisted out of the pair loop. ``F`` is finite at ``r = 0`` (every kernel
    here has ``dw/dq = O(q)`` there) so that ``grad_i W_ij = F x_ij`` needs no
    branch.
    """
    q = r / h
    w, dw = _w_and_dw(q, kid, dim)
    norm = sigma / (h * h * h if dim == 3 else (h * h if dim == 2 else h))
    if q > 1e-12:
        f = norm * dw / (h * r)
    else:
        f = 0.0
    return norm * w, f


@nb.njit(cache=True, inline="always")
def pair_h(h, hv, i, j):
    """The smoothing length of pair ``(i, j)``: the scheme's ``h``, or with
    per-particle smoothing lengths ``hv`` (variable resolution) their mean::

        h_ij = (h_i + h_j) / 2

    one kernel per pair, symmetric in (i, j), so ``grad_i W_ij = -grad_j
    W_ji`` and the symmetric pair forces keep Newton's third law (Vacondio
    et al., Comput. Methods Appl. Mech. Eng. 256, 2013, sec. 2). ``hv`` is
    None at uniform resolution: numba then compiles the branch away.
    """
    if hv is None:
        return h
    return 0.5 * (hv[i] + hv[j])


@nb.njit(cache=True, inline="always")
def pair_eta2(eta2, hv, hij):
    """``eta^2 = 0.01 h_ij^2`` of the pair terms' ``1 / (r^2 + eta^2)``:
    ``eta2``, taken once per pass, at uniform resolution (computing it per
    pair there cost 12 % of the momentum pass: LLVM kept it in the loop)."""
    if hv is None:
        return eta2
    return 0.01 * hij * hij
