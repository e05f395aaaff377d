"""Walls as geometry, for the collision handling of seed section 5."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core.update import collide_planes


@dataclass(frozen=True)
class Planes:
    """Planar walls; the fluid keeps to the side each normal points to.

    Parameters
    ----------
    points : (K, dim) array
        A point on each plane [m].
    normals : (K, dim) array
        Normals into the fluid (normalised here).
    restitution : float
        Coefficient e in ``u_n <- -e u_n`` for a particle hitting a wall.
    """

    points: np.ndarray
    normals: np.ndarray
    restitution: float = 0.0

    def __post_init__(self):
        p = np.atleast_2d(np.asarray(self.points, float))
        nrm = np.atleast_2d(np.asarray(self.normals, float))
        if p.shape != nrm.shape:
            raise ValueError(f"Planes: points {p.shape} and normals {nrm.shape} differ in shape")
        nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        object.__setattr__(self, "points", np.ascontiguousarray(p))
        object.__setattr__(self, "normals", np.ascontiguousarray(nrm))
        if not 0.0 <= self.restitution <= 1.0:
            raise ValueError(f"restitution: {self.restitution} is outside [0, 1]")

    @classmethod
    def open_box(cls, size, restitution: float = 0.0) -> Planes:
        """The inner faces of a tank ``[0, size]`` without a lid (axis 1 up)."""
        dim = len(size)
        pts, nrm = [], []
        for d in range(dim):
            e = np.eye(dim)[d]
            pts.append(np.zeros(dim))
            nrm.append(e)
            if d != 1:
                pts.append(e * size[d])
                nrm.append(-e)
        return cls(np.array(pts), np.array(nrm), restitution)

    def outside(self, x: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Mask of points more than ``tol`` on the wrong side of any plane."""
        dist = np.einsum("nkd,kd->nk", x[:, None, :] - self.points[None], self.normals)
        return np.any(dist < -tol, axis=1)

    def collide(self, x: np.ndarray, v: np.ndarray, mask: np.ndarray, hits: np.ndarray) -> int:
        """Put particles back inside and reflect their normal velocity;
        returns the number of collisions."""
        collide_planes(x, v, mask, self.points, self.normals, self.restitution, 0.0, hits)
        return int(hits.sum())
