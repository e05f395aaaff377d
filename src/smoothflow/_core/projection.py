"""The pressure projection of the incompressible scheme, as passes over the
CSR neighbour list.

One step (:class:`smoothflow.incompressible.Projection`) builds the
pressure Poisson system once from the positions (:func:`ppe_system`: the
kernel gradients of every pair are kept, so that the divergences and the
pressure gradient need no kernel evaluation), then iterates over the kept
coefficients (:func:`ppe_jacobi`), each iterate's image rows filled in
between by the caller. The unknowns are the pressures of every row: fluid
rows carry the Poisson equation, free-surface rows ``p = 0``, wall rows the
Adami et al. (2012) extrapolation from their fluid neighbours, so that the
wall pressure is part of every iteration.

Arrays as in :mod:`smoothflow._core.physics`; ``dW (P, dim)`` holds ``grad_i W_ij`` of
pair ``k`` of the list (``P = nbr_j.shape[0]``), ``a (P,)`` the pair's
coefficient, ``kind`` 0 fluid and 1 wall, ``free`` 1 for a free-surface
fluid row.
"""

import numba as nb
import numpy as np

from ._fast import FAST
from .kernels import kernel, pair_h
from .physics import FLUID, WALL


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def ppe_system(
    x, m, rho, kind, nbr_start, nbr_j, h, hv, kid, sigma_k, n_fluid, g, rho0, a, dW, diag, c, w_sum
):
    """What the pressure system keeps of the positions ``x``.

    Every pair of a fluid row: ``dW[k] = grad_i W_ij``; the row's kernel sum
    ``w_sum_i = sum_j (m_j / rho0) W_ij`` (itself included: about 1 inside,
    0.5 at a flat surface) and the diagonal of the density operator of
    :func:`ppe_product` (the derivative of ``<div a_p>_i`` by ``p_i``, the
    factor of Ihmsen et al. 2014 and Bender & Koschier 2015)::

        diag_i = (m_i sum_(j fluid) V_j |grad_i W_ij|^2 + S_i . sum_j V_j grad_i W_ij) / rho_i^2,
        S_i = sum_j m_j grad_i W_ij,  V_j = m_j / rho_j

    Wall row w, Adami et al. (2012, eq. 27) over its first ``n_fluid[w]``
    neighbours (its fluid ones)::

        p_w = sum_f a_wf p_f + c_w,   a_wf = W_wf / sum_f W_wf,
        c_w = g . sum_f rho_f x_wf W_wf / sum_f W_wf

    (a wall particle without fluid neighbours gets p = 0).

    References
    ----------
    M. Ihmsen, J. Cornelis, B. Solenthaler, C. Horvath, M. Teschner, IEEE
    Trans. Vis. Comput. Graph. 20 (2014) 426.
    J. Bender, D. Koschier, Proc. ACM SIGGRAPH/Eurographics SCA (2015) 147.
    S. Adami, X. Y. Hu, N. A. Adams, J. Comput. Phys. 231 (2012) 7057.
    """
    n, dim = nbr_start.shape[0] - 1, x.shape[1]
    for i in nb.prange(n):
        start, end = nbr_start[i], nbr_start[i + 1]
        for k in range(start, end):
            a[k] = 0.0
        if kind[i] == WALL:
            diag[i] = 1.0
            sw = 0.0
            sg = 0.0
            for k in range(start, start + n_fluid[i]):
                j = nbr_j[k]
                r2 = 0.0
                gx = 0.0
                for d in range(dim):
                    dd = x[i, d] - x[j, d]
                    r2 += dd * dd
                    gx += g[d] * dd
                w, _ = kernel(np.sqrt(r2), pair_h(h, hv, i, j), kid, dim, sigma_k)
                a[k] = w
                sw += w
                sg += rho[j] * gx * w
            if sw > 0.0:
                for k in range(start, start + n_fluid[i]):
                    a[k] /= sw
                c[i] = sg / sw
            else:
                c[i] = 0.0
            w_sum[i] = 1.0
            continue
        w_self, _ = kernel(0.0, pair_h(h, hv, i, i), kid, dim, sigma_k)
        s = w_self * m[i]
        s0 = s1 = s2 = 0.0  # S_i
        t0 = t1 = t2 = 0.0  # sum_j V_j grad W
        q = 0.0
        for k in range(start, end):
            j = nbr_j[k]
            r2 = 0.0
            for d in range(dim):
                dd = x[i, d] - x[j, d]
                r2 += dd * dd
            w, f = kernel(np.sqrt(r2), pair_h(h, hv, i, j), kid, dim, sigma_k)
            vj = m[j] / rho[j]
            g2 = 0.0
            for d in range(dim):
                gd = f * (x[i, d] - x[j, d])
                dW[k, d] = gd
                g2 += gd * gd
            if kind[j] == FLUID:
                q += vj * g2
            s0 += m[j] * dW[k, 0]
            t0 += vj * dW[k, 0]
            if dim > 1:
                s1 += m[j] * dW[k, 1]
                t1 += vj * dW[k, 1]
            if dim > 2:
                s2 += m[j] * dW[k, 2]
                t2 += vj * dW[k, 2]
            s += w * m[j]
        diag[i] = (m[i] * q + s0 * t0 + s1 * t1 + s2 * t2) / (rho[i] * rho[i])
        c[i] = 0.0
        w_sum[i] = s / rho0


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def divergence(v, m, rho, kind, nbr_start, nbr_j, dW, div):
    """``<div u>_i = sum_j (m_j / rho_j) (u_j - u_i) . grad_i W_ij`` of the
    fluid rows (seed eq. 13's trace; the continuity rate is ``-rho_i`` times
    it, seed eq. 12), with the kept gradients ``dW``; wall neighbours enter
    with their own velocity. Wall rows get 0."""
    n, dim = nbr_start.shape[0] - 1, v.shape[1]
    for i in nb.prange(n):
        if kind[i] != FLUID:
            div[i] = 0.0
            continue
        s = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            vj = m[j] / rho[j]
            for d in range(dim):
                s += vj * (v[j, d] - v[i, d]) * dW[k, d]
        div[i] = s


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def ppe_product(nbr_start, nbr_j, a, dW, m, rho, kind, free, diag, p, acc, out):
    """``out = A p`` of the pressure system, Jacobi-scaled (every row has
    a unit diagonal, and rows of each kind read alike)::

        fluid:          (A p)_i = <div a_p>_i / diag_i
        free surface:   (A p)_i = p_i
        wall:           (A p)_w = p_w - sum_f a_wf p_f

    with ``acc`` the pressure acceleration ``a_p`` of ``p``
    (:func:`pressure_acceleration`; 0 on walls, which do not move with it)
    and ``<div a>_i = sum_j V_j (a_j - a_i) . grad_i W_ij``: ``dt^2 <div
    a_p>_i`` is the density change ``-(rho_n+1 - rho*) / rho_i`` that the
    pressure makes, so the operator is the one of the continuity equation
    itself (an exact projection: the step's density error is the solve's
    residual). ``p`` and ``acc`` have the image rows after the owned ones."""
    n, dim = nbr_start.shape[0] - 1, acc.shape[1]
    for i in nb.prange(n):
        s = 0.0
        if kind[i] == WALL:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                s += a[k] * p[nbr_j[k]]
            out[i] = p[i] - s
        elif free[i]:
            out[i] = p[i]
        else:
            for k in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[k]
                vj = m[j] / rho[j]
                for d in range(dim):
                    s += vj * (acc[j, d] - acc[i, d]) * dW[k, d]
            out[i] = s / diag[i]


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def pressure_acceleration(m, rho, p, kind, nbr_start, nbr_j, dW, out):
    """The pressure term of seed eq. (16) in its symmetric form, with the
    kept gradients::

        a_i = -sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2) grad_i W_ij

    antisymmetric in (i, j): pair forces obey Newton's third law. Fluid rows
    of ``out``; wall rows get 0."""
    n, dim = nbr_start.shape[0] - 1, out.shape[1]
    for i in nb.prange(n):
        for d in range(dim):
            out[i, d] = 0.0
        if kind[i] != FLUID:
            continue
        pi = p[i] / (rho[i] * rho[i])
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            s = -m[j] * (pi + p[j] / (rho[j] * rho[j]))
            for d in range(dim):
                out[i, d] += s * dW[k, d]
