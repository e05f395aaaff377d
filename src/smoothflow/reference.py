"""Published reference data shipped with the package (copied verbatim from
``shared/reference/``; each file's header names its source)."""

from __future__ import annotations

from importlib import resources

import numpy as np

MARTIN_MOYCE = {
    "pysph": "dambreak_surge_MartinMoyce1952_n2_a2.25in_pysph.csv",
    "lethe": "dambreak_surge_MartinMoyce1952_n2_lethe.csv",
}


def load(name: str) -> tuple[list[str], np.ndarray]:
    """Column names and data of a reference CSV (``#`` lines are comments)."""
    text = resources.files("smoothflow.data").joinpath(name).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return header, data


def buchner_pressure() -> np.ndarray:
    """Buchner (2002) impact-wall pressure, dam break H x 2H in a tank
    5.366 H long: rows (T, P), T = t sqrt(g/H), P = p/(rho g H), sorted by T
    (the digitised points are not time-ordered in the file)."""
    data = load("dambreak2d_pressure_Buchner2002_P1_pysph.csv")[1]
    return data[np.argsort(data[:, 0], kind="stable")]


def marrone_pressure() -> dict[str, np.ndarray]:
    """Marrone et al. (2011) delta-SPH impact-wall pressure at H/dx = 40, 80
    and 320 with Buchner's measurement, on one time base: columns ``T``
    (t sqrt(g/H)), ``exp``, ``h40``, ``h80``, ``h320`` (P = p/(rho g H))."""
    header, data = load("dambreak2d_pressure_P1_Marrone2011_deltaSPH_trixi.csv")
    cols = dict(zip(header, data.T))
    cols["T"] = cols.pop("time")
    return cols


def martin_moyce(which: str = "pysph") -> np.ndarray:
    """Martin & Moyce (1952) surge front, column height 2a: rows (T, Z) with
    T = t sqrt(2 g / a), Z = z / a."""
    return load(MARTIN_MOYCE[which])[1]


GHIA = {
    "u": "cavity_Ghia1982_TableI_u_vertical_centerline.csv",
    "v": "cavity_Ghia1982_TableII_v_horizontal_centerline.csv",
}


def ghia(component: str, Re: float) -> tuple[np.ndarray, np.ndarray]:
    """Ghia, Ghia & Shin (1982) lid-driven cavity centre lines, U = L = 1:
    ``"u"`` gives (y, u) along x = 1/2 (Table I), ``"v"`` gives (x, v) along
    y = 1/2 (Table II), sorted by position, without the wall end points
    (where the values are the boundary condition)."""
    header, data = load(GHIA[component])
    column = f"Re{Re:g}"
    if column not in header:
        tabulated = [c[2:] for c in header[2:]]
        raise ValueError(f"Re = {Re:g}: Ghia et al. tabulate Re = {', '.join(tabulated)} only")
    s, value = data[:, 1], data[:, header.index(column)]
    order = np.argsort(s)
    interior = (s[order] > 0.0) & (s[order] < 1.0)
    return s[order][interior], value[order][interior]


#: SPHERIC Test 2 height gauges: x on the tank's centre line [m] -> the
#: measured file's column (its "H1" and "H3" labels are swapped: the column
#: headed H1 wets first, so it is the gauge nearest the reservoir)
SPHERIC_GAUGE_COLUMNS = {
    0.496: "H3_m_filelabel_x0.496",
    0.992: "H2_m_x0.992",
    1.488: "H1_m_filelabel_x1.488",
    2.638: "H4_m_x2.638_reservoir",
}


def spheric_test2() -> dict[str, np.ndarray]:
    """SPHERIC Test 2, the MARIN 3D dam break against a box (Kleefsman et
    al. 2005): ``t`` [s], pressures ``P1`` ... ``P8`` [Pa] and water heights
    ``H0.496``, ``H0.992``, ``H1.488``, ``H2.638`` [m] named by the gauge's x
    (:data:`SPHERIC_GAUGE_COLUMNS`)."""
    header, data = load("spheric_test2_MARIN_exp_P1-P8_H1-H4.csv")
    cols = dict(zip(header, data.T))
    out = {"t": cols["t_s"]}
    out.update({f"P{k}": cols[f"P{k}_Pa"] for k in range(1, 9)})
    out.update({f"H{x:g}": cols[c] for x, c in SPHERIC_GAUGE_COLUMNS.items()})
    return out
