"""``smoothflow bench`` measures what it says (its numbers are not checked
here: timings live in the benchmark output, never in tests)."""

import json
import time

import pytest

from smoothflow.bench import STAGES, measure
from smoothflow.cli import main


def test_measure_reports_every_stage_of_a_real_run():
    r = measure("dam_break", 10, steps=5, threads=None, t_spawn=time.time())
    # a/dx = 10: a 10 x 20 column; tank 40 x 25 spacings inside 3 wall layers
    assert r["fluid"] == 200 and r["particles"] == 200 + 3 * (40 + 6) + 2 * 3 * 25
    assert r["steps"] == 5 and r["simulated_s"] > 0
    assert set(r["stages_ms"]) == set(STAGES) | {"integration_and_python"}
    # the stages are parts of the step: none negative, together not above it
    assert all(v >= 0 for k, v in r["stages_ms"].items() if k != "integration_and_python")
    assert (
        sum(v for k, v in r["stages_ms"].items() if k != "integration_and_python")
        <= r["ms_per_step"] + 1e-9
    )
    assert r["stages_ms"]["velocity_gradient"] > 0 and r["stages_ms"]["momentum"] > 0
    assert (
        r["pairs_per_particle"] > 10
    )  # quintic, h = dx: about 28 within 3h, fewer at walls and surface
    assert r["particle_steps_per_s"] == pytest.approx(r["particles"] * 5 / r["wall_s"], rel=0.01)
    assert r["threading_layer"] in ("tbb", "omp", "workqueue")


def test_bench_command_writes_json(tmp_path):
    path = tmp_path / "bench.json"
    args = ["bench", "--size", "S", "--dim", "2", "--steps", "2", "--no-start-up"]
    assert main([*args, "--json", str(path)]) == 0
    rows = json.loads(path.read_text())
    assert [r["workload"] for r in rows] == ["2D S"]
    assert rows[0]["steps"] == 2 and rows[0]["particles"] > 10_000  # S: about 12k
    assert "cold_start_s" not in rows[0]  # the start-up timings cost a compilation: skipped
