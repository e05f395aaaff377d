"""Heat conduction and the temperature-dependent viscosity (tier 1)."""

import numpy as np
import pytest
from scipy.special import erf

from smoothflow import scene
from smoothflow._core import physics as core
from smoothflow.cli import main
from smoothflow.domain import Domain
from smoothflow.geometry import lattice
from smoothflow.model import Model
from smoothflow.output import read_h5
from smoothflow.params import ConfigError, NumericsParams, make
from smoothflow.particles import FLUID, WALL, Particles
from smoothflow.physics import Heat
from smoothflow.render import snapshots
from smoothflow.rheology import Rheology
from smoothflow.scheme import Scheme
from smoothflow.simulation import Simulation
from smoothflow.timestep import CFL, TimeStepPolicy
from smoothflow.validation.suite import _heat_scene


def test_temperature_scales_every_viscosity_parameter():
    """mu(gamma_dot, T) = exp(-beta_T (T - T_ref)) mu(gamma_dot): the
    factor is exact for each particle, and walls stay untouched."""
    grad_v = np.zeros((4, 2, 2))
    grad_v[:, 0, 1] = 0.3
    kind = np.array([0, 0, 0, 1], np.int8)
    T = np.array([273.0, 300.0, 373.0, 500.0])
    r = Rheology("bingham", K=1.0, tau0=50.0, m=100.0)
    sigma, mu = np.zeros((4, 2, 2)), np.zeros(4)
    core.generalised_stress(grad_v, kind, *r.args(), T, 0.05, 273.0, sigma, mu)
    expected = r(0.3) * np.exp(-0.05 * (T[:3] - 273.0))
    np.testing.assert_allclose(mu[:3], expected, rtol=1e-12)
    np.testing.assert_allclose(sigma[:3, 0, 1], expected * 0.3, rtol=1e-12)
    assert mu[3] == 0.0


def _wave(res: int):
    sim = scene.build(scene.load(_heat_scene(res, True, 1.0)))
    pa = sim.particles
    pa.T[:] = 300.0 + 10.0 * np.sin(2 * np.pi * pa.x[:, 1])
    return sim


def test_heat_is_conserved_and_a_wave_decays_at_the_analytic_rate():
    """Periodic wave T = 300 + 10 sin(2 pi y), chi = 1e-3 m^2/s: after
    t = 2.5 s (a tenth of the e-folding time; the amplitude has fallen by
    0.94, nine times the tolerance) the amplitude is 10 exp(-chi (2 pi)^2 t)
    within 1 % of the initial amplitude (measured 0.65 % after one e-folding
    time at 1 m/dx = 20, validation case heat_conduction); the antisymmetric
    pair form keeps the total heat to round-off."""
    sim = _wave(20)
    sim.t_end = 2.5
    heat0 = sim.particles.T.sum()
    sim.run()
    pa = sim.particles
    amp = 2 * np.mean((pa.T - 300.0) * np.sin(2 * np.pi * pa.x[:, 1]))
    assert abs(amp - 10.0 * np.exp(-1e-3 * (2 * np.pi) ** 2 * 2.5)) < 0.1
    assert pa.T.sum() == pytest.approx(heat0, rel=1e-13)
    assert sim.stats.limit_counts.keys() == {"acoustic"}


def test_heat_conduction_in_3d():
    """A wave along z in a periodic 3D box, 10 particles per wavelength:
    after one e-folding time its amplitude is within 3 % of the initial one
    from 10 exp(-1) (measured 1.8 %, 0.8 % at 16 per wavelength: first
    order, as in 2D), and the heat is conserved."""
    dx, heat = 0.1, Heat(k=1.0, c_p=1.0)
    x = lattice([0.0] * 3, [1.0] * 3, dx)
    pa = Particles(
        x=x,
        v=0.0,
        m=1000 * dx**3,
        rho=1000.0,
        kind=FLUID,
        T=300 + 10 * np.sin(2 * np.pi * x[:, 2]),
        k=1.0,
    )
    scheme = Scheme(
        dim=3,
        h=dx,
        c0=1.0,
        kernel="quintic",
        viscosity="none",
        g=(0.0, 0.0, 0.0),
        diffusion="none",
        heat=heat,
        dx=dx,
    )
    chi = heat.diffusivity(1000.0)
    sim = Simulation(
        Model(pa, Domain([0.0] * 3, [1.0] * 3, [True] * 3), scheme),
        1 / (chi * (2 * np.pi) ** 2),
        TimeStepPolicy(),
    )
    heat0 = pa.T.sum()
    sim.run()
    pa = sim.particles
    amp = 2 * np.mean((pa.T - 300.0) * np.sin(2 * np.pi * pa.x[:, 2]))
    assert abs(amp - 10.0 * np.exp(-1.0)) < 0.3
    assert pa.T.sum() == pytest.approx(heat0, rel=1e-13)


def test_a_wall_at_fixed_temperature_sits_on_the_wall_surface():
    """Floor at 350 K under fluid at 300 K: the erf solution of the
    semi-infinite solid within 1 % of the jump after 25 s, when the heat
    has reached 3 spacings deep (measured 0.61 %; after 10 s, 2 spacings,
    1.3 %: the first-order SPH Laplacian across a steep profile; the ghost
    temperatures put the floor on the wall surface; without them it sits
    half a spacing lower and the error is about 10 %); the floor keeps its
    temperature."""
    sim = scene.build(scene.load(_heat_scene(20, False, 25.0)))
    pa = sim.particles
    floor = (pa.kind == WALL) & (pa.x[:, 1] < 0)
    lid = (pa.kind == WALL) & (pa.x[:, 1] > 1)
    assert (pa.k[floor] > 0).all() and (pa.k[lid] == 0).all() and (pa.T[floor] == 350.0).all()
    sim.run()
    pa = sim.particles
    f = pa.fluid
    exact = 350.0 - 50.0 * erf(pa.x[f, 1] / (2 * np.sqrt(1e-3 * sim.t)))
    assert np.abs(pa.T[f] - exact).max() < 0.5
    assert (pa.T[pa.kind == WALL][pa.x[pa.kind == WALL, 1] < 0] == 350.0).all()


def test_the_thermal_time_step_limit_binds_when_conduction_is_fast():
    sim = _wave(20)
    k = 20.0  # chi = 0.02 m^2/s: 0.125 h^2 / chi = 1.6e-2 s, below the acoustic 0.05 / 1 s
    sim.particles.k[:] = k  # the thermal limit takes the largest conductivity of the fluid
    sim.t_end = 0.03  # several whole steps before the last is shortened
    sim.run()
    assert set(sim.stats.limit_counts) == {"thermal"}
    assert sim.stats.dt_max == pytest.approx(CFL * 0.125 * 0.05**2 / 0.02, rel=1e-6)


def test_particles_carry_temperature_and_conductivity_together():
    with pytest.raises(ValueError, match="T and k go together"):
        Particles(x=np.zeros((2, 2)), v=0.0, m=1.0, rho=1.0, kind=FLUID, T=300.0)
    a = Particles(x=np.zeros((2, 2)), v=0.0, m=1.0, rho=1.0, kind=FLUID, T=300.0, k=0.6)
    b = Particles(x=np.ones((3, 2)), v=0.0, m=1.0, rho=1.0, kind=WALL)
    both = Particles.concat(a, b)
    assert both.T.tolist() == [300.0, 300.0, 0.0, 0.0, 0.0] and both.k.tolist() == [
        0.6,
        0.6,
        0,
        0,
        0,
    ]
    assert "T" not in b.arrays() and "T" in both.arrays()


@pytest.mark.parametrize(
    "values, message",
    [
        (
            {"beta_T": 0.05},
            "beta_T = 0.05: a temperature-dependent viscosity needs heat = cleary_monaghan",
        ),
        (
            {"heat": "cleary_monaghan", "beta_T": 0.05, "viscosity": "morris"},
            "viscosity = 'morris': a temperature",
        ),
        (
            {"heat": "cleary_monaghan", "beta_T": 0.05, "lam": 0.0},
            "lam = 0.0: a temperature-dependent",
        ),
        ({"heat": "conduction"}, "heat = 'conduction': not allowed; one of none, cleary_monaghan"),
        (
            {"heat": "cleary_monaghan", "conductivity": 0.0},
            "conductivity = 0.0: out of range; must be > 0.0",
        ),
        ({"heat": "cleary_monaghan", "beta_T": 2.0}, "beta_T = 2.0: out of range"),
    ],
)
def test_bad_heat_parameters_are_clear_errors(values, message):
    with pytest.raises(ConfigError) as err:
        make(NumericsParams, values)
    assert any(p.startswith(message) for p in err.value.problems), err.value.problems


def test_scene_temperatures_are_checked_and_placed():
    bad = _heat_scene(10, False, 1.0)
    bad["material"]["heat"] = "none"
    with pytest.raises(
        ConfigError, match=r"wall\[0\]\.temperature = 350.0: needs heat = 'cleary_monaghan'"
    ):
        scene.load(bad)
    bad = _heat_scene(10, False, 1.0)
    bad["fluid"][0]["temperature"] = -5
    with pytest.raises(ConfigError, match=r"fluid\[0\]\.temperature = -5.0: must be >= 0"):
        scene.load(bad)
    good = _heat_scene(20, False, 1.0)
    good["fluid"][0]["temperature"] = 320.0
    pa = scene.build(scene.load(good)).particles
    assert (pa.T[pa.fluid] == 320.0).all() and (pa.k[pa.fluid] == 1.0).all()


def test_melting_run_writes_temperature_restarts_and_renders(tmp_path):
    """A short melting run through the CLI: snapshots carry the
    temperature (VTU name with its unit), the heat integrals are written,
    the temperature movie renders, and a run extended by ``--restart``
    ends with the very temperatures and positions of one run straight
    through."""
    sets = ["--set", "resolution=6", "--set", "output_interval=0.01"]
    out, straight = tmp_path / "melt", tmp_path / "straight"
    assert (
        main(["run", "melting", "--quiet", "--out", str(out), "--set", "end_time=0.02", *sets]) == 0
    )
    fields, _ = read_h5(snapshots(out)[-1])
    assert (
        fields["T"].max() == pytest.approx(373.15)
        and fields["T"][fields["kind"] == 0].min() >= 273.15 - 1e-9
    )
    assert "temperature [K]" in (out / "vtk" / "particles_00002.vtu").read_text(errors="ignore")
    header = (out / "integrals.csv").read_text().splitlines()[0]
    assert header.endswith("heat_J,mean_T_K")
    assert main(["render", str(out), "--field", "temperature", "--format", "png"]) == 0
    assert len(list((out / "render" / "temperature").glob("*.png"))) == 3
    assert main(["run", "--restart", str(out), "--quiet", "--set", "end_time=0.03"]) == 0
    assert (
        main(["run", "melting", "--quiet", "--out", str(straight), "--set", "end_time=0.03", *sets])
        == 0
    )
    a, _ = read_h5(snapshots(out)[-1])
    b, attrs = read_h5(snapshots(straight)[-1])
    assert attrs["t"] == pytest.approx(0.03)
    np.testing.assert_array_equal(a["T"], b["T"])
    np.testing.assert_array_equal(a["x"], b["x"])
    assert not np.array_equal(a["T"], fields["T"])  # the heat went on conducting after the restart
    dry = tmp_path / "dry"
    assert (
        main(
            [
                "run",
                "dam_break",
                "--quiet",
                "--out",
                str(dry),
                "--set",
                "resolution=6",
                "--set",
                "end_time=0.01",
            ]
        )
        == 0
    )
    assert main(["render", str(dry), "--field", "temperature"]) == 2
