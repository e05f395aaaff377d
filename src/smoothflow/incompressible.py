"""The incompressible scheme: a pressure projection each step, whose time
step follows the flow, not the sound.

The seed's Definition 1 is incompressibility, ``D rho / D t = 0``. With
``Scheme(method="incompressible")`` the pressure is no longer ``f(rho)``
(seed eq. 14) but the field that keeps every fluid particle's density at
``rho0``. One step of ``dt`` (:meth:`Projection.step`)::

    at x_n, v_n:  <grad u>, sigma, the walls' ghost velocities   (the scheme's gradient pass)
    a*   = <div sigma / rho> + viscous and artificial terms + b  (the momentum pass with p = 0)
    v*   = v_n + dt a*                                           (then the implicit viscous solve, if any)
    solve  rho_i - dt rho_i <div (v* + dt a_p)>_i = rho0 (+ s: the compression to take back)
    v_n+1 = v* + dt a_p,  a_p = -sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2) grad_i W_ij  (seed eq. 16)
    rho_n+1 = rho_n - dt rho_n <div v_n+1>                       (continuity, seed eq. 12)
    x_n+1 = x_n + dt v_n+1,  then the wall collisions

The density condition's operator is the continuity equation's own (an exact
projection, as in IISPH, Ihmsen et al. 2014, and DFSPH, Bender & Koschier
2015): the step's density error is the solve's residual. Its unknowns are the
pressures of every row: fluid rows carry the condition, wall rows the
pressure of Adami et al. (2012) extrapolated from their fluid neighbours (the
wall pressure is part of every iteration), and where the free surface would
pull, ``p = 0``: every row is solved for, then the surface rows whose
pressure came out negative are set free and the rest solved again. BiCGSTAB
(van der Vorst 1992) solves the non-symmetric system matrix-free
(:mod:`smoothflow._core.projection`), warm-started from the last pressure,
until the mean density error it leaves is at most ``ppe_tol``. Besides the
step's divergence the condition takes back the particles' compression (the
kernel sum above 1) over one flow time ``h / u``. The time step is ``C h /
max(|u|max, |u_wall|max, sqrt(|g| h))`` and the force limit ``C sqrt(h /
|a|max)``, with the viscous and thermal limits of the terms. The theory page
("The incompressible scheme") gives what was measured and what was tried.

References
----------
M. Ihmsen, J. Cornelis, B. Solenthaler, C. Horvath, M. Teschner, IEEE Trans.
Vis. Comput. Graph. 20 (2014) 426.
J. Bender, D. Koschier, Proc. ACM SIGGRAPH/Eurographics SCA (2015) 147.
S. Adami, X. Y. Hu, N. A. Adams, J. Comput. Phys. 231 (2012) 7057.
H. A. van der Vorst, SIAM J. Sci. Stat. Comput. 13 (1992) 631.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core import physics as core
from ._core.physics import weighted_dot
from ._core.projection import divergence, ppe_product, ppe_system, pressure_acceleration
from ._core.update import axpy
from .scheme import EOS, SURFACE_W_SUM

#: the time over which a fluid row's density error is taken back, in flow times
#: h / u (:meth:`Projection.flow_speed`)
DENSITY_RELAXATION = 1.0
#: solves per step at most: the first over every fluid row, each further one
#: with the surface rows whose pressure came out negative set free
SURFACE_PASSES = 3
#: the largest density error a solve leaves in one row, in tolerances (with the
#: mean alone a few rows at a wall gathered 10 % over a dam break's first 0.6 s;
#: with 100 tolerances the 3D peers' dam break stopped on 10 % at t = 0.89 s,
#: with 10 it ran to 1 s with 2.5 % at most, at 10 iterations a step against 5)
PEAK = 10.0
#: BiCGSTAB starts again from its best iterate when the residual has grown to
#: this many times the best one
STAGNATION = 1e4
#: a fluid row whose diagonal is below this fraction of the median is free
#: (p = 0): its neighbours are at the edge of its support, its pressure would
#: move nothing (a splash particle at t = 0.75 s of the default dam break had
#: 6e-31 against 0.65, and made the system singular)
DIAG_FLOOR = 1e-3


class Projection:
    """The step of the incompressible scheme (module docstring).

    Parameters
    ----------
    tol : float
        The solve stops when the mean residual over the fluid rows, as the
        density error it would leave this step (``dt^2`` times the residual
        of ``<div (grad p / rho)>``), is at most ``tol``.
    max_iter : int
        Sweeps allowed; a solve that has not converged by then stops the
        run (:class:`~smoothflow.model.Unstable`, with the residual).

    Attributes
    ----------
    iterations, residual :
        The last step's BiCGSTAB iterations (all its solves) and mean
        residual (as a density error).
    free : ndarray of bool
        The rows the last solve set free (free surface, ``p = 0``).
    """

    def __init__(self, tol: float, max_iter: int):
        self.tol, self.max_iter = tol, max_iter
        self.iterations, self.residual = 0, 0.0
        self.free = np.zeros(0, np.bool_)

    @staticmethod
    def start(pa, scheme) -> None:
        """The first guess of the pressure from the densities the case set
        (a fluid at rest starts hydrostatic: the equation of state gives its
        pressure back), and the density of every fluid particle ``rho0``."""
        core.pressure(pa.rho, EOS[scheme.eos], scheme.rho0, scheme.c0, scheme.gamma, pa.p)
        pa.rho[pa.fluid] = scheme.rho0

    @staticmethod
    def flow_speed(model, u_max: float) -> float:
        """``max(|u|max, |u_wall|max, sqrt(|g| h))``: the fastest fluid or
        wall particle, at least the speed of a gravity wave as long as h."""
        pa = model.particles
        u_wall = float(np.sqrt((pa.v[~pa.fluid] ** 2).sum(1).max(initial=0.0)))
        return max(u_max, u_wall, float(np.sqrt(np.linalg.norm(model.scheme.g3) * model.h_min)))

    @classmethod
    def limits(cls, model, u_max: float, a_max: float) -> dict[str, float]:
        """The flow's limits [s], before the safety factor: ``flow``, ``h /``
        :meth:`flow_speed`, and ``force``, ``sqrt(h / |a|max)``."""
        h, u = model.h_min, cls.flow_speed(model, u_max)
        return {
            "flow": h / u if u > 0 else np.inf,
            "force": float(np.sqrt(h / a_max)) if a_max > 0 else np.inf,
        }

    def step(self, model, dt: float) -> None:
        """Advance ``model`` by ``dt`` (module docstring; ``dt = 0``: nothing)."""
        if not dt > 0.0:
            return
        pa, sc, work, clock = model.particles, model.scheme, model.work, model.clock
        fluid = pa.fluid
        v_n = pa.v.copy()
        model.rhs(("drho_dt",))  # gradients, stresses, walls and the terms' rates at (x_n, v_n)
        nb = model.neighbours
        halo = nb.halo
        halo.release()  # the velocities change within the step
        with clock("momentum"):
            p_n = pa.p.copy()
            pa.p[:] = 0.0
            sc.pair_accelerations(pa, nb, work, (nb.nbr_start, nb.nbr_j), work.dv_dt, sc.g3)
            for term in model._hooks["accelerations"]:
                term.accelerations(model)
            pa.p[:] = p_n
            axpy(pa.v, dt, work.dv_dt, fluid)
        if model._hooks["after_kick"]:
            model._after_kick(dt, v_n)
        with clock("pressure_solve"):
            x, m, rho, kind, v_star = halo.extended(pa, "x", "m", "rho", "kind", "v")
            n, pairs = pa.n, nb.nbr_j.shape[0]
            system = PressureSystem(
                a=np.empty(pairs),
                dW=np.empty((pairs, pa.dim)),
                diag=np.empty(n),
                c=np.empty(n),
                m=m,
                rho=rho,
                kind=kind,
            )
            ppe_system(
                x,
                m,
                rho,
                kind,
                *sc.pair_lists(nb),
                work.fluid_neighbours,
                sc.hydrostatic_g(model.period),
                sc.rho0,
                system.a,
                system.dW,
                system.diag,
                system.c,
                work.w_sum,
            )
            surface = fluid & (work.w_sum < SURFACE_W_SUM)
            # a compression is the particles' own, rho0 sum_j (m_j / rho0) W_ij above rho0 (the
            # continuity equation's record drifts from it: 10 % at the bottom of a tank at rest
            # after 4 s, measured, while it showed 0.04 %); a kernel sum below 1 is a support
            # that reaches past the free surface as often as an expansion, and is left alone
            squeezed = fluid & (work.w_sum > 1.0)
            pa.rho[squeezed] = sc.rho0 * work.w_sum[squeezed]
            (rho,) = halo.extended(pa, "rho")
            rho_n = rho[:n]
            div = np.empty(n)
            divergence(v_star, m, rho, kind, nb.nbr_start, nb.nbr_j, system.dW, div)
            # the density change of the step without pressure, and the compression to take back
            error = np.maximum(work.w_sum - 1.0, 0.0)
            # the error is taken back over DENSITY_RELAXATION flow times h / u (a share of it
            # per step, not all: at a short step the last solve's residual, taken back at once,
            # would come back as velocities of residual h / dt, and grow)
            u = self.flow_speed(model, float(np.sqrt((pa.v[fluid] ** 2).sum(1).max(initial=0.0))))
            share = min(1.0, dt * u / (DENSITY_RELAXATION * model.h_min))
            change = np.where(fluid, -dt * div + share * error, 0.0)
            p = self.solve(model, system, change, surface, dt)
            pa.p[:] = p[:n]
            a_p = np.empty_like(pa.v)
            pressure_acceleration(m, rho, p, kind, nb.nbr_start, nb.nbr_j, system.dW, a_p)
            axpy(pa.v, dt, a_p, fluid)
            work.dv_dt[:] = np.where(fluid[:, None], (pa.v - v_n) / dt, 0.0)
        with clock("continuity"):
            (v_new,) = halo.extended(pa, "v")
            divergence(v_new, m, rho, kind, nb.nbr_start, nb.nbr_j, system.dW, div)
            work.drho_dt[:] = np.where(fluid, -rho_n * div, 0.0)
            everyone = np.ones(n, np.bool_)
            for f, rate in sc.evolved.items():
                if f not in sc.kicked and not hasattr(pa, rate):  # rho, T: by their rates
                    axpy(getattr(pa, f), dt, getattr(work, rate), everyone)
            # at the free surface the density records no compression (a free row is not held,
            # a splash has too few neighbours): it is set back to rho0 each step
            pa.rho[surface | self.free] = sc.rho0
        axpy(pa.x, dt, pa.v, fluid)
        model.constrain()
        model.integrator.rates = work.rates()
        model.stats.ppe_iterations += self.iterations

    def solve(self, model, system: PressureSystem, change, surface, dt: float) -> np.ndarray:
        """The pressures that bring every fluid row's density to ``rho0``
        (``change``: its relative density change without pressure, plus the
        error it has), with ``p = 0`` where the free surface would pull: all
        rows are solved for first, then the ``surface`` rows (kernel sum
        under :data:`~smoothflow.scheme.SURFACE_W_SUM`) whose pressure came
        out negative are set free (``p = 0``) and the rest solved again, at
        most :data:`SURFACE_PASSES` times (an active set, as the clamped
        iterations of Ihmsen et al. 2014 find it). Without a free surface
        anywhere (a closed or periodic flow, whose pressure is defined up to
        a constant) the sources are made to sum to 0 and the fluid's mean
        pressure is set to 0. Returns the pressures with their image rows."""
        pa = model.particles
        n, fluid = pa.n, pa.fluid
        x = np.zeros(n + model.neighbours.halo.n_images)
        x[:n] = pa.p
        # a fluid particle without neighbours, or with its neighbours at the edge of its support
        # (a singular row: its pressure moves nothing)
        ref = model._over_all(float(np.median(system.diag[fluid])) if fluid.any() else 0.0, "MAX")
        free = fluid & ~(system.diag > DIAG_FLOOR * ref)
        closed = not model._over_all(bool(surface.any()), "MAX")
        if closed:
            change = change - self._mean(model, change, fluid)
        self.iterations = 0
        self.free = free
        for _ in range(SURFACE_PASSES):
            b = np.where(fluid & ~free, change / (dt * dt * np.where(free, 1.0, system.diag)), 0.0)
            b = np.where(fluid, b, system.c)
            x[:n][free] = 0.0
            self._bicgstab(model, system, free, b, x, dt)
            release = surface & ~free & (x[:n] < 0.0)
            if not model._over_all(bool(release.any()), "MAX"):
                break
            free |= release
        if closed:
            x[:n] -= self._mean(model, x[:n], fluid)
        model.neighbours.halo.fill("ppe", x)
        return x

    @staticmethod
    def _mean(model, u, rows) -> float:
        """The mean of ``u`` over ``rows``, over every process."""
        total = model._over_all(float(u[rows].sum()), "SUM")
        return total / max(model._over_all(float(rows.sum()), "SUM"), 1.0)

    def _bicgstab(self, model, system: PressureSystem, free, b, x, dt: float) -> None:
        """BiCGSTAB (van der Vorst 1992) on the Jacobi-scaled system of
        :func:`~smoothflow._core.projection.ppe_product` from ``x`` (owned
        rows and images, updated in place). The image rows of each iterate
        and of its pressure acceleration are filled through the halo before
        each product (over several processes an exchange each, every inner
        product summed over all). Stops when the mean residual of the
        solved fluid rows, as the density error it leaves (``dt^2 diag_i``
        times the scaled residual), is at most ``tol``; raises
        :class:`~smoothflow.model.Unstable` if it is not after ``max_iter``
        iterations."""
        from .model import Unstable

        pa, nb = model.particles, model.neighbours
        halo, n = nb.halo, pa.n
        solved = pa.fluid & ~free
        count = max(model._over_all(float(solved.sum()), "SUM"), 1.0)
        weight = np.where(solved, system.diag, 0.0) * dt * dt / count
        ones = np.ones(n)
        acc = np.zeros((n + halo.n_images, pa.dim))
        out = np.empty(n)

        def dot(u, w) -> float:
            return model._over_all(weighted_dot(u, w, ones), "SUM")

        def product(u) -> np.ndarray:
            halo.fill("ppe", u)
            pressure_acceleration(
                system.m, system.rho, u, system.kind, nb.nbr_start, nb.nbr_j, system.dW, acc
            )
            halo.fill("ppe_acc", acc)
            ppe_product(
                nb.nbr_start,
                nb.nbr_j,
                system.a,
                system.dW,
                system.m,
                system.rho,
                system.kind,
                free,
                system.diag,
                u,
                acc,
                out,
            )
            return out

        def residual(r) -> float:
            """The mean density error over the solved rows, or the largest
            over :data:`PEAK` times the tolerance if that is larger."""
            e = np.abs(r * weight)
            mean = model._over_all(float(e.sum()), "SUM")
            peak = model._over_all(float(e.max(initial=0.0)), "MAX") * count / PEAK
            return max(mean, peak)

        y, z = np.zeros_like(x), np.zeros_like(x)
        it = 0
        best = (np.inf, x[:n].copy())
        # BiCGSTAB, started again from its best iterate when it stagnates or breaks down
        while True:
            x[:n] = best[1]
            r = b - product(x)
            res = residual(r)
            best = min(best, (res, x[:n].copy()), key=lambda e: e[0])
            if res <= self.tol or it >= self.max_iter:
                break
            r_hat = r.copy()
            rho = alpha = omega = 1.0
            v, p = np.zeros(n), np.zeros(n)
            while it < self.max_iter:
                it += 1
                rho_new = dot(r_hat, r)
                p = r + (rho_new / rho) * (alpha / omega) * (p - omega * v)
                y[:n] = p
                v = product(y).copy()
                den = dot(r_hat, v)
                if rho_new == 0.0 or den == 0.0:
                    break
                alpha = rho_new / den
                x[:n] += alpha * p
                s = r - alpha * v
                res = residual(s)
                if res <= self.tol:
                    r = s
                    break
                z[:n] = s
                t = product(z)
                tt = dot(t, t)
                omega = dot(t, s) / tt if tt > 0.0 else 0.0
                x[:n] += omega * s
                r = s - omega * t
                rho = rho_new
                res = residual(r)
                if res < best[0]:
                    best = (res, x[:n].copy())
                if not np.isfinite(res) or res > STAGNATION * best[0] or omega == 0.0:
                    break
            if res <= self.tol:
                best = (res, x[:n].copy())
                break
        x[:n] = best[1]
        res = best[0]
        self.iterations += it
        self.residual = res
        if res > self.tol:
            error = np.abs((b - product(x)) * weight) * count
            raise Unstable(
                "pressure solve",
                f"the pressure solve did not converge in {self.max_iter} iterations: mean "
                f"density error {res:.3g} per step left (ppe_tol = {self.tol:g})",
                solved & (error > self.tol),
                error,
                "density error per step",
            )


@dataclass
class PressureSystem:
    """What one step's pressure solve iterates over: the pairs' kept
    coefficients ``a`` (walls' extrapolation weights) and gradients ``dW``,
    the fluid rows' diagonal ``diag`` and the walls' ``c``
    (:func:`~smoothflow._core.projection.ppe_system`), and the rows' ``m``,
    ``rho``, ``kind`` with their images."""

    a: np.ndarray
    dW: np.ndarray
    diag: np.ndarray
    c: np.ndarray
    m: np.ndarray
    rho: np.ndarray
    kind: np.ndarray
