"""The two pair passes of :mod:`smoothflow._core.physics`, written out for 2D.

Same equations, arguments and results as :func:`smoothflow._core.physics.velocity_gradient`
and :func:`smoothflow._core.physics.momentum` (the tests hold both to the NumPy oracle).
The generic passes carry three components whatever the dimension, and
LLVM may not drop the zero ones (``0 * x`` is not 0 for non-finite ``x``,
and NaN must still reach the blow-up checks); here every sum has exactly
the 2D terms, the minimum image is branch-free (``period = 0`` on an open
axis makes the correction vanish) and the per-pair choices (fluid or wall
neighbour, which viscous term) are weights instead of branches. Measured on
the 103k-particle dam break, one thread, idle machine: gradient pass 47 ms
-> 23 ms, momentum pass 48 ms -> 25 ms.
"""

import numba as nb
import numpy as np

from ._fast import FAST
from .kernels import kernel
from .neighbours import inverse_period
from .physics import DIFF_FOURTAKAS, DIFF_NONE, FLUID, VISC_MORRIS, VISC_NONE, VISC_STRESS


@nb.njit(cache=True, inline="always", fastmath=FAST)
def _separation(x, j, xi0, xi1, period, q0, q1):
    """x_i - x_j (minimum image, branch-free) and r^2."""
    d0 = xi0 - x[j, 0]
    d0 -= period[0] * np.rint(d0 * q0)
    d1 = xi1 - x[j, 1]
    d1 -= period[1] * np.rint(d1 * q1)
    return d0, d1, d0 * d0 + d1 * d1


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
    period,
    h,
    kid,
    sigma_k,
    visc,
    mu,
    lam,
    diff,
    delta,
    c0,
    rho0,
    g,
    wall_continuity,
    grad_v,
    sigma,
    drho_dt,
):
    """:func:`.physics.velocity_gradient` for ``dim = 2``."""
    n = x.shape[0]
    eta2 = 0.01 * h * h
    q0, q1, _ = inverse_period(period)
    hydro = rho0 / (c0 * c0) if diff == DIFF_FOURTAKAS else 0.0
    diffusion = delta * h * c0 if diff != DIFF_NONE else 0.0
    stress = visc == VISC_STRESS
    for i in nb.prange(n):
        is_fluid = kind[i] == FLUID
        if not (is_fluid or wall_continuity):
            drho_dt[i] = 0.0
            continue
        fluid_i = 1.0 if is_fluid else 0.0
        xi0, xi1 = x[i, 0], x[i, 1]
        vi0, vi1 = v[i, 0], v[i, 1]
        ui0, ui1 = v_visc[i, 0], v_visc[i, 1]
        rhoi = rho[i]
        div = dd = 0.0
        g00 = g01 = g10 = g11 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            d0, d1, r2 = _separation(x, j, xi0, xi1, period, q0, q1)
            _, f = kernel(np.sqrt(r2), h, kid, 2, sigma_k)
            vj = m[j] / rho[j]
            w0 = d0 * f
            w1 = d1 * f
            div += vj * ((v[j, 0] - vi0) * w0 + (v[j, 1] - vi1) * w1)
            u0 = vj * (v_visc[j, 0] - ui0)
            u1 = vj * (v_visc[j, 1] - ui1)
            g00 += u0 * w0
            g01 += u0 * w1
            g10 += u1 * w0
            g11 += u1 * w1
            # density diffusion over fluid-fluid pairs; Fourtakas: minus rho0 g . x_ji / c0^2
            pair = fluid_i if kind[j] == FLUID else 0.0
            drho = rho[j] - rhoi + hydro * (g[0] * d0 + g[1] * d1)
            dd -= pair * 2.0 * drho * f * r2 / (r2 + eta2) * vj
        drho_dt[i] = -rhoi * div + diffusion * dd
        grad_v[i, 0, 0] = g00
        grad_v[i, 0, 1] = g01
        grad_v[i, 1, 0] = g10
        grad_v[i, 1, 1] = g11
        if stress:
            tr = lam * (g00 + g11)
            sigma[i, 0, 0] = 2.0 * mu * g00 + tr
            sigma[i, 1, 1] = 2.0 * mu * g11 + tr
            sigma[i, 0, 1] = sigma[i, 1, 0] = mu * (g01 + g10)


@nb.njit(cache=True, parallel=True, fastmath=FAST)
def momentum(
    x,
    v,
    v_visc,
    m,
    rho,
    p,
    sigma,
    kind,
    nbr_start,
    nbr_j,
    period,
    h,
    kid,
    sigma_k,
    visc,
    mu,
    alpha,
    beta,
    c0,
    g,
    dv_dt,
):
    """:func:`.physics.momentum` for ``dim = 2``: with the stress form, the
    stress term over fluid neighbours and the Morris term (the wall
    traction) over wall neighbours; with Morris viscosity, the Morris term
    over all."""
    n = x.shape[0]
    eta2 = 0.01 * h * h
    q0, q1, _ = inverse_period(period)
    on_fluid = 1.0 if visc == VISC_STRESS else 0.0  # stress term weight, fluid neighbour
    morris_fluid = 1.0 if visc == VISC_MORRIS else 0.0  # Morris term weight, fluid neighbour
    morris_wall = 1.0 if visc != VISC_NONE else 0.0  # Morris term weight, wall neighbour
    for i in nb.prange(n):
        if kind[i] != FLUID:
            dv_dt[i, 0] = 0.0
            dv_dt[i, 1] = 0.0
            continue
        xi0, xi1 = x[i, 0], x[i, 1]
        vi0, vi1 = v[i, 0], v[i, 1]
        ui0, ui1 = v_visc[i, 0], v_visc[i, 1]
        rhoi = rho[i]
        ri2 = rhoi * rhoi
        pi_ = p[i] / ri2
        mui = mu[i]
        s00, s01, s10, s11 = (
            sigma[i, 0, 0] / ri2,
            sigma[i, 0, 1] / ri2,
            sigma[i, 1, 0] / ri2,
            sigma[i, 1, 1] / ri2,
        )
        a0 = a1 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            d0, d1, r2 = _separation(x, j, xi0, xi1, period, q0, q1)
            _, f = kernel(np.sqrt(r2), h, kid, 2, sigma_k)
            rhoj = rho[j]
            rj2 = rhoj * rhoj
            mf = m[j] * f
            # pressure and Monaghan viscosity (zero for receding pairs) along grad W = f x_ij
            vx = (vi0 - v[j, 0]) * d0 + (vi1 - v[j, 1]) * d1
            mu_ij = h * min(vx, 0.0) / (r2 + eta2)
            s = -(pi_ + p[j] / rj2) - (-alpha * c0 * mu_ij + beta * mu_ij * mu_ij) / (
                0.5 * (rhoi + rhoj)
            )
            a0 += mf * s * d0
            a1 += mf * s * d1
            fluid_j = kind[j] == FLUID
            ws = on_fluid if fluid_j else 0.0
            wm = morris_fluid if fluid_j else morris_wall
            # (sigma_i/rho_i^2 + sigma_j/rho_j^2) . grad_i W_ij
            t0 = (s00 + sigma[j, 0, 0] / rj2) * d0 + (s01 + sigma[j, 0, 1] / rj2) * d1
            t1 = (s10 + sigma[j, 1, 0] / rj2) * d0 + (s11 + sigma[j, 1, 1] / rj2) * d1
            cm = wm * 2.0 * mui * r2 / (rhoi * rhoj * (r2 + eta2))
            a0 += mf * (ws * t0 + cm * (ui0 - v_visc[j, 0]))
            a1 += mf * (ws * t1 + cm * (ui1 - v_visc[j, 1]))
        dv_dt[i, 0] = a0 + g[0]
        dv_dt[i, 1] = a1 + g[1]
