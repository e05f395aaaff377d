"""Measurements on a particle set: surge front, kernel interpolation,
the face of a pressure sensor."""

from __future__ import annotations

import numpy as np

from .kernels import Kernel
from .particles import FLUID


def front_position(pa, support: float, min_neighbours: int = 3, liquid=None) -> float:
    """Largest x of the liquid's particles (default: the fluid's; a mask
    with several phases) with at least ``min_neighbours`` liquid
    neighbours within ``support``, so that isolated droplets ahead of the
    front do not count. The neighbours are counted near the front only (a
    k-d tree over the liquid within a few supports of its largest x, the
    band widened until a particle qualifies): a neighbour list of the whole
    set cost 128 ms a sample in the 3D dam break of the peers' benchmark,
    1.9 s of its 13 steps."""
    from scipy.spatial import cKDTree

    fluid = pa.kind == FLUID if liquid is None else liquid
    x = pa.x[fluid]
    if x.shape[0] == 0:
        return float("nan")
    x_max, width = float(x[:, 0].max()), 4.0 * support
    while True:
        lo = x_max - width
        near = x[x[:, 0] >= lo - support]
        counts = cKDTree(near).query_ball_point(near, support, return_length=True) - 1
        attached = (counts >= min_neighbours) & (near[:, 0] >= lo)
        if attached.any():
            return float(near[attached, 0].max())
        if near.shape[0] == x.shape[0]:
            return float("nan")
        width *= 2.0


def particle_h(pa, h: float):
    """The smoothing length of each particle of a variable-resolution run
    (its field ``h``), else the scheme's ``h``."""
    return pa.h if "refine" in pa.groups else h


def interpolate(
    pa, points: np.ndarray, field: np.ndarray, kernel: Kernel, h: float, kinds=(FLUID,)
) -> np.ndarray:
    """Shepard-normalised kernel interpolation of ``field`` at ``points``::

        f(x) = sum_j f_j W(x - x_j) V_j / sum_j W(x - x_j) V_j,   V_j = m_j / rho_j

    over particles whose kind is in ``kinds``, each with its own smoothing
    length at variable resolution (``h`` otherwise). NaN where no particle
    is within the support.
    """
    sel = np.isin(pa.kind, kinds)
    xj, fj, vj = pa.x[sel], field[sel], pa.m[sel] / pa.rho[sel]
    hj = particle_h(pa, h)
    hj = hj[sel] if np.ndim(hj) else hj
    out = np.full(len(points), np.nan)
    for k, pt in enumerate(np.atleast_2d(points)):
        r = np.linalg.norm(xj - pt, axis=1)
        near = r < kernel.kappa * hj
        if near.any():
            w, _ = kernel(r[near], hj[near] if np.ndim(hj) else hj)
            wv = w * vj[near]
            out[k] = (wv * fj[near]).sum() / wv.sum()
    return out


def sensor_face(centre, normal, diameter: float, spacing: float) -> np.ndarray:
    """Points covering the face of a sensor of ``diameter`` centred at
    ``centre`` on a wall of ``normal``: a segment across the normal in 2D, a
    disc in 3D, sampled at most ``spacing`` apart (the centre alone for
    ``diameter = 0``). A sensor reads the mean pressure over its face, as a
    pressure transducer does, so the probe averages the interpolated
    pressure over these points."""
    c = np.asarray(centre, float)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    if diameter <= 0.0:
        return c[None, :]
    k = int(np.ceil(diameter / spacing)) + 1
    s = np.linspace(-0.5 * diameter, 0.5 * diameter, k)
    if c.size == 2:
        return c + s[:, None] * np.array([-n[1], n[0]])
    t1 = np.cross(n, np.eye(3)[np.argmin(np.abs(n))])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    a, b = (g.ravel() for g in np.meshgrid(s, s))
    disc = a * a + b * b <= (0.5 * diameter) ** 2 * (1 + 1e-12)
    return c + a[disc, None] * t1 + b[disc, None] * t2
