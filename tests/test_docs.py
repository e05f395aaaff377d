"""The documentation builds without a single warning, and shows what it must.

Runs ``python -m sphinx -W --keep-going -b html docs <tmp>`` as a user
would (a few seconds: nothing is simulated, the API pages only import the
package). Sphinx and myst-parser come with the test extra.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@pytest.fixture(scope="module")
def html(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs_html")
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", str(DOCS), str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if proc.returncode != 0:
        print(proc.stdout)
        print(proc.stderr)
    assert proc.returncode == 0, f"sphinx failed (exit {proc.returncode}):\n{proc.stderr[-6000:]}"
    return out


def test_every_page_is_built(html):
    for page in (
        "index",
        "user-guide",
        "parameters",
        "scenes",
        "theory",
        "validation",
        "benchmarks",
        "api",
    ):
        assert (html / f"{page}.html").is_file(), page


def test_parameter_reference_is_generated(html):
    text = (html / "parameters.html").read_text(encoding="utf-8")
    for key in ("resolution", "guard_density", "end_time", "kernel", "sample_times"):
        assert key in text, key
    # every case has its section
    from smoothflow.cases import CASES

    for name in CASES:
        assert f'id="{name.replace("_", "-")}-parameters"' in text, name


def test_validation_page_shows_its_figures(html):
    text = (html / "validation.html").read_text(encoding="utf-8")
    images = re.findall(r'<img[^>]*\ssrc="([^"]+\.png)"', text)
    assert images, "the validation page shows no PNG"
    missing = [src for src in images if not (html / src).is_file()]
    assert not missing, f"images referenced but not in the output: {missing}"


def test_api_documents_the_numba_core(html):
    text = (html / "api.html").read_text(encoding="utf-8")
    for name in (
        "smoothflow._core.physics2d.momentum",
        "smoothflow._core.physics.PairParams",
        "smoothflow.model.Model",
        "smoothflow._core.kernels.kernel",
        "smoothflow.simulation.Simulation",
        "smoothflow.params.NumericsParams",
        "smoothflow.incompressible.Projection",
        "smoothflow._core.projection.ppe_product",
    ):
        assert f'id="{name}"' in text, name
