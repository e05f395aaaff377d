"""Runs over several processes (MPI, :mod:`smoothflow.parallel`) against the
same runs on one: the outputs, restarts across process counts, more
processes than cores, a blow-up on one process, what is refused.

Every comparison allows round-off only. A process's pair sums add the same
terms as one process's in another order (its images after its own rows), a
relative difference of about 1e-16 per sum, which the flow then amplifies:
measured on the dam break at a/dx = 20 after 300 steps, positions 9e-16 m,
speeds 3e-14 m/s, densities 5e-13 kg/m^3 apart (1,500 steps: 4e-14, 1e-12,
5e-12). A halo 30 % too narrow (pairs missed near the cut) gives speeds 1e-4
m/s apart. The tolerances, 1e-10 m, 1e-8 m/s and 1e-7 kg/m^3, sit four
orders above the round-off and four below a missed pair.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from smoothflow.cli import main

pytest.importorskip("mpi4py", reason="no MPI installed: pip install 'smoothflow[mpi]'")
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
pytestmark = pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec: pip install 'smoothflow[mpi]'")

EXAMPLES = Path(__file__).parents[1] / "examples"
TOL = {"x": 1e-10, "v": 1e-8, "rho": 1e-7}
#: the dam break at a/dx = 16 (512 fluid particles), an output every 0.05 s
CASE = ["dam_break", "--set", "resolution=16", "--set", "output_interval=0.05", "--quiet"]


@pytest.fixture(scope="module", autouse=True)
def compiled(tmp_path_factory):
    """A short run in this process first: with an empty numba cache the
    processes under mpiexec would each compile the core at once."""
    out = tmp_path_factory.mktemp("warm")
    assert main(["run", *CASE, "--set", "end_time=0.002", "--out", str(out)]) == 0


def mpirun(n: int, *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    """``mpiexec -n n`` of ``python -m smoothflow ARGS`` (or of a script),
    one numba thread per process, with a timeout: no test waits forever."""
    command = [MPIEXEC, "-n", str(n), sys.executable, *args]
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)


def smoothflow(n: int, *args: str) -> subprocess.CompletedProcess:
    return mpirun(n, "-m", "smoothflow", *args)


def last_snapshot(run: Path) -> dict[str, np.ndarray]:
    """The newest HDF5 snapshot's arrays, sorted by particle id."""
    path = sorted((run / "h5").glob("snap_*.h5"))[-1]
    with h5py.File(path) as f:
        a = {k: np.asarray(f[k]) for k in ("id", "x", "v", "rho")}
        t = float(f.attrs["t"])
    order = np.argsort(a["id"])
    return {"t": t, **{k: v[order] for k, v in a.items()}}


def assert_round_off(a: dict, b: dict) -> None:
    assert a["t"] == pytest.approx(b["t"], rel=1e-12)
    assert np.array_equal(a["id"], b["id"])
    for k, tol in TOL.items():
        assert np.abs(a[k] - b[k]).max() <= tol, k


def test_two_processes_write_the_outputs_of_one_and_restart_across_counts(tmp_path):
    """``mpiexec -n 2 smoothflow run`` writes what the run on one process
    writes (HDF5 snapshots, integrals, the front, checkpoints), and its
    ParaView series as one ``.pvtu`` of the two processes' pieces per
    snapshot (read back with VTK: every particle, where the HDF5 file has
    it): the states within round-off, the integrals' particle count and
    mass exactly; a checkpoint of 2 processes goes on on 1 and one of 1 on
    2, both within round-off of the run on one that goes on from its own."""
    one, two = tmp_path / "one", tmp_path / "two"
    assert main(["run", *CASE, "--set", "end_time=0.1", "--out", str(one)]) == 0
    done = smoothflow(2, "run", *CASE, "--set", "end_time=0.1", "--out", str(two))
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("done:") == 1 and "on 2 processes" in done.stdout
    assert_round_off(last_snapshot(one), last_snapshot(two))
    for name in ("particles.pvd", "front.csv", "final_state.png"):
        assert (two / name).is_file(), name
    assert len(list((one / "vtk").glob("*.vtu"))) == len(list((two / "vtk").glob("*.pvtu"))) == 3
    assert len(list((two / "vtk").glob("*_[01].vtu"))) == 6
    pyvista = pytest.importorskip("pyvista")
    series = pyvista.read(two / "vtk" / "particles_00002.pvtu")
    ids = np.asarray(series.point_data["id"])
    snapshot = last_snapshot(two)
    assert np.array_equal(np.sort(ids), snapshot["id"])
    dim = snapshot["x"].shape[1]
    assert np.array_equal(np.asarray(series.points)[np.argsort(ids), :dim], snapshot["x"])
    a, b = (np.loadtxt(r / "integrals.csv", delimiter=",", skiprows=1) for r in (one, two))
    assert np.array_equal(a[:, :4], b[:, :4])  # t, step, n_fluid, mass
    front = [np.loadtxt(r / "front.csv", delimiter=",", skiprows=1)[:, 1] for r in (one, two)]
    assert np.abs(front[0] - front[1]).max() <= TOL["x"]

    shutil.copytree(one, tmp_path / "one_on_two")
    on = ["--set", "end_time=0.15", "--quiet"]
    assert main(["run", "--restart", str(one), *on]) == 0
    assert main(["run", "--restart", str(two), *on]) == 0  # 2 -> 1
    assert_round_off(last_snapshot(one), last_snapshot(two))
    done = smoothflow(2, "run", "--restart", str(tmp_path / "one_on_two"), *on)  # 1 -> 2
    assert done.returncode == 0, done.stderr
    assert_round_off(last_snapshot(one), last_snapshot(tmp_path / "one_on_two"))


SCRIPT = """
import json
import sys
import numpy as np
from smoothflow import scene
from smoothflow.cases import CASES
from smoothflow.params import make
from smoothflow.parallel import cost, distribute, world

steps, out, case, resolution, push, *extra = sys.argv[1:]
keys = {k: json.loads(v) if v[:1].isdigit() else v for k, v in (e.split("=") for e in extra)}
balance = keys.pop("balance", "counted")
if case.endswith(".toml"):  # a scene
    sim = scene.build(scene.load(case, [f"{k}={v}" for k, v in keys.items()]))
else:
    module, cls = CASES[case]
    params = make(cls, {"resolution": int(resolution), "end_time": 10.0, **keys})
    sim = module.build(params, out=None)
sim.particles.v[sim.particles.fluid] += float(push)  # the fluid thrown along every axis
comm = world()
if comm.Get_size() > 1:
    distribute(sim, comm, balance=balance)
sim.model.rates()
for _ in range(int(steps)):
    sim.step()
groups = sim.model.state()[0]["particles"]  # sorted by id over several processes
order = np.argsort(groups["id"])
groups = {k: a[order] for k, a in groups.items()}
sim.model.wrap(groups["x"])  # (into the box on periodic axes: the lists were built at other steps)
par = sim.model.parallel
st = sim.stats
counts = {"migrations": 0, "rebalances": 0}
counts.update({k: getattr(st, k) for k in ("substeps", "wakeups", "splits", "merges")})
if par is not None:
    counts.update(migrations=par.migrations, rebalances=par.rebalances)
    # each process's work in its measured milliseconds per step (timed), or counted
    counted = float(cost(sim.particles, sim.model.neighbours).sum())
    work = comm.gather((float(par.work().sum()), par.busy_ms_per_step, par._steps, counted))
    if comm.Get_rank() == 0:
        names = ("work", "busy_ms", "busy_steps", "counted")
        counts.update(zip(names, np.array(work).T))
if comm.Get_rank() == 0:
    np.savez(out, t=sim.t, **counts, **groups)
"""


def run_script(
    tmp_path, n: int, steps: int, case: str, resolution: int, push=0.0, *keys: str
) -> dict:
    """The state after ``steps`` steps of ``case`` on ``n`` processes (by
    id), its fluid given ``push`` m/s along every axis at the start, with
    the parameters ``keys`` (``key=value``) besides."""
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    out = tmp_path / f"{case}_{n}.npz"
    done = mpirun(n, str(script), str(steps), str(out), case, str(resolution), str(push), *keys)
    assert done.returncode == 0, done.stderr
    found = dict(np.load(out))
    return {**found, "t": float(found["t"])}


def test_four_processes_on_two_cores_conserve_particles_mass_and_momentum(tmp_path):
    """Four processes (more than this machine's cores) over 150 steps of the
    dam break's column thrown up and along at 3 m/s each way (0.13 m, two
    spacings, in that time, across any cut), cut by measured time
    (``balance = timed``: each process's particles weigh its busy
    milliseconds per step outside exchanges and reductions, once it has
    counted TIMED_STEPS since the last cut; the counted work before): every
    particle id once, the mass exactly and the state within round-off of one
    process's; particles changed process on the way."""
    from smoothflow.parallel import TIMED_STEPS

    one = run_script(tmp_path, 1, 150, "dam_break", 16, 3.0)
    four = run_script(tmp_path, 4, 150, "dam_break", 16, 3.0, "balance=timed")
    assert four["migrations"] > 0
    assert np.array_equal(one["id"], four["id"]) and len(set(four["id"])) == len(four["id"])
    assert one["m"].sum() == four["m"].sum()
    fluid = four["kind"] == 0
    p1, p4 = ((r["m"][fluid, None] * r["v"][fluid]).sum(0) for r in (one, four))
    assert np.abs(p1 - p4).max() <= TOL["v"] * one["m"].sum()
    assert_round_off(one, four)
    timed = four["busy_steps"] >= TIMED_STEPS  # counted as long as that since the last cut
    assert np.all(four["busy_ms"][timed] > 0)
    np.testing.assert_allclose(four["work"][timed], four["busy_ms"][timed], rtol=1e-9)
    np.testing.assert_array_equal(four["work"][~timed], four["counted"][~timed])


def test_a_bad_balance_is_refused_naming_the_choices():
    from smoothflow.cases import CASES
    from smoothflow.parallel import distribute
    from smoothflow.params import make

    module, cls = CASES["dam_break"]
    sim = module.build(make(cls, {"resolution": 8, "output_interval": 0.0}))
    with pytest.raises(ValueError, match="balance = 'fast': allowed: counted, timed"):
        distribute(sim, None, balance="fast")


def test_a_periodic_taylor_green_on_two_processes_matches_one(tmp_path):
    """Periodic on both axes (the cut's axis too: the two boxes are
    neighbours across the face as well): within round-off of one process
    after 50 steps (measured 6e-16 m, 2e-15 m/s; this lattice flow amplifies
    round-off fast: 2e-11 m after 100 steps, as much between one process and
    the same run with its neighbour lists built at other steps)."""
    one, two = (run_script(tmp_path, n, 50, "taylor_green", 24) for n in (1, 2))
    assert_round_off(one, two)


def test_the_implicit_viscous_solve_on_two_processes_matches_one(tmp_path):
    """``viscosity = implicit`` (a conjugate-gradient solve over every
    process, its sums taken over all) on the Poiseuille channel at 1e4
    times water's viscosity, 60 steps from rest (to 95 % of the steady
    centre-line speed): the velocities within 1e-6 of that speed of one
    process's (measured 4e-9). Not to round-off: each solve stops at a
    relative residual of 1e-8, reached with sums added in another order,
    so the runs may part by about that much per step (6e-7 over 60)."""
    keys = ("flow=poiseuille", "viscosity=implicit", "mu=10.0", "F=1.0")
    one, two = (run_script(tmp_path, n, 60, "channel", 20, 0.0, *keys) for n in (1, 2))
    fluid = one["kind"] == 0
    assert np.array_equal(one["id"], two["id"])
    u_max = np.abs(one["v"][fluid, 0]).max()
    assert u_max > 0
    assert np.abs(one["v"] - two["v"]).max() <= 1e-6 * u_max
    assert np.abs(one["x"] - two["x"]).max() <= 1e-9


def test_a_scene_with_walls_two_phases_probes_and_gauges_on_two_processes(tmp_path):
    """The oil-on-water example (walls, two phases, a probe and a gauge) to
    t = 0.06 s (420 steps): the state within round-off of one process's,
    the probe's and the gauge's samples the same."""
    runs = {n: tmp_path / str(n) for n in (1, 2)}
    args = [str(EXAMPLES / "oil_on_water.toml"), "--set", "end_time=0.06", "--quiet"]
    assert main(["run", *args, "--out", str(runs[1])]) == 0
    done = smoothflow(2, "run", *args, "--out", str(runs[2]))
    assert done.returncode == 0, done.stderr
    assert_round_off(last_snapshot(runs[1]), last_snapshot(runs[2]))
    for name in ("probes.csv", "gauges.csv"):
        a, b = (np.loadtxt(r / name, delimiter=",", skiprows=1) for r in runs.values())
        assert np.abs(a - b).max() <= 1e-6 * np.abs(a).max(), name


TOWED = """
name = "towed cylinder"
dim = 2
dx = 0.04
u_ref = 0.4
gravity = [0.0, 0.0]
[domain]
lo = [-0.12, -0.12]
hi = [1.32, 0.72]
[material]
mu = 0.2
[numerics]
alpha = 0.0
end_time = 0.1
output_interval = 0.05
[[fluid]]
box = { lo = [0.0, 0.0], hi = [1.2, 0.6] }
[[wall]]
box = { lo = [-0.12, -0.12], hi = [1.32, 0.0] }
[[wall]]
box = { lo = [-0.12, 0.6], hi = [1.32, 0.72] }
[[wall]]
box = { lo = [-0.12, 0.0], hi = [0.0, 0.6] }
[[wall]]
box = { lo = [1.2, 0.0], hi = [1.32, 0.6] }
[[wall]]
circle = { centre = [0.6, 0.3], radius = 0.1 }
velocity = [0.2, 0.0]
moving = true
name = "cylinder"
"""


def test_the_force_on_a_moving_named_wall_on_two_processes_is_one_process_s(tmp_path):
    """A cylinder towed through a tank (moving walls, a named body, the
    examples' towed cylinder without its refined zones) to t = 0.1 s: the
    state within round-off of one process's, and the drag and lift on the
    cylinder (each process adds its own fluid particles' pairs, the sums
    added up; at 1e-9 of the largest, the pair sums' round-off) the same at
    every sample."""
    scene = tmp_path / "towed.toml"
    scene.write_text(TOWED)
    runs = {n: tmp_path / str(n) for n in (1, 2)}
    args = [str(scene), "--quiet"]
    assert main(["run", *args, "--out", str(runs[1])]) == 0
    done = smoothflow(2, "run", *args, "--out", str(runs[2]))
    assert done.returncode == 0, done.stderr
    assert_round_off(last_snapshot(runs[1]), last_snapshot(runs[2]))
    a, b = (np.loadtxt(r / "forces.csv", delimiter=",", skiprows=1) for r in runs.values())
    assert a.shape == b.shape and len(a) > 10
    assert np.abs(a[:, 1]).max() > 0  # a drag to compare
    assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max()


def test_a_blow_up_on_one_process_stops_all_with_its_diagnosis(tmp_path):
    """A density guard no particle can meet fails on the process owning the
    worst particle; every process stops (exit code 3, none waits), the first
    prints that process's diagnosis once."""
    done = smoothflow(2, "run", *CASE, "--set", "guard_density=1e-9", "--out", str(tmp_path))
    assert done.returncode == 3
    assert done.stderr.count("the run went unstable") == 1
    assert "density: |rho/rho0 - 1|" in done.stderr and "(on process " in done.stderr


def test_what_several_processes_do_not_do_yet_is_refused_before_the_run(tmp_path):
    """A neighbour list without a skin (rebuilt every step) under mpiexec
    stops before the run with the reason, printed once (by the first
    process), exit code 2."""
    done = smoothflow(2, "run", *CASE, "--set", "skin=0", "--out", str(tmp_path))
    assert done.returncode == 2
    assert done.stderr.count("with several processes: not yet with skin = 0") == 1


def test_a_refined_band_on_time_levels_with_splits_on_two_processes_matches_one(tmp_path):
    """The Taylor-Green vortices with a band of level 2 (h_slope 0.2: its
    particles reach the fine h) on time levels 1, 2 and 4, 60 steps: the
    particles that the flow carries into the band split on the first
    process's events (every process's particles), and the state, the
    particle ids, the splits and the finest steps are one process's within
    round-off (the levels limited over pairs within their support, not over
    the list's skin, which each run builds at other steps)."""
    keys = ("band_level=2", "time_levels=2", "h_slope=0.2", "viscosity=morris", "c0=20.0")
    one, two = (run_script(tmp_path, n, 60, "taylor_green", 32, 0.0, *keys) for n in (1, 2))
    assert one["splits"] > 0 and two["splits"] == one["splits"]
    assert one["substeps"] == 4 * 60 and two["substeps"] == one["substeps"]
    assert two["migrations"] > 0
    assert_round_off(one, two)


def test_a_moving_zone_splitting_and_merging_on_three_processes_matches_one(tmp_path):
    """The zone crossing the tank, 160 steps (to t = 0.064 s) on three
    processes, particles changing process on the way (the zone's clock
    with them: it places the zone): the same splits and merges (measured
    14 and 6), mass exact and the state within round-off of one process's."""
    from test_refinement import MOVING  # a circle of level 1 at 2 m/s: splits ahead, merges behind

    path = tmp_path / "moving.toml"
    path.write_text(MOVING)
    one, three = (run_script(tmp_path, n, 160, str(path), 0, 0.0) for n in (1, 3))
    assert one["splits"] > 0 and one["merges"] > 0 and three["migrations"] > 0
    assert (three["splits"], three["merges"]) == (one["splits"], one["merges"])
    assert one["m"].sum() == three["m"].sum()
    assert_round_off(one, three)


WAKE_SCRIPT = """
import sys
import numpy as np
from smoothflow import scene
from smoothflow.model import WAKE
from smoothflow.parallel import distribute, world

path, out = sys.argv[1:]
sim = scene.build(scene.load(path))
comm = world()
distribute(sim, comm)
u, a = sim.diagnose()
limits = sim.step_limits(u, a)
dt, _ = sim.policy(limits)
tau = sim.model.time_levels(limits, 1, dt)
pa = sim.particles
mine = pa.id == 0  # the first fluid particle: on one process
woken = []
for speed in (0.0, 0.5 * (WAKE - 1) * sim.scheme.c0, 1.5 * (WAKE - 1) * sim.scheme.c0):
    wake = sim.model.wake(u, a, dt, tau, sim.policy.cfl)
    pa.v[mine] = [speed, 0.0]
    woken.append(wake(1))
seen = comm.gather((int(mine.sum()), tau is not None, woken))
if comm.Get_rank() == 0:
    np.save(out, np.array([[n, levels, *w] for n, levels, w in seen]))
"""


def test_one_fast_particle_wakes_the_step_on_every_process(tmp_path):
    """The tank with a refined zone on two time levels, on two processes:
    one particle made fast on its process wakes the step on both, at the
    speed that wakes it on one (the acoustic limit h / (c0 + |u|) shortened
    by more than the factor WAKE), and not below it."""
    from test_time_levels import TANK

    path, script, out = tmp_path / "tank.toml", tmp_path / "wake.py", tmp_path / "woken.npy"
    path.write_text(TANK)
    script.write_text(WAKE_SCRIPT)
    done = mpirun(2, str(script), str(path), str(out))
    assert done.returncode == 0, done.stderr
    seen = np.load(out)
    assert seen[:, 0].sum() == 1  # the particle on one process
    assert np.all(seen[:, 1] == 1)  # on levels on both
    assert np.all(seen[:, 2:] == [0, 0, 1])


COUNT_SCRIPT = """
import sys
import numpy as np
from smoothflow.cases import CASES
from smoothflow.params import make
from smoothflow.parallel import Distributed, MPIHalo, distribute, world

out = sys.argv[1]
module, cls = CASES["dam_break"]
sim = module.build(make(cls, {"resolution": 16, "end_time": 10.0}), out=None)
comm = world()
distribute(sim, comm)
calls = {"fills": 0, "collectives": 0}
fill, reduce, extremes = MPIHalo.fill_all, Distributed.reduce, Distributed.extremes


def counted(key, f):
    def g(self, *args):
        calls[key] += key != "fills" or bool(args[0])  # (a fill of nothing exchanges nothing)
        return f(self, *args)
    return g


MPIHalo.fill_all = counted("fills", fill)
Distributed.reduce = counted("collectives", reduce)
Distributed.extremes = counted("collectives", extremes)
nbrs, seen = sim.model.neighbours, []
for _ in range(60):
    before, builds = dict(calls), nbrs.builds
    sim.step()
    seen.append([calls[k] - before[k] for k in ("fills", "collectives")] + [nbrs.builds - builds])
if comm.Get_rank() == 0:
    np.save(out, np.array(seen))
"""


def test_a_step_on_two_processes_exchanges_once_per_pass_and_reduces_five_times(tmp_path):
    """The dam break (Adami walls) on two processes: a step without a
    neighbour build fills the image rows 4 times, each pass's fields in one
    exchange (the wall model's x, v, rho, p; the velocity gradient's rho and
    ghost velocities; the acceleration's wall model's rho, p; the momentum
    pass's rho, p, ghost velocities, stresses and viscosities), and takes 5
    collectives (the step's rebuild test, the positions' check with the
    list's, the extremes, the checks' verdict, the time-step limits): each
    more would be another wait for the slower process."""
    script, out = tmp_path / "count.py", tmp_path / "count.npy"
    script.write_text(COUNT_SCRIPT)
    done = mpirun(2, str(script), str(out))
    assert done.returncode == 0, done.stderr
    fills, collectives, builds = np.load(out).T
    quiet = builds == 0
    assert quiet.sum() >= 30 and (~quiet).sum() >= 1  # steps of both kinds seen
    assert np.all(fills[quiet] == 4)
    assert np.all(collectives[quiet] == 5)


def _processes_writing_to(out: Path) -> list[int]:
    """The pids of this interpreter's ``-m smoothflow run ... --out OUT``
    processes (not mpiexec's own), from /proc."""
    want = [sys.executable, "-m", "smoothflow", "run"]
    found = []
    for entry in Path("/proc").iterdir():
        try:
            args = (entry / "cmdline").read_bytes().decode().split("\0")
        except (OSError, ValueError):
            continue
        if args[:4] == want and str(out) in args:
            found.append(int(entry.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc (Linux)")
def test_sigterm_to_the_processes_stops_all_after_one_step_with_one_checkpoint(tmp_path):
    """SIGTERM to every process (what Slurm sends at the time limit): they
    agree on the step to stop after, write one checkpoint there and exit
    with 130; a run on one process goes on from it."""
    out = tmp_path / "run"
    command = [MPIEXEC, "-n", "2", sys.executable, "-m", "smoothflow", "run", *CASE]
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    with subprocess.Popen(
        [*command, "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    ) as run:
        deadline = time.monotonic() + 120
        while not list((out / "checkpoints").glob("step_*.h5")) and time.monotonic() < deadline:
            time.sleep(0.2)  # running: the first checkpoint is written at the start
        time.sleep(2.0)
        pids = _processes_writing_to(out)
        assert len(pids) == 2
        for pid in pids:
            os.kill(pid, signal.SIGTERM)
        stdout, _ = run.communicate(timeout=120)
    assert run.returncode == 130
    assert stdout.decode().count("interrupted at t =") == 1
    steps = sorted(int(p.stem[5:]) for p in (out / "checkpoints").glob("step_*.h5"))
    assert steps[0] == 0 and steps[-1] > 0
    assert main(["run", "--restart", str(out), "--set", "end_time=0.6", "--quiet"]) == 0


HANG = """
import time
from smoothflow.cases import CASES
from smoothflow.params import make
from smoothflow.parallel import distribute, world

module, cls = CASES["dam_break"]
sim = module.build(make(cls, {"resolution": 8, "end_time": 10.0}), out=None)
comm = world()
distribute(sim, comm, timeout=3.0)
sim.model.rates()
for step in range(20):
    sim.step()
    if step == 5 and comm.Get_rank() == 1:
        time.sleep(600)  # this process hangs; the other waits in the next exchange
"""


def test_a_process_that_hangs_makes_the_others_abort_after_the_timeout(tmp_path):
    """One process stops answering: after the timeout (3 s here) a watchdog
    aborts every process, saying why, instead of waiting forever."""
    script = tmp_path / "hang.py"
    script.write_text(HANG)
    start = time.monotonic()
    done = mpirun(2, str(script), timeout=120)
    assert done.returncode != 0
    # the waiting process's watchdog, or the sleeping one's own, whichever looks first
    assert "of 2: no step ended for" in done.stderr and "aborting every process" in done.stderr
    assert time.monotonic() - start < 60


def test_the_work_of_a_particle_is_its_neighbour_count_weighted_by_kind():
    """The cuts balance the pair passes' work: each particle's cost is its
    neighbour count in the current list (walls, whose rows list their fluid
    neighbours, times WALL_COST) plus ROW_COST, so a particle at the dam's
    free surface, with part of its support empty, costs less than one in
    the bulk, and a wall particle far from the fluid the row alone; without
    a list of these rows, 1 per fluid and WALL_SHARE per wall particle."""
    from smoothflow.cases import CASES
    from smoothflow.parallel import ROW_COST, WALL_COST, WALL_SHARE, cost
    from smoothflow.params import make

    module, cls = CASES["dam_break"]
    sim = module.build(make(cls, {"resolution": 16, "output_interval": 0.0}))
    pa, nbrs = sim.particles, sim.model.neighbours
    assert np.array_equal(cost(pa), np.where(pa.fluid, 1.0, WALL_SHARE))
    sim.model.rates()  # builds the list
    counts = np.diff(nbrs.nbr_start)
    weight = np.where(pa.fluid, 1.0, WALL_COST)
    assert np.array_equal(cost(pa, nbrs), weight * counts + ROW_COST)
    y = np.where(pa.fluid, pa.x[:, 1], -np.inf)
    top, bulk = (
        np.argmax(y),
        np.argmin(np.abs(pa.x[:, 1] - 0.5) + np.abs(pa.x[:, 0] - 0.5) + ~pa.fluid),
    )
    pairs = cost(pa, nbrs) - ROW_COST  # the pair passes' part
    assert pairs[top] < 0.8 * pairs[bulk]
    far = ~pa.fluid & (pa.x[:, 0] > 3.0)  # the far wall, the water 2 m away
    assert far.any() and np.all(cost(pa, nbrs)[far] == ROW_COST)
    # put in cell order (the list is void until its next build): each keeps its cost
    before = pa.id.copy()
    by_id = dict(zip(pa.id.tolist(), cost(pa, nbrs)))
    sim.model.reorder()
    pa = sim.particles
    assert not np.array_equal(pa.id, before)  # another order
    assert np.array_equal(cost(pa, nbrs), [by_id[i] for i in pa.id.tolist()])


def test_walls_of_their_own_slip_on_two_processes_match_one(tmp_path):
    """The half channel of test_scene (a no-slip floor, a free-slip lid:
    each wall particle carries its own condition) to t = 0.02 s, about 200
    steps, on two processes: within round-off of one process's (a no-slip
    lid instead changes the speeds by 1.6e-6 m/s, measured: far above the
    1e-8 m/s allowed)."""
    import tomli_w
    from test_scene import _half_channel

    data = _half_channel("free_slip")
    data["run"] = {"end_time": 0.02, "output_interval": 0.02}
    path = tmp_path / "half_channel.toml"
    path.write_text(tomli_w.dumps(data))
    runs = {n: tmp_path / str(n) for n in (1, 2)}
    assert main(["run", str(path), "--quiet", "--out", str(runs[1])]) == 0
    done = smoothflow(2, "run", str(path), "--quiet", "--out", str(runs[2]))
    assert done.returncode == 0, done.stderr
    assert_round_off(last_snapshot(runs[1]), last_snapshot(runs[2]))
