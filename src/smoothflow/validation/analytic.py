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
    series = (
        4
        * F
        * L**2
        / (nu * np.pi**3 * k**3)
        * np.sin(k * np.pi * y[None] / L)
        * np.exp(-(k**2) * np.pi**2 * nu * t / L**2)
    ).sum(0)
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
    series = (
        2
        * V0
        / (n * np.pi)
        * (-1.0) ** n
        * np.sin(n * np.pi * y[None] / L)
        * np.exp(-nu * n**2 * np.pi**2 * t / L**2)
    ).sum(0)
    return V0 * y / L + series


def power_law_poiseuille(y, G: float, K: float, n: float, L: float):
    """Steady plane Poiseuille flow of a power-law fluid (tau = K gamma_dot^n)
    between plates at y = 0 and L, driven by a pressure gradient (or body
    force rho F) G::

        u(y) = n / (n + 1) (G / K)^(1/n) (b^(1 + 1/n) - |y - b|^(1 + 1/n)),   b = L / 2

    References
    ----------
    R. B. Bird, R. C. Armstrong, O. Hassager, Dynamics of Polymeric Liquids
    vol. 1 (Wiley, 1987), section 4.2.
    """
    b = 0.5 * L
    s = np.abs(np.asarray(y, float) - b)
    e = 1.0 + 1.0 / n
    return n / (n + 1.0) * (G / K) ** (1.0 / n) * (b**e - s**e)


def bingham_poiseuille(y, G: float, mu_p: float, tau0: float, L: float):
    """Steady plane Poiseuille flow of a Bingham fluid: a rigid plug where
    ``|y - b| < y0 = tau0 / G``, and outside it::

        u(y) = G / (2 mu_p) ((b - y0)^2 - (|y - b| - y0)^2),   b = L / 2

    References
    ----------
    Bird, Armstrong & Hassager (1987), section 4.2 (and Bird, Dai & Yarusso,
    Rev. Chem. Eng. 1 (1983) 1).
    """
    b = 0.5 * L
    y0 = tau0 / G
    s = np.abs(np.asarray(y, float) - b)
    return G / (2.0 * mu_p) * ((b - y0) ** 2 - np.clip(s - y0, 0.0, None) ** 2)


def layered_couette(y, V: float, layers, iterations: int = 200):
    """Steady plane Couette flow of stacked layers of fluid, the wall at
    y = 0 at rest and the one on top of the last layer moving at ``V``.

    The shear stress ``tau`` is the same in every layer (no pressure
    gradient), so each layer k shears at the constant rate ``gamma_k`` with
    ``mu_k(gamma_k) gamma_k = tau`` and the profile is piecewise linear::

        u(y) = sum_k gamma_k (length of layer k below y),   sum_k h_k gamma_k = V

    ``layers`` are ``(h_k, mu_k)`` from the bottom, ``mu_k(gamma_dot)`` a
    viscosity (a number or a :class:`~smoothflow.rheology.Rheology`); tau and
    each gamma_k are found by bisection (each ``mu(gamma) gamma`` increasing).
    Returns u(y) and tau.

    References
    ----------
    Bird, Stewart & Lightfoot, Transport Phenomena (2002), problem 2B.7 (two
    immiscible fluids between plates).
    """

    def bisect(f, target, hi):
        lo = 0.0
        while f(hi) < target:
            hi *= 2.0
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) < target else (lo, mid)
        return 0.5 * (lo + hi)

    mus = [mu if callable(mu) else (lambda gd, mu=mu: mu) for _, mu in layers]
    h = np.array([hk for hk, _ in layers], float)

    def rates(tau):
        return np.array([bisect(lambda g, m=m: m(g) * g, tau, 1.0) for m in mus])

    tau = bisect(lambda t: float(h @ rates(t)), V, 1.0)
    gamma = rates(tau)
    y = np.asarray(y, float)
    below = np.clip(y[..., None] - np.concatenate([[0.0], np.cumsum(h)[:-1]]), 0.0, h)
    return below @ gamma, tau


def channel_fd(
    viscosity, G: float, rho: float, L: float, t: float, cells: int = 100, steps: int = 0
):
    """Start-up plane Poiseuille flow of a generalised Newtonian fluid by
    finite differences: the reference for models without a closed form.

    Solves ``rho du/dt = G + d/dy (mu(|du/dy|) du/dy)`` on ``cells`` cells
    across the channel (u at cell centres, the stress at faces, u = 0 on the
    walls by antisymmetric ghost cells), from rest. ``steps = 0``: explicit
    in time with ``dt = 0.2 rho dy^2 / max mu``; ``steps > 0``: that many
    equal backward-Euler steps with the viscosity of the previous step (a
    tridiagonal solve each; for stiff models such as a viscosity plateau at
    rest, whose explicit step would be tiny, and for steady states).
    ``viscosity(gamma_dot)`` gives mu for an array of shear rates (a
    :class:`~smoothflow.rheology.Rheology`). Returns the cell centres and
    u(y, t); for a sequence of times, the list of u at each (one march).
    """
    dy = L / cells
    y = (np.arange(cells) + 0.5) * dy
    u = np.zeros(cells)
    time = 0.0
    targets, profiles = np.atleast_1d(np.asarray(t, float)), []
    for target in targets:
        time, u = _march(viscosity, G, rho, dy, u, time, target, targets[-1], steps)
        profiles.append(u)
    return y, profiles if np.ndim(t) else profiles[0]


def _march(viscosity, G, rho, dy, u, time, t, t_last, steps):
    """:func:`channel_fd` from ``time`` to ``t`` (backward Euler: steps of
    ``t_last / steps``)."""
    from scipy.linalg import solve_banded

    cells = u.size
    while time < t:
        ext = np.concatenate([[-u[0]], u, [-u[-1]]])
        shear = np.diff(ext) / dy  # at the cells + 1 faces
        mu = viscosity(np.abs(shear))
        if steps == 0:
            dt = min(0.2 * rho * dy**2 / mu.max(), t - time)
            u = u + dt / rho * (G + np.diff(mu * shear) / dy)
        else:
            dt = min(t_last / steps, t - time)
            c = dt / (rho * dy * dy) * mu  # face coefficients
            bands = np.zeros((3, cells))
            bands[0, 1:] = -c[1:-1]
            bands[2, :-1] = -c[1:-1]
            bands[1] = 1.0 + c[:-1] + c[1:]
            bands[1, 0] += c[0]  # the ghost cells: u_ghost = -u
            bands[1, -1] += c[-1]
            u = solve_banded((1, 1), bands, u + dt * G / rho)
        time += dt
    return time, u


def taylor_green_3d_energy(Re: float, times, n: int = 32, dt: float = 2e-3) -> np.ndarray:
    """Kinetic energy E(t) / E(0) of the 3D Taylor-Green vortex in the unit
    periodic box (U = L = 1, nu = 1 / Re; the start of
    :func:`smoothflow.cases.taylor_green.velocity_3d`) at ``times``.

    Not closed-form: a pseudo-spectral solution of the incompressible
    Navier-Stokes equations on n^3 Fourier modes, du/dt = P(u x omega) +
    nu lap u (the rotational form; P projects onto divergence-free fields),
    with the 2/3 rule against aliasing and the viscous term integrated
    exactly inside a classical RK4 step (Canuto et al., Spectral Methods in
    Fluid Dynamics, 1988, sect. 4.4 and 7.2; Orszag & Patterson 1972). At
    Re = 100 (Re = 16 in Brachet's 2 pi-box units) 24^3 and 32^3 modes agree
    to 1e-6 at t = 1 (tested): the flow is resolved. For t -> 0 the decay
    rate is the linear 2 nu k^2 = 24 pi^2 / Re (k^2 = 3 (2 pi)^2).

    References
    ----------
    M. E. Brachet et al., "Small-scale structure of the Taylor-Green
    vortex", J. Fluid Mech. 130 (1983) 411.
    """
    nu = 1.0 / Re
    k = 2 * np.pi * np.fft.fftfreq(n, 1.0 / n)
    kz = 2 * np.pi * np.fft.rfftfreq(n, 1.0 / n)
    K = np.array(np.meshgrid(k, k, kz, indexing="ij"))
    K2 = (K**2).sum(0)
    keep = np.all(np.abs(K) < 2.0 / 3.0 * np.pi * n, axis=0)  # the 2/3 rule
    K2_safe = np.where(K2 == 0, 1.0, K2)
    x = np.arange(n) / n
    X, Y, Z = np.meshgrid(2 * np.pi * x, 2 * np.pi * x, 2 * np.pi * x, indexing="ij")
    u = np.array([np.sin(X) * np.cos(Y) * np.cos(Z), -np.cos(X) * np.sin(Y) * np.cos(Z), 0 * X])
    uh = np.fft.rfftn(u, axes=(1, 2, 3))

    def nonlinear(uh):
        u = np.fft.irfftn(uh, s=(n, n, n), axes=(1, 2, 3))
        omega = np.fft.irfftn(1j * np.cross(K, uh, axis=0), s=(n, n, n), axes=(1, 2, 3))
        f = np.fft.rfftn(np.cross(u, omega, axis=0), axes=(1, 2, 3)) * keep
        return f - K * (K * f).sum(0) / K2_safe

    def energy(uh):
        return 0.5 * np.mean(np.fft.irfftn(uh, s=(n, n, n), axes=(1, 2, 3)) ** 2) * 3

    E0, t, out = energy(uh), 0.0, []
    for target in np.asarray(times, float):
        while t < target - 1e-12:
            h = min(dt, target - t)
            half, full = np.exp(-nu * K2 * h / 2), np.exp(-nu * K2 * h)
            k1 = nonlinear(uh)
            k2 = nonlinear(half * (uh + h / 2 * k1))
            k3 = nonlinear(half * uh + h / 2 * k2)
            k4 = nonlinear(full * uh + h * half * k3)
            uh = full * uh + h / 6 * (full * k1 + 2 * half * (k2 + k3) + k4)
            t += h
        out.append(energy(uh) / E0)
    return np.array(out)


def rayleigh_taylor_growth(
    k: float, g: float, rho_heavy: float, rho_light: float, mu_heavy: float, mu_light: float
) -> float:
    """Growth rate n of a small interface wave ``exp(i k x + n t)`` with a
    heavy viscous fluid resting on a light one, both unbounded (Chandrasekhar
    1961, ch. X, section 94), without surface tension.

    In each fluid the vertical velocity ``w(z)`` solves ``(D^2 - k^2)(D^2 -
    q^2) w = 0`` with ``q^2 = k^2 + n rho / mu``; decaying away from the
    interface z = 0 (heavy above)::

        w_heavy = A e^{-k z} + B e^{-q_h z},   w_light = C e^{k z} + E e^{q_l z}

    At z = 0: w and Dw are continuous (no slip, no penetration), and so are
    the tangential stress ``mu (D^2 + k^2) w`` and the normal stress, which
    with the displacement ``w / n`` reads::

        (rho n Dw - mu D^3 w + 3 mu k^2 Dw) / k^2 + rho g w / n

    n is the positive root of the determinant of these four conditions, below
    the inviscid ``sqrt(A g k)`` (Atwood number A); with equal kinematic
    viscosities nu it is close to ``sqrt(A g k + nu^2 k^4) - nu k^2``
    (Bellman & Pennington 1954).

    References
    ----------
    S. Chandrasekhar, Hydrodynamic and Hydromagnetic Stability, Oxford (1961),
    ch. X; R. Bellman, R. H. Pennington, Q. Appl. Math. 12 (1954) 151.
    """

    def det(n):
        qh = np.sqrt(k * k + n * rho_heavy / mu_heavy)
        ql = np.sqrt(k * k + n * rho_light / mu_light)

        def normal(rho, mu, dw, d3w):  # of a solution with w(0) = 1
            return (rho * n * dw - mu * d3w + 3 * mu * k * k * dw) / k**2 + rho * g / n

        # columns: A, B (heavy, z > 0), C, E (light, z < 0); rows: the four conditions
        return np.linalg.det(
            np.array(
                [
                    [1.0, 1.0, -1.0, -1.0],
                    [-k, -qh, -k, -ql],
                    [
                        2 * mu_heavy * k * k,
                        mu_heavy * (qh * qh + k * k),
                        -2 * mu_light * k * k,
                        -mu_light * (ql * ql + k * k),
                    ],
                    [
                        normal(rho_heavy, mu_heavy, -k, -(k**3)),
                        normal(rho_heavy, mu_heavy, -qh, -(qh**3)),
                        -normal(rho_light, mu_light, k, k**3),
                        -normal(rho_light, mu_light, ql, ql**3),
                    ],
                ]
            )
        )

    atwood = (rho_heavy - rho_light) / (rho_heavy + rho_light)
    top = np.sqrt(atwood * g * k)
    grid = np.linspace(1e-6 * top, top, 2001)
    values = np.array([det(n) for n in grid])
    change = np.flatnonzero(np.sign(values[1:]) != np.sign(values[:-1]))
    if not len(change):
        raise ValueError("no growing mode: the interface is stable")
    lo, hi = grid[change[-1]], grid[change[-1] + 1]
    for _ in range(60):  # bisection to round-off
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(det(mid)) == np.sign(det(lo)) else (lo, mid)
    return 0.5 * (lo + hi)
