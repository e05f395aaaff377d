"""The shipped reference tables load as their sources describe them."""

import numpy as np
import pytest

from smoothflow.reference import buchner_pressure, ghia, martin_moyce


def test_ghia_centre_lines_are_interior_sorted_and_physical():
    for Re in (100, 1000):
        y, u = ghia("u", Re)
        x, v = ghia("v", Re)
        assert len(y) == len(x) == 15  # 17 tabulated points less the two walls
        assert np.all(np.diff(y) > 0) and np.all((y > 0) & (y < 1))
        # the primary vortex turns the flow back below the lid: u < 0 low in
        # the cavity, u > 0 near the lid; v > 0 on the upstream side
        assert u.min() < -0.15 and u[-1] > 0.4
        assert v.max() > 0.15 and v.min() < -0.2
    # Ghia Table I, Re = 100, y = 0.5: u = -0.20581 (read from the file)
    y, u = ghia("u", 100)
    assert u[np.argmin(abs(y - 0.5))] == pytest.approx(-0.20581)


def test_ghia_rejects_an_untabulated_reynolds_number():
    with pytest.raises(ValueError, match="Re = 250.*100, 400, 1000"):
        ghia("u", 250)


def test_experimental_series_are_time_ordered():
    for which in ("pysph", "lethe"):
        TZ = martin_moyce(which)
        assert TZ.shape[1] == 2 and np.all(TZ[:, 1] >= 1.0)
    TP = buchner_pressure()
    assert np.all(np.diff(TP[:, 0]) >= 0)


def test_spheric_gauges_are_named_by_where_they_stand():
    """The MARIN file's "H1" and "H3" columns are swapped (reference README):
    by name, the gauge nearest the water (x = 1.488 m) wets first and the one
    behind the box (x = 0.496 m) last; the reservoir gauge starts at the
    water height 0.55 m and falls; P1 first passes 1 kPa near 0.394 s."""
    from smoothflow.reference import spheric_test2

    d = spheric_test2()
    t = d["t"]
    assert np.all(np.diff(t) > 0) and t[-1] > 7.0

    def wets(x):
        return t[np.argmax(d[f"H{x:g}"] > 0.01)]

    assert wets(1.488) < wets(0.992) < wets(0.496)
    assert d["H2.638"][0] == pytest.approx(0.55, abs=0.01) and d["H2.638"][-1] < 0.3
    assert t[np.argmax(d["P1"] > 1000.0)] == pytest.approx(0.394, abs=0.003)
