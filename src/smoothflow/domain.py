"""The simulation box: bounds, periodic axes and the minimum-image rule."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Domain:
    """Axis-aligned box ``lo <= x < hi``.

    Only the periodic axes constrain particles (they wrap around); on the
    other axes the bounds are informative, and the walls confine the fluid.

    Parameters
    ----------
    lo, hi : sequence of float, length dim
        Box corners [m].
    periodic : sequence of bool, length dim
        Which axes wrap around.
    """

    lo: tuple
    hi: tuple
    periodic: tuple

    def __post_init__(self):
        object.__setattr__(self, "lo", tuple(float(a) for a in self.lo))
        object.__setattr__(self, "hi", tuple(float(a) for a in self.hi))
        object.__setattr__(self, "periodic", tuple(bool(a) for a in self.periodic))
        if not (len(self.lo) == len(self.hi) == len(self.periodic)) or len(self.lo) not in (
            1,
            2,
            3,
        ):
            raise ValueError("Domain: lo, hi and periodic must all have length 1, 2 or 3")
        if any(b <= a for a, b in zip(self.lo, self.hi)):
            raise ValueError(f"Domain: need lo < hi on every axis, got lo={self.lo}, hi={self.hi}")

    @property
    def dim(self) -> int:
        return len(self.lo)

    @property
    def period(self) -> np.ndarray:
        """Box length on periodic axes, 0 elsewhere; padded to 3 entries."""
        out = np.zeros(3)
        for d in range(self.dim):
            if self.periodic[d]:
                out[d] = self.hi[d] - self.lo[d]
        return out

    def min_image(self, dx: np.ndarray) -> np.ndarray:
        """Separation vectors (..., dim) wrapped onto the nearest image."""
        L = self.period[: self.dim]
        safe = np.where(L > 0, L, 1.0)
        return np.where(L > 0, dx - L * np.rint(dx / safe), dx)
