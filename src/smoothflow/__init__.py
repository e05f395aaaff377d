"""smoothflow: weakly compressible SPH (seed section 4) with a numba core."""

import os

# numba's OpenMP layer spins while it waits for work. Fully passive waiting
# (OMP_WAIT_POLICY=passive) cost 20 % per step here; unbounded spinning
# (active) makes an oversubscribed machine several times slower. A bounded
# spin (about 20k iterations, tens of microseconds, then sleep) keeps the
# speed of the default without the trap. Both can be overridden.
os.environ.setdefault("GOMP_SPINCOUNT", "20000")

__version__ = "0.1.0"

from .domain import Domain  # noqa: E402
from .particles import Particles  # noqa: E402
from .scheme import Scheme  # noqa: E402
from .simulation import BlowUp, Simulation  # noqa: E402

__all__ = ["Domain", "Particles", "Scheme", "Simulation", "BlowUp", "__version__"]
