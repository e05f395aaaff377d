"""``smoothflow bench``: standard workloads, timed stage by stage.

Each workload is the dam break (2D or 3D) at a size class, run for a fixed
number of steps from rest with output off, in its own process, so that its
peak memory and its start-up time are its own. Reported per workload:
particles, steps, wall time, particle-steps per second, neighbour pairs
per second (directed pairs of the neighbour list, counted once per step),
milliseconds per step by stage, neighbour-list builds per step, peak
resident memory and bytes per particle, threads and the numba threading
layer. Once per run: the cold start (empty compilation cache) and the warm
start (cached), both from process start to the end of the first step.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

#: (dim, size) -> (case, resolution a/dx, approximate particle count)
WORKLOADS = {
    (2, "S"): ("dam_break", 70, "12k"),
    (2, "M"): ("dam_break", 220, "103k"),
    (2, "L"): ("dam_break", 700, "1.0M"),
    (3, "S"): ("dam_break_3d", 12, "16k"),
    (3, "M"): ("dam_break_3d", 28, "105k"),
    (3, "L"): ("dam_break_3d", 68, "0.98M"),
}
#: particle-steps per timed workload (steps = this / particles, at least 10)
WORK = 2.0e7
#: untimed steps first (first calls, first neighbour build)
WARMUP = 3
STAGES = (
    "neighbours",
    "eos_walls",
    "velocity_gradient",
    "momentum",
    "pressure_solve",
    "continuity",
    "boundaries",
    "shifting",
    "diagnose",
    "reorder",
)


def _rss_bytes() -> int:
    """Peak resident set size of this process so far (Linux: KiB units)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def measure(
    case: str,
    resolution: int,
    steps: int | None,
    threads: int | None,
    t_spawn: float,
    balance: str = "counted",
    overrides: dict | None = None,
) -> dict:
    """Build the workload (its case's parameters changed by ``overrides``:
    ``bench --set``), time ``steps`` steps after :data:`WARMUP`; the dict
    described in the module docstring."""
    import numba

    from .cases import CASES
    from .parallel import distribute, launched, world
    from .params import make

    if threads:
        numba.set_num_threads(threads)
    module, cls = CASES[case]
    keys = dict(output_interval=0.0, end_time=1e9, **(overrides or {}))
    tiny = module.build(make(cls, dict(keys, resolution=6)))
    tiny.step()  # loads the compiled code, so the memory baseline holds it
    base_rss = _rss_bytes()
    sim = module.build(make(cls, dict(keys, resolution=resolution)))
    pa = sim.particles
    n, fluid = pa.n, int(pa.fluid.sum())
    comm = world() if launched() > 1 else None
    if comm is not None:  # over several processes (bench --processes)
        distribute(sim, comm, balance=balance)
    sim.step()
    first_step_s = time.time() - t_spawn
    for _ in range(WARMUP - 1):
        sim.step()
    steps = steps or max(10, int(WORK / n))
    sim.clock.reset()
    builds0, pairs, sweeps0 = sim.model.neighbours.builds, 0, sim.stats.ppe_iterations
    start = time.perf_counter()
    images = 0
    for _ in range(steps):
        sim.step()
        pairs += sim.model.neighbours.nbr_j.size
        images += sim.model.neighbours.halo.n_images
    wall = time.perf_counter() - start
    ms = {k: 1e3 * v / steps for k, v in sim.clock.seconds.items()}
    per_step = ms.pop("step")
    stages = {k: round(ms.get(k, 0.0), 4) for k in STAGES}
    stages["integration_and_python"] = round(per_step - sum(stages.values()), 4)
    peak = _rss_bytes()
    extra = {}
    if comm is not None:  # the slowest process's wall time, all processes' pairs
        wall, pairs = comm.allreduce(wall, op=_mpi_max()), comm.allreduce(pairs)
        extra = dict(
            processes=comm.Get_size(),
            # exchanges of image rows and particles between processes, inside the stages
            halo_ms_per_step=round(ms.get("halo", 0.0), 4),
            migrate_ms_per_step=round(ms.get("migrate", 0.0), 4),
            # reductions (time step, extremes, guard, list validity), waits included
            reduce_ms_per_step=round(ms.get("reduce", 0.0), 4),
            rebalances=sim.model.parallel.rebalances,
            balance=balance,
            images_per_process=round(comm.allreduce(images) / steps / comm.Get_size()),
            migrations_per_step=sim.model.parallel.migrations / steps,
        )
        if comm.Get_rank() != 0:
            return {}
    return dict(
        case=case,
        dim=pa.dim,
        resolution=resolution,
        particles=n,
        fluid=fluid,
        steps=steps,
        wall_s=wall,
        particle_steps_per_s=n * steps / wall,
        pairs_per_s=pairs / wall,
        pairs_per_particle=pairs / steps / n,
        ms_per_step=round(per_step, 4),
        stages_ms=stages,
        builds_per_step=(sim.model.neighbours.builds - builds0) / steps,
        # the incompressible scheme's BiCGSTAB iterations (0 otherwise)
        pressure_iterations_per_step=(sim.stats.ppe_iterations - sweeps0) / steps,
        scheme=sim.scheme.method,
        simulated_s=sim.t,
        peak_rss_mb=round(peak / 2**20, 1),
        bytes_per_particle=round((peak - base_rss) / n),
        threads=numba.get_num_threads(),
        threading_layer=numba.threading_layer(),
        first_step_after_spawn_s=round(first_step_s, 2),
        **extra,
    )


def _mpi_max():
    from mpi4py import MPI

    return MPI.MAX


def _spawn(
    case: str,
    resolution: int,
    steps,
    threads,
    env=None,
    processes=1,
    balance="counted",
    overrides: dict | None = None,
) -> dict:
    """:func:`measure` in a fresh interpreter (``processes`` > 1: under
    mpiexec, each with ``threads`` or one thread); its JSON line back."""
    launch = []
    if processes > 1:
        import shutil

        mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable))
        if mpiexec is None:
            raise RuntimeError("--processes needs mpiexec: pip install 'smoothflow[mpi]'")
        launch = [mpiexec, "-n", str(processes)]
        threads = threads or 1
    args = [
        *launch,
        sys.executable,
        "-m",
        "smoothflow.bench",
        case,
        str(resolution),
        str(steps or 0),
        str(threads or 0),
        repr(time.time()),
        balance,
        json.dumps(overrides or {}),
    ]
    done = subprocess.run(args, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise RuntimeError(
            f"benchmark worker {case} a/dx={resolution} failed:\n{done.stderr[-2000:]}"
        )
    return json.loads(done.stdout.strip().splitlines()[-1])


def start_times(threads=None) -> dict:
    """Cold start (empty numba cache) and warm start (cached), seconds from
    process start to the end of the first step of the small 2D workload."""
    case, res, _ = WORKLOADS[(2, "S")]
    _spawn(case, res, 1, threads)  # make sure the real cache is filled
    warm = _spawn(case, res, 1, threads)["first_step_after_spawn_s"]
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = _spawn(case, res, 1, threads, env=env)["first_step_after_spawn_s"]
    return dict(cold_start_s=cold, warm_start_s=warm)


def run(
    sizes=("S", "M"),
    dims=(2, 3),
    threads=None,
    steps=None,
    json_path=None,
    start_up=True,
    echo=print,
    processes=1,
    balance="counted",
    overrides: dict | None = None,
) -> list[dict]:
    """Every requested workload (and, with ``start_up``, the start-up
    times: a compilation from an empty cache, some 40 s), their cases'
    parameters changed by ``overrides`` (``--set``); prints a table."""
    rows, starts = [], {}
    if start_up:
        starts = start_times(threads)
        echo(
            f"start-up: cold {starts['cold_start_s']:.1f} s (empty compilation cache), "
            f"warm {starts['warm_start_s']:.1f} s, process start to end of first step"
        )
    if overrides:
        echo("parameters: " + ", ".join(f"{k} = {v}" for k, v in overrides.items()))
    echo(
        f"machine load (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}, cores {os.cpu_count()}"
    )
    header = (
        f"{'workload':<14}{'particles':>10}{'steps':>7}{'wall s':>8}{'M p-steps/s':>12}"
        f"{'M pairs/s':>10}{'ms/step':>9}{'builds/step':>12}{'MB peak':>9}{'B/particle':>11}{'threads':>8}"
    )
    echo(header)
    for dim in dims:
        for size in sizes:
            case, res, _ = WORKLOADS[(dim, size)]
            r = _spawn(
                case, res, steps, threads, processes=processes, balance=balance, overrides=overrides
            )
            r.update(starts, workload=f"{dim}D {size}", load_avg=os.getloadavg()[0])
            rows.append(r)
            echo(
                f"{r['workload']:<14}{r['particles']:>10}{r['steps']:>7}{r['wall_s']:>8.1f}"
                f"{r['particle_steps_per_s'] / 1e6:>12.2f}{r['pairs_per_s'] / 1e6:>10.0f}{r['ms_per_step']:>9.2f}"
                f"{r['builds_per_step']:>12.2f}{r['peak_rss_mb']:>9.0f}{r['bytes_per_particle']:>11}"
                f"{r['threads']:>4} {r['threading_layer']}"
            )
            if r["pressure_iterations_per_step"]:
                echo(f"    pressure solve: {r['pressure_iterations_per_step']:.1f} iterations/step")
            echo(
                "    ms/step by stage: "
                + ", ".join(f"{k} {v:.2f}" for k, v in r["stages_ms"].items())
            )
            if processes > 1:
                echo(
                    f"    {processes} processes: exchanges {r['halo_ms_per_step']:.2f} ms/step "
                    f"(within the stages), reductions {r['reduce_ms_per_step']:.2f} ms/step, "
                    f"migration {r['migrate_ms_per_step']:.2f} ms/step, {r['rebalances']} rebalances, "
                    f"{r['images_per_process']} image rows per process, "
                    f"{r['migrations_per_step']:.2f} migrations per step"
                )
    if any(r["dim"] == 3 for r in rows):
        big = max((r for r in rows if r["dim"] == 3), key=lambda r: r["particles"])
        per = big["bytes_per_particle"]
        echo(
            f"memory estimate, 10M particles in 3D: {per * 1e7 / 2**30:.1f} GiB ({per} B/particle, "
            f"measured at {big['particles']} particles)"
        )
    if json_path:
        with open(json_path, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":  # the worker: case resolution steps threads t_spawn balance overrides
    case, res, steps, threads, t_spawn, balance, overrides = sys.argv[1:8]
    out = measure(
        case,
        int(res),
        int(steps) or None,
        int(threads) or None,
        float(t_spawn),
        balance,
        json.loads(overrides),
    )
    if out:  # over several processes only the first reports
        print(json.dumps(out))
