"""smoothflow: weakly compressible SPH (seed section 4) with a numba core."""

import os

# numba's OpenMP layer spins while waiting; on a shared or oversubscribed
# machine that makes threads slower than one. Passive waiting avoids it.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

__version__ = "0.1.0"

from .domain import Domain  # noqa: E402
from .particles import Particles  # noqa: E402
from .scheme import Scheme  # noqa: E402
from .simulation import BlowUp, Simulation  # noqa: E402

__all__ = ["Domain", "Particles", "Scheme", "Simulation", "BlowUp", "__version__"]
