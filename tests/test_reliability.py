"""Reliability: pre-run checks, the blow-up guard, checkpoints and restarts,
interruption and kills (tier 3: real runs, output read back)."""

import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import h5py
import meshio
import numpy as np
import pytest
from restart import assert_same_particles, run_and_restart, steps

from smoothflow import checkpoint, preflight
from smoothflow.cases import CASES
from smoothflow.checkpoint import CheckpointError
from smoothflow.cli import main
from smoothflow.guard import BlowUp
from smoothflow.output import read_h5
from smoothflow.params import make
from smoothflow.timestep import CFL

#: a dam break small enough to run in a few seconds and long enough to interrupt
SMALL = ["--set", "resolution=20", "--set", "end_time=0.6", "--set", "checkpoint_steps=50"]
#: fixed dt 18x the acoustic limit 0.3 h / c0 of the resolution-8 dam break
UNSTABLE = [
    "--set",
    "resolution=8",
    "--set",
    "dt=0.01",
    "--set",
    "end_time=0.5",
    "--set",
    "output_interval=0.1",
]


def _build(name, out=None, **kw):
    module, cls = CASES[name]
    return module.build(make(cls, kw), out=out)


def _cli(*args, out=None):
    return [sys.executable, "-m", "smoothflow.cli", "run", "dam_break", "--quiet", *args] + (
        ["--out", str(out)] if out else []
    )


def _snapshots(run: Path) -> list[tuple[dict, dict]]:
    return [read_h5(p) for p in sorted((run / "h5").glob("snap_*.h5"))]


def _same_results(a: Path, b: Path) -> None:
    """Every snapshot, the front samples and the series index equal bit for bit."""
    sa, sb = _snapshots(a), _snapshots(b)
    assert len(sa) == len(sb) > 2
    for (fa, aa), (fb, ab) in zip(sa, sb):
        assert aa["step"] == ab["step"] and aa["t"] == ab["t"]
        for k in fa:
            assert np.array_equal(fa[k], fb[k]), (k, aa["step"])
    assert (a / "front.csv").read_text() == (b / "front.csv").read_text()
    assert (a / "particles.pvd").read_text() == (b / "particles.pvd").read_text()


# ---------------------------------------------------------------- bad input
def test_unwritable_output_folder_is_refused_before_compute(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["run", "dam_break", "--quiet", "--out", str(blocker / "run")])
    err = capsys.readouterr().err
    assert code == 2 and f"--out {blocker / 'run'}: cannot write there" in err


def test_not_enough_disk_is_refused_before_compute(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(preflight.shutil, "disk_usage", lambda path: SimpleNamespace(free=1000))
    code = main(
        ["run", "dam_break", "--quiet", "--out", str(tmp_path / "r"), "--set", "resolution=8"]
    )
    err = capsys.readouterr().err
    assert code == 2 and "GB is free" in err and "output_interval" in err
    assert not (tmp_path / "r" / "h5" / "snap_00000.h5").exists()


def test_output_estimate_matches_what_a_run_writes(tmp_path):
    sim = _build("dam_break", out=tmp_path, resolution=10, end_time=0.1, output_interval=0.05)
    snapshot, ckpt, _ = preflight.output_bytes(sim)
    sim.run()
    vtu = sorted((tmp_path / "vtk").glob("*.vtu"))[-1].stat().st_size
    h5 = sorted((tmp_path / "h5").glob("*.h5"))[-1].stat().st_size
    written = sorted((tmp_path / "checkpoints").glob("*.h5"))[-1].stat().st_size
    # the estimate counts raw array bytes; file headers add a few kB at this size
    assert 0.5 < (vtu + h5) / snapshot < 2.0 and 0.5 < written / ckpt < 3.0


@pytest.mark.parametrize(
    "sets, expected",
    [
        ({"c0": 2.0}, "estimated Mach number 3.13 > 0.1"),
        (
            {"h_factor": 2.0},
            "h / dx = 2 is outside 0.9..1.3, the usual range of the quintic kernel",
        ),
        ({"resolution": 6}, "only 6 particles across the fluid along axis 0"),
        ({"dt": 0.01}, "fixed dt = 0.01 s is above the acoustic stability limit"),
    ],
)
def test_physical_sanity_warnings_name_the_numbers(sets, expected):
    sim = _build("dam_break", **{"resolution": 20, **sets})
    assert any(expected in w for w in preflight.warnings(sim)), preflight.warnings(sim)


def test_default_cases_raise_no_warning():
    for name in ("dam_break", "hydrostatic", "cavity", "taylor_green", "channel"):
        assert preflight.warnings(_build(name)) == [], name


def test_fluid_overlapping_a_wall_is_reported():
    sim = _build("hydrostatic", resolution=10)
    pa = sim.particles
    fluid = np.flatnonzero(pa.fluid)
    pa.x[fluid[0]] = pa.x[~pa.fluid][0] + 0.01 * 0.1  # onto a wall particle
    found = preflight.warnings(sim)
    assert any(
        "fluid particles lie closer than dx/2" in w and str(pa.id[fluid[0]]) in w for w in found
    ), found
    assert any("start beyond a wall plane" in w for w in found), found


# ------------------------------------------------------------- checkpoints
def test_checkpoint_round_trip_and_corruption(tmp_path):
    groups = {"a": {"x": np.arange(10.0), "k": np.arange(3, dtype=np.int8)}}
    path = checkpoint.write(tmp_path / "step_000000001.h5", groups, {"t": 0.5})
    back, attrs = checkpoint.read(path)
    assert attrs == {"t": 0.5} and np.array_equal(back["a"]["x"], groups["a"]["x"])
    # one flipped value: the checksum catches it
    with h5py.File(path, "r+") as f:
        f["a"]["x"][3] = 7.5
    with pytest.raises(CheckpointError, match="checksum mismatch"):
        checkpoint.read(path)
    # truncated file
    good = checkpoint.write(tmp_path / "step_000000002.h5", groups, {"t": 0.5})
    data = good.read_bytes()
    good.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="unreadable checkpoint"):
        checkpoint.read(good)
    # a snapshot is not a checkpoint
    with h5py.File(tmp_path / "snap.h5", "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(CheckpointError, match="not a smoothflow checkpoint"):
        checkpoint.read(tmp_path / "snap.h5")


def test_restart_with_only_a_broken_checkpoint_is_a_clear_error(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "dam_break",
                "--quiet",
                "--out",
                str(tmp_path),
                "--set",
                "resolution=8",
                "--set",
                "end_time=0.02",
            ]
        )
        == 0
    )
    for p in (tmp_path / "checkpoints").glob("*.h5"):
        p.write_bytes(p.read_bytes()[:1000])
    assert main(["run", "--restart", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "no readable checkpoint" in err and "truncated or corrupted" in err


def test_restart_skips_a_truncated_newest_checkpoint(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "dam_break",
                "--quiet",
                "--out",
                str(tmp_path),
                "--set",
                "resolution=8",
                "--set",
                "end_time=0.05",
                "--set",
                "checkpoint_steps=20",
            ]
        )
        == 0
    )
    newest = sorted((tmp_path / "checkpoints").glob("*.h5"))[-1]
    newest.write_bytes(newest.read_bytes()[:2000])
    assert main(["run", "--restart", str(tmp_path), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert f"skipping {newest}" in captured.err and "restarting from" in captured.out


def test_same_configuration_gives_bit_identical_results(tmp_path):
    runs = []
    for k in range(2):
        sim = _build("dam_break", out=tmp_path / str(k), resolution=16, end_time=0.3)
        sim.run()
        runs.append(tmp_path / str(k))
    _same_results(*runs)


@pytest.mark.parametrize(
    "case, kw",
    [("taylor_green", {}), ("dam_break", {"tension": "bulk", "reorder_every": 10})],
)
def test_stop_and_restart_is_bit_identical_in_process(tmp_path, case, kw):
    """A run that stopped (in memory, at any step) and went on from its
    state ends exactly where an uninterrupted run does (also with the
    kernel sums of ``tension = bulk``, across cell reorders)."""
    ref, again = run_and_restart(
        lambda: _build(case, resolution=16, end_time=0.2, **kw), lambda sim: steps(sim, 37)
    )
    assert again.step_count == ref.step_count
    assert_same_particles(ref, again)


def test_interrupt_then_restart_is_bit_identical(tmp_path):
    """SIGINT / SIGTERM mid-run: exit 130 after a checkpoint, with how to
    resume; ``--restart`` then ends with every output equal to an
    uninterrupted run's (one reference run for both signals)."""
    ref = tmp_path / "ref"
    # numba's freshly compiled parallel fastmath code and the same code loaded
    # from its cache differ in the last bits (measured: the density rate, 1e-16
    # relative): a short run first puts every kernel these runs call in the cache
    warm = [a if a != "end_time=0.6" else "end_time=0.005" for a in SMALL]
    subprocess.run(_cli(*warm, out=tmp_path / "warm"), check=True, capture_output=True)
    subprocess.run(_cli(*SMALL, out=ref), check=True, capture_output=True)
    for sig in (signal.SIGINT, signal.SIGTERM):
        cut = tmp_path / f"cut_{sig.name}"
        proc = subprocess.Popen(
            _cli(*SMALL, out=cut), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        _wait_for(lambda: len(list((cut / "checkpoints").glob("step_*.h5"))) >= 2, proc)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 130, (sig.name, err)
        assert f"resume with: smoothflow run --restart {cut}" in out
        stopped = read_h5(sorted((cut / "h5").glob("snap_*.h5"))[-1])[1]["t"]
        assert stopped < 0.6
        done = subprocess.run(_cli("--restart", str(cut)), capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        assert "restarting from" in done.stdout
        _same_results(ref, cut)


def _wait_for(condition, proc, timeout=120.0):
    end = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, "the run ended before the condition was met"
        assert time.monotonic() < end
        time.sleep(0.02)


def test_sigkill_at_any_moment_leaves_only_complete_files(tmp_path):
    """Kill -9 a run that writes a snapshot every few steps and a checkpoint
    every 10 steps, at random moments, until a kill has landed in the middle
    of a write (a temporary file is left): every file under its final name
    is complete, the .pvd names only such files, and the run restarts."""
    run = tmp_path / "run"
    args = [
        "--set",
        "resolution=16",
        "--set",
        "end_time=0.3",
        "--set",
        "output_interval=0.002",
        "--set",
        "checkpoint_steps=10",
    ]
    rng = np.random.default_rng(1)
    mid_write = 0
    for k in range(16):
        proc = subprocess.Popen(
            _cli(*args, out=run) if k == 0 else _cli("--restart", str(run), *args),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        before = len(_complete(run, "vtk/*.vtu"))
        _wait_for(lambda: len(_complete(run, "vtk/*.vtu")) > before + 2, proc)
        time.sleep(rng.uniform(0.0, 0.3))
        proc.kill()
        proc.wait()
        mid_write += bool(list(run.rglob(".*.tmp*")))
        _check_complete(run)
        if mid_write and k >= 3:
            break
    assert mid_write, "no kill landed during a write"
    done = subprocess.run(_cli("--restart", str(run), *args), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    _check_complete(run)
    assert not list(run.rglob(".*.tmp*"))  # the restart removed what the kills left half written


def _complete(run: Path, pattern: str) -> list[Path]:
    """Files under their final names (a killed run may leave hidden
    temporary ones, which no index names)."""
    return [p for p in run.glob(pattern) if not p.name.startswith(".")] if run.exists() else []


def _check_complete(run: Path) -> None:
    names = [d.get("file") for d in ET.parse(run / "particles.pvd").getroot().iter("DataSet")]
    assert names
    for name in names:
        assert not Path(name).name.startswith(".")
        assert meshio.read(run / name).points.shape[0] > 0
    for vtu in _complete(run, "vtk/*.vtu"):
        assert meshio.read(vtu).points.shape[0] > 0
    for h5 in _complete(run, "h5/*.h5"):
        read_h5(h5)
    for ckpt in _complete(run, "checkpoints/step_*.h5"):
        checkpoint.read(ckpt)
    assert (run / "front.csv").read_text().count("\n") >= 1
    assert "case" in (run / "config.toml").read_text()


# ---------------------------------------------------------------- the guard
def test_unstable_run_stops_with_the_diagnosis_and_keeps_the_last_good_state(tmp_path, capsys):
    code = main(["run", "dam_break", "--quiet", "--out", str(tmp_path), *UNSTABLE])
    err = capsys.readouterr().err
    assert code == 3
    assert "density: |rho/rho0 - 1| =" in err and "limited by 'fixed'" in err
    assert (
        "first suspect: the fixed dt = 0.01 s" in err
        and "particle id" in err
        and "neighbours" in err
    )
    good = sorted((tmp_path / "blowup").glob("last_good_step*.h5"))
    assert good and (tmp_path / "blowup" / "diagnosis_step2.txt").exists()
    fields, attrs = read_h5(good[0])
    assert np.abs(fields["rho"] / 1000.0 - 1.0).max() < 0.1  # it passed the checks
    groups, cattrs = checkpoint.newest(tmp_path / "checkpoints")[1:3]
    assert cattrs["step"] == attrs["step"]


def test_rollback_halves_the_step_until_the_run_is_stable(tmp_path, capsys):
    code = main(
        [
            "run",
            "dam_break",
            "--quiet",
            "--out",
            str(tmp_path),
            *UNSTABLE,
            "--on-blowup",
            "rollback",
            "--retries",
            "6",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    tries = [line for line in out.splitlines() if line.startswith("rollback:")]
    assert len(tries) >= 1 and "dt = 0.005 s" in tries[0]
    assert read_h5(sorted((tmp_path / "h5").glob("snap_*.h5"))[-1])[1]["t"] == pytest.approx(0.5)


def test_rollback_gives_up_and_reports_every_attempt(tmp_path, capsys):
    code = main(
        [
            "run",
            "dam_break",
            "--quiet",
            "--out",
            str(tmp_path),
            *UNSTABLE,
            "--on-blowup",
            "rollback",
            "--retries",
            "1",
        ]
    )
    err = capsys.readouterr().err
    assert code == 3 and "gave up after 1 rollbacks" in err and f"cfl {CFL / 2:.4g}" in err


def test_injected_nan_is_caught_with_the_particle_named():
    sim = _build("hydrostatic", resolution=10, end_time=0.2)
    victim = int(sim.particles.id[sim.particles.fluid][17])

    def inject(s):
        if s.t > 0.05:
            s.particles.v[s.particles.id == victim] = np.nan

    sim.add_callback(inject, 0.01)
    with pytest.raises(BlowUp) as exc:
        sim.run()
    assert exc.value.check == "non-finite" and victim in exc.value.ids
    assert f"particle id {victim}" in str(exc.value)


def test_energy_jump_and_dt_floor_checks():
    sim = _build("hydrostatic", resolution=10, end_time=0.2)
    sim.step()
    sim.particles.v[sim.particles.fluid] += 10.0  # far more energy than one step can give
    with pytest.raises(BlowUp) as exc:
        sim.step()
    assert exc.value.check == "energy jump"
    sim = _build("hydrostatic", resolution=10, end_time=0.2)
    sim.step()
    i = np.flatnonzero(sim.particles.fluid)[3]
    sim.model.work.dv_dt[i] = 1e12  # the force limit sqrt(h / |a|) collapses
    with pytest.raises(BlowUp) as exc:
        sim.step()
    assert exc.value.check == "dt floor" and int(sim.particles.id[i]) in exc.value.ids
