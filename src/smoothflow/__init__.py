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
    sources = (
        sorted(here.glob("_core/*.py")) + sorted(here.glob("physics/*.py")) + [here / "kernels.py"]
    )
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


def _load_tbb() -> str | None:
    """Load the TBB library that the ``tbb`` wheel puts in the environment's
    ``lib/`` folder, so that numba finds it.

    numba opens ``libtbb.so.12`` by name, and the dynamic loader does not
    look in a virtual environment's ``lib/``: without this, numba falls back
    to OpenMP in a venv (measured: 2.32 M particle-steps/s against 3.06 M
    with TBB, 2D M bench, 2 threads). Loaded once with global symbols, the
    library is found by name. Returns the path loaded, or None (no such file:
    no tbb wheel, or another platform; numba then chooses as it would)."""
    import ctypes
    import sys

    if os.environ.get("NUMBA_THREADING_LAYER", "tbb") not in ("tbb", "default", "threadsafe"):
        return None
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        for name in ("libtbb.so.12", "libtbb.12.dylib"):
            path = Path(prefix) / "lib" / name
            if path.exists():
                try:
                    ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
                except OSError:
                    return None
                return str(path)
    return None


#: the TBB library loaded for numba's threading layer (None: not from here)
TBB_LIBRARY = _load_tbb()

__version__ = "0.1.0"

from .domain import Domain  # noqa: E402
from .model import Model  # noqa: E402
from .particles import Particles  # noqa: E402
from .scheme import Scheme  # noqa: E402
from .simulation import BlowUp, Simulation  # noqa: E402

__all__ = ["Domain", "Particles", "Scheme", "Model", "Simulation", "BlowUp", "__version__"]
