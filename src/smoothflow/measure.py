"""Measurements during a run: integral quantities, point probes and
water-level gauges, each written as CSV as it goes and plotted at the end.

Every recorder has ``attach()`` (register its callbacks), ``state()`` and
``restore(arrays)`` (its samples in checkpoints) and ``write()`` (the CSV,
rewritten atomically; also called at the end with the PNG). :class:`Table`
is their shared base, also that of the dam break's surge-front recorder.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ._core.neighbours import pairs_with
from .checkpoint import CheckpointError
from .diagnostics import interpolate, particle_h, sensor_face
from .output import atomic, pyplot, save_figure
from .particles import FLUID, WALL

#: rewrite a recorder's CSV every this many samples (and at the end)
WRITE_EVERY = 10


class Table:
    """Rows of floats under a header, sampled every ``interval`` seconds by
    ``sample(sim)``, kept in memory and in ``out/<name>.csv``, drawn at the
    end by ``figure(sim, rows) -> matplotlib figure`` into ``out/<name>.png``."""

    def __init__(self, sim, name: str, header: list[str], interval: float):
        self.sim, self.name, self.header, self.interval = sim, name, header, interval
        self.rows: list[list[float]] = []
        self.path = Path(sim.out) / f"{name}.csv" if sim.out is not None else None

    def attach(self) -> None:
        self.sim.add_callback(self.sample, self.interval, name=self.name)
        self.sim.finals.append(self.plot)

    def plot(self, sim) -> None:
        """The CSV, and the PNG of :meth:`figure`."""
        self.write()
        if self.path is None or not self.rows:
            return
        fig = self.figure(sim, self.array())
        fig.tight_layout()
        save_figure(fig, self.path.with_suffix(".png"))
        pyplot().close(fig)

    def add(self, row) -> None:
        self.rows.append([float(v) for v in row])
        if len(self.rows) % WRITE_EVERY == 1:
            self.write()

    def write(self, sim=None) -> None:
        if self.path is None:
            return
        with atomic(self.path) as f:
            w = csv.writer(f)
            w.writerow(self.header)
            w.writerows([[f"{v:.9g}" for v in r] for r in self.rows])

    def array(self) -> np.ndarray:
        return np.array(self.rows, float).reshape(-1, len(self.header))

    def state(self) -> dict[str, np.ndarray]:
        return {"rows": self.array(), "header": np.array([h.encode() for h in self.header])}

    def restore(self, state: dict) -> None:
        """Rows back from :meth:`state`; a checkpoint whose columns differ
        from this table's was written by a run measuring something else."""
        if "rows" in state:
            header = [h.decode() for h in np.asarray(state.get("header", []), bytes)]
            if header != self.header:
                raise CheckpointError(
                    f"{self.name}: the checkpoint's columns "
                    f"{header} differ from this run's {self.header}"
                )
        self.rows = state["rows"].tolist() if "rows" in state else []
        self.write()


class Integrals(Table):
    """At every output time: number of fluid particles, fluid mass, kinetic
    energy ``sum m |u|^2 / 2``, momentum ``sum m u``, ``max |rho/rho0 - 1|``
    and the wall collisions so far; with heat conduction also the fluid's
    heat ``sum m c_p T`` and its mean temperature. ``integrals.csv`` and
    ``integrals.png``."""

    def __init__(self, sim, interval: float):
        dim = sim.domain.dim
        self.heat = sim.scheme.heat
        super().__init__(
            sim,
            "integrals",
            ["t_s", "step", "n_fluid", "mass_kg", "kinetic_energy_J"]
            + [f"momentum_{'xyz'[d]}_kg_m_s" for d in range(dim)]
            + ["max_density_error", "collisions"]
            + (["heat_J", "mean_T_K"] if self.heat is not None else []),
            interval,
        )

    def sample(self, sim) -> None:
        pa = sim.particles
        f = pa.fluid
        m, v = pa.m[f], pa.v[f]
        rho0 = sim.scheme.reference_density(pa)
        err = (
            sim.scheme.density_error(
                pa.rho[f], sim.model.work.w_sum[f], rho0[f] if np.ndim(rho0) else None
            ).max()
            if f.any()
            else 0.0
        )
        heat = []
        if self.heat is not None:
            heat = [self.heat.c_p * (m * pa.T[f]).sum(), (m * pa.T[f]).sum() / m.sum()]
        self.add(
            [
                sim.t,
                sim.step_count,
                f.sum(),
                m.sum(),
                0.5 * (m * (v * v).sum(1)).sum(),
                *(m[:, None] * v).sum(0),
                err,
                sim.stats.collisions,
                *heat,
            ]
        )

    def figure(self, sim, a: np.ndarray):
        fig, axes = pyplot().subplots(2, 2, figsize=(10, 6.5), dpi=110, sharex=True)
        t = a[:, 0]
        axes[0, 0].plot(t, a[:, 4])
        axes[0, 0].set_ylabel("kinetic energy [J]")
        for d in range(sim.domain.dim):
            axes[0, 1].plot(t, a[:, 5 + d], label=f"{'xyz'[d]}")
        axes[0, 1].set_ylabel("momentum [kg m/s]")
        axes[0, 1].legend(fontsize=8)
        m0 = a[0, 3] if a[0, 3] else 1.0
        axes[1, 0].plot(t, a[:, 3] / m0 - 1.0, label="mass / initial - 1")
        axes[1, 0].plot(t, a[:, 2] / a[0, 2] - 1.0, "--", label="fluid particles / initial - 1")
        if self.heat is not None:
            axes[1, 0].plot(t, a[:, -2] / a[0, -2] - 1.0, ":", label="heat / initial - 1")
        axes[1, 0].legend(fontsize=8)
        axes[1, 1].plot(t, 100 * a[:, 5 + sim.domain.dim])
        axes[1, 1].set_ylabel("max |rho/rho0 - 1| [%]")
        for ax in axes[1]:
            ax.set_xlabel("t [s]")
        for ax in axes.flat:
            ax.grid(alpha=0.3)
        fig.suptitle(f"{sim.name}: integral quantities")
        return fig


class Probes(Table):
    """Pressure and velocity at fixed points, by Shepard-normalised kernel
    interpolation (:func:`~smoothflow.diagnostics.interpolate`: sum_j f_j W_j
    V_j / sum_j W_j V_j): the pressure over fluid and wall particles (walls
    carry the wall model's pressure, so a probe on a wall reads the wall
    pressure), the velocity over fluid particles. NaN where no particle is
    within the support. A probe with a sensor face (``sensors``) reads the
    mean pressure over the face (:func:`~smoothflow.diagnostics.sensor_face`,
    points dx / 4 apart, h / 4 without a dx), as a transducer of that
    diameter does; points of the face out of reach of every particle read 0
    (dry: ambient pressure).
    ``probes.csv`` and ``probes.png``.

    Parameters
    ----------
    points : dict
        name -> position (the sensor's centre).
    interval : float
        Sampling interval [s].
    sensors : dict, optional
        name -> (normal, diameter [m]) of the wall a probe sits on.
    """

    def __init__(self, sim, points: dict[str, list[float]], interval: float, sensors=None):
        self.names = list(points)
        self.points = np.array([points[k] for k in self.names], float).reshape(
            len(self.names), sim.domain.dim
        )
        sensors = sensors or {}
        self.faces = [
            sensor_face(pt, *sensors[k], 0.25 * (sim.scheme.dx or sim.scheme.h))
            if k in sensors
            else pt[None, :]
            for k, pt in zip(self.names, self.points)
        ]
        dim = sim.domain.dim
        header = ["t_s"]
        for k in self.names:
            header += [f"{k}_p_Pa"] + [f"{k}_u{'xyz'[d]}_m_s" for d in range(dim)]
        super().__init__(sim, "probes", header, interval)

    def sample(self, sim) -> None:
        pa, sc = sim.particles, sim.scheme
        pf = interpolate(pa, np.concatenate(self.faces), pa.p, sc.W, sc.h, kinds=(FLUID, WALL))
        ends = np.cumsum([len(f) for f in self.faces])
        p = [
            pf[e - 1] if len(f) == 1 else np.nan_to_num(pf[e - len(f) : e]).mean()
            for f, e in zip(self.faces, ends)
        ]
        u = np.column_stack(
            [interpolate(pa, self.points, pa.v[:, d], sc.W, sc.h) for d in range(pa.dim)]
        )
        row = [sim.t]
        for k in range(len(self.names)):
            row += [p[k], *u[k]]
        self.add(row)

    def figure(self, sim, a: np.ndarray):
        dim = sim.domain.dim
        fig, (ax_p, ax_u) = pyplot().subplots(2, 1, figsize=(9, 6), dpi=110, sharex=True)
        for k, name in enumerate(self.names):
            col = 1 + k * (1 + dim)
            ax_p.plot(a[:, 0], a[:, col], label=name)
            ax_u.plot(a[:, 0], np.linalg.norm(a[:, col + 1 : col + 1 + dim], axis=1), label=name)
        ax_p.set_ylabel("pressure [Pa]")
        ax_u.set_ylabel("speed [m/s]")
        ax_u.set_xlabel("t [s]")
        for ax in (ax_p, ax_u):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(f"{sim.name}: probes (Shepard-normalised kernel interpolation)")
        return fig


class Forces(Table):
    """The force of the fluid on named wall bodies: the momentum the fluid
    particles exchange with the body's wall particles, the pair terms of
    the momentum equation (:meth:`~smoothflow.scheme.Scheme.pair_accelerations`
    over the pairs of fluid particles with the body's, the pressures and
    stresses of the last evaluation)::

        F_B = - sum_{i fluid} m_i sum_{j in B} a_ij

    Newton's third law makes this the force the body exerts on the fluid
    with its sign reversed (with the symmetric pair terms, the pressure,
    viscous and artificial-viscosity forces alike). 2D: per unit depth.
    Over several processes each sums over its own fluid particles (their
    pairs with the body's particles, its own or images) and the sums are
    added up.
    ``forces.csv`` (``<name>_Fx_N`` ...) and ``forces.png``.

    Parameters
    ----------
    bodies : dict
        name -> permanent ids of the body's wall particles.
    interval : float
        Sampling interval [s].
    """

    def __init__(self, sim, bodies: dict[str, np.ndarray], interval: float):
        self.names = list(bodies)
        self.ids = [np.asarray(bodies[k], np.int64) for k in self.names]
        unit = "N" if sim.domain.dim == 3 else "N_m"
        header = ["t_s"] + [
            f"{k}_F{'xyz'[d]}_{unit}" for k in self.names for d in range(sim.domain.dim)
        ]
        super().__init__(sim, "forces", header, interval)

    def sample(self, sim) -> None:
        self.add([sim.t, *np.concatenate(self.forces(sim))])

    def forces(self, sim) -> list[np.ndarray]:
        """The force on each body at the current state [N, or N/m in 2D]."""
        model = sim.model
        model.rates()
        model.update_neighbours()
        pa, nbrs = model.particles, model.neighbours
        n = nbrs.nbr_start.shape[0]
        start, j, a = np.empty(n, np.int64), np.empty_like(nbrs.nbr_j), np.zeros_like(pa.v)
        out = []
        for ids in self.ids:
            members = nbrs.halo.append("member", np.isin(pa.id, ids))
            used = pairs_with(pa.fluid, members, nbrs.nbr_start, nbrs.nbr_j, start, j)
            sim.scheme.pair_accelerations(pa, nbrs, model.work, (start, j[:used]), a)
            out.append(-(pa.m[pa.fluid, None] * a[pa.fluid]).sum(0))
        if model.parallel is not None:  # each process's fluid particles: the sum over all
            return list(model.parallel.sum(np.array(out)))
        return out

    def figure(self, sim, a: np.ndarray):
        dim = sim.domain.dim
        fig, axes = pyplot().subplots(dim, 1, figsize=(9, 2.5 * dim), dpi=110, sharex=True)
        for k, name in enumerate(self.names):
            for d, ax in enumerate(axes):
                ax.plot(a[:, 0], a[:, 1 + k * dim + d], label=name)
        for d, ax in enumerate(axes):
            ax.set_ylabel(f"F{'xyz'[d]} [{'N' if dim == 3 else 'N/m'}]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(f"{sim.name}: forces of the fluid on the walls")
        return fig


class Gauges(Table):
    """Water level along lines, as a wire (resistance or capacitance) wave
    gauge reads it: the wetted length of the line from ``start`` to ``end``.
    The line is sampled at the midpoints of dx / 4 intervals; a sample is
    wet where the fluid's kernel sum sum_j W_j V_j (1 inside the fluid,
    falling to 0 across the free surface) is at least 1/2, and the level is
    the number of wet samples times their spacing. Under a connected layer this is the
    height of its free surface above ``start``; a splash crossing the line
    above the layer adds only its own thickness (DualSPHysics' gauges take
    the highest wet point instead, so that a drop at the top of the line
    reads as a full column). ``gauges.csv`` (level in m along each line)
    and ``gauges.png``.
    """

    #: kernel-sum threshold of the free surface
    THRESHOLD = 0.5

    def __init__(self, sim, lines: dict[str, tuple[list[float], list[float]]], interval: float):
        self.names = list(lines)
        self.lines = [
            (np.array(a, float), np.array(b, float)) for a, b in (lines[k] for k in self.names)
        ]
        super().__init__(sim, "gauges", ["t_s"] + [f"{k}_level_m" for k in self.names], interval)

    def level(self, sim, start: np.ndarray, end: np.ndarray) -> float:
        pa, sc = sim.particles, sim.scheme
        length = float(np.linalg.norm(end - start))
        n = max(int(4 * length / sc.dx), 1)
        pts = start + (np.arange(n) + 0.5)[:, None] * (end - start) / n  # midpoints
        f = pa.fluid
        near = np.all(
            (pa.x[f] > pts.min(0) - sc.support) & (pa.x[f] < pts.max(0) + sc.support), axis=1
        )
        xj, vj = pa.x[f][near], (pa.m[f] / pa.rho[f])[near]
        hj = particle_h(pa, sc.h)
        hj = hj[f][near] if np.ndim(hj) else hj
        filled = np.zeros(n, bool)
        for k, pt in enumerate(pts):
            r = np.linalg.norm(xj - pt, axis=1)
            w, _ = sc.W(r, hj)
            filled[k] = (w * vj).sum() >= self.THRESHOLD
        return float(np.count_nonzero(filled) * length / n)

    def sample(self, sim) -> None:
        self.add([sim.t] + [self.level(sim, a, b) for a, b in self.lines])

    def figure(self, sim, a: np.ndarray):
        fig, ax = pyplot().subplots(figsize=(9, 4), dpi=110)
        for k, name in enumerate(self.names):
            ax.plot(a[:, 0], a[:, 1 + k], label=name)
        ax.set(
            xlabel="t [s]", ylabel="water level along the gauge [m]", title=f"{sim.name}: gauges"
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        return fig
