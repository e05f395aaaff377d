"""Cases end to end: smoke runs with output read back (tier 3) and the
physics checks of the core-solver issue (tier 2)."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from smoothflow.cases import CASES
from smoothflow.cases.dam_break import TIME_SHIFT, front_error
from smoothflow.cases.hydrostatic import profile
from smoothflow.cli import main
from smoothflow.output import read_h5
from smoothflow.params import make

SMOKE = {
    "dam_break": dict(resolution=8, end_time=0.02, output_interval=0.01),
    "dam_break_3d": dict(resolution=5, end_time=0.01, output_interval=0.005),
    "hydrostatic": dict(resolution=8, end_time=0.02, output_interval=0.01),
    "hydrostatic_3d": dict(resolution=5, end_time=0.01, output_interval=0.005),
    "channel": dict(resolution=8, end_time=0.005, output_interval=0.0025, sample_times="0.005"),
    "taylor_green": dict(resolution=12, end_time=0.01, output_interval=0.005),
    "taylor_green_3d": dict(resolution=8, end_time=0.01, output_interval=0.005),
    "cavity": dict(resolution=10, end_time=0.02, output_interval=0.01),
    "melting": dict(resolution=6, end_time=0.02, output_interval=0.01),
}


def _build(name, out=None, **kw):
    module, cls = CASES[name]
    return module.build(make(cls, kw), out=out)


@pytest.mark.parametrize("name", list(CASES))
def test_smoke_every_case_writes_readable_output(name, tmp_path):
    out = tmp_path / name
    args = ["run", name, "--out", str(out), "--quiet"]
    for k, v in SMOKE[name].items():
        args += ["--set", f"{k}={v}"]
    assert main(args) == 0
    for f in ("config.toml", "particles.pvd", "final_state.png"):
        assert (out / f).stat().st_size > 0
    entries = ET.parse(out / "particles.pvd").getroot().findall(".//DataSet")
    assert len(entries) == 3  # t = 0, one interval, end
    times = [float(e.get("timestep")) for e in entries]
    assert times[0] == 0.0 and times[-1] == pytest.approx(SMOKE[name]["end_time"])
    last = meshio.read(out / entries[-1].get("file"))
    fields, attrs = read_h5(out / "h5" / "snap_00002.h5")
    assert attrs["t"] == pytest.approx(SMOKE[name]["end_time"])
    order = np.argsort(fields["id"])
    vtu_order = np.argsort(last.point_data["id"].ravel())
    dim = fields["x"].shape[1]
    assert np.allclose(last.points[vtu_order, :dim], fields["x"][order])
    assert np.allclose(last.point_data["density [kg/m^3]"].ravel()[vtu_order], fields["rho"][order])
    assert set(fields) >= {"x", "v", "rho", "p", "m", "kind", "id"}
    if (
        name == "cavity"
    ):  # centre-line velocities beside Ghia et al. at their 2 x 15 interior points
        rows = (out / "centrelines.csv").read_text().splitlines()
        assert rows[0] == "component,s,sph_over_U,ghia_over_U" and len(rows) == 31


def test_taylor_green_3d_starts_from_brachets_field():
    """The 3D start (Brachet et al. 1983): kinetic energy rho U^2 / 8 per unit
    volume (exact on the lattice), no net momentum, and a divergence-free
    field: its SPH divergence (the density rate over rho) below 3 % of the
    velocity gradient's scale 2 pi sqrt(3) U on 16^3."""
    sim = _build("taylor_green_3d", resolution=16)
    pa = sim.particles
    E = 0.5 * (pa.m[:, None] * pa.v**2).sum()
    assert E == pytest.approx(1000.0 / 8, rel=1e-12)
    assert np.abs((pa.m[:, None] * pa.v).sum(0)).max() < 1e-9
    div = -sim.model.rhs(("drho_dt",))["drho_dt"] / pa.rho
    assert np.abs(div).max() < 0.03 * 2 * np.pi * np.sqrt(3)
    with pytest.raises(ValueError, match="band_level = 1: the refined band is 2D only"):
        _build("taylor_green_3d", resolution=8, band_level=1)


def test_kernels_run_without_jit(tmp_path):
    """The whole step loop also runs as plain Python (NUMBA_DISABLE_JIT=1)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "smoothflow.cli",
            "run",
            "hydrostatic",
            "--quiet",
            "--out",
            str(tmp_path / "r"),
            "--set",
            "resolution=5",
            "--set",
            "dt=1e-4",
            "--set",
            "end_time=3e-4",
            "--set",
            "output_interval=0",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "3 steps" in r.stdout


@pytest.mark.parametrize("scheme", ["weakly_compressible", "incompressible"])
def test_hydrostatic_tank_pressure(scheme):
    """H/dx = 20, after 2 s: pressure at the bottom (kernel-interpolated from
    fluid and wall particles) within 2 % of rho0 g H (the issue's target;
    weak compressibility and the wall extrapolation each contribute a few
    0.1 %; measured 0.8 %), the whole profile within 2 % of rho0 g H, the
    fluid nearly at rest and no particle outside the tank. (The case's
    default H/dx = 40 took 43 s of the test run, against 6 s here.) The
    incompressible scheme at the default C = 0.3 (dt = 0.3 sqrt(h / g) at
    rest, 21 ms) takes 101 steps where the weakly compressible one takes
    5,907 (profile measured within 1.4 %, largest speed 0.01 sqrt(g H))."""
    sim = _build("hydrostatic", resolution=20, end_time=2.0, scheme=scheme)
    p = make(CASES["hydrostatic"][1], dict(resolution=20))
    sim.run()
    y, pr = profile(sim, p)
    exact = p.rho0 * p.g * (p.H - y)
    scale = p.rho0 * p.g * p.H
    assert abs(pr[0] - scale) / scale < 0.02
    assert np.nanmax(np.abs(pr[:-3] - exact[:-3])) / scale < 0.02
    fluid = sim.particles.fluid
    assert np.linalg.norm(sim.particles.v[fluid], axis=1).max() < 0.05 * np.sqrt(p.g * p.H)
    assert not sim.model.walls.outside(sim.particles.x[fluid]).any()
    if scheme == "incompressible":
        assert sim.stats.steps < 200


@pytest.mark.parametrize("scheme", ["weakly_compressible", "incompressible"])
def test_dam_break_front_against_martin_moyce(scheme):
    """The default case's set-up at a/dx = 25 (its default, 50, is what
    ``smoothflow run`` runs: 54 s of the test run, against 10 s here). With
    the stated time shift (TIME_SHIFT = 0.175 in T, the correction Lethe
    applies to the same data) the front is within 10 % of both
    digitisations for T in [0.5, 2.5] (measured 3.5 and 4.1 %), the issue's
    target. Raw (unshifted) it runs ahead of the experiment, whose gate took
    time to open; we only guard that it stays within 20 % (measured 15 %).
    The incompressible scheme (260 steps): shifted 4.6 and 5.1 %, raw 16 and
    17 %, its density error below 5 % (measured 3.9 %)."""
    end = (2.5 + TIME_SHIFT) / np.sqrt(2 * 9.81) + 0.02
    sim = _build("dam_break", resolution=25, end_time=end, scheme=scheme)
    sim.run()
    TZ = sim.recorder.TZ()
    for which in ("pysph", "lethe"):
        assert front_error(TZ, which, shift=TIME_SHIFT).max() < 0.10, which
        assert front_error(TZ, which).max() < 0.20, which
    fluid = sim.particles.fluid
    assert not sim.model.walls.outside(sim.particles.x[fluid]).any()
    if scheme == "incompressible":
        assert sim.stats.max_density_error < 0.05 and sim.stats.ppe_iterations > 0
    else:
        assert sim.stats.max_density_error < 0.1


def test_interrupt_finishes_the_step_and_keeps_the_state(tmp_path):
    """SIGINT mid-run: the run stops after the current step, writes the
    state reached as a snapshot and the end-of-run outputs."""
    import signal

    sim = _build("hydrostatic", out=tmp_path, resolution=8, end_time=1.0, output_interval=0.5)
    sim.add_callback(lambda s: os.kill(os.getpid(), signal.SIGINT) if s.t >= 0.02 else None, 0.01)
    sim.run()
    assert sim.interrupted and 0.02 <= sim.t < 0.05
    fields, attrs = read_h5(tmp_path / "h5" / f"snap_{sim.snapshots - 1:05d}.h5")
    assert attrs["t"] == pytest.approx(sim.t) and attrs["step"] == sim.step_count
    assert (tmp_path / "pressure.csv").exists() and (tmp_path / "final_state.png").exists()


def test_blow_up_stops_with_a_diagnosis(tmp_path, capsys):
    """A fixed dt far above the acoustic limit must stop the run with exit
    code 3 and say what went wrong, keeping what was written."""
    code = main(
        [
            "run",
            "dam_break",
            "--quiet",
            "--out",
            str(tmp_path),
            "--set",
            "resolution=8",
            "--set",
            "dt=0.02",
            "--set",
            "end_time=2",
            "--set",
            "output_interval=0.1",
        ]
    )
    err = capsys.readouterr().err
    assert code == 3
    assert "unstable" in err and "dt" in err
    assert (tmp_path / "h5" / "snap_00000.h5").exists()
