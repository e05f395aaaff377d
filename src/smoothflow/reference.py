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


def martin_moyce(which: str = "pysph") -> np.ndarray:
    """Martin & Moyce (1952) surge front, column height 2a: rows (T, Z) with
    T = t sqrt(2 g / a), Z = z / a."""
    return load(MARTIN_MOYCE[which])[1]
