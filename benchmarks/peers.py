"""The same 2D dam break in smoothflow and in PySPH, back to back.

Geometry of PySPH's ``dam_break_2d`` example: a 1 x 2 water column in a
4 x 4 tank, c0 = 10 sqrt(2 g 2). PySPH runs its stock WCSPH scheme
(Wendland quintic, h = 1.3 dx, PEC integrator, alpha = 0.1); smoothflow
its defaults. Both run to the same physical time with the same dx and no
output. The stock PySPH example takes h and the particle mass from its
default dx whatever ``--dx`` says; the driver below sets both from dx.

Reported: particles, steps, run wall time (the solver loop; PySPH's own
"Run took"), particle-steps per second, the machine load, and the ratios.

Usage::

    python benchmarks/peers.py [--dx 0.01] [--tf 0.1] [--threads 1,2]
                               [--pysph-python /path/to/python] [--pysph-openmp]

``--pysph-python`` is an interpreter with ``pip install pysph`` (its
compiled extensions are built at the first run and cached in ~/.pysph).
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DRIVER = '''
from pysph.examples.dam_break_2d import DamBreak2D, ro


class FromDx(DamBreak2D):
    """The stock example with h = hdx dx and m = rho0 dx^2 from --dx."""

    def create_particles(self):
        fluid, boundary = super().create_particles()
        for pa in (fluid, boundary):
            pa.h[:] = self.h
            pa.m[:] = self.dx**2 * ro
        return [fluid, boundary]


if __name__ == "__main__":
    FromDx().run()
'''


def run_smoothflow(dx: float, tf: float, threads: int) -> dict:
    import numba

    from smoothflow.cases import CASES
    from smoothflow.params import make

    numba.set_num_threads(threads)
    module, cls = CASES["dam_break"]
    params = make(
        cls,
        dict(
            a=1.0,
            column_ratio=2.0,
            tank_length=4.0,
            tank_height=4.0,
            resolution=round(1.0 / dx),
            end_time=tf,
            output_interval=0.0,
        ),
    )
    sim = module.build(params)
    sim.step()  # compilation (or cache load) and first neighbour build, outside the timing
    start = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - start
    n = sim.particles.n
    steps = sim.stats.steps - 1
    return dict(
        code="smoothflow",
        threads=threads,
        particles=n,
        steps=steps,
        wall_s=wall,
        psps=n * steps / wall,
    )


def run_pysph(python: str, dx: float, tf: float, threads: int, openmp: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        driver = Path(tmp) / "db2d.py"
        driver.write_text(DRIVER)
        out = Path(tmp) / "out"
        args = [
            python,
            str(driver),
            "--dx",
            str(dx),
            "--tf",
            str(tf),
            "--disable-output",
            "-d",
            str(out),
        ]
        env = dict(os.environ)
        if openmp:
            args.append("--openmp")
            env["OMP_NUM_THREADS"] = str(threads)
        done = subprocess.run(args, capture_output=True, text=True, env=env)
        if done.returncode != 0:
            raise RuntimeError(
                f"PySPH failed ({' '.join(args)}):\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}"
            )
        n = int(re.search(r"Total:\s*(\d+)", done.stdout).group(1))
        wall = float(re.search(r"Run took:\s*([\d.]+)", done.stdout).group(1))
        with open(out / "profile_info.csv") as f:
            steps = next(
                int(r["calls"]) for r in csv.DictReader(f) if r["function"] == "Integrator.stage1"
            )
    return dict(
        code="PySPH" + (" (OpenMP)" if openmp else " (serial)"),
        threads=threads if openmp else 1,
        particles=n,
        steps=steps,
        wall_s=wall,
        psps=n * steps / wall,
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--dx", type=float, default=0.01, help="particle spacing [m] (default 0.01: 20k fluid)"
    )
    ap.add_argument("--tf", type=float, default=0.1, help="physical time [s]")
    ap.add_argument("--threads", default="1,2", help="smoothflow thread counts, comma-separated")
    ap.add_argument(
        "--pysph-python", default=sys.executable, help="interpreter with pysph installed"
    )
    ap.add_argument(
        "--pysph-openmp", action="store_true", help="also run PySPH with --openmp at each count"
    )
    a = ap.parse_args(argv)
    threads = [int(t) for t in a.threads.split(",")]
    print(
        f"2D dam break, dx = {a.dx}, t = 0 .. {a.tf} s, no output; load (1 min) {os.getloadavg()[0]:.2f}, "
        f"{os.cpu_count()} cores"
    )
    rows = [run_pysph(a.pysph_python, a.dx, a.tf, 1, False)]
    if a.pysph_openmp:
        rows += [run_pysph(a.pysph_python, a.dx, a.tf, t, True) for t in threads]
    rows += [run_smoothflow(a.dx, a.tf, t) for t in threads]
    ref = rows[0]
    print(
        f"{'code':<20}{'threads':>8}{'particles':>10}{'steps':>7}{'run s':>9}{'M p-steps/s':>12}"
        f"{'p-steps/s ratio':>16}{'time ratio':>11}"
    )
    for r in rows:
        print(
            f"{r['code']:<20}{r['threads']:>8}{r['particles']:>10}{r['steps']:>7}{r['wall_s']:>9.2f}"
            f"{r['psps'] / 1e6:>12.2f}{r['psps'] / ref['psps']:>16.2f}{ref['wall_s'] / r['wall_s']:>11.2f}"
        )
    print(
        f"ratios against {ref['code']}; time ratio = its run time / this run time. "
        f"Load after: {os.getloadavg()[0]:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
