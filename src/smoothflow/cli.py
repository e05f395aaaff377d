"""Command line: ``smoothflow run|validate|bench|render|surface|list|info``."""

from __future__ import annotations

import argparse
import logging
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from . import checkpoint, parallel, scene
from .cases import CASES
from .cases.common import gravity
from .checkpoint import CheckpointError
from .guard import BlowUp
from .output import atomic
from .params import ConfigError, as_dict, help_table, make
from .preflight import output_problems, warnings, writable_folder

EXIT_CONFIG = 2
EXIT_BLOWUP = 3
EXIT_INTERRUPTED = 130


def _parse_sets(items: list[str]) -> tuple[dict, list[str]]:
    out, problems = {}, []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            problems.append(f"--set {item!r}: expected key=value")
            continue
        out[key.strip()] = value.strip()
    return out, problems


def _read_config(path: str) -> tuple[str | None, dict]:
    """A TOML file of flat ``key = value`` lines and an optional ``case``."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError([f"--config {path}: no such file"]) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError([f"--config {path}: not valid TOML ({exc})"]) from None
    case = data.pop("case", None)
    nested = [k for k, v in data.items() if isinstance(v, dict)]
    if nested:
        raise ConfigError(
            [
                f"--config {path}: tables are not used ({', '.join(nested)}); write flat key = value lines"
            ]
        )
    return case, data


def resolve(case: str | None, config: str | None, sets: list[str], base: dict | None = None):
    """Case name and validated parameters from ``base`` values, the config
    file and --set options (later ones win); raises ConfigError listing
    every problem."""
    values, problems = dict(base or {}), []
    file_case = None
    if config:
        file_case, more = _read_config(config)
        values.update(more)
    case = case or file_case or "dam_break"
    if case not in CASES:
        import difflib

        near = difflib.get_close_matches(case, CASES, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise ConfigError([f"case '{case}' is not known{hint}; cases: {', '.join(CASES)}"])
    more, bad = _parse_sets(sets)
    problems += bad
    values.update(more)
    try:
        params = make(CASES[case][1], values)
    except ConfigError as exc:
        problems += exc.problems
    if problems:
        raise ConfigError(problems)
    return case, params


def _threads_problem(threads: int | None) -> str | None:
    """What is wrong with ``--threads`` (None if unset or possible here)."""
    if threads is None:
        return None
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    if not 1 <= threads <= most:
        return f"--threads {threads}: allowed 1 to {most} (the threads numba can start here)"
    return None


def _bad_config(problems: list[str], say: bool = True) -> int:
    """Print the problems (unless ``say`` is false: a process other than
    the first of a run over several); exit code 2."""
    if say:
        print("smoothflow: bad configuration:", file=sys.stderr)
        for prob in problems:
            print(f"  - {prob}", file=sys.stderr)
    return EXIT_CONFIG


#: a scene file holds every value of its run; a --config beside it would be ignored
_SCENE_CONFIG = (
    "--config {config}: a scene run takes its values from the scene file; put them in its "
    "[numerics] or [material] table, or give them with --set KEY=VALUE"
)


def _from_checkpoint(args, sets: list[str], say=print):
    """Case, parameters, checkpoint content and run folder for --restart."""
    run_dir = Path(args.restart)
    path, groups, attrs, skipped = checkpoint.newest(run_dir / "checkpoints")
    for problem in skipped:
        say(f"smoothflow: skipping {problem}", file=sys.stderr)
    saved = tomllib.loads(attrs["config"])
    case = saved.pop("case")
    if args.case and args.case != case:
        raise ConfigError([f"--restart {run_dir}: the run is a {case} run, not {args.case}"])
    if case == "scene":
        if args.config:
            raise ConfigError([_SCENE_CONFIG.format(config=args.config)])
        params = scene.load(saved, sets)
    else:
        case, params = resolve(case, args.config, sets, base=saved)
    say(f"smoothflow: restarting from {path} (t = {attrs['t']:.6g} s, step {attrs['step']})")
    return case, params, (groups, attrs), run_dir


def cmd_run(args) -> int:
    if args.help_params:
        name = args.case or "dam_break"
        if name not in CASES:
            print(f"unknown case '{name}'; cases: {', '.join(CASES)}", file=sys.stderr)
            return EXIT_CONFIG
        module, cls = CASES[name]
        print(f"{name}: {module.SUMMARY}\n\nparameters (--set key=value):")
        print(help_table(cls))
        return 0
    if problem := _threads_problem(args.threads):
        return _bad_config([problem])
    comm = None
    if parallel.launched() > 1:  # under mpiexec: one box of the run per process
        try:
            comm = parallel.world()
        except ImportError as exc:
            return _bad_config([str(exc)])
    first = comm is None or comm.Get_rank() == 0
    say = print if first else (lambda *a, **k: None)
    sets = (
        (args.set or [])
        + ([f"on_blowup={args.on_blowup}"] if args.on_blowup else [])
        + ([f"retries={args.retries}"] if args.retries is not None else [])
    )
    saved = None
    try:
        if args.restart:
            case, params, saved, out = _from_checkpoint(args, sets, say)
        elif args.case and args.case.endswith(".toml"):
            if args.config:
                raise ConfigError([_SCENE_CONFIG.format(config=args.config)])
            case, params = "scene", scene.load(args.case, sets)
        else:
            case, params = resolve(args.case, args.config, sets)
        if not args.restart:
            label = Path(args.case).stem if case == "scene" else case
            out = (
                Path(args.out)
                if args.out
                else Path("runs") / f"{label}_{time.strftime('%Y%m%d-%H%M%S')}"
            )
            out = out if comm is None else comm.bcast(out)  # the first process's clock
    except (ConfigError, CheckpointError) as exc:
        return _bad_config(exc.problems if isinstance(exc, ConfigError) else [str(exc)], first)
    problem = writable_folder(out) if first else None
    if comm is not None:
        problem = comm.bcast(problem)
    if problem:
        return _bad_config([problem], first)
    if args.threads or comm is not None:
        import numba

        # over several processes the cores are shared out among them
        numba.set_num_threads(
            args.threads or max(1, numba.config.NUMBA_NUM_THREADS // comm.Get_size())
        )
    if case == "scene":  # the body force as resolved from up or gravity, written out
        config = tomli_w.dumps({"case": case, **params.data, "gravity": params.gravity.tolist()})
    else:
        config = (
            f"# gravity = {list(gravity(params))} m/s^2: the built-in cases have y up\n"
            + tomli_w.dumps({"case": case, **as_dict(params)})
        )
    if first:
        with atomic(out / "config.toml") as f:
            f.write(config)
    if comm is not None:  # a build clears the folder's unfinished files: not the config's
        comm.Barrier()
    try:
        sim = (
            scene.build(params, out=out)
            if case == "scene"
            else CASES[case][0].build(params, out=out)
        )
        sim.config = config
        if saved is not None:
            sim.restore(*saved)
        if comm is not None:
            parallel.distribute(sim, comm, balance=args.balance)
    except (
        ValueError,
        CheckpointError,
    ) as exc:  # values the case cannot build, or a checkpoint that does not fit
        return _bad_config([str(exc)], first)
    problems = output_problems(sim)
    if problems:
        return _bad_config(problems, first)
    for warning in warnings(sim) if first else ():
        print(f"smoothflow: warning: {warning}", file=sys.stderr)
    n, fluid = sim.particles.n, int(sim.particles.fluid.sum())
    if comm is not None:
        n, fluid = comm.allreduce(n), comm.allreduce(fluid)
    on = "" if comm is None else f" on {comm.Get_size()} processes"
    say(
        f"smoothflow: {sim.name if case == 'scene' else case}, {fluid} fluid + {n - fluid} "
        f"wall particles, to t = {sim.t_end:g} s, gravity [{', '.join(f'{c:g}' for c in sim.scheme.g)}] "
        f"m/s^2; writing to {out}{on}"
    )
    try:
        stats = sim.run(progress=not args.quiet)
    except BlowUp as exc:
        if first:
            print(f"smoothflow: the run went unstable.\n{exc}", file=sys.stderr)
            print(f"outputs written so far are in {out.resolve()}", file=sys.stderr)
        return EXIT_BLOWUP
    collisions = stats.collisions if comm is None else comm.allreduce(stats.collisions)
    for r in sim.rollbacks:
        dt = f", dt = {r['dt_fixed']:.3g} s" if r["dt_fixed"] else ""
        say(
            f"rollback: {r['check']} at t = {r['t']:.6g} s (step {r['step']}); went back to t = "
            f"{r['back_to']:.6g} s with cfl = {r['cfl']:.4g}{dt}"
        )
    if sim.interrupted:
        say(
            f"interrupted at t = {sim.t:.6g} s (step {sim.step_count}); a checkpoint and a snapshot of the state "
            f"reached are in {out.resolve()}\nresume with: smoothflow run --restart {out}"
        )
    say(
        f"done: {stats.session_steps} steps in {stats.wall_s:.1f} s ({stats.particle_steps_per_s(n) / 1e6:.2f} M "
        f"particle-steps/s), dt {stats.dt_min:.2e}..{stats.dt_max:.2e} s, "
        f"max |rho/rho0 - 1| = {stats.max_density_error:.2%}, wall collisions = {collisions}"
    )
    limits = ", ".join(f"{k} {v / stats.steps:.0%}" for k, v in sorted(stats.limit_counts.items()))
    if sim.scheme.incompressible:  # its solves instead of rates
        work = f"{stats.ppe_iterations / max(stats.steps, 1):.1f} pressure-solve iterations a step"
    else:
        work = f"{stats.rhs_evaluations} right-hand-side evaluations"
    say(f"time step limited by: {limits}; {work}")
    say(f"results: {out.resolve()}")
    return EXIT_INTERRUPTED if sim.interrupted else 0


def cmd_validate(args) -> int:
    from .validation import suite

    unknown = [c for c in args.cases if c not in suite.CASES]
    if unknown:
        print(
            f"smoothflow: unknown validation case(s) {', '.join(unknown)}; cases: {', '.join(suite.CASES)}",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    if problem := _threads_problem(args.threads):
        return _bad_config([problem])
    method, problems = _parse_sets(args.set or [])
    if problems:
        return _bad_config(problems)
    if args.threads:
        import numba

        numba.set_num_threads(args.threads)
    try:
        metrics = suite.run(args.cases or None, quick=args.quick, out=args.out, method=method)
    except ConfigError as exc:
        return _bad_config(exc.problems)
    except KeyboardInterrupt:
        print(f"interrupted; the report so far is in {Path(args.out).resolve()}", file=sys.stderr)
        return EXIT_INTERRUPTED
    failed = [m for m in metrics if m.status == "fail"]
    for m in metrics:
        tol = "reported" if m.passed is None else f"tol {m.tolerance:.3g}"
        print(
            f"{m.status.upper() if m.status == 'fail' else m.status:<8}  {m.case:<18} "
            f"{m.metric:<48} {m.value:.4g} ({tol}, {m.resolution})"
        )
    print(f"{suite.summary(metrics)}; report: {Path(args.out).resolve() / 'report.md'}")
    return 1 if failed else 0


def cmd_list(args) -> int:
    for name, (module, _) in CASES.items():
        print(f"{name:<16} {module.SUMMARY} [{module.EXPECTED_RUNTIME[name]}]")
    return 0


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "not installed"


def cmd_info(args) -> int:
    import numba

    from . import TBB_LIBRARY, __version__

    print(f"smoothflow {__version__}, numba {numba.__version__}, numpy {np.__version__}")
    import os

    from ._core.update import axpy

    one = np.ones(4)
    axpy(one, 1.0, one, np.ones(4, np.bool_))  # start the thread pool, so the layer is known
    print(
        f"threads: {numba.get_num_threads()}, threading layer {numba.threading_layer()!r}, "
        f"GOMP_SPINCOUNT={os.environ.get('GOMP_SPINCOUNT')}, OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}"
    )
    if TBB_LIBRARY:
        print(f"TBB library: {TBB_LIBRARY}")
    print(f"compilation cache: {numba.config.CACHE_DIR or '(beside the sources, numba default)'}")
    import h5py

    print(
        f"python {sys.version.split()[0]}, h5py {h5py.__version__}, matplotlib {_version('matplotlib')}, "
        f"pyevtk {_version('pyevtk')}, scipy {_version('scipy')}"
    )
    return 0


def cmd_bench(args) -> int:
    from .bench import run

    if problem := _threads_problem(args.threads):
        return _bad_config([problem])
    if args.steps is not None and args.steps < 1:
        return _bad_config([f"--steps {args.steps}: must be at least 1"])
    if args.processes < 1:
        return _bad_config([f"--processes {args.processes}: must be at least 1"])
    overrides, problems = _parse_sets(args.set or [])
    if problems:
        return _bad_config(problems)
    from .bench import WORKLOADS
    from .cases import CASES

    for case in sorted({c for c, _, _ in WORKLOADS.values()}):  # every problem before any run
        try:
            make(CASES[case][1], overrides)
        except ConfigError as exc:
            return _bad_config(exc.problems)
    run(
        sizes=args.size or ("S", "M"),
        dims=args.dim or (2, 3),
        threads=args.threads,
        steps=args.steps,
        json_path=args.json,
        start_up=not args.no_start_up,
        processes=args.processes,
        balance=args.balance,
        overrides=overrides,
    )
    return 0


def cmd_render(args) -> int:
    from . import render

    problems = render.problems(args.run_dir, args.field, args.format, args.fps, args.surface)
    view = {}
    for key in ("camera", "focus", "size"):
        text, n = getattr(args, key), 2 if key == "size" else 3
        try:
            value = [float(v) for v in text.split(",")] if text else None
            if value is not None and (len(value) != n or not all(np.isfinite(value))):
                raise ValueError
        except ValueError:
            problems.append(f"--{key} {text!r}: expected {n} numbers separated by commas")
            continue
        view[key] = value
    if view.get("size") and min(view["size"]) < 16:
        problems.append(f"--size {args.size}: width and height must be at least 16 pixels")
    if problems:
        for prob in problems:
            print(f"smoothflow render: {prob}", file=sys.stderr)
        return EXIT_CONFIG
    path = render.render(
        args.run_dir,
        args.field,
        args.format,
        args.fps,
        args.out,
        surface=args.surface,
        position=view.get("camera"),
        focus=view.get("focus"),
        size=tuple(int(v) for v in view.get("size") or (960, 540)),
    )
    print(f"wrote {path}")
    return 0


def cmd_surface(args) -> int:
    from . import surface

    try:
        surface.surface(args.run_dir, args.every)
    except (ValueError, ImportError) as exc:
        print(f"smoothflow surface: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    return 0


def main(argv=None) -> int:
    from . import __version__

    parser = argparse.ArgumentParser(prog="smoothflow", description="SPH fluid simulator")
    parser.add_argument("--version", action="version", version=f"smoothflow {__version__}")
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run a case", add_help=False)
    run.add_argument(
        "case",
        nargs="?",
        help="case name (default dam_break; see 'smoothflow list') or a scene file SCENE.toml",
    )
    run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter")
    run.add_argument("--config", metavar="FILE.toml", help="parameters from a TOML file")
    run.add_argument("--out", metavar="DIR", help="run folder (default runs/CASE_TIMESTAMP)")
    run.add_argument("--threads", type=int, help="number of threads")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--restart",
        metavar="RUN_DIR",
        help="continue the run in RUN_DIR from its newest checkpoint "
        "(--set may change values, e.g. a later end_time)",
    )
    run.add_argument(
        "--on-blowup",
        choices=("stop", "rollback"),
        help="when a blow-up check fails: stop (exit "
        "code 3, the default) or go back to the last checkpoint with half the cfl",
    )
    run.add_argument("--retries", type=int, help="rollbacks allowed before giving up (default 3)")
    run.add_argument(
        "--balance",
        choices=parallel.BALANCES,
        default=parallel.BALANCES[0],
        help="under mpiexec: weigh each particle by its counted work (counted, the default: "
        "the same cuts, so the same round-off, in every run) or by that scaled by its "
        "process's measured time per step (timed)",
    )
    run.add_argument(
        "-h",
        "--help",
        dest="help_params",
        action="store_true",
        help="list the case's parameters with units and defaults",
    )
    val = sub.add_parser("validate", help="run the validation cases against their references")
    val.add_argument("cases", nargs="*", help="validation cases (default: all)")
    val.add_argument(
        "--quick", action="store_true", help="coarse resolutions, a few minutes in total"
    )
    val.add_argument(
        "--out", default="validation", metavar="DIR", help="report folder (default ./validation)"
    )
    val.add_argument("--threads", type=int, help="number of threads")
    val.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="judge another method: change a method or guard key in every case (e.g. tension=bulk)",
    )
    bench = sub.add_parser("bench", help="time the standard dam-break workloads stage by stage")
    bench.add_argument(
        "--size",
        action="append",
        choices=("S", "M", "L"),
        help="S ~12k, M ~100k, L ~1M particles; repeat for several (default S and M)",
    )
    bench.add_argument(
        "--dim",
        action="append",
        type=int,
        choices=(2, 3),
        help="2 or 3; repeat for both (default both)",
    )
    bench.add_argument("--threads", type=int, help="number of threads (default: all cores)")
    bench.add_argument(
        "--steps", type=int, help="timed steps per workload (default: 2e7 particle-steps)"
    )
    bench.add_argument("--json", metavar="FILE", help="also write the results as a JSON list")
    bench.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="change a parameter of every workload (e.g. scheme=incompressible)",
    )
    bench.add_argument(
        "--processes",
        type=int,
        default=1,
        help="run each workload over this many MPI processes (mpiexec; one thread each "
        "unless --threads)",
    )
    bench.add_argument(
        "--no-start-up",
        action="store_true",
        help="skip the cold and warm start-up timings (a compilation from an empty cache)",
    )
    bench.add_argument(
        "--balance",
        choices=parallel.BALANCES,
        default=parallel.BALANCES[0],
        help="with --processes: how the cuts weigh the particles (as for run)",
    )
    rend = sub.add_parser("render", help="movie or pictures of a run's snapshots")
    rend.add_argument("run_dir", metavar="RUN_DIR", help="run folder written by 'smoothflow run'")
    rend.add_argument(
        "--field",
        default="speed",
        help="speed (default), pressure, density, vorticity, temperature or level",
    )
    rend.add_argument(
        "--format",
        default="mp4",
        help="mp4 (default; a GIF if ffmpeg is missing), gif, or png "
        "(one picture per snapshot in a folder)",
    )
    rend.add_argument(
        "--fps", type=int, default=10, help="frames per second of a movie (default 10)"
    )
    rend.add_argument(
        "--out",
        metavar="FILE",
        help="output file, a folder for png (default RUN_DIR/render/FIELD.mp4, .gif or FIELD/)",
    )
    rend.add_argument(
        "--surface",
        action="store_true",
        help="3D: render the free-surface meshes (made by 'smoothflow surface' where missing)",
    )
    rend.add_argument("--camera", metavar="X,Y,Z", help="--surface: the camera's position [m]")
    rend.add_argument(
        "--focus", metavar="X,Y,Z", help="--surface: the point it looks at (default: the middle)"
    )
    rend.add_argument(
        "--size", metavar="W,H", help="--surface: frame width and height in pixels (960,540)"
    )
    surf = sub.add_parser(
        "surface", help="free-surface meshes of a run's snapshots (.ply, .vtp, .pvd)"
    )
    surf.add_argument("run_dir", metavar="RUN_DIR", help="run folder written by 'smoothflow run'")
    surf.add_argument("--every", type=int, default=1, help="every N-th snapshot (default 1)")
    sub.add_parser("list", help="list the cases")
    sub.add_parser("info", help="versions and threading")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="smoothflow: %(message)s")
    if args.command == "run":
        return cmd_run(args)
    if args.command == "list":
        return cmd_list(args)
    if args.command == "validate":
        return cmd_validate(args)
    if args.command == "info":
        return cmd_info(args)
    if args.command == "bench":
        return cmd_bench(args)
    if args.command == "render":
        return cmd_render(args)
    if args.command == "surface":
        return cmd_surface(args)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
