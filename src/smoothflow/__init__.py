"""smoothflow: weakly compressible SPH (seed section 4) with a numba core."""

import hashlib
import os
from pathlib import Path


def _numba_cache_dir() -> str:
    """A cache folder named after the numba sources of this package.

    numba invalidates a cached function only when its own file changes, not
    when an inlined helper in another file does; keying the whole cache on
    the hash of every file with compiled code makes any edit recompile."""
    here = Path(__file__).parent
    sources = sorted(here.glob("_core/*.py")) + [here / "kernels.py"]
    digest = hashlib.sha1(b"".join(f.read_bytes() for f in sources)).hexdigest()[:16]
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return str(base / "smoothflow" / f"numba-{digest}")


def _writable(path: Path) -> bool:
    while not path.exists():
        path = path.parent
    return os.access(path, os.W_OK)


if "NUMBA_CACHE_DIR" not in os.environ and _writable(Path(_numba_cache_dir())):
    os.environ["NUMBA_CACHE_DIR"] = _numba_cache_dir()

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
