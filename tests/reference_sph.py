"""Brute-force NumPy versions of the SPH terms: the oracle for the core.

Written from the formulas in the docstrings (seed eqs. 12-16, Adami et al.
2012, Morris et al. 1997, Monaghan 1992), O(N^2), no neighbour lists.
"""

import numpy as np


def pair_h(h):
    """h_ij: ``h`` itself, or (h_i + h_j) / 2 (N, N) for per-particle ``h``."""
    h = np.asarray(h, float)
    return h if h.ndim == 0 else 0.5 * (h[:, None] + h[None, :])


def kernel_at(kernel, r, h):
    """W and F = (dW/dr) / r at the separations ``r`` with the pair
    smoothing lengths ``pair_h(h)``, from the kernel at h = 1:
    ``W = w1(r/h) / h^d``, ``F = f1(r/h) / h^(d+2)``."""
    hij = np.broadcast_to(pair_h(h), r.shape)
    w, f = kernel((r / hij).ravel(), 1.0)
    d = kernel.dim
    return w.reshape(r.shape) / hij**d, f.reshape(r.shape) / hij ** (d + 2)


def pairs(x, kernel, h, period=None):
    """x_ij (N, N, dim), r_ij, W_ij and grad_i W_ij, with minimum image;
    ``h`` a scalar or per particle (pairs at h_ij, :func:`pair_h`)."""
    dx = x[:, None, :] - x[None, :, :]
    if period is not None:
        L = np.asarray(period, float)
        per = L > 0
        dx[..., per] -= L[per] * np.rint(dx[..., per] / L[per])
    r = np.linalg.norm(dx, axis=-1)
    w, f = kernel_at(kernel, r, h)
    np.fill_diagonal(w, 0.0)  # self excluded, as in the neighbour lists
    np.fill_diagonal(f, 0.0)
    return dx, r, w, f[..., None] * dx


def velocity_gradient(x, v, m, rho, kernel, h, period=None):
    _, _, _, dW = pairs(x, kernel, h, period)
    V = m / rho
    du = v[None, :, :] - v[:, None, :]  # u_j - u_i
    return np.einsum("j,ija,ijb->iab", V, du, dW)


def kernel_sum(x, m, rho, kernel, h, period=None):
    """sum_j (m_j / rho_j) W_ij, the particle itself included."""
    _, _, w, _ = pairs(x, kernel, h, period)
    V = m / rho
    w_self = kernel(np.zeros(1), 1.0)[0][0] / np.asarray(h, float) ** kernel.dim
    return w @ V + V * w_self


def momentum(
    x,
    v,
    m,
    rho,
    p,
    sig,
    kernel,
    h,
    alpha,
    beta,
    c0,
    mu_morris=None,
    period=None,
    wall=None,
    v_wall=None,
    n_wall=None,
    wall_tension=True,
):
    """Fluid accelerations. ``sig`` given: the stress form over fluid pairs
    and, with ``wall`` (a mask), the Morris term with ``mu_morris`` for
    fluid-wall pairs; without ``sig``, the Morris term over all pairs. Wall
    neighbours enter the Morris term with their ghost velocities ``v_wall``
    where given. With ``n_wall`` (wall normals, rows of zeros for none) the
    artificial viscosity against a wall neighbour j acts between i and its
    mirror image: u_ij = 2 ((u_i - u_j) . n_j) n_j along (x_ij . n_j) n_j.
    Without ``wall_tension`` fluid-wall pairs see max(p, 0)."""
    dx, r, _, dW = pairs(x, kernel, h, period)
    wall = np.zeros(len(x), bool) if wall is None else wall
    P = p / rho**2
    Pij = P[:, None] + P[None, :]
    if not wall_tension:
        Q = np.maximum(P, 0.0)
        Pij = np.where(wall[None, :], Q[:, None] + Q[None, :], Pij)
    acc = -np.einsum("j,ij,ijd->id", m, Pij, dW)
    if sig is not None:
        S = sig / rho[:, None, None] ** 2
        fluid_j = (~wall)[None, :, None, None]
        acc += np.einsum("j,ijab,ijb->ia", m, np.where(fluid_j, S[:, None] + S[None, :], 0.0), dW)
    vij = v[:, None, :] - v[None, :, :]
    hij = pair_h(h)
    eta2 = 0.01 * hij * hij
    if alpha > 0 or beta > 0:
        q, k_u = dx, 1.0
        if (
            n_wall is not None
        ):  # against walls: x_ij -> (x_ij . n_j) n_j, u_ij -> 2 (u_ij . n_j) n_j
            nj = n_wall[None, :, :]
            q = np.where(wall[None, :, None], (nj * dx).sum(-1, keepdims=True) * nj, dx)
            k_u = np.where(wall[None, :], 2.0, 1.0)
        vx = k_u * (vij * q).sum(-1)
        mu = hij * vx / (r**2 + eta2)
        rhobar = 0.5 * (rho[:, None] + rho[None, :])
        Pi = np.where(vx < 0, (-alpha * c0 * mu + beta * mu**2) / rhobar, 0.0)
        f = kernel_at(kernel, r, h)[1].copy()  # grad_i W_ij = f x_ij
        np.fill_diagonal(f, 0.0)
        acc -= np.einsum("j,ij,ijd->id", m, Pi * f, q)
    if mu_morris is not None:
        xdW = (dx * dW).sum(-1)
        c = m[None, :] * 2 * mu_morris * xdW / (rho[:, None] * rho[None, :] * (r**2 + eta2))
        if sig is not None:  # walls only
            c = np.where(wall[None, :], c, 0.0)
        if v_wall is not None:  # wall neighbours with their ghost velocities
            vij = v[:, None, :] - np.where(wall[:, None], v_wall, v)[None, :, :]
        acc += np.einsum("ij,ijd->id", c, vij)
    acc[wall] = 0.0
    return acc
