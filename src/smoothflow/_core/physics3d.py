"""The two fused pair passes, written out for 3D.

As :mod:`.physics2d` (Euclidean separations, per-pair weights instead
of branches, every component named), with three components.
"""

import numba as nb
import numpy as np

from ._fast import FAST
from .kernels import kernel, pair_eta2, pair_h
from .physics import (
    FLUID,
    VISC_MORRIS,
    VISC_NONE,
    VISC_STRESS,
    WALL_AV_MIRROR,
    felt,
    momentum_factors,
    phase_of,
    pressure_pair,
    same_phase,
)


@nb.njit(cache=True, inline="always", fastmath=FAST)
def _separation(x, j, xi0, xi1, xi2):
    """x_i - x_j and r^2."""
    d0 = xi0 - x[j, 0]
    d1 = xi1 - x[j, 1]
    d2 = xi2 - x[j, 2]
    return d0, d1, d2, d0 * d0 + d1 * d1 + d2 * d2


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def velocity_gradient(
    x,
    v,
    v_visc,
    m,
    rho,
    kind,
    nbr_start,
    nbr_j,
    hv,
    g,
    prm,
    tau,
    phase,
    ptab,
    grad_v,
    sigma,
    drho_dt,
):
    """:func:`.physics2d.velocity_gradient` for ``dim = 3``."""
    h, kid, sigma_k, visc, mu, lam = prm.h, prm.kid, prm.sigma_k, prm.visc, prm.mu, prm.lam
    wall_continuity = prm.wall_continuity
    n = nbr_start.shape[0] - 1  # the owned rows (images follow them)
    eta2 = 0.01 * h * h  # at uniform h (kernels.pair_eta2)
    stress = visc == VISC_STRESS
    levelled = tau.shape[0] > 0
    for i in nb.prange(n):
        if levelled and tau[i] == 0.0:
            continue  # a particle between its kicks (time levels): nothing is written
        is_fluid = kind[i] == FLUID
        if not (is_fluid or wall_continuity):
            drho_dt[i] = 0.0
            continue
        fluid_i = 1.0 if is_fluid else 0.0
        ph = phase_of(phase, i)
        hyd, dif = ptab[ph, 0], ptab[ph, 1]  # Fourtakas' rho0 / c0^2, delta h c0
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
        ui0, ui1, ui2 = v_visc[i, 0], v_visc[i, 1], v_visc[i, 2]
        rhoi = rho[i]
        div = dd = 0.0
        g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            d0, d1, d2, r2 = _separation(x, j, xi0, xi1, xi2)
            hij = pair_h(h, hv, i, j)
            _, f = kernel(np.sqrt(r2), hij, kid, 3, sigma_k)
            vj = felt(phase, ptab, ph, j, kind[j] == FLUID) * m[j] / rho[j]
            w0 = d0 * f
            w1 = d1 * f
            w2 = d2 * f
            div += vj * ((v[j, 0] - vi0) * w0 + (v[j, 1] - vi1) * w1 + (v[j, 2] - vi2) * w2)
            u0 = vj * (v_visc[j, 0] - ui0)
            u1 = vj * (v_visc[j, 1] - ui1)
            u2 = vj * (v_visc[j, 2] - ui2)
            g00 += u0 * w0
            g01 += u0 * w1
            g02 += u0 * w2
            g10 += u1 * w0
            g11 += u1 * w1
            g12 += u1 * w2
            g20 += u2 * w0
            g21 += u2 * w1
            g22 += u2 * w2
            pair = fluid_i if kind[j] == FLUID and same_phase(phase, ph, j) else 0.0
            drho = rho[j] - rhoi + hyd * (g[0] * d0 + g[1] * d1 + g[2] * d2)
            e2 = pair_eta2(eta2, hv, hij)
            dd -= (1.0 if hv is None else hij / h) * pair * 2.0 * drho * f * r2 / (r2 + e2) * vj
        drho_dt[i] = -rhoi * div + dif * dd
        grad_v[i, 0, 0] = g00
        grad_v[i, 0, 1] = g01
        grad_v[i, 0, 2] = g02
        grad_v[i, 1, 0] = g10
        grad_v[i, 1, 1] = g11
        grad_v[i, 1, 2] = g12
        grad_v[i, 2, 0] = g20
        grad_v[i, 2, 1] = g21
        grad_v[i, 2, 2] = g22
        if stress:
            tr = lam * (g00 + g11 + g22)
            sigma[i, 0, 0] = 2.0 * mu * g00 + tr
            sigma[i, 1, 1] = 2.0 * mu * g11 + tr
            sigma[i, 2, 2] = 2.0 * mu * g22 + tr
            sigma[i, 0, 1] = sigma[i, 1, 0] = mu * (g01 + g10)
            sigma[i, 0, 2] = sigma[i, 2, 0] = mu * (g02 + g20)
            sigma[i, 1, 2] = sigma[i, 2, 1] = mu * (g12 + g21)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def momentum(x, v, v_visc, m, rho, p, sigma, kind, phase, nbr_start, nbr_j, hv, mu, g, prm, dv_dt):
    """:func:`.physics2d.momentum` for ``dim = 3`` (term choices as in
    :func:`.physics2d.momentum`).
    """
    h, kid, sigma_k, visc = prm.h, prm.kid, prm.sigma_k, prm.visc
    alpha, beta, c0 = prm.alpha, prm.beta, prm.c0
    n = nbr_start.shape[0] - 1  # the owned rows (images follow them)
    eta2 = 0.01 * h * h  # at uniform h (kernels.pair_eta2)
    on_fluid = 1.0 if visc == VISC_STRESS else 0.0
    morris_fluid = 1.0 if visc == VISC_MORRIS else 0.0
    morris_wall = 1.0 if visc != VISC_NONE else 0.0
    wall_av = 0.0 if prm.wall_av == WALL_AV_MIRROR else 1.0  # the mirror: mirror_wall_viscosity
    q = momentum_factors(rho, p, sigma, phase is not None)  # 1/rho, p/rho^2, sigma/rho^2: xx, ...
    for i in nb.prange(n):
        if kind[i] != FLUID:
            dv_dt[i, 0] = 0.0
            dv_dt[i, 1] = 0.0
            dv_dt[i, 2] = 0.0
            continue
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        vi0, vi1, vi2 = v[i, 0], v[i, 1], v[i, 2]
        ui0, ui1, ui2 = v_visc[i, 0], v_visc[i, 1], v_visc[i, 2]
        rhoi = rho[i]
        s00, s01, s02, s11, s12, s22 = q[i, 2], q[i, 3], q[i, 4], q[i, 5], q[i, 6], q[i, 7]
        mui2 = 2.0 * mu[i] * q[i, 0]  # 2 mu_i / rho_i
        vi = m[i] * q[i, 0]  # V_i = m_i / rho_i
        a0 = a1 = a2 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            d0, d1, d2, r2 = _separation(x, j, xi0, xi1, xi2)
            hij = pair_h(h, hv, i, j)
            _, f = kernel(np.sqrt(r2), hij, kid, 3, sigma_k)
            mf = m[j] * f
            fluid_j = kind[j] == FLUID
            ire = 1.0 / (r2 + pair_eta2(eta2, hv, hij))
            vx = (vi0 - v[j, 0]) * d0 + (vi1 - v[j, 1]) * d1 + (vi2 - v[j, 2]) * d2
            mu_ij = hij * min(vx, 0.0) * ire
            w_av = 1.0 if fluid_j else wall_av
            wm = morris_fluid if fluid_j else morris_wall
            sp, cm = pressure_pair(phase, m, rho, q, mu, i, j, fluid_j, prm.p_background, vi, mui2)
            cm *= wm * r2 * ire
            s = sp - w_av * (-alpha * c0 * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rho[j]))
            ws = on_fluid if fluid_j else 0.0
            S00 = s00 + q[j, 2]
            S01 = s01 + q[j, 3]
            S02 = s02 + q[j, 4]
            S11 = s11 + q[j, 5]
            S12 = s12 + q[j, 6]
            S22 = s22 + q[j, 7]
            t0 = S00 * d0 + S01 * d1 + S02 * d2
            t1 = S01 * d0 + S11 * d1 + S12 * d2
            t2 = S02 * d0 + S12 * d1 + S22 * d2
            a0 += mf * (s * d0 + ws * t0 + cm * (ui0 - v_visc[j, 0]))
            a1 += mf * (s * d1 + ws * t1 + cm * (ui1 - v_visc[j, 1]))
            a2 += mf * (s * d2 + ws * t2 + cm * (ui2 - v_visc[j, 2]))
        dv_dt[i, 0] = a0 + g[0]
        dv_dt[i, 1] = a1 + g[1]
        dv_dt[i, 2] = a2 + g[2]
