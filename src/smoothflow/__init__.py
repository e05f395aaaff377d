"""smoothflow: weakly compressible SPH (seed section 4) with a numba core."""

import os

# Threading layer: numba takes TBB (a dependency) first. Measured here, with
# two 2-thread runs sharing the 2 cores, a small case took 18 s under the
# OpenMP layer (with any wait policy) against 1.1 s under TBB, while alone
# both ran the dam break at the same 3.5 ms per step. Where TBB is missing
# and OpenMP is used, a bounded spin (about 20k iterations, then sleep)
# avoids burning the cores while waiting. `smoothflow info` says which.
os.environ.setdefault("GOMP_SPINCOUNT", "20000")

__version__ = "0.1.0"

from .domain import Domain  # noqa: E402
from .particles import Particles  # noqa: E402
from .scheme import Scheme  # noqa: E402
from .simulation import BlowUp, Simulation  # noqa: E402

__all__ = ["Domain", "Particles", "Scheme", "Simulation", "BlowUp", "__version__"]
