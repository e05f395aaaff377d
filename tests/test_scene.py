"""Scene files, probes, gauges, integrals and the examples (tiers 1 and 3)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from restart import assert_same_particles, run_and_restart, steps

from smoothflow import scene
from smoothflow.cases import CASES
from smoothflow.cli import main
from smoothflow.params import ConfigError, make

EXAMPLES = Path(__file__).parent.parent / "examples"

TANK = """
name = "tank"
dim = 2
dx = 0.05
[domain]
lo = [-0.2, -0.2]
hi = [1.2, 2.0]
[numerics]
end_time = 0.02
output_interval = 0.01
[[fluid]]
box = { lo = [0.0, 0.0], hi = [1.0, 1.0] }
[[wall]]
polyline = { points = [[0.0, 1.5], [0.0, 0.0], [1.0, 0.0], [1.0, 1.5]], thickness = 0.15 }
[[probe]]
name = "mid"
point = [0.5, 0.5]
[[gauge]]
name = "centre"
start = [0.5, 0.0]
end = [0.5, 1.5]
"""


@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.toml")))
def test_every_example_scene_runs_and_writes_its_measurements(name, tmp_path):
    assert (
        main(
            [
                "run",
                str(EXAMPLES / f"{name}.toml"),
                "--quiet",
                "--out",
                str(tmp_path),
                "--set",
                "end_time=0.02",
                "--set",
                "output_interval=0.01",
            ]
        )
        == 0
    )
    for f in (
        "config.toml",
        "particles.pvd",
        "integrals.csv",
        "integrals.png",
        "probes.csv",
        "probes.png",
    ):
        assert (tmp_path / f).stat().st_size > 0, f
    rows = np.loadtxt(tmp_path / "probes.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "probes.csv").read_text().splitlines()[0].split(",")
    # pressures read 0 at a dry sensor; a velocity is NaN where no fluid is near
    pressures = [k for k, name in enumerate(header) if name == "t_s" or name.endswith("_p_Pa")]
    assert rows.shape[0] >= 3 and np.isfinite(rows[:, pressures]).all()


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_every_example_script_runs(script, tmp_path):
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), "0.01", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]


def test_scene_cavity_is_the_builtin_cavity():
    """The cavity example places the same particles, with the same lid
    velocity, as the hand-written case."""
    mine = scene.build(scene.load(EXAMPLES / "cavity.toml")).particles
    module, cls = CASES["cavity"]
    case = module.build(make(cls, {"resolution": 40})).particles

    def rows(pa):
        a = np.round(np.column_stack([pa.x, pa.v, pa.kind]), 9)
        return a[np.lexsort(a.T[::-1])]

    assert mine.n == case.n
    assert np.allclose(rows(mine), rows(case), atol=1e-12)


def test_spheric_example_is_the_validation_scene():
    """examples/spheric_test2.toml places the particles, densities and up
    axis of the validation case's scene at its dx (0.05 m)."""
    from smoothflow.validation.suite import spheric_scene

    mine = scene.build(scene.load(EXAMPLES / "spheric_test2.toml")).particles
    case = scene.build(scene.load(spheric_scene(0.05, 2.0))).particles

    def rows(pa):
        a = np.round(np.column_stack([pa.x, pa.rho, pa.kind]), 9)
        return a[np.lexsort(a.T[::-1])]

    assert mine.n == case.n
    assert np.allclose(rows(mine), rows(case), atol=1e-12)


def test_probe_and_gauge_read_the_hydrostatic_start(tmp_path):
    """At t = 0 the tank holds p = rho0 g (H - y): the probe at mid-depth
    reads it within 1 % (Shepard interpolation of a linear field, exact in
    the interior up to the lattice's symmetry), the gauge finds the free
    surface within dx / 2 of H (the kernel sum falls through 1/2 there)."""
    sim = scene.build(scene.load(TANK), out=tmp_path)
    sim.run()
    probe = np.loadtxt(tmp_path / "probes.csv", delimiter=",", skiprows=1)
    assert probe[0, 1] == pytest.approx(1000 * 9.81 * 0.5, rel=0.01)
    gauge = np.loadtxt(tmp_path / "gauges.csv", delimiter=",", skiprows=1)
    assert abs(gauge[0, 1] - 1.0) <= 0.025
    integrals = np.loadtxt(tmp_path / "integrals.csv", delimiter=",", skiprows=1)
    assert np.all(integrals[:, 2] == 400) and np.allclose(integrals[:, 3], 400 * 1000 * 0.05**2)


def test_gauge_reads_the_wetted_length_not_the_highest_splash(tmp_path):
    """A wire gauge reads the wetted length: the top 3 x 3 particles over
    the gauge lifted 0.5 m clear of the 1 m layer leave 0.85 m of layer and
    a 0.15 m blob, 1 m wet, where the highest wet point would read 1.5 m;
    within dx for the four free surfaces (dx / 2 for the layer's own)."""
    from smoothflow.measure import Gauges

    sim = scene.build(scene.load(TANK), out=tmp_path)
    pa = sim.particles
    gauge = Gauges(sim, {"c": ([0.525, 0.0], [0.525, 1.9])}, 1.0)
    assert abs(gauge.level(sim, *gauge.lines[0]) - 1.0) <= 0.025
    fluid = np.flatnonzero(pa.fluid)
    x = pa.x[fluid]
    blob = fluid[(np.abs(x[:, 0] - 0.525) < 0.075) & (x[:, 1] > 0.85)]
    assert len(blob) == 9
    pa.x[blob, 1] += 0.5
    assert abs(gauge.level(sim, *gauge.lines[0]) - 1.0) <= 0.05


def test_sensor_reads_the_mean_pressure_over_its_face(tmp_path):
    """A sensor 0.4 m across on the tank's right wall, centred at
    mid-depth, reads the mean of rho0 g (H - y) over its face at t = 0:
    rho0 g H / 2 within 1 % (the linear field's mean is its centre value;
    the tolerance is the point probe's). One across the free surface (centre
    at y = H) averages the wet half with the dry half read as 0: about a
    quarter of the wet half's bottom value, rho0 g 0.2 / 4, within 25 % (the
    kernel smears the free surface over 2 h)."""
    text = TANK.replace(
        "[[gauge]]",
        "[[probe]]\nname = 'wall'\npoint = [1.0, 0.5]\nnormal = [-1.0, 0.0]\ndiameter = 0.4\n"
        "[[probe]]\nname = 'edge'\npoint = [1.0, 1.0]\nnormal = [-1.0, 0.0]\ndiameter = 0.4\n"
        "[[gauge]]",
    )
    sim = scene.build(scene.load(text), out=tmp_path)
    sim.run()
    rows = np.loadtxt(tmp_path / "probes.csv", delimiter=",", skiprows=1)
    assert rows[0, 4] == pytest.approx(1000 * 9.81 * 0.5, rel=0.01)
    assert rows[0, 7] == pytest.approx(1000 * 9.81 * 0.2 / 4, rel=0.25)


@pytest.mark.parametrize("dim", [2, 3])
def test_sensor_face_covers_a_disc_across_the_normal(dim):
    from smoothflow.diagnostics import sensor_face

    normal = np.array([1.0, 2.0, 2.0][:dim])
    centre = np.array([0.3, -1.0, 2.0][:dim])
    pts = sensor_face(centre, normal, 0.2, 0.01)
    rel = pts - centre
    assert np.allclose(rel @ normal, 0.0, atol=1e-12)  # on the wall plane
    assert np.allclose(rel.mean(0), 0.0, atol=1e-12)  # centred
    r = np.linalg.norm(rel, axis=1)
    assert r.max() == pytest.approx(0.1, rel=1e-9)  # reaches the rim
    assert len(pts) >= (21 if dim == 2 else 300)  # at most 0.01 apart
    assert sensor_face(centre, normal, 0.0, 0.01).shape == (1, dim)


def test_sensor_needs_normal_and_diameter():
    text = TANK.replace("point = [0.5, 0.5]", "point = [0.5, 0.5]\ndiameter = 0.1")
    with pytest.raises(ConfigError, match="needs both 'normal' and 'diameter'"):
        scene.load(text)
    text = TANK.replace("point = [0.5, 0.5]", "point = [0.5, 0.5]\nnormal = [0, 0]\ndiameter = 0.1")
    with pytest.raises(ConfigError, match="normal.*non-zero"):
        scene.load(text)


def test_polyline_walls_sit_on_the_right_of_the_walk():
    sim = scene.build(scene.load(TANK))
    pa = sim.particles
    walls = pa.x[~pa.fluid]
    assert (pa.x[pa.fluid].min(0) > 0).all() and (pa.x[pa.fluid, 0].max() < 1.0)
    assert walls[:, 1].min() > -0.15 and walls[:, 1].max() < 1.5  # no caps past the line's ends
    assert (
        (walls[:, 0] < 0) | (walls[:, 0] > 1) | (walls[:, 1] < 0)
    ).all()  # none on the fluid side
    assert ((walls[:, 0] < 0) & (walls[:, 1] < 0)).sum() == 9  # the outer corner filled: 3 x 3


def test_every_scene_problem_is_named_at_once(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("""
dim = 2
dx = 0.03
gravty = [0, -9.81]
[domain]
lo = [0.0, 0.0]
hi = [1.0, 1.0]
periodic = [true, false]
[numerics]
alpah = 0.1
[[fluid]]
circle = { centre = [0.5, 0.5], radius = -1 }
[[wall]]
sphere = { centre = [0.5, 0.5, 0.5], radius = 0.1 }
[[probe]]
name = "bad name"
point = [0.5]
""")
    assert main(["run", str(bad), "--quiet", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    for expected in (
        "unknown key 'gravty'; did you mean 'gravity'?",
        "numerics: unknown key 'alpah'; did you mean 'alpha'?",
        "the periodic axis 0 is 1 long: it must hold a whole number of dx",
        "fluid[0].circle.radius = -1: must be > 0",
        "wall[0].sphere: a sphere needs dim = 3; use circle",
        "probe[0].name = 'bad name'",
    ):
        assert expected in err, (expected, err)
    assert not (tmp_path / "run").exists()


def test_scene_errors_from_python():
    with pytest.raises(ConfigError, match="fluid: a scene needs at least one"):
        scene.load({"dim": 2, "dx": 0.1, "domain": {"lo": [0, 0], "hi": [1, 1]}})
    with pytest.raises(ConfigError, match="not valid TOML"):
        scene.load("dim = = 2\n")


def test_set_changes_a_material_key_and_the_resolved_config_keeps_it(tmp_path):
    """``--set`` wins over the scene's [material] as over its [numerics]
    (it was once silently overridden by [material]), and the config.toml of
    the run holds the value set; a key in both tables is an error."""
    text = TANK.replace("[numerics]", "[material]\nmu = 0.5\n[numerics]")
    sc = scene.load(text, ["mu=0.25", "alpha=0.1"])
    assert sc.params.mu == 0.25 and sc.params.alpha == 0.1
    path = tmp_path / "tank.toml"
    path.write_text(text)
    run = tmp_path / "run"
    assert main(["run", str(path), "--quiet", "--out", str(run), "--set", "mu=0.25"]) == 0
    assert scene.load((run / "config.toml").read_text()).params.mu == 0.25
    with pytest.raises(
        ConfigError, match=r"mu: given in both \[material\] and \[numerics\]; keep one"
    ):
        scene.load(text.replace("end_time = 0.02", "end_time = 0.02\nmu = 0.1"))


def test_scene_run_restarts(tmp_path, capsys):
    path = tmp_path / "tank.toml"
    path.write_text(TANK)
    run = tmp_path / "run"
    assert main(["run", str(path), "--quiet", "--out", str(run)]) == 0
    assert main(["run", "--restart", str(run), "--quiet", "--set", "end_time=0.04"]) == 0
    assert "restarting from" in capsys.readouterr().out
    t = np.loadtxt(run / "probes.csv", delimiter=",", skiprows=1)[:, 0]
    assert t[-1] == pytest.approx(0.04) and np.all(np.diff(t) > 0)


def test_config_beside_a_scene_is_refused_not_ignored(tmp_path, capsys):
    path, config = tmp_path / "tank.toml", tmp_path / "more.toml"
    path.write_text(TANK)
    config.write_text("mu = 0.5\n")
    run = tmp_path / "run"
    assert main(["run", str(path), "--config", str(config), "--quiet", "--out", str(run)]) == 2
    assert f"--config {config}: a scene run takes its values from the scene file" in (
        capsys.readouterr().err
    )
    assert main(["run", str(path), "--quiet", "--out", str(run)]) == 0
    assert main(["run", "--restart", str(run), "--config", str(config), "--quiet"]) == 2
    assert "a scene run takes its values from the scene file" in capsys.readouterr().err


PISTON = """
dim = 2
dx = 0.025
[domain]
lo = [-0.2, -0.1]
hi = [1.1, 1.0]
[numerics]
end_time = 0.1
output_interval = 0.05
[[fluid]]
box = { lo = [0.0, 0.0], hi = [1.0, 0.5] }
[[wall]]
polyline = { points = [[1.0, 0.0], [1.0, 0.7]] }
[[wall]]
box = { lo = [-0.2, -0.075], hi = [1.075, 0.0] }
[[wall]]
box = { lo = [-0.075, 0.0], hi = [0.0, 0.7] }
velocity = [0.5, 0.0]
moving = true
"""


def test_a_moving_wall_moves_and_pushes_the_fluid():
    sim = scene.build(scene.load(PISTON))
    x0 = {int(i): x.copy() for i, x in zip(sim.particles.id, sim.particles.x)}
    sim.run()
    pa = sim.particles
    walls = ~pa.fluid
    moved = np.array([pa.x[k] - x0[int(i)] for k, i in enumerate(pa.id)])
    piston = walls & (pa.v[:, 0] == 0.5)
    assert piston.sum() == 3 * 28
    assert np.allclose(moved[piston], [0.5 * sim.t, 0.0], atol=1e-12)  # x <- x + dt v, every step
    assert np.all(moved[walls & ~piston] == 0.0)
    assert pa.v[pa.fluid, 0].mean() > 0.01  # pushed along
    assert pa.x[pa.fluid, 0].min() > pa.x[piston, 0].max()  # none got through


FORCE_TANK = """
name = "forces on a tank's walls"
dim = 2
dx = 0.025
[domain]
lo = [-0.075, -0.075]
hi = [1.075, 0.7]
[numerics]
end_time = 0.01
[[fluid]]
box = { lo = [0.0, 0.0], hi = [1.0, 0.5] }
[[wall]]
box = { lo = [-0.075, -0.075], hi = [1.075, 0.0] }
name = "bottom"
[[wall]]
box = { lo = [-0.075, 0.0], hi = [0.0, 0.7] }
name = "left"
[[wall]]
box = { lo = [1.0, 0.0], hi = [1.075, 0.7] }
name = "right"
"""


def test_named_walls_feel_the_hydrostatic_forces():
    """Water at rest, 1 m x 0.5 m. The forces on all walls sum to the
    weight less the fluid's momentum rate, M g - sum_i m_i a_i, to round-off
    (Newton's third law pair by pair); the bottom carries the weight rho g H W
    = 4905 N/m within 2 % (the SPH error of the initial balance: measured
    0.9 %) and each side the thrust rho g H^2 / 2 = 1226 N/m within 5 % (the
    wall pressure is extrapolated from particles dx / 2 and more inside:
    measured 2.8 %); forces.csv has them."""
    sim = scene.build(scene.load(FORCE_TANK))
    forces = sim.measures["forces"]
    bottom, left, right = forces.forces(sim)
    pa, rho, g, H = sim.particles, 1000.0, 9.81, 0.5
    f = pa.fluid
    budget = (pa.m[f, None] * (np.array([0.0, -g]) - sim.model.work.dv_dt[f])).sum(0)
    assert np.allclose(bottom + left + right, budget, rtol=0, atol=1e-9 * rho * g * H)
    assert abs(bottom[1] / (-rho * g * H * 1.0) - 1) < 0.02
    assert abs(left[0] / (-0.5 * rho * g * H**2) - 1) < 0.05
    assert abs(right[0] / (0.5 * rho * g * H**2) - 1) < 0.05
    assert forces.header[:3] == ["t_s", "bottom_Fx_N_m", "bottom_Fy_N_m"]


def test_wall_names_must_be_unique_identifiers():
    text = FORCE_TANK.replace('name = "left"', 'name = "bottom"')
    with pytest.raises(ConfigError, match=r"wall\[1\].name = 'bottom'"):
        scene.load(text)
    with pytest.raises(ConfigError, match=r"wall\[0\].name = 'the floor'"):
        scene.load(FORCE_TANK.replace('name = "bottom"', 'name = "the floor"'))


def test_a_run_measuring_forces_restarts_bit_identical():
    """The force samples rebuild the run's neighbour list when it is out of
    date; a run stopped and continued from its state still ends exactly
    where an uninterrupted one does, with the same force samples."""
    text = FORCE_TANK.replace("end_time = 0.01", "end_time = 0.02\n[measure]\ninterval = 0.001")

    def advance(sim):
        sim.model.rates()
        sim._run_due()  # the samples at t = 0, as run() takes them
        steps(sim, 40)

    ref, again = run_and_restart(lambda: scene.build(scene.load(text)), advance)
    assert ref.step_count > 40
    assert_same_particles(ref, again)
    assert np.array_equal(ref.measures["forces"].array(), again.measures["forces"].array())


#: a small open-topped 3D tank, z up as in SPHERIC Test 2, with no up or gravity
BOX_TANK = {
    "name": "z-up tank",
    "dim": 3,
    "dx": 0.1,
    "domain": {"lo": [-0.3, -0.3, -0.3], "hi": [1.3, 1.3, 1.3]},
    "run": {"end_time": 0.001},
    "fluid": [{"box": {"lo": [0.0, 0.0, 0.0], "hi": [1.0, 1.0, 0.5]}}],
    "wall": [
        {"box": {"lo": [-0.3, -0.3, -0.3], "hi": [1.3, 1.3, 0.0]}},
        {"box": {"lo": [-0.3, -0.3, 0.0], "hi": [0.0, 1.3, 1.0]}},
        {"box": {"lo": [1.0, -0.3, 0.0], "hi": [1.3, 1.3, 1.0]}},
        {"box": {"lo": [0.0, -0.3, 0.0], "hi": [1.0, 0.0, 1.0]}},
        {"box": {"lo": [0.0, 1.0, 0.0], "hi": [1.0, 1.3, 1.0]}},
    ],
}


def test_a_3d_scene_must_say_which_way_is_up():
    """Gravity along -y by default was a silent guess in 3D (a z-up scene's
    water fell sideways): a 3D scene names ``up`` or ``gravity``, and the two
    must agree."""
    with pytest.raises(ConfigError, match='up: a 3D scene must say which way is up: up = "z"'):
        scene.load(BOX_TANK)
    with pytest.raises(ConfigError, match="up = 'w': the up axis: one of 'x', 'y', 'z'"):
        scene.load({**BOX_TANK, "up": "w"})
    with pytest.raises(ConfigError, match="gravity = \\[0, -9.81, 0\\]: must point along -up"):
        scene.load({**BOX_TANK, "up": "z", "gravity": [0, -9.81, 0]})
    z = scene.load({**BOX_TANK, "up": "z", "run": {"end_time": 0.001, "g": 5.0}})
    assert z.up == 2 and z.gravity.tolist() == [0.0, 0.0, -5.0]
    assert scene.load({**BOX_TANK, "gravity": [0, 0, -9.81]}).up == 2
    # a 2D scene keeps y up; a body force driving a flow has no up
    assert scene.load(TANK).gravity.tolist() == [0.0, -9.81]
    assert scene.load({**scene.load(TANK).data, "gravity": [1e-4, 0.0]}).up is None


def test_a_z_up_scene_starts_hydrostatic_along_z():
    """p = rho0 g (H - z) in the lattice column (the start was along y only):
    the bottom row's density above the top row's by the Tait step of rho0 g
    H / c0^2 within 2 % (the rows are dx / 2 from the bottom and the top)."""
    sim = scene.build(scene.load({**BOX_TANK, "up": "z"}))
    pa, sc = sim.particles, sim.scheme
    f = pa.fluid
    z = pa.x[f, 2]
    bottom, top = pa.rho[f][z < z.min() + 1e-9], pa.rho[f][z > z.max() - 1e-9]
    assert np.ptp(bottom) < 1e-9 and np.ptp(top) < 1e-9  # uniform in x and y
    drop = 1000.0 * 9.81 * (z.max() - z.min()) / sc.c0**2
    assert bottom[0] - top[0] == pytest.approx(drop, rel=0.02)


def test_gravity_along_the_wrong_axis_is_warned_before_the_run():
    """The z-up tank run with y up: the walls close every side but +z, so a
    warning asks whether z is up; gravity towards the open top: no wall in
    its direction, the fluid will fall out; with up = "z": no warning."""
    from smoothflow.preflight import warnings

    def said(data):
        return [w for w in warnings(scene.build(scene.load(data))) if "gravity" in w]

    assert said({**BOX_TANK, "up": "z"}) == []
    (w,) = said({**BOX_TANK, "up": "y"})
    assert "points along -y" in w and "every side except +z" in w and 'up = "z"' in w
    (w,) = said({**BOX_TANK, "gravity": [0.0, 0.0, 9.81]})  # towards the open top
    assert "points along +z" in w and "no wall below 100% of the fluid" in w


def test_the_run_header_and_config_give_gravity(tmp_path, capsys):
    out, path = tmp_path / "run", tmp_path / "tank.toml"
    path.write_text(tomli_w.dumps({**BOX_TANK, "up": "z"}))
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert "gravity [0, 0, -9.81] m/s^2" in capsys.readouterr().out
    assert scene.load((out / "config.toml").read_text()).gravity.tolist() == [0.0, 0.0, -9.81]


def _half_channel(top_slip: str | None) -> dict:
    """The lower half of the Poiseuille channel of Morris et al. (1997),
    L = 1 mm: fluid 0 < y < L/2, a no-slip floor and, with ``top_slip``, a
    top wall of that slip condition (the run's default is no-slip)."""
    dx, L, pad = 5e-5, 0.5e-3, 1.5e-4
    top = {"box": {"lo": [0.0, L], "hi": [8 * dx, L + pad]}}
    return {
        "name": "half channel",
        "dim": 2,
        "dx": dx,
        "u_ref": 1.25e-5,
        "gravity": [1e-4, 0.0],  # the body force F along x
        "domain": {"lo": [0.0, -pad - dx], "hi": [8 * dx, L + pad + dx], "periodic": [True, False]},
        "material": {"rho0": 1000.0, "mu": 1e-3},
        "method": {"alpha": 0.0},
        "run": {"end_time": 0.1125, "output_interval": 0.0},
        "fluid": [{"box": {"lo": [0.0, 0.0], "hi": [8 * dx, L]}}],
        "wall": [
            {"box": {"lo": [0.0, -pad], "hi": [8 * dx, 0.0]}},
            {**top, "slip": top_slip} if top_slip else top,
        ],
    }


def test_a_free_slip_wall_beside_a_no_slip_one_mirrors_the_channel():
    """A channel half, no-slip floor and free-slip lid, is the whole channel
    of twice its height cut along its symmetry plane: its start-up flow is
    the Poiseuille series of Morris et al. (1997) for width 2 x 0.5 mm.
    Tolerance 2 % of u_max at t = 0.1125 s, the transient target of the
    whole channel's validation (measured 0.6 %). With the
    lid no-slip too, the flow is that of a 0.5 mm channel and misses the
    1 mm series by far more. Only walls that differ carry ``slip``."""
    from smoothflow.validation.analytic import poiseuille

    errors = {}
    for top in ("free_slip", "no_slip"):
        sim = scene.build(scene.load(_half_channel(top)))
        assert sim.model.scheme.slip_per_wall == (top == "free_slip")
        assert ("slip" in sim.particles.groups) == (top == "free_slip")
        sim.run()
        pa = sim.particles
        y, u = pa.x[pa.fluid, 1], pa.v[pa.fluid, 0]
        exact = poiseuille(y, sim.t, F=1e-4, nu=1e-6, L=1e-3)
        errors[top] = np.abs(u - exact).max() / 1.25e-5
    assert errors["free_slip"] < 0.02, errors
    assert errors["no_slip"] > 0.2, errors


def test_a_wall_slip_must_be_a_known_condition_on_adami_walls():
    bad = _half_channel("sticky")
    with pytest.raises(ConfigError, match=r"wall\[1\].slip = 'sticky': expected one of 'no_slip'"):
        scene.load(bad)
    dynamic = {**_half_channel("free_slip"), "method": {"alpha": 0.0, "wall": "dynamic"}}
    with pytest.raises(ConfigError, match=r"wall\[1\].slip = 'free_slip': needs wall = 'adami'"):
        scene.load(dynamic)


def test_per_wall_slip_restarts_bit_identical():
    """The walls' own slip conditions travel in the checkpoint: a run
    stopped and continued ends where an uninterrupted one does."""
    text = {**_half_channel("free_slip"), "run": {"end_time": 0.01, "output_interval": 0.0}}
    ref, again = run_and_restart(lambda: scene.build(scene.load(text)), lambda sim: steps(sim, 40))
    assert ref.step_count > 40 and "slip" in again.particles.arrays()
    assert_same_particles(ref, again)


def test_the_starting_lattice_is_checked_naming_the_key():
    channel = _half_channel(None)
    with pytest.raises(ConfigError, match="lattice = 'hex': one of 'square', 'hexagonal'"):
        scene.load({**channel, "lattice": "hex"})
    with pytest.raises(ConfigError, match="lattice = 'hexagonal': a 2D lattice"):
        scene.load({**BOX_TANK, "lattice": "hexagonal"})
    refined = {**channel, "refine": [{"box": {"lo": [0, 0], "hi": [1e-4, 1e-4]}, "level": 1}]}
    with pytest.raises(ConfigError, match="lattice = 'hexagonal': not with"):
        scene.load({**refined, "lattice": "hexagonal"})
    assert scene.load(channel, ["lattice=hexagonal"]).lattice == "hexagonal"  # --set
