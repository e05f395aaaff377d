"""The same dam break in smoothflow, PySPH and SPlisHSPlasH, back to back.

Geometry of PySPH's ``dam_break_2d`` example: a 1 x 2 water column in a
4 x 4 tank, c0 = 10 sqrt(2 g 2). PySPH runs its stock WCSPH scheme
(Wendland quintic, h = 1.3 dx, PEC integrator, alpha = 0.1); smoothflow
its defaults (``--scheme``: weakly compressible, incompressible or both). Both run to the same physical time with the same dx and no
output. The stock PySPH example takes h and the particle mass from its
default dx whatever ``--dx`` says; the driver below sets both from dx. Its
fluid block has (1/dx + 1)(2/dx + 1) particles (lattice nodes on both
edges) where smoothflow and SPlisHSPlasH have (1/dx)(2/dx).

SPlisHSPlasH (``--splishsplash-python``) runs the same column with its WCSPH
and its DFSPH at each thread count (OpenMP, OMP_NUM_THREADS): the scene is
written by :func:`splishsplash_scene`, which states every choice (boundary
particles of Akinci et al. 2012 on smoothflow's first wall row, a Morris
viscosity equal to PySPH's alpha = 0.1, WCSPH with PySPH's Tait EOS and an
acoustic step limit, DFSPH with the library's defaults).

``--dim 3`` runs the column 1 x 2 x DEPTH_3D in a 4 x 4 x DEPTH_3D box in
smoothflow (its ``dam_break_3d`` case) and SPlisHSPlasH; PySPH is skipped
(its ``dam_break_3d`` is the SPHERIC obstacle case, another geometry).

Reported: fluid and total particles, steps, the physical time reached, run
wall time (the solver loop: PySPH's own "Run took", SPlisHSPlasH's own
"SimStep" time sum, smoothflow's run after its first step), particle-steps
per second (total particles), the machine load, and the ratios.

Usage::

    python benchmarks/peers.py [--dx 0.01[,0.005,...]] [--tf 0.1] [--threads 1,2]
                               [--dim 2|3] [--scheme weakly_compressible,incompressible]
                               [--no-pysph] [--pysph-python /path/to/python] [--pysph-openmp]
                               [--splishsplash-python /path/to/python]
                               [--splishsplash-methods WCSPH,DFSPH]
                               [--splishsplash-preload /path/to/libGLdispatch.so.0]
                               [--json rows.json] [--plot rows.png]

``--pysph-python`` is an interpreter with ``pip install pysph`` (its
compiled extensions are built at the first run and cached in ~/.pysph);
``--splishsplash-python`` one with ``pip install pysplishsplash``, whose
wheel needs the system's libGLdispatch in LD_PRELOAD to import (without it
the import dies of a segmentation fault). The OpenMP runs inherit
OMP_WAIT_POLICY and the like from the environment: on a machine with other
load, libgomp's default spin-waiting makes more threads far slower, not
faster; measure on a quiet machine (each row records the load).
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from smoothflow.timestep import CFL

G = 9.81
RHO0 = 1000.0
#: PySPH's sound speed, 10 sqrt(2 g H) with H = 2 (the column height)
C0 = 10.0 * math.sqrt(2.0 * G * 2.0)
#: PySPH dam_break_2d's artificial viscosity and h / dx
PYSPH_ALPHA, PYSPH_HDX = 0.1, 1.3
#: column (and box) depth in 3D; smoothflow's dam_break_3d default
DEPTH_3D = 1.0
TANK = (4.0, 4.0)  # tank length and wall height
COLUMN = (1.0, 2.0)  # column width and height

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
    app = FromDx()
    app.run()
    print(f"Final time: {float(app.solver.t)!r}")
'''

SPLISH_DRIVER = '''
"""Runs a SPlisHSPlasH scene headless; prints what the step callback saw as JSON."""
import json
import sys
import time

import pysplishsplash as sph

scene, out, stop = sys.argv[1], sys.argv[2], float(sys.argv[3])
seen = {"steps": 0}


def param(obj, cls, name, get):
    try:
        return getattr(obj, get)(getattr(cls, name))
    except Exception as e:  # a binding this version lacks
        return repr(e)


def on_step():
    seen["steps"] += 1
    now = time.perf_counter()
    if seen["steps"] == 1:
        seen["t_first"] = now
        sim = sph.Simulation.getCurrent()
        S = sph.Simulation
        seen["fluid"] = sim.getFluidModel(0).numActiveParticles()
        seen["boundary"] = sum(
            sim.getBoundaryModel(i).numberOfParticles() for i in range(sim.numberOfBoundaryModels())
        )
        seen["support_radius"] = sim.getSupportRadius()
        seen["config"] = {
            name: param(sim, S, name, get)
            for name, get in (
                ("CFL_METHOD", "getValueInt"),
                ("CFL_FACTOR", "getValueFloat"),
                ("CFL_MIN_TIMESTEPSIZE", "getValueFloat"),
                ("CFL_MAX_TIMESTEPSIZE", "getValueFloat"),
                ("KERNEL_METHOD", "getValueInt"),
                ("BOUNDARY_HANDLING_METHOD", "getValueInt"),
            )
        }
        ts = sim.getTimeStep()
        for cls, names in (
            ("TimeStepWCSPH", (("STIFFNESS", "getValueFloat"), ("EXPONENT", "getValueFloat"))),
            (
                "TimeStepDFSPH",
                (
                    ("MAX_ERROR", "getValueFloat"),
                    ("MAX_ERROR_V", "getValueFloat"),
                    ("MIN_ITERATIONS", "getValueUInt"),
                    ("MAX_ITERATIONS", "getValueUInt"),
                    ("USE_DIVERGENCE_SOLVER", "getValueBool"),
                ),
            ),
        ):
            if type(ts).__name__ == cls:
                seen["config"].update({n: param(ts, getattr(sph, cls), n, g) for n, g in names})
    seen["t_last"] = now
    tm = sph.TimeManager.getCurrent()
    t = seen["time"] = tm.getTime()
    if t >= stop * (1 - 1e-6):  # at stop (to float32 round-off): no further step
        base.setValueFloat(base.STOP_AT, 0.5 * t)
    elif t + tm.getTimeStepSize() > stop:  # the next step would pass stop: end it there
        tm.setTimeStepSize(stop - t)


base = sph.Exec.SimulatorBase()
base.init(
    sceneFile=scene, outputDir=out, useCache=False, useGui=False, initialPause=False, stopAt=stop
)
base.setTimeStepCB(on_step)
start = time.perf_counter()
base.run()
seen["run_total_s"] = time.perf_counter() - start
print("SPLISHSPLASH_RESULT " + json.dumps(seen), flush=True)
'''

#: a unit cube, the faces of SPlisHSPlasH's data/models/UnitBox.obj
UNIT_BOX_OBJ = """\
v -0.5 -0.5 0.5
v 0.5 -0.5 0.5
v -0.5 0.5 0.5
v 0.5 0.5 0.5
v -0.5 0.5 -0.5
v 0.5 0.5 -0.5
v -0.5 -0.5 -0.5
v 0.5 -0.5 -0.5
f 1 2 3
f 3 2 4
f 3 4 5
f 5 4 6
f 5 6 7
f 7 6 8
f 7 8 1
f 1 8 2
f 2 8 4
f 4 8 6
f 7 1 5
f 5 1 3
"""

SPLISH_METHODS = {"WCSPH": 0, "DFSPH": 4}


def pysph_equivalent_nu(dx: float, dim: int) -> float:
    """The kinematic viscosity of PySPH's artificial viscosity alpha = 0.1 at
    h = 1.3 dx, nu = alpha h c0 / (2 (dim + 2)) (Monaghan's equivalence; it is
    the same factor SPlisHSPlasH's standard viscosity multiplies by)."""
    return PYSPH_ALPHA * PYSPH_HDX * dx * C0 / (2 * (dim + 2))


def splishsplash_scene(dx: float, tf: float, method: str, dim: int, box_obj: str) -> dict:
    """The dam break as a SPlisHSPlasH scene.

    * Geometry: smoothflow's. The fluid block is the cell-centred lattice of
      [0, 1] x [0, 2] (x [0, DEPTH_3D]): particles at (k + 1/2) dx. A
      FluidBlock in denseMode 0 puts particles at start + dx, start + 2 dx,
      ... up to end - dx, so start = -dx/2 and end = size + dx/2. The tank is
      a closed box whose faces lie on smoothflow's first wall row, half a
      spacing behind the inner faces: [-dx/2, 4 + dx/2] x [-dx/2, 4 + dx/2]
      (x [-dx/2, DEPTH_3D + dx/2]); in 2D the scene's z extent only has to
      hold more than one layer.
    * Boundary: Akinci et al. 2012 (boundaryHandlingMethod 0), one layer of
      boundary particles sampled on the box faces by the library (2D: a
      regular sampling at 1.75 r; 3D: samplingMode 1, its regular triangle
      sampling at 1.5 r, the default in 2.19), the particle analogue of the
      other two codes' wall particles; no volume or density map to build.
    * Viscosity: standard (Morris-type) viscosity, nu = the equivalent of
      PySPH's alpha = 0.1 (:func:`pysph_equivalent_nu`), on the boundary too
      (PySPH's artificial viscosity also acts against its wall particles).
    * Kernel: the library's default (cubic spline, support radius 4 r = 2 dx).
    * WCSPH: PySPH's Tait EOS, stiffness B = rho0 c0^2 / 7, exponent 7
      (SPlisHSPlasH clamps negative pressure). Its own CFL (cflMethod 1)
      only looks at the velocity, so its maximum step (and the first step)
      is set to the acoustic limit C dx / c0 (smoothflow's default C at
      h = dx) and its minimum step (a floor applied after the maximum,
      1e-4 s by default) to a thousandth of that.
    * DFSPH: the library's defaults for the solver (density error 0.01 %,
      divergence error 0.1 %, 2 to 100 iterations, divergence solver on)
      and the time step (cflMethod 1, cflFactor 0.5, 1e-4 <= dt <= 5e-3 s).
    * No output: every exporter off; stopAt = tf. The driver's step callback
      shortens the last step so that the run ends on tf, as the other two
      codes do (SPlisHSPlasH alone would stop after the first step that ends
      past tf).
    """
    half = dx / 2
    z_lo, z_hi = (-half, DEPTH_3D + half) if dim == 3 else (-0.5, 0.5)  # box and block
    lo = [-half, -half, z_lo]
    hi = [TANK[0] + half, TANK[1] + half, z_hi]
    nu = pysph_equivalent_nu(dx, dim)
    config = {
        "sim2D": dim == 2,
        "particleRadius": half,
        "simulationMethod": SPLISH_METHODS[method],
        "gravitation": [0.0, -G, 0.0],
        "boundaryHandlingMethod": 0,
        "stopAt": tf,
        "enablePartioExport": False,
        "enableVTKExport": False,
        "enableRigidBodyExport": False,
        "enableRigidBodyVTKExport": False,
        "enableStateExport": False,
    }
    if method == "WCSPH":
        dt_acoustic = CFL * dx / C0
        config.update(
            cflMethod=1,
            cflMaxTimeStepSize=dt_acoustic,
            # the default floor, 1e-4 s, applied last, is above dt_acoustic for dx < 0.025
            cflMinTimeStepSize=1e-3 * dt_acoustic,
            timeStepSize=dt_acoustic,
            WCSPH={"stiffness": RHO0 * C0**2 / 7.0, "exponent": 7.0},
        )
    return {
        "Configuration": config,
        "Materials": [
            {
                "id": "Fluid",
                "density0": RHO0,
                "viscosityMethod": 1,
                "Standard viscosity": {"viscosity": nu, "viscosityBoundary": nu},
            }
        ],
        "RigidBodies": [
            {
                "geometryFile": box_obj,
                "translation": [(a + b) / 2 for a, b in zip(lo, hi)],
                "scale": [b - a for a, b in zip(lo, hi)],
                "isDynamic": False,
                "isWall": True,
                "samplingMode": 1,
            }
        ],
        "FluidBlocks": [
            {
                "id": "Fluid",
                "denseMode": 0,
                "start": [-half, -half, z_lo],
                "end": [COLUMN[0] + half, COLUMN[1] + half, z_hi],
            }
        ],
    }


def find_gldispatch() -> str:
    """The system's libGLdispatch.so.0 (the pysplishsplash wheel needs it in
    LD_PRELOAD), or '' if there is none."""
    try:
        listing = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
        for line in listing.splitlines():
            if "libGLdispatch.so.0" in line and "=>" in line:
                path = line.split("=>")[-1].strip()
                if os.path.exists(path):
                    return path
    except OSError:
        pass
    for d in ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib"):
        hits = sorted(glob.glob(f"{d}/libGLdispatch.so.0*"))
        if hits:
            return hits[0]
    return ""


def run_smoothflow(
    dx: float, tf: float, threads: int, dim: int = 2, scheme: str = "weakly_compressible"
) -> dict:
    """smoothflow's ``dam_break`` (``dam_break_3d``) case with its defaults
    and ``scheme``; besides the timing, the pressure solve's iterations per
    step (incompressible) and the density error |rho / rho0 - 1| over the
    fluid: its mean and largest at the end, and the largest of the run."""
    import numba

    from smoothflow.cases import CASES
    from smoothflow.params import make

    numba.set_num_threads(threads)
    module, cls = CASES["dam_break" if dim == 2 else "dam_break_3d"]
    overrides = dict(
        a=1.0,
        column_ratio=COLUMN[1] / COLUMN[0],
        tank_length=TANK[0],
        tank_height=TANK[1],
        resolution=round(1.0 / dx),
        end_time=tf,
        output_interval=0.0,
        scheme=scheme,
    )
    if dim == 3:
        overrides["depth"] = DEPTH_3D
    sim = module.build(make(cls, overrides))
    sim.step()  # compilation (or cache load) and first neighbour build, outside the timing
    start = time.perf_counter()
    try:
        sim.run()
    except Exception as exc:
        raise RuntimeError(
            f"smoothflow {scheme} on {threads} thread(s) stopped at t = {sim.t:.4g} s: {exc}"
        ) from exc
    wall = time.perf_counter() - start
    n = sim.particles.n
    steps = sim.stats.steps - 1
    pa = sim.particles
    error = np.abs(pa.rho[pa.fluid] / sim.scheme.rho0 - 1.0)
    return dict(
        code="smoothflow" + (" ISPH" if scheme == "incompressible" else ""),
        threads=threads,
        fluid=int(sim.particles.fluid.sum()),
        particles=n,
        steps=steps,
        t_end=float(sim.t),
        wall_s=wall,
        psps=n * steps / wall,
        pressure_iters=sim.stats.ppe_iterations / sim.stats.steps
        if sim.stats.ppe_iterations
        else None,
        density_error_mean=float(error.mean()),
        density_error_max=float(error.max()),
        density_error_run_max=float(sim.stats.max_density_error),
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
        fluid = int(re.search(r"fluid:\s*(\d+)", done.stdout).group(1))
        wall = float(re.search(r"Run took:\s*([\d.]+)", done.stdout).group(1))
        t_end = re.search(r"Final time:\s*(\S+)", done.stdout)
        with open(out / "profile_info.csv") as f:
            steps = next(
                int(r["calls"]) for r in csv.DictReader(f) if r["function"] == "Integrator.stage1"
            )
    return dict(
        code="PySPH" + (" (OpenMP)" if openmp else " (serial)"),
        threads=threads if openmp else 1,
        fluid=fluid,
        particles=n,
        steps=steps,
        t_end=float(t_end.group(1)) if t_end else float("nan"),
        wall_s=wall,
        psps=n * steps / wall,
    )


def run_splishsplash(
    python: str, dx: float, tf: float, method: str, dim: int, threads: int = 1, preload: str = ""
) -> dict:
    """SPlisHSPlasH's ``method`` (WCSPH or DFSPH) on the dam break of
    :func:`splishsplash_scene`, headless, on ``threads`` OpenMP threads.

    The run time is the library's own "Time sum: SimStep" (the solver's
    step, neighbour search included, summed over every step; it leaves out
    the scene setup and boundary sampling); the steps are counted by a
    time-step callback, which also reads the particle counts and the
    physical time reached."""
    with tempfile.TemporaryDirectory() as tmp:
        box = Path(tmp) / "box.obj"
        box.write_text(UNIT_BOX_OBJ)
        scene = Path(tmp) / "dam_break.json"
        scene.write_text(json.dumps(splishsplash_scene(dx, tf, method, dim, str(box)), indent=1))
        driver = Path(tmp) / "splash_run.py"
        driver.write_text(SPLISH_DRIVER)
        args = [python, str(driver), str(scene), str(Path(tmp) / "out"), repr(float(tf))]
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        if preload:
            env["LD_PRELOAD"] = ":".join(p for p in (preload, env.get("LD_PRELOAD", "")) if p)
        done = subprocess.run(args, capture_output=True, text=True, env=env)
        found = re.search(r"^SPLISHSPLASH_RESULT (.*)$", done.stdout, re.M)
        sums = re.search(r"Time sum: SimStep:\s*([\d.eE+-]+) ms", done.stdout)
        if done.returncode != 0 or not found or not sums:
            hint = " (no libGLdispatch in LD_PRELOAD?)" if done.returncode == -11 else ""
            raise RuntimeError(
                f"SPlisHSPlasH failed{hint}, rc {done.returncode} ({' '.join(args)}):\n"
                f"{done.stdout[-1500:]}\n{done.stderr[-1500:]}"
            )
    seen = json.loads(found.group(1))
    wall = float(sums.group(1)) / 1e3
    steps = seen["steps"]
    n = seen["fluid"] + seen["boundary"]
    iters = re.search(r"Average number: DFSPH - iterations:\s*([\d.eE+-]+)", done.stdout)
    return dict(
        code=f"SPlisHSPlasH {method}",
        threads=threads,
        fluid=seen["fluid"],
        particles=n,
        steps=steps,
        t_end=seen["time"],
        wall_s=wall,
        psps=n * steps / wall,
        loop_wall_s=seen["t_last"] - seen["t_first"],  # steps 2 .. N by the callback's clock
        pressure_iters=float(iters.group(1)) if iters else None,
        nu=pysph_equivalent_nu(dx, dim),
        config=seen.get("config"),
    )


def print_table(rows: list, skipped: list) -> None:
    ref = rows[0]
    print(
        f"{'code':<20}{'threads':>8}{'fluid':>9}{'particles':>10}{'steps':>7}{'t end':>8}"
        f"{'run s':>9}{'M p-steps/s':>12}{'p-steps/s ratio':>16}{'time ratio':>11}"
        f"{'it/step':>8}{'rho err mean/max/run max':>26}"
    )
    for r in rows:
        it = r.get("pressure_iters")
        err = (
            f"{r['density_error_mean']:.1e}/{r['density_error_max']:.1e}"
            f"/{r['density_error_run_max']:.1e}"
            if "density_error_mean" in r
            else "-"
        )
        print(
            f"{r['code']:<20}{r['threads']:>8}{r['fluid']:>9}{r['particles']:>10}{r['steps']:>7}"
            f"{r['t_end']:>8.4f}{r['wall_s']:>9.2f}{r['psps'] / 1e6:>12.2f}"
            f"{r['psps'] / ref['psps']:>16.2f}{ref['wall_s'] / r['wall_s']:>11.2f}"
            f"{'-' if it is None else f'{it:.1f}':>8}{err:>26}"
        )
    for code, why in skipped:
        print(f"{code:<20}  skipped: {why}")
    print(
        f"ratios against {ref['code']}; time ratio = its run time / this run time. "
        f"Load after: {os.getloadavg()[0]:.2f}"
    )


def plot(rows: list, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5), dpi=120)
    lines = {}
    for r in rows:
        lines.setdefault((r["code"], r["threads"]), []).append((r["fluid"], r["wall_s"]))
    for (code, threads), pts in lines.items():
        pts.sort()
        ax.loglog(*zip(*pts), "o-", label=f"{code}, {threads} thread{'s' * (threads > 1)}")
    dims = sorted({r["dim"] for r in rows})
    tfs = sorted({r["tf"] for r in rows})
    ax.set_xlabel("fluid particles")
    ax.set_ylabel("time to solution [s] (solver loop)")
    ax.set_title(
        f"{'/'.join(map(str, dims))}D dam break to t = {'/'.join(map(str, tfs))} s, "
        f"{os.cpu_count()} cores"
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--dx",
        default="0.01",
        help="particle spacing [m], or a comma-separated list of them, one table each "
        "(default 0.01: 20k fluid in 2D, 2M in 3D)",
    )
    ap.add_argument("--tf", type=float, default=0.1, help="physical time [s]")
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2, help="2D or 3D dam break")
    ap.add_argument(
        "--threads",
        default="1,2",
        help="thread counts of smoothflow, SPlisHSPlasH and PySPH --openmp, comma-separated",
    )
    ap.add_argument(
        "--pysph-python", default=sys.executable, help="interpreter with pysph installed"
    )
    ap.add_argument(
        "--pysph-openmp", action="store_true", help="also run PySPH with --openmp at each count"
    )
    ap.add_argument(
        "--splishsplash-python",
        help="interpreter with pysplishsplash installed: runs its WCSPH and DFSPH "
        "at each thread count",
    )
    gl = find_gldispatch()
    ap.add_argument(
        "--splishsplash-preload",
        default=gl,
        help=f"library put in LD_PRELOAD for SPlisHSPlasH (default: {gl or 'none found'})",
    )
    ap.add_argument(
        "--scheme",
        default="weakly_compressible",
        help="smoothflow's schemes, comma-separated (weakly_compressible, incompressible)",
    )
    ap.add_argument("--no-pysph", action="store_true", help="leave PySPH out")
    ap.add_argument(
        "--splishsplash-methods",
        default=",".join(SPLISH_METHODS),
        help=f"SPlisHSPlasH's methods, comma-separated (default {','.join(SPLISH_METHODS)})",
    )
    ap.add_argument("--json", help="write every row (with dx, dim, tf and load) to this file")
    ap.add_argument("--plot", help="write a log-log plot of run time against fluid particles (PNG)")
    a = ap.parse_args(argv)
    threads = [int(t) for t in a.threads.split(",")]
    spacings = [float(d) for d in a.dx.split(",")]
    all_rows = []
    for dx in spacings:
        extra = ""
        if a.splishsplash_python:
            extra = f"; SPlisHSPlasH nu = {pysph_equivalent_nu(dx, a.dim):.3g} m^2/s"
        print(
            f"{a.dim}D dam break, dx = {dx}, t = 0 .. {a.tf} s, no output{extra}; "
            f"load (1 min) {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores"
        )
        runs, skipped = [], []
        if a.no_pysph:
            skipped.append(("PySPH", "--no-pysph"))
        elif a.dim == 2:
            runs.append(lambda: run_pysph(a.pysph_python, dx, a.tf, 1, False))
            if a.pysph_openmp:
                runs += [lambda t=t: run_pysph(a.pysph_python, dx, a.tf, t, True) for t in threads]
        else:
            skipped.append(("PySPH", "no 3D example of this geometry"))
        if a.splishsplash_python:
            runs += [
                lambda t=t, m=m: run_splishsplash(
                    a.splishsplash_python, dx, a.tf, m, a.dim, t, a.splishsplash_preload
                )
                for m in a.splishsplash_methods.split(",")
                for t in threads
            ]
        runs += [
            lambda t=t, sc=sc: run_smoothflow(dx, a.tf, t, a.dim, sc)
            for sc in a.scheme.split(",")
            for t in threads
        ]
        rows = []
        for run in runs:
            load = os.getloadavg()[0]
            try:
                r = run()
            except Exception as exc:  # a run that stopped (a blow-up): said, the others kept
                skipped.append(("a run", str(exc).splitlines()[0]))
                print(f"stopped: {exc}", file=sys.stderr)
                continue
            r.update(dx=dx, dim=a.dim, tf=a.tf, load=load)
            rows.append(r)
        print_table(rows, skipped)
        all_rows += rows
        if len(spacings) > 1:
            print()
    if a.json:
        Path(a.json).write_text(json.dumps(all_rows, indent=1) + "\n")
    if a.plot:
        plot(all_rows, a.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
