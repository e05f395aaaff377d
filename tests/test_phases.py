"""Several fluids in one run: the scene's materials, the start, a layered
tank at rest (tier 2; the pair forms against the oracle are in
test_physics)."""

import numpy as np
import pytest

from smoothflow import scene
from smoothflow.guard import BlowUp
from smoothflow.params import ConfigError
from smoothflow.validation import suite
from smoothflow.validation.analytic import layered_couette
from smoothflow.validation.suite import box

#: water under air (density ratio 1000) in a closed 1 m box
LAYERS = {
    "name": "water under air",
    "dim": 2,
    "dx": 0.05,
    "domain": {"lo": [-0.15, -0.15], "hi": [1.15, 1.15]},
    "materials": {"water": {"rho0": 1000.0, "mu": 1e-3}, "air": {"rho0": 1.0, "mu": 1e-5}},
    "material": {"viscosity": "morris"},
    "run": {"end_time": 0.3, "output_interval": 0.0},
    "fluid": [
        {"box": {"lo": [0.0, 0.0], "hi": [1.0, 0.5]}, "phase": "water"},
        {"box": {"lo": [0.0, 0.5], "hi": [1.0, 1.0]}, "phase": "air"},
    ],
    "wall": [
        {"box": {"lo": [-0.15, -0.15], "hi": [1.15, 0.0]}},
        {"box": {"lo": [-0.15, 1.0], "hi": [1.15, 1.15]}},
        {"box": {"lo": [-0.15, 0.0], "hi": [0.0, 1.0]}},
        {"box": {"lo": [1.0, 0.0], "hi": [1.15, 1.0]}},
    ],
}


def _with(**changes) -> dict:
    return {**LAYERS, **changes}


@pytest.mark.parametrize(
    "changes, named",
    [
        (
            {"fluid": [{"box": {"lo": [0, 0], "hi": [1, 1]}, "phase": "oil"}]},
            "fluid[0].phase = 'oil'",
        ),
        ({"fluid": [{"box": {"lo": [0, 0], "hi": [1, 1]}}]}, "fluid[0].phase = ''"),
        ({"materials": {"water": {"rho0": -1.0}}}, "materials.water.rho0 = -1.0"),
        ({"materials": {"water": {"density": 1.0}}}, "materials.water.density"),
        ({"materials": {"water": {"rheology": "bingham"}}}, "materials.water: K = 0.0"),
        ({"materials": {"water": {"tau0": -1.0}}}, "materials.water: tau0 = -1.0"),
        ({"materials": {"water": {"rheology": "mud"}}}, "materials.water: rheology = 'mud'"),
    ],
)
def test_materials_are_checked_naming_the_key(changes, named):
    with pytest.raises(ConfigError) as exc:
        scene.load(_with(**changes))
    assert named in str(exc.value)


def test_a_method_the_phases_do_not_know_is_refused_before_the_run():
    with pytest.raises(ValueError, match="viscosity = 'stress': with several phases"):
        scene.build(scene.load(_with(material={"viscosity": "stress"})))


def test_phases_start_with_their_own_mass_and_the_weight_above_them():
    """Each phase's particles carry its rho0 dx^2; the start is hydrostatic
    through both layers: at the tank's floor rho_w g 0.5 m + rho_a g 0.5 m
    less half a spacing of water, within the EOS's round-off."""
    sim = scene.build(scene.load(LAYERS))
    pa, dx = sim.particles, 0.05
    f = pa.fluid
    water, air = f & (pa.phase == 0), f & (pa.phase == 1)
    assert water.sum() == air.sum() == 200
    assert np.allclose(pa.m[water], 1000 * dx**2) and np.allclose(pa.m[air], dx**2)
    bottom = water & (pa.x[:, 1] < dx)
    sim.model.rates()
    want = 9.81 * (1000 * (0.5 - dx / 2) + 1.0 * 0.5)
    assert np.allclose(pa.p[bottom], want, rtol=1e-9)


@pytest.mark.parametrize("lattice", ["square", "hexagonal"])
def test_water_under_air_stays_at_rest(tmp_path, lattice):
    """Density ratio 1000, closed box, 0.3 s (about three periods of the
    water layer's gravest sloshing mode would show any drift), on either
    starting lattice: the water's pressure stays hydrostatic within 2 % of
    rho_w g H on average (the single-phase tank's tolerance) below layers as
    deep as the lattice's rows make them (0.5 m on the square one), the
    interface stays within dx / 2 of its start and the phases do not mix
    (the water's highest particle stays below the air's lowest), each
    phase's mass is exact."""
    sim = scene.build(scene.load(_with(lattice=lattice)), out=tmp_path)
    pa, dx = sim.particles, 0.05
    water, air = pa.fluid & (pa.phase == 0), pa.fluid & (pa.phase == 1)
    b = dx if lattice == "square" else dx * (np.sqrt(3) / 2) ** 0.5  # the rows' spacing
    top_w, top_a = pa.x[water, 1].max() + b / 2, pa.x[air, 1].max() + b / 2
    mass = [pa.m[pa.fluid & (pa.phase == k)].sum() for k in (0, 1)]
    sim.run()
    pa = sim.particles  # in the run's own order
    water, air = pa.fluid & (pa.phase == 0), pa.fluid & (pa.phase == 1)
    y = pa.x[:, 1]
    deep = water & (y < 0.4)
    want = 1000 * 9.81 * (top_w - y) + 9.81 * (top_a - top_w)
    assert np.abs(pa.p - want)[deep].mean() <= 0.02 * 1000 * 9.81 * 0.5
    assert y[water].max() < y[air].min()
    assert abs(y[water].max() - (top_w - b / 2)) <= dx / 2
    assert abs(y[air].min() - (top_w + b / 2)) <= dx / 2
    assert [pa.m[pa.fluid & (pa.phase == k)].sum() for k in (0, 1)] == mass


def _drop(dx: float) -> dict:
    """The static-drop scene with a circle of radius 0.25 instead of its
    square."""
    drop = suite.drop_scene(dx, 1.0)
    drop["fluid"][1] = {"circle": {"centre": [0.5, 0.5], "radius": 0.25}, "phase": "drop"}
    return drop


def _inward_surface_force(data: dict) -> tuple[float, float, float]:
    """The surface force on the scene's start, summed over the fluid:
    inward (towards the box's centre), net, and the radius of the drop's
    volume."""
    sim = scene.build(scene.load(data))
    model = sim.model
    model.rates()
    (term,) = [t for t in model.terms if t.name == "surface_tension"]
    model.work.dv_dt[:] = 0.0
    term.accelerations(model)
    pa, a, dim = model.particles, model.work.dv_dt, data["dim"]
    r = pa.x - 0.5
    inward = -(pa.m * (r * a).sum(1) / np.linalg.norm(r, axis=1).clip(1e-12))[pa.fluid].sum()
    volume = (pa.fluid & (pa.phase == 1)).sum() * data["dx"] ** dim
    radius = np.sqrt(volume / np.pi) if dim == 2 else (3 * volume / (4 * np.pi)) ** (1 / 3)
    return inward, np.abs((pa.m[:, None] * a).sum(0)).max(), radius


def test_surface_force_on_a_circle_sums_to_its_perimeter_times_sigma_over_R():
    """On a lattice circle of radius R = 10 dx the continuum surface force,
    summed over both phases, pulls inward with sigma / R times the
    perimeter 2 pi R = 2 pi sigma, within 3 % (measured 1.0 %, and 1.5 % at
    20 dx: the lattice's staircase; the scalar normalisation of the
    curvature of Adami et al. gave 15 % too much), with no net force (the
    circle's symmetry)."""
    inward, net, _ = _inward_surface_force(_drop(0.025))
    assert inward == pytest.approx(2 * np.pi * 1.0, rel=0.03)
    assert net <= 1e-9 * inward


@pytest.mark.parametrize("semi, exact", [((0.25, 0.25), 1.0), ((0.3, 0.2), 0.97007)])
def test_interface_perimeter_gives_the_circularity_of_a_lattice_shape(semi, exact):
    """The rising bubble's circularity (perimeter of the circle of the same
    area over the contour's): lattice particles inside a circle of radius
    10 dx and an ellipse of semi-axes 12 and 8 dx (Ramanujan's perimeter:
    circularity 0.97007), within 0.5 % (measured 0.997 and 0.970)."""
    from smoothflow.validation.suite import interface_perimeter

    dx = 0.025
    g = np.arange(dx / 2, 1, dx)
    x = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    inside = ((x[:, 0] - 0.5) / semi[0]) ** 2 + ((x[:, 1] - 0.5) / semi[1]) ** 2 < 1
    area = inside.sum() * dx**2
    perimeter = interface_perimeter(x, inside, np.full(len(x), dx**2), dx)
    assert 2 * np.sqrt(np.pi * area) / perimeter == pytest.approx(exact, rel=0.005)


def test_surface_force_on_a_sphere_sums_to_its_area_times_2_sigma_over_R():
    """3D: a lattice sphere of radius R = 5 dx (its volume's radius) pulls
    inward with 2 sigma / R times its area 4 pi R^2, within 5 % (measured
    3.0 % low: a coarse sphere), with no net force."""
    dx, pad = 0.05, 0.15
    three = {
        **_drop(dx),
        "dim": 3,
        "gravity": [0.0, 0.0, 0.0],
        "domain": {"lo": [-pad] * 3, "hi": [1 + pad] * 3},
        "fluid": [
            {**box([0, 0, 0], [1, 1, 1]), "phase": "liquid"},
            {"sphere": {"centre": [0.5] * 3, "radius": 0.25}, "phase": "drop"},
        ],
        "wall": [
            box([-pad] * 3, [1 + pad, 1 + pad, 0.0]),
            box([-pad, -pad, 1.0], [1 + pad] * 3),
            box([-pad, -pad, 0], [0, 1 + pad, 1]),
            box([1, -pad, 0], [1 + pad, 1 + pad, 1]),
            box([0, -pad, 0], [1, 0, 1]),
            box([0, 1, 0], [1, 1 + pad, 1]),
        ],
    }
    inward, net, radius = _inward_surface_force(three)
    assert inward == pytest.approx(8 * np.pi * 1.0 * radius, rel=0.05)
    assert net <= 1e-9 * inward


def test_a_multiphase_run_restarts_bit_for_bit():
    """The phase field is state like any other: a layered tank stopped
    after 40 steps and continued from its state ends with the particles of
    the uninterrupted run, phases included."""
    from restart import assert_same_particles, run_and_restart, steps

    layers = {**LAYERS, "run": {"end_time": 0.02, "output_interval": 0.0}}
    ref, again = run_and_restart(lambda: scene.build(scene.load(layers)), lambda s: steps(s, 40))
    assert_same_particles(ref, again)
    assert np.array_equal(ref.particles.phase, again.particles.phase)


#: two layers sheared between a wall at rest (y = 0) and one moving at V (y = 1)
COUETTE_V, COUETTE_END = 1.0, 1.0


def _couette(lower: dict, dx: float = 0.1) -> dict:
    pad, w = 3 * dx, 10 * dx  # periodic along x, 10 columns
    return {
        "name": "two-layer Couette",
        "dim": 2,
        "dx": dx,
        "u_ref": COUETTE_V,
        "gravity": [0.0, 0.0],
        "domain": {"lo": [0.0, -pad], "hi": [w, 1.0 + pad], "periodic": [True, False]},
        "materials": {"lower": {"rho0": 1.0, **lower}, "upper": {"rho0": 1.0, "mu": 0.5}},
        "material": {"viscosity": "morris"},
        "run": {"end_time": COUETTE_END, "output_interval": 0.0},
        "fluid": [
            {**box([0.0, 0.0], [w, 0.5]), "phase": "lower"},
            {**box([0.0, 0.5], [w, 1.0]), "phase": "upper"},
        ],
        "wall": [
            box([0.0, -pad], [w, 0.0]),
            {**box([0.0, 1.0], [w, 1.0 + pad]), "velocity": [COUETTE_V, 0.0]},
        ],
    }


BINGHAM = {"rheology": "bingham", "K": 1.0, "tau0": 0.2, "m_reg": 100.0, "mu_max": 4.0}


@pytest.mark.parametrize(
    "lower", [{"mu": 2.0}, BINGHAM], ids=["newtonian 4:1", "bingham under newtonian"]
)
def test_two_layer_couette_matches_the_piecewise_linear_profile(lower):
    """Each phase's own viscosity model, across the interface by the harmonic
    mean: the steady profile of two layers (Newtonian mu 2 under 0.5, or a
    Bingham plastic, mu_p 1 and tau0 0.2, under the same) is the analytic
    one (:func:`.analytic.layered_couette`: interface speed 0.2 V or
    0.267 V). At 10 layers (dx = 0.1) within 1 % of V: measured 0.20 % and
    0.53 % at 1 s, 0.20 % and 0.56 % at 2 s (steady), 0.10 % and 0.30 % at 20 layers
    (the harmonic mean across the interface row is first order in dx)."""
    sim = scene.build(scene.load(_couette(lower)))
    phase = sim.scheme.phases[0]
    sim.run()
    pa = sim.particles
    y, u = pa.x[pa.fluid, 1], pa.v[pa.fluid, 0]
    exact, _ = layered_couette(
        y, COUETTE_V, [(0.5, phase.rheology if lower is BINGHAM else 2.0), (0.5, 0.5)]
    )
    assert np.abs(u - exact).max() < 0.01 * COUETTE_V


def _rates(data: dict):
    """``id -> (dv_dt, drho_dt)`` of the fluid rows at the scene's start, and
    the particles."""
    sim = scene.build(scene.load(data))
    sim.model.rates()
    pa, work = sim.particles, sim.model.work
    rows = zip(pa.id, work.dv_dt.copy(), work.drho_dt.copy(), pa.fluid)
    return {i: (a, r) for i, a, r, f in rows if f}, pa


def _stirred(water_v, air_v, **changes) -> dict:
    water, air = LAYERS["fluid"]
    return {
        **LAYERS,
        "fluid": [{**water, "velocity": water_v}, {**air, "velocity": air_v}],
        **changes,
    }


@pytest.mark.parametrize("ratio, felt", [(100.0, False), (0.0, True)])
def test_a_heavy_phase_leaves_a_light_one_out_of_its_continuity_from_the_one_way_ratio(ratio, felt):
    """With ``one_way_ratio = 100`` the water (1000 x the air's density)
    leaves the air out of its continuity sum: the density rates of the water
    away from the walls (whose ghost velocities average the air's too) are
    bit for bit the same whatever the air's velocity, while the air's
    change with the water's; the water's accelerations still feel the air.
    Two-way (ratio 0) the water's first rows' density rates feel the air."""
    method = {"method": {"one_way_ratio": ratio}}
    base, pa = _rates(_stirred([0.3, -0.2], [-0.5, 0.4], **method))
    air_moved, _ = _rates(_stirred([0.3, -0.2], [0.6, 0.1], **method))
    water_moved, _ = _rates(_stirred([-0.1, 0.2], [-0.5, 0.4], **method))
    x, y = pa.x[:, 0], pa.x[:, 1]
    inner = (np.abs(x - 0.5) < 0.2) & (y > 0.25)  # beyond the walls' support (3 h = 0.195 m)
    water = [i for i, k, f, c in zip(pa.id, pa.phase, pa.fluid, inner) if f and c and k == 0]
    air = [i for i, k, f, c in zip(pa.id, pa.phase, pa.fluid, inner) if f and c and k == 1]
    assert all(base[i][1] == air_moved[i][1] for i in water) != felt
    assert not all(np.array_equal(base[i][0], air_moved[i][0]) for i in water)
    assert not all(base[i][1] == water_moved[i][1] for i in air)


def test_a_phase_s_own_guard_density_judges_its_particles():
    """``guard_density`` in ``[materials.air]`` replaces the run's for the air:
    a bound no particle can meet stops the run at once, naming the phase
    (the water's bound, the run's 10 %, is met)."""
    tight = {"rho0": 1.0, "mu": 1e-5, "guard_density": 1e-12}
    run = {"end_time": 0.005, "output_interval": 0.0}
    sim = scene.build(scene.load(_with(materials={**LAYERS["materials"], "air": tight}, run=run)))
    with pytest.raises(BlowUp, match="> 1e-12 \\(phase 'air'\\)"):
        sim.run()
    assert sim.scheme.phases[1].guard_density == 1e-12


def test_the_acoustic_step_takes_a_squeezed_phase_s_own_sound_speed():
    """With several phases the acoustic limit is ``h / (c + |u|)`` with ``c``
    the largest of ``c0`` and the particles' ``c0 (rho / rho0)^((gamma -
    1) / 2)`` (the Tait law's ``sqrt(dp / drho)``): one air particle at 2
    rho0 (gamma 7: ``c = 8 c0``) shortens it 8 times, exactly; a rarefied
    one (0.5 rho0) leaves ``c0``; with one phase ``c0`` always."""
    sim = scene.build(scene.load(LAYERS))
    pa, sc = sim.particles, sim.scheme
    pa.rho[:] = sc.reference_density(pa)  # not the hydrostatic start's: its c is 1.007 c0
    at_rest = sim.step_limits(0.0, 0.0)["acoustic"]
    assert at_rest == pytest.approx(sc.h / sc.c0, rel=1e-14)
    (air,) = np.flatnonzero(pa.fluid & (pa.phase == 1))[:1]
    pa.rho[air] = 0.5
    assert sim.step_limits(0.0, 0.0)["acoustic"] == at_rest
    pa.rho[air] = 2.0
    assert sim.step_limits(0.0, 0.0)["acoustic"] == pytest.approx(at_rest / 8, rel=1e-12)
    one = {k: v for k, v in LAYERS.items() if k != "materials"}
    one["fluid"] = [{"box": {"lo": [0.0, 0.0], "hi": [1.0, 0.5]}}]
    single = scene.build(scene.load(one))
    single.particles.rho[0] *= 2.0
    assert single.step_limits(0.0, 0.0)["acoustic"] == pytest.approx(
        single.scheme.h / single.scheme.c0
    )
