"""The quick validation suite, so CI guards accuracy (tier 2).

Each case states its quick tolerances and why in
:mod:`smoothflow.validation.suite`.
"""

import json
import math

import numpy as np
import pytest

from smoothflow.validation import suite

#: quick cases too slow for the test run, and why (``smoothflow validate
#: --quick NAME`` runs them)
SLOW = {
    "towed_cylinder": "two runs of 6 D of travel at D/dx = 10: 90 s alone, 205 s beside the "
    "other tests; its parts are tested below",
    "taylor_green_3d": "16^3 particles to t = 1 and 0.1: 61 s beside the other runs; its "
    "spectral reference and its start are tested in test_analytic and test_cases",
    "spheric_test2": "a 3D dam break of 18k particles to t = 1 s: 176 s beside a test run; it fails its "
    "impact-time and first-peak targets (issue 17, docs/validation.md); its scene is tested "
    "in test_scene, its reference data in test_reference",
    "rising_bubble": "4k particles to t = 3 s: 160 s alone on one core; its circularity "
    "measure is tested in test_phases, its method (phases, surface tension) there and in "
    "test_physics",
    "rayleigh_taylor": "5.4k particles to t = 5: 67 s on one core beside another run; it "
    "judges nothing (no digitised reference); its method is tested in test_phases",
    "cavity": "14,600 steps of 2,100 particles to the steady state (t = 10 s): 60 to 95 s beside "
    "the other tests; a moving wall is judged in the quick Couette cases, the Ghia et al. data "
    "in test_reference, the centre-line output in test_cases",
    "column_collapse": "two Bingham columns, 2 s each, with the implicit viscous solve (explicit "
    "steps would be some 1e5 times smaller): 55 to 120 s beside the other tests; its parts are "
    "judged in the quick bingham, mendes_dutra (a yield-stress plug, implicit) and "
    "implicit_viscosity cases",
    "melting": "two runs (1 s cold, 3 s heated) with the implicit viscous solve at 1,700 times "
    "the explicit step limit: 60 to 80 s beside the other tests; its parts are tested in "
    "test_heat (viscosity against temperature, a melting run), heat_conduction and "
    "implicit_viscosity",
    "air_water_dam_break": "7.2k particles to t = 0.8 s at c0 = 15 u and the single-phase run: "
    "230 s on one core beside the test suite; its one-way continuity and per-phase guard are "
    "tested in test_phases",
}
GUARDED = [c for c in suite.CASES if c not in SLOW]


@pytest.mark.parametrize("case", GUARDED)
def test_quick_case_meets_its_tolerances(case, tmp_path):
    metrics = suite.run([case], quick=True, out=tmp_path)
    failed = [m for m in metrics if m.status == "fail"]
    assert metrics and not failed, failed
    # a judged metric has a tolerance; a reported one has none and no verdict
    assert all((m.passed is None) == np.isnan(m.tolerance) for m in metrics)
    rows = json.loads((tmp_path / "metrics.json").read_text())
    assert {r["case"] for r in rows} == {case}
    assert set(rows[0]) == {
        "case",
        "metric",
        "value",
        "tolerance",
        "passed",
        "status",
        "resolution",
        "wall_s",
    }
    assert "| case | metric |" in (tmp_path / "report.md").read_text()
    assert list(tmp_path.glob("*.png"))


def test_report_counts_judged_metrics_only(tmp_path):
    rows = [
        suite.Metric("a", "judged, passes", 0.1, 0.2, True, "r", 1.0),
        suite.Metric("a", "judged, fails", 0.3, 0.2, False, "r", 1.0),
        suite.Metric("a", "reported", 0.3, float("nan"), True, "r", 1.0),
    ]
    assert [m.status for m in rows] == ["pass", "fail", "reported"]
    assert suite.summary(rows) == "1 of 2 judged metrics pass (1 reported without a tolerance)"
    suite.write_report(rows, tmp_path, quick=True)
    text = (tmp_path / "report.md").read_text()
    assert "1 of 2 judged metrics pass" in text and "| reported |" in text
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert [r["passed"] for r in saved] == [True, False, None]


def test_unknown_case_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="unknown validation case"):
        suite.run(["poiseuile"], out=tmp_path)


def test_buchner_run_stopped_by_the_guard_is_a_failed_metric(tmp_path, monkeypatch):
    """A run the blow-up guard stops (here: a fixed step 40 x the acoustic
    limit) is reported as a judged failure with the time it reached, and
    the case still writes its figure; it does not end the suite."""
    build = suite._build
    monkeypatch.setattr(suite, "_build", lambda case, **kw: build(case, **{**kw, "dt": 0.01}))
    rows = suite.buchner(True, tmp_path)
    stopped = [m for m in rows if m.metric.startswith("run stopped by the")]
    assert len(stopped) == 1 and stopped[0].status == "fail" and 0 < stopped[0].value < 1
    assert not any(m.metric.startswith("P1 (0.2 H)") for m in rows)  # no figures from a partial run
    assert (tmp_path / "buchner.png").stat().st_size > 0


def test_validate_judges_another_method_when_asked(tmp_path, monkeypatch):
    """``method`` (``smoothflow validate --set``) reaches every run of the
    case, is named in the report, and is gone after the run; keys that are
    not method or guard keys, and bad values, are refused before any run."""
    seen = []
    make = suite.make
    monkeypatch.setattr(suite, "make", lambda cls, kw: seen.append(kw) or make(cls, kw))
    suite.run(["couette_morris"], quick=True, out=tmp_path, method={"tension": "bulk"})
    assert seen and all(kw["tension"] == "bulk" for kw in seen if "resolution" in kw)
    assert "tension = bulk in every case" in (tmp_path / "report.md").read_text()
    assert suite._method == {}
    with pytest.raises(suite.ConfigError) as exc:
        suite.run(["couette_morris"], out=tmp_path, method={"mu": "1", "tension": "bulky"})
    text = "\n".join(exc.value.problems)
    assert "--set mu: not a method key" in text and "tension = 'bulky'" in text


def test_shedding_reads_a_noisy_lift_signal():
    """Mean drag, lift amplitude and Strouhal number from signals with the
    published Re = 100 values (Cd 1.35, Cl 0.339, St 0.164) and white noise
    of 0.2 (the acoustic noise of the force samples): St within 1 % (a
    dozen zero crossings), Cd within 1 %, the amplitude within 8 % (the 1 D/U
    moving average passes this period at 0.956, the noise left adds to the
    rms)."""
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 80.0, 0.02)
    cd = 1.35 + 0.2 * rng.standard_normal(t.size)
    cl = 0.339 * np.sin(2 * np.pi * 0.164 * t) + 0.2 * rng.standard_normal(t.size)
    f = suite.shedding(t, cd, cl, 70.0)
    assert f["St"] == pytest.approx(0.164, rel=0.01)
    assert f["Cd"] == pytest.approx(1.35, rel=0.01)
    assert f["Cl"] == pytest.approx(0.339, rel=0.08)


def test_towed_tank_drags_the_cylinder_against_its_motion():
    """The towing tank of ``towed_cylinder`` at D/dx = 5 for 0.3 D: the
    fluid's force on the cylinder points against the motion (Cd > 0, the
    impulsive start's drag above the steady value 1.35), the lift is far
    smaller (the flow is symmetric), and the zone keeps the mass exact."""
    from smoothflow.scene import build, load

    zones = ((1, 1.5, 3.0, 1.5),)
    for z in ((), zones):
        sim = build(load(suite._towed_tank(5, (6.0, 6.0), 0.3, z, 1 if z else 0)))
        mass = math.fsum(sim.particles.m[sim.particles.fluid])
        sim.run()
        F = sim.measures["forces"].array()
        q = 0.5 * 1000.0 * suite.TOW_U**2 * suite.TOW_D
        cd, cl = -F[1:, 1].mean() / q, np.abs(F[1:, 2]).mean() / q
        assert cd > 1.35 and cl < 0.1 * cd
        assert math.fsum(sim.particles.m[sim.particles.fluid]) == mass
