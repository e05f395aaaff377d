"""The two fused pair passes, written out for 2D: the one implementation of
each (:mod:`.physics3d` is the same for 3D).

Every sum has exactly the 2D terms (a generic pass carrying three
components whatever the dimension leaves LLVM zero terms it may not drop:
``0 * x`` is not 0 for non-finite ``x``, and NaN must still reach the
blow-up checks), separations are Euclidean (periodic neighbours are
image rows, :mod:`smoothflow.halo`) and the per-pair choices (fluid or
wall neighbour, which viscous term) are weights instead of branches.
Measured on the 103k-particle dam break, one thread, idle machine, against
the generic pass this replaced: gradient pass 47 ms -> 23 ms, momentum pass
48 ms -> 25 ms. The tests hold both passes to the NumPy oracle.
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
def _separation(x, j, xi0, xi1):
    """x_i - x_j and r^2."""
    d0 = xi0 - x[j, 0]
    d1 = xi1 - x[j, 1]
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
    """Velocity gradient, Newtonian stress and continuity rate in one pass.

    Seed eq. (13) and (15)::

        <grad u>_i = sum_j (m_j / rho_j) (u_j - u_i) (x) grad_i W_ij
        D_i = (<grad u>_i + <grad u>_i^T) / 2
        sigma_i = lam tr(D_i) I + 2 mu D_i

    (``grad_v[i, a, b] = d u_a / d x_b``) with ``u = v_visc``, and seed
    eq. (12) with the particle velocities ``v``::

        drho_i/dt = -rho_i <div u>_i + delta h c0 sum_j psi_ij . grad_i W_ij m_j / rho_j

    The density-diffusion term (fluid-fluid pairs only) is that of Molteni &
    Colagrossi (2009), ``psi_ij = 2 (rho_j - rho_i) x_ji / |x_ij|^2``, or of
    Fourtakas et al. (2019), which subtracts the hydrostatic part
    ``rho0 g . x_ji / c0^2`` (first order in the Tait and linear EOS) from
    ``rho_j - rho_i`` so that a fluid at rest under gravity is not diffused.

    Wall rows are computed only if ``wall_continuity`` (dynamic boundary
    particles); otherwise their rate is zero and their gradient and stress
    are left untouched (the momentum pass reads no wall stress). ``sigma``
    is written only for ``visc == VISC_STRESS``.

    References
    ----------
    D. Molteni, A. Colagrossi, Comput. Phys. Commun. 180 (2009) 861.
    G. Fourtakas, J. M. Dominguez, R. Vacondio, B. D. Rogers, Comput. Fluids
    190 (2019) 346.

    The scalars come in ``prm``, a :class:`.physics.PairParams`; ``hv``
    are the per-particle smoothing lengths of a variable-resolution run (pairs
    at h_ij, also in ``delta h_ij c0``), or None. ``ptab[k] = (rho0_k / c0_k^2,
    delta h c0_k, w_k0, w_k1, ...)`` are Fourtakas' hydrostatic factor and the
    diffusion coefficient of phase k (one row with one phase) and whether its
    sums take phase l's particles (``w_kl`` 1 or 0: :func:`.physics.felt`; a
    heavy phase may leave a far lighter one out: its density then evolves
    as at a free surface); with several phases ``phase`` is each row's phase and the
    density is diffused between particles of one phase only (a density jump
    across an interface is no error); with one it is None and numba compiles
    the pass without it (:func:`.physics.phase_of`, :func:`.physics.same_phase`:
    a phase test per pair cost 1.8 x in this pass, measured). The continuity
    sum ``rho_i sum_j V_j u_ij . grad W`` is the form that holds across a
    density jump (Colagrossi & Landrini 2003).
    """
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
        xi0, xi1 = x[i, 0], x[i, 1]
        vi0, vi1 = v[i, 0], v[i, 1]
        ui0, ui1 = v_visc[i, 0], v_visc[i, 1]
        rhoi = rho[i]
        div = dd = 0.0
        g00 = g01 = g10 = g11 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            d0, d1, r2 = _separation(x, j, xi0, xi1)
            hij = pair_h(h, hv, i, j)
            _, f = kernel(np.sqrt(r2), hij, kid, 2, sigma_k)
            vj = felt(phase, ptab, ph, j, kind[j] == FLUID) * m[j] / rho[j]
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
            pair = fluid_i if kind[j] == FLUID and same_phase(phase, ph, j) else 0.0
            drho = rho[j] - rhoi + hyd * (g[0] * d0 + g[1] * d1)
            e2 = pair_eta2(eta2, hv, hij)
            dd -= (1.0 if hv is None else hij / h) * pair * 2.0 * drho * f * r2 / (r2 + e2) * vj
        drho_dt[i] = -rhoi * div + dif * dd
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
def momentum(x, v, v_visc, m, rho, p, sigma, kind, phase, nbr_start, nbr_j, hv, mu, g, prm, dv_dt):
    """Acceleration of fluid particles, seed eq. (16) in symmetric form::

        du_i/dt = - sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij
                  + sum_j m_j (sigma_i/rho_i^2 + sigma_j/rho_j^2) . grad_i W_ij
                  - sum_j m_j Pi_ij grad_i W_ij + b

    Every pair term is antisymmetric in (i, j), so pair forces obey Newton's
    third law. With ``visc == VISC_MORRIS`` the stress term is replaced by
    the laminar viscosity of Morris, Fox & Zhu (1997, eq. 8)::

        sum_j m_j 2 mu_ij (x_ij . grad_i W_ij) / (rho_i rho_j (r_ij^2 + 0.01 h^2)) u_ij

    with ``mu_ij = mu_i`` from the array ``mu`` of per-particle viscosities:
    constant for a Newtonian fluid (the Morris form then obeys Newton's
    third law), the fluid particle's own against a wall for a generalised
    Newtonian one (:func:`generalised_stress`; such fluids take the stress
    form, whose fluid pairs are symmetric through sigma, or the implicit
    solve, which uses the pair mean).

    With the stress form the sum over sigma runs over fluid neighbours only:
    a wall particle has no stress of its own (its ghost velocity, a Shepard
    average, is too crude a velocity field to differentiate: the stresses of
    the deeper wall layers come out with the wrong sign and excite an
    odd-even velocity mode, 8 % in Poiseuille flow at L/dx = 40). The
    traction of the walls is the Morris pair term above with the ghost
    velocities of Adami et al. (2012), u_ij = u_i - v_visc_j.

    ``Pi_ij`` is the artificial viscosity of Monaghan (1992)::

        Pi_ij = (-alpha c0 mu_ij + beta mu_ij^2) / rho_ij,  mu_ij = h u_ij.x_ij / (r_ij^2 + 0.01 h^2)

    for approaching pairs (u_ij . x_ij < 0) and zero otherwise, with
    rho_ij = (rho_i + rho_j)/2. Wall rows get zero. Against a wall
    neighbour j, u_ij = u_i - u_j: tangential flow along the wall is damped
    too, a wall friction. With the mirror (``prm.wall_av ==
    WALL_AV_MIRROR``) this pass leaves out Pi_ij for wall neighbours and
    :func:`.physics.mirror_wall_viscosity` adds its mirror form after it.
    With the scheme's ``tension = bulk``,
    :func:`.physics.wall_pairs_without_tension` then takes the negative
    pressures out of the fluid-wall pairs.

    With several phases (``phase`` not None) the pressure term takes the
    form of Hu & Adams (2006), with the volumes ``V = m / rho`` of the
    continuity equation and the inter-particle pressure weighted by the
    other particle's density::

        - sum_j (V_i^2 + V_j^2) / (m_i m_j) p~_ij m_j grad_i W_ij,
        p~_ij = (rho_j p_i + rho_i p_j) / (rho_i + rho_j) + p_b

    so that a light particle beside a heavy one sees its own pressure, not
    the heavy phase's hydrostatic gradient smoothed over the kernel (with
    ``(p_i + p_j) / (rho_i rho_j)``, Colagrossi & Landrini's form, water
    under air at rest pushes the air's first rows up at 10^4 m/s^2,
    measured), and ``p_b = prm.p_background`` a confined flow's background
    pressure. The viscous term is Morris's with the same factor and the
    harmonic mean of the two viscosities (:func:`.physics.harmonic_viscosity`;
    each phase's own, also a generalised Newtonian one's from its shear rate;
    the stress form is not offered with phases). Still antisymmetric in
    (i, j): momentum is conserved across interfaces.

    References
    ----------
    J. P. Morris, P. J. Fox, Y. Zhu, J. Comput. Phys. 136 (1997) 214.
    J. J. Monaghan, Annu. Rev. Astron. Astrophys. 30 (1992) 543.
    X. Y. Hu, N. A. Adams, J. Comput. Phys. 213 (2006) 844.

    With the stress form: the stress term over fluid neighbours and the
    Morris term (the wall traction) over wall neighbours; with Morris
    viscosity, the Morris term over all. The scalars come in ``prm``, a
    :class:`.physics.PairParams`; ``mu`` is the array of per-particle
    viscosities. ``1/rho``, ``p/rho^2`` and ``sigma/rho^2`` are taken once
    per particle (:func:`.physics.momentum_factors`), not per pair. With
    per-particle smoothing lengths ``hv`` (else None) every pair takes h_ij.
    """
    h, kid, sigma_k, visc = prm.h, prm.kid, prm.sigma_k, prm.visc
    alpha, beta, c0 = prm.alpha, prm.beta, prm.c0
    n = nbr_start.shape[0] - 1  # the owned rows (images follow them)
    eta2 = 0.01 * h * h  # at uniform h (kernels.pair_eta2)
    on_fluid = 1.0 if visc == VISC_STRESS else 0.0  # stress term weight, fluid neighbour
    morris_fluid = 1.0 if visc == VISC_MORRIS else 0.0  # Morris term weight, fluid neighbour
    morris_wall = 1.0 if visc != VISC_NONE else 0.0  # Morris term weight, wall neighbour
    wall_av = 0.0 if prm.wall_av == WALL_AV_MIRROR else 1.0  # the mirror: mirror_wall_viscosity
    q = momentum_factors(
        rho, p, sigma, phase is not None
    )  # 1/rho, p/rho^2, sigma/rho^2: xx, xy, yy
    for i in nb.prange(n):
        if kind[i] != FLUID:
            dv_dt[i, 0] = 0.0
            dv_dt[i, 1] = 0.0
            continue
        xi0, xi1 = x[i, 0], x[i, 1]
        vi0, vi1 = v[i, 0], v[i, 1]
        ui0, ui1 = v_visc[i, 0], v_visc[i, 1]
        rhoi = rho[i]
        s00, s01, s11 = q[i, 2], q[i, 3], q[i, 4]
        mui2 = 2.0 * mu[i] * q[i, 0]  # 2 mu_i / rho_i
        vi = m[i] * q[i, 0]  # V_i = m_i / rho_i
        a0 = a1 = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            d0, d1, r2 = _separation(x, j, xi0, xi1)
            hij = pair_h(h, hv, i, j)
            _, f = kernel(np.sqrt(r2), hij, kid, 2, sigma_k)
            mf = m[j] * f
            fluid_j = kind[j] == FLUID
            ire = 1.0 / (r2 + pair_eta2(eta2, hv, hij))
            # pressure and Monaghan viscosity (zero for receding pairs) along grad W = f x_ij
            vx = (vi0 - v[j, 0]) * d0 + (vi1 - v[j, 1]) * d1
            mu_ij = hij * min(vx, 0.0) * ire
            w_av = 1.0 if fluid_j else wall_av
            wm = morris_fluid if fluid_j else morris_wall
            sp, cm = pressure_pair(phase, m, rho, q, mu, i, j, fluid_j, prm.p_background, vi, mui2)
            cm *= wm * r2 * ire
            s = sp - w_av * (-alpha * c0 * mu_ij + beta * mu_ij * mu_ij) / (0.5 * (rhoi + rho[j]))
            ws = on_fluid if fluid_j else 0.0
            # (sigma_i/rho_i^2 + sigma_j/rho_j^2) . grad_i W_ij, and the Morris term
            S00 = s00 + q[j, 2]
            S01 = s01 + q[j, 3]
            S11 = s11 + q[j, 4]
            a0 += mf * (s * d0 + ws * (S00 * d0 + S01 * d1) + cm * (ui0 - v_visc[j, 0]))
            a1 += mf * (s * d1 + ws * (S01 * d0 + S11 * d1) + cm * (ui1 - v_visc[j, 1]))
        dv_dt[i, 0] = a0 + g[0]
        dv_dt[i, 1] = a1 + g[1]
