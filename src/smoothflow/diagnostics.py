"""Measurements on a particle set: surge front, kernel interpolation."""

from __future__ import annotations

import numpy as np

from .kernels import Kernel
from .particles import FLUID


def front_position(pa, nbrs, min_neighbours: int = 3) -> float:
    """Largest x of fluid particles with at least ``min_neighbours`` fluid
    neighbours, so that isolated droplets ahead of the front do not count."""
    fluid = pa.kind == FLUID
    counts = np.diff(np.concatenate([[0], np.cumsum(fluid[nbrs.nbr_j])])[nbrs.nbr_start])
    attached = fluid & (counts >= min_neighbours)
    return float(pa.x[attached, 0].max()) if attached.any() else float("nan")


def interpolate(
    pa, points: np.ndarray, field: np.ndarray, kernel: Kernel, h: float, kinds=(FLUID,)
) -> np.ndarray:
    """Shepard-normalised kernel interpolation of ``field`` at ``points``::

        f(x) = sum_j f_j W(x - x_j) V_j / sum_j W(x - x_j) V_j,   V_j = m_j / rho_j

    over particles whose kind is in ``kinds``. NaN where no particle is
    within the support.
    """
    sel = np.isin(pa.kind, kinds)
    xj, fj, vj = pa.x[sel], field[sel], pa.m[sel] / pa.rho[sel]
    out = np.full(len(points), np.nan)
    for k, pt in enumerate(np.atleast_2d(points)):
        r = np.linalg.norm(xj - pt, axis=1)
        near = r < kernel.kappa * h
        if near.any():
            w, _ = kernel(r[near], h)
            wv = w * vj[near]
            out[k] = (wv * fj[near]).sum() / wv.sum()
    return out
