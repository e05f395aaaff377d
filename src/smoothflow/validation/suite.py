"""``smoothflow validate``: run cases, compare with references, report.

Each case is a function ``(quick, out) -> list[Metric]`` registered in
:data:`CASES`; it runs the solver with the project's default scheme (a case
chooses only the viscous formulation and its physical inputs), compares with
an analytic solution or published data, and draws one PNG. The runner writes
``report.md`` and ``metrics.json`` and passes only if every metric does.

Tolerances for ``--quick`` (coarse resolutions, used by the test suite) are
stated next to each case with the reason; the full-resolution targets are
those of the validation issue.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..cases import CASES as RUN_CASES
from ..output import pyplot, save_figure
from ..params import ConfigError, GuardParams, MethodParams, NumericsParams, make
from ..schedules import TimeInterval


@dataclass
class Metric:
    """One measured quantity of a validation case.

    A metric with a tolerance is judged (``passed`` True or False); one
    without (``tolerance`` NaN) is reported only: ``passed`` is None and its
    :attr:`status` is ``reported``, and it counts neither as passed nor as
    failed."""

    case: str
    metric: str
    value: float
    tolerance: float
    passed: bool | None
    resolution: str
    wall_s: float

    def __post_init__(self):
        self.value, self.tolerance, self.wall_s = (
            float(self.value),
            float(self.tolerance),
            float(self.wall_s),
        )
        self.passed = None if np.isnan(self.tolerance) else bool(self.passed)

    @property
    def status(self) -> str:
        """``pass``, ``fail`` or ``reported`` (no tolerance: not judged)."""
        return "reported" if self.passed is None else ("pass" if self.passed else "fail")

    def as_json(self) -> dict:
        """The fields and the status, with a missing tolerance (NaN) as null."""
        d = asdict(self)
        d["tolerance"] = None if np.isnan(self.tolerance) else self.tolerance
        d["status"] = self.status
        return d


def summary(metrics: list[Metric]) -> str:
    """``N of M judged metrics pass (K reported without a tolerance)``."""
    judged = [m for m in metrics if m.passed is not None]
    passed = sum(m.passed for m in judged)
    return (
        f"{passed} of {len(judged)} judged metrics pass "
        f"({len(metrics) - len(judged)} reported without a tolerance)"
    )


def _save(fig, ax, path: Path, xlabel: str, ylabel: str, title: str = "") -> None:
    """Label, save and close a validation figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    pyplot().close(fig)


#: the keys ``smoothflow validate --set`` may change in every case: the
#: method and the blow-up guard (not the physical inputs, resolutions or times)
METHOD_KEYS = tuple(f.name for cls in (MethodParams, GuardParams) for f in fields(cls))
#: the method changes of this run (:func:`run`'s ``method``)
_method: dict = {}


def _params(cls, kw: dict):
    """``make(cls, kw)`` with the run's method changes, which win over the
    case's own choices."""
    return make(cls, {**kw, **_method})


def _scene_sets() -> list[str]:
    """The run's method changes as a scene's ``--set`` items."""
    return [f"{k}={v}" for k, v in _method.items()]


def box(lo, hi) -> dict:
    """A scene's box shape table."""
    return {"box": {"lo": lo, "hi": hi}}


def _save_panels(fig, title: str, path: Path) -> None:
    """Title a figure of several panels, save it and close it."""
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)
    pyplot().close(fig)


def closed_walls(width: float, height: float, pad: float) -> list[dict]:
    """The walls, ``pad`` thick, of a closed box [0, width] x [0, height]."""
    return [
        box([-pad, -pad], [width + pad, 0.0]),
        box([-pad, height], [width + pad, height + pad]),
        box([-pad, 0.0], [0.0, height]),
        box([width, 0.0], [width + pad, height]),
    ]


def closed_planes(width: float, height: float, pad: float) -> list[dict]:
    """The walls of :func:`closed_walls` as planes, which also stop
    particles as collision walls (seed section 5)."""
    return [
        {"plane": {"point": point, "normal": normal, "thickness": pad}}
        for point, normal in (
            ([0.0, 0.0], [0.0, 1.0]),
            ([0.0, height], [0.0, -1.0]),
            ([0.0, 0.0], [1.0, 0.0]),
            ([width, 0.0], [-1.0, 0.0]),
        )
    ]


def _build(case: str, **kw):
    """The registered case with parameters ``kw``: (simulation, params)."""
    module, cls = RUN_CASES[case]
    params = _params(cls, kw)
    return module.build(params), params


def _timed(sim) -> float:
    """Run ``sim`` to its end time; wall seconds. Ctrl-C or SIGTERM stops
    the whole suite, not just this run."""
    start = time.perf_counter()
    sim.run()
    if sim.interrupted:
        raise KeyboardInterrupt
    return time.perf_counter() - start


def _run(case: str, **kw):
    sim, params = _build(case, **kw)
    return sim, params, _timed(sim)


# ---------------------------------------------------------------- channel
#: Morris et al. (1997) sampling times for L = 1 mm, nu = 1e-6 m^2/s; 1 s is steady (first mode e^-9.9)
CHANNEL_TIMES = (0.0225, 0.045, 0.1125, 1.0)


def _channel(flow: str, viscosity: str, quick: bool, out: Path) -> list[Metric]:
    """Start-up Poiseuille or Couette flow against the series solution.

    Full: L/dx = 40, targets max|u - u_exact|/u_max < 1 % (Poiseuille) or
    0.5 % (Couette) at steady state and < 2 % at the transient times.
    Quick: L/dx = 20; the same targets doubled, since the error of the
    second-order kernel sums grows about twofold from L/dx = 40 to 20."""
    res = 20 if quick else 40
    sim, p, wall = _run(
        "channel",
        flow=flow,
        viscosity=viscosity,
        resolution=res,
        sample_times=",".join(map(str, CHANNEL_TIMES)),
    )
    rec = sim.recorder
    errs = rec.errors()
    steady_tol = 0.01 if flow == "poiseuille" else 0.005
    scale = 2.0 if quick else 1.0
    name = f"{flow}_{viscosity}"
    rows = []
    for t, e in errs.items():
        tol = scale * (steady_tol if t == max(errs) else 0.02)
        label = "steady" if t == max(errs) else f"t={t:g}s"
        rows.append(
            Metric(name, f"max|u-u_exact|/u_max {label}", e, tol, e < tol, f"L/dx={res}", wall)
        )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4), dpi=110)
    from ..cases.channel import u_max

    U = u_max(p)
    yy = np.linspace(0, p.L, 200)
    for t, (y, u) in rec.profiles.items():
        ax.plot(rec.exact(yy, t) / U, yy / p.L, "k-", lw=1)
        ax.plot(u / U, y / p.L, ".", ms=3, label=f"t = {t:g} s")
    _save(
        fig,
        ax,
        out / f"{name}.png",
        "u / u_max",
        "y / L",
        f"{flow} ({viscosity} viscosity), L/dx = {res}; lines: Morris et al. 1997",
    )
    return rows


def _orders(
    case: str, what: str, resolutions, errors: dict, walls: dict, ax, xlabel: str
) -> list[Metric]:
    """Metrics and log-log plot of a convergence study: the error at each
    resolution (reported) and the observed order between the two finest,
    which must be positive (the error decreases)."""
    rows = []
    for variant, errs in errors.items():
        r = np.asarray(resolutions, float)
        orders = np.log(np.array(errs[:-1]) / np.array(errs[1:])) / np.log(r[1:] / r[:-1])
        label = ",".join(map(str, resolutions))
        for res, e in zip(resolutions, errs):
            rows.append(
                Metric(
                    case,
                    f"{what}, {variant}",
                    e,
                    float("nan"),
                    True,
                    f"{xlabel}={res}",
                    walls[variant],
                )
            )
        rows.append(
            Metric(
                case,
                f"observed order (two finest), {variant}, must be > 0",
                orders[-1],
                0.0,
                orders[-1] > 0.0,
                label,
                walls[variant],
            )
        )
        ax.loglog(
            resolutions, errs, "o-", label=f"{variant}: orders {np.round(orders, 2).tolist()}"
        )
    ref = np.array(resolutions, float)
    first = next(iter(errors.values()))[0]
    ax.loglog(ref, first * (ref[0] / ref), "k:", lw=1, label="slope 1")
    ax.loglog(ref, first * (ref[0] / ref) ** 2, "k--", lw=1, label="slope 2")
    return rows


def convergence_poiseuille(quick: bool, out: Path) -> list[Metric]:
    """Observed order of the steady Poiseuille error, both viscous forms.

    L/dx = 10, 20, 40 (quick: 6, 12, 18; the cost grows as (L/dx)^4, the
    viscous step limit being h^2 / nu), error max|u - u_exact|/u_max at
    t = 1 s (steady). The issue asks for the order to be reported; the only
    check is that the error decreases (order > 0) between the two finest
    resolutions."""
    resolutions = (6, 12, 18) if quick else (10, 20, 40)
    errors, walls = {}, {}
    for viscosity in ("stress", "morris"):
        errors[viscosity], walls[viscosity] = [], 0.0
        for res in resolutions:
            sim, p, wall = _run(
                "channel",
                flow="poiseuille",
                viscosity=viscosity,
                resolution=res,
                sample_times="1.0",
                end_time=1.0,
            )
            errors[viscosity].append(sim.recorder.errors()[1.0])
            walls[viscosity] += wall
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    rows = _orders("convergence_poiseuille", "steady error", resolutions, errors, walls, ax, "L/dx")
    _save(
        fig,
        ax,
        out / "convergence_poiseuille.png",
        "L / dx",
        "max|u - u_exact| / u_max (steady)",
        "Poiseuille flow: convergence",
    )
    return rows


def convergence_taylor_green(quick: bool, out: Path) -> list[Metric]:
    """Observed order of the Taylor-Green L2 velocity error at t = 1,
    25 x 25, 50 x 50, 100 x 100 (quick: 12, 24, 36; the 50 x 50 run is the
    quick :func:`taylor_green`'s), both viscous forms, with the same scheme
    as :func:`taylor_green`. Check: the error decreases between the two
    finest resolutions."""
    resolutions = (12, 24, 36) if quick else (25, 50, 100)
    errors, walls = {}, {}
    for viscosity in ("morris", "stress"):
        errors[viscosity], walls[viscosity] = [], 0.0
        for res in resolutions:
            e_max, e_l2, wall, _ = _taylor_green_run(res, viscosity)
            errors[viscosity].append(e_l2)
            walls[viscosity] += wall
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    rows = _orders(
        "convergence_taylor_green", "L2 velocity error at t=1", resolutions, errors, walls, ax, "N"
    )
    _save(
        fig,
        ax,
        out / "convergence_taylor_green.png",
        "particles per side N",
        "L2 velocity error at t = 1",
        "Taylor-Green vortex, Re = 100: convergence",
    )
    return rows


# ------------------------------------------------------------ Taylor-Green
#: sound speed of the Taylor-Green runs, 20 U (Mach 0.05): at Mach 0.1 the
#: acoustic oscillation of max|u| reaches 1.2 % (measured at 50 x 50: max|u|
#: swings between -0.01 % and +1.16 % of the exact decay over t in [0.5, 1]);
#: it scales with the Mach number (-0.04 % .. +0.67 % at Mach 0.05)
TAYLOR_GREEN_C0 = 20.0


def _taylor_green_run(res: int, viscosity: str):
    """One Taylor-Green run to t = 1: (|max|u| / U e^{bt} - 1|, L2 velocity
    error, wall seconds, (t, max|u|) history every 0.02)."""
    from ..cases.taylor_green import exact_velocity

    sim, params = _build("taylor_green", resolution=res, viscosity=viscosity, c0=TAYLOR_GREEN_C0)
    hist = []
    sim.add_callback(
        lambda s: hist.append((s.t, np.linalg.norm(s.particles.v, axis=1).max())), 0.02
    )
    wall = _timed(sim)
    pa = sim.particles
    ue = exact_velocity(pa.x, sim.t, params.U, params.Re)
    decay = params.U * np.exp(-8 * np.pi**2 / params.Re * sim.t)
    e_max = abs(np.linalg.norm(pa.v, axis=1).max() / decay - 1)
    e_l2 = float(np.sqrt(((pa.v - ue) ** 2).sum() / (ue**2).sum()))
    return e_max, e_l2, wall, np.array(hist)


def taylor_green(quick: bool, out: Path) -> list[Metric]:
    """Taylor-Green vortex, Re = 100, unit periodic box, to t = 1, with the
    particle shifting of Sun et al. (2017) (standard WCSPH without it loses
    54 % of max|u| at 50 x 50 from particle disorder) and c0 = 20 U
    (:data:`TAYLOR_GREEN_C0`). Judged with the Morris viscous term; the
    seed's stress form is reported beside it (full only: the quick run
    judges, and convergence_taylor_green's quick runs judge the stress form).
    Targets (full, 100 x 100): max|u| within 1 % of U e^{bt}; L2 velocity
    error below 5 %. Quick (50 x 50): max|u| within 1.5 %, L2 below 5 %;
    the 50 x 50 discretisation error is about twice the 100 x 100 one
    (L2 1.0 % against 0.75 % measured, max|u| +0.5 % to +0.7 %)."""
    res = 50 if quick else 100
    rows = []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4), dpi=110)
    for viscosity in ("morris",) if quick else ("morris", "stress"):
        e_max, e_l2, wall, hist = _taylor_green_run(res, viscosity)
        judged = viscosity == "morris"
        tol1, tol2 = ((0.015 if quick else 0.01), 0.05) if judged else (float("nan"), float("nan"))
        label = f"{res}x{res}, {viscosity}, shifting sun2017"
        rows += [
            Metric(
                "taylor_green",
                f"|max|u| / U e^(bt) - 1| at t=1 ({viscosity})",
                e_max,
                tol1,
                e_max < tol1 if judged else True,
                label,
                wall,
            ),
            Metric(
                "taylor_green",
                f"L2 velocity error at t=1 ({viscosity})",
                e_l2,
                tol2,
                e_l2 < tol2 if judged else True,
                label,
                wall,
            ),
        ]
        ax.semilogy(hist[:, 0], hist[:, 1], "-", label=f"smoothflow, {viscosity}")
    tt = np.linspace(0, 1, 50)
    ax.semilogy(tt, np.exp(-8 * np.pi**2 / 100 * tt), "k--", label="U exp(-8 pi^2 t / Re)")
    _save(
        fig,
        ax,
        out / "taylor_green.png",
        "t",
        "max |u|",
        f"Taylor-Green vortex, Re = 100, {res} x {res}",
    )
    return rows


#: 3D Taylor-Green: particles per side by ``quick``, the Reynolds numbers
#: with their end times, and the judged tolerances (see :func:`taylor_green_3d`)
TG3D_RES = {True: (16,), False: (24, 32, 48)}
TG3D_RUNS = {100.0: 1.0, 10.0: 0.1}
TG3D_TOL = {True: (0.12, 0.08), False: (0.05, 0.03)}


def _energy_run(res: int, Re: float, end: float, viscosity: str = "morris"):
    """A 3D Taylor-Green run: (t, E_k / E_k(0)) every 0.01 (Re = 10: every
    0.002), the simulation, wall seconds."""
    sim, params = _build(
        "taylor_green_3d",
        resolution=res,
        Re=Re,
        viscosity=viscosity,
        c0=TAYLOR_GREEN_C0,
        end_time=end,
    )
    hist = []

    def sample(s):
        pa = s.particles
        hist.append((s.t, 0.5 * (pa.m[:, None] * pa.v**2).sum()))

    sim.add_callback(sample, end / 50)
    wall = _timed(sim)
    h = np.array(hist)
    return h[:, 0], h[:, 1] / h[0, 1], sim, wall


def taylor_green_3d(quick: bool, out: Path) -> list[Metric]:
    """The 3D Taylor-Green vortex (Brachet et al. 1983) in the unit
    periodic box, U = 1, c0 = 20 U, Morris viscosity and shifting sun2017
    as in :func:`taylor_green`, N^3 particles, N = 24, 32, 48 (quick: 16).
    References: the kinetic energy of a pseudo-spectral solution of the
    same flow (:func:`~smoothflow.validation.analytic.taylor_green_3d_energy`,
    converged to 1e-6; no published DNS curve at this Reynolds number is in
    the reference data: Brachet's and DeBonis's are at Re = 1600 in 2 pi-box
    units, 10,000 here), and for Re = 10 the linear decay exp(-24 pi^2 t /
    Re), which that solution follows within 0.4 % to t = 0.1.

    Judged at the finest N: Re = 100 to t = 1, max over t of abs(E / E_ref - 1)
    below 5 % (E falls to 6.7 % of its start; the vortex stretching makes it
    29 % lower than the linear decay at t = 1); Re = 10 to t = 0.1, the mean
    decay rate -ln(E(0.1)) / 0.1 within 3 % of the linear one; at the other
    N these errors are reported (the trend is the convergence). The SPH
    energy decays too slowly, and the error falls with the spacing: measured
    at N = 16 and 24, 9.7 and 6.4 % at Re = 100 (first order), 5.5 and 2.7 %
    in the rate at Re = 10 (second order), so N = 48 should give about 3 and
    1 %. Quick, N = 16, three times the finest spacing: 12 % and 8 %, below
    the full targets scaled at those orders (15 % and 27 %); a viscosity off
    by a factor of two moves the Re = 10 rate by 100 %."""
    from .analytic import taylor_green_3d_energy

    rows, tol_e, tol_r = [], *TG3D_TOL[quick]
    resolutions = TG3D_RES[quick]
    fig, (ax, ax10) = pyplot().subplots(1, 2, figsize=(10, 4), dpi=110)
    for Re, end in TG3D_RUNS.items():
        t_ref = np.linspace(0.0, end, 51)
        E_ref = taylor_green_3d_energy(Re, t_ref, n=24, dt=min(4e-3, end / 50))
        linear = 24 * np.pi**2 / Re
        axis = ax if Re == 100 else ax10
        axis.semilogy(t_ref, E_ref, "k-", lw=1.5, label="spectral 24^3")
        axis.semilogy(t_ref, np.exp(-linear * t_ref), "k:", lw=1, label="linear decay")
        for res in resolutions:
            t, E, sim, wall = _energy_run(res, Re, end)
            judged = res == resolutions[-1]
            resl = f"N={res}, Re={Re:g}"
            axis.semilogy(t, E, "o-", ms=2, lw=1, label=f"smoothflow N = {res}")
            if Re == 100:
                err, tol = float(np.abs(E / np.interp(t, t_ref, E_ref) - 1).max()), tol_e
                text = f"max over t<={end:g} |E/E_spectral - 1|, Re={Re:g}"
            else:
                err, tol = abs(-np.log(E[-1]) / t[-1] / linear - 1), tol_r
                text = f"|mean decay rate to t={end:g} / (24 pi^2 / Re) - 1|, Re={Re:g}"
            tol = tol if judged else float("nan")
            rows.append(
                Metric("taylor_green_3d", text, err, tol, err < tol if judged else True, resl, wall)
            )
        axis.set(title=f"Re = {Re:g}", xlabel="t")
        axis.legend(fontsize=7)
    _save(fig, ax, out / "taylor_green_3d.png", "t", "E_k / E_k(0)", "3D Taylor-Green, Re = 100")
    return rows


#: refined Taylor-Green runs by ``quick``: the coarse resolution (the band
#: of level 1 has twice it) and the end time
REFINED_TG = {True: (40, 0.25), False: (100, 1.0)}
#: tolerance on the kinetic-energy decay rate (the issue's 2 %)
REFINED_TG_TOL = 0.02


def _decay_run(res: int, band: int, end: float):
    """A Morris Taylor-Green run at Re = 100 (c0 = 20 U), as a dict:
    ``rate`` (the slope of ln E_k against t, sampled every 0.02), ``sim``,
    ``wall`` seconds, ``mass`` (the initial fluid mass, an exactly rounded
    sum), ``momentum`` (the largest ``|total momentum| / (M U)``) and
    ``hist`` (t, E_k, momentum rows)."""
    sim, params = _build(
        "taylor_green",
        resolution=res,
        band_level=band,
        viscosity="morris",
        c0=TAYLOR_GREEN_C0,
        end_time=end,
    )
    mass = math.fsum(sim.particles.m)
    hist = []

    def sample(s):
        pa = s.particles
        mv = pa.m[:, None] * pa.v
        hist.append((s.t, 0.5 * (mv * pa.v).sum(), np.abs(mv.sum(0)).max() / mass))

    sim.add_callback(sample, 0.02)
    wall = _timed(sim)
    h = np.array(hist)
    rate = np.polyfit(h[:, 0], np.log(h[:, 1]), 1)[0]
    return dict(rate=rate, sim=sim, wall=wall, mass=mass, momentum=h[:, 2].max(), hist=h)


def refined_taylor_green(quick: bool, out: Path) -> list[Metric]:
    """Taylor-Green vortex, Re = 100, with the band 0.2 < y < 0.7 at
    refinement level 1 (:data:`~smoothflow.cases.taylor_green.BAND`: the
    flow crosses its edges, and particles split and merge there), coarse N
    x N with the band at 2N (quick: N = 40 to t = 0.25; full: N = 100 to t =
    1), against the analytic decay rate of the kinetic energy, 2b = -16
    pi^2 / Re, and (full only: 40 % of the quick case's time, 21 of 52 s) a
    uniform run at the fine spacing 2N. The rate is the
    slope of ln E_k over the run. Targets (issue 16): the rate within 2 %
    of the analytic one and of the uniform-fine run's; the fluid mass
    exact (its exactly rounded sum unchanged by every split and merge).
    Reported: the mass-weighted L2 velocity error of both runs, the error
    near the band's edges (within two coarse spacings) over the error
    elsewhere (banding: 1 is none), the largest ``|total momentum| / (M U)``
    of both (the uniform run's is round-off), the particle counts and the
    split and merge counts."""
    from ..cases.taylor_green import BAND, exact_velocity

    res, end = REFINED_TG[quick]
    exact = -16 * np.pi**2 / 100.0
    rows, resl, resf = [], f"{res}x{res}, band at level 1", f"{2 * res}x{2 * res} uniform"
    name = "refined_taylor_green"
    band = _decay_run(res, 1, end)
    runs, refs = [(band, resl)], [("analytic", exact)]
    if not quick:
        fine = _decay_run(2 * res, 0, end)
        runs.append((fine, resf))
        refs.append(("uniform-fine run", fine["rate"]))
    for label, ref in refs:
        err = abs(band["rate"] / ref - 1)
        rows.append(
            Metric(
                name,
                f"|kinetic-energy decay rate / that of the {label} - 1|, t in [0, {end:g}]",
                err,
                REFINED_TG_TOL,
                err < REFINED_TG_TOL,
                resl,
                band["wall"],
            )
        )
    dm = abs(math.fsum(band["sim"].particles.m) - band["mass"]) / band["mass"]
    rows.append(Metric(name, "|fluid mass change| / mass", dm, 0.0, dm == 0.0, resl, 0))
    errs = {}
    for run, label in runs:
        pa, t = run["sim"].particles, run["sim"].t
        ue = exact_velocity(pa.x, t, 1.0, 100.0)
        e2 = pa.m * ((pa.v - ue) ** 2).sum(1)
        errs[label] = (pa, ue, e2)
        l2 = float(np.sqrt(e2.sum() / (pa.m * (ue**2).sum(1)).sum()))
        rows += [
            Metric(name, f"mass-weighted L2 velocity error at t={t:g}", l2, np.nan, None, label, 0),
            Metric(name, "max |total momentum| / (M U)", run["momentum"], np.nan, None, label, 0),
            Metric(
                name,
                f"kinetic-energy decay rate (analytic {exact:.4f})",
                run["rate"],
                np.nan,
                None,
                label,
                run["wall"],
            ),
            Metric(name, "fluid particles at the end", pa.n, np.nan, None, label, 0),
        ]
    pa, ue, e2 = errs[resl]
    y = np.mod(pa.x[:, 1], 1.0)
    edge = np.minimum(np.abs(y - BAND[0]), np.abs(y - BAND[1])) < 2.0 / res
    banding = np.sqrt(e2[edge].sum() / pa.m[edge].sum() / (e2[~edge].sum() / pa.m[~edge].sum()))
    st = band["sim"].stats
    rows += [
        Metric(
            name,
            "rms velocity error near the band edges / elsewhere",
            banding,
            np.nan,
            None,
            resl,
            0,
        ),
        Metric(
            name,
            f"splits and merges ({st.splits} and {st.merges})",
            st.splits + st.merges,
            np.nan,
            None,
            resl,
            0,
        ),
    ]
    plt = pyplot()
    fig, (ax, ax_e) = plt.subplots(1, 2, figsize=(11, 4.4), dpi=110)
    for run, label in runs:
        h = run["hist"]
        ax.semilogy(h[:, 0], h[:, 1] / h[0, 1], label=f"{label}: rate {run['rate']:.4f}")
    tt = np.linspace(0, end, 50)
    ax.semilogy(tt, np.exp(exact * tt), "k--", label=f"exp(-16 pi^2 t / Re): {exact:.4f}")
    ax.set(xlabel="t", ylabel="E_k / E_k(0)", title="Taylor-Green, Re = 100: kinetic energy")
    ax.legend(fontsize=8)
    sc = ax_e.scatter(
        np.mod(pa.x[:, 0], 1.0),
        y,
        c=np.linalg.norm(pa.v - ue, axis=1),
        s=3 / 2.0**pa.level,
        cmap="magma",
    )
    for yb in BAND:
        ax_e.axhline(yb, color="c", ls="--", lw=1)
    fig.colorbar(sc, ax=ax_e, label=f"|u - u_exact| / U at t = {end:g}")
    ax_e.set_aspect("equal")
    ax_e.set(xlabel="x", ylabel="y", title=f"{resl} (dashed: band edges)")
    fig.tight_layout()
    fig.savefig(out / "refined_taylor_green.png")
    plt.close(fig)
    return rows


# ------------------------------------------------------------- hydrostatic
#: sound speed of the hydrostatic runs / sqrt(2 g H) (Mach 0.05 on the
#: free-fall speed; the defaults' Mach 0.1 leaves a density variation
#: gH/c0^2 = 0.5 % in the column and a bottom-pressure bias of 1.2 %,
#: measured at H/dx = 40; at Mach 0.05 the bias is 0.2-0.4 %)
HYDROSTATIC_MACH_FACTOR = 20.0


def hydrostatic(quick: bool, out: Path) -> list[Metric]:
    """Tank at rest, 5 s, H/dx = 40 and 80 (quick: H/dx = 20, 2 s), c0 = 20
    sqrt(2 g H). Targets: bottom pressure within 0.5 % of rho g H after
    settling (the mean over the last 1 s, sampled every 0.05 s); max speed
    below 1e-3 sqrt(g H) at the end; no fluid particle moves more than 0.1
    dx over the last 2 s (quick: the last 1 s). Quick tolerances: 2 % and
    2e-2 sqrt(gH), those of the core-solver issue's hydrostatic check, as
    the coarse column has not settled after 2 s; the displacement bound
    stays 0.1 dx."""
    return _hydrostatic("hydrostatic", (20,) if quick else (40, 80), quick, out, (2.0, 1.0))


def hydrostatic_3d(quick: bool, out: Path) -> list[Metric]:
    """The same in 3D: a cube of water H x H x H in a tank with walls on
    five sides (case ``hydrostatic_3d``), 5 s at H/dx = 12 and 20 (quick:
    10, 1 s, the pressure averaged and the displacement measured over the
    last 0.5 s), the targets and quick tolerances of :func:`hydrostatic`;
    the pressure is read on the vertical centre line."""
    return _hydrostatic("hydrostatic_3d", (10,) if quick else (12, 20), quick, out, (1.0, 0.5))


def _hydrostatic(case: str, resolutions, quick: bool, out: Path, times) -> list[Metric]:
    """The hydrostatic tank ``case`` at each H/dx of ``resolutions``; quick
    runs to ``times = (end, window)``."""
    from ..cases.hydrostatic import profile

    rows = []
    for res in resolutions:
        end, window = times if quick else (5.0, 2.0)
        averaged = min(1.0, window)  # the bottom pressure's averaging window
        module, cls = RUN_CASES[case]
        p = _params(cls, dict(resolution=res, end_time=end))
        p = replace(p, c0=HYDROSTATIC_MACH_FACTOR * np.sqrt(2 * p.g * p.H))
        sim = module.build(p)
        before, bottom = {}, []
        sim.add_callback(
            lambda s: before.update(x=s.particles.x.copy(), id=s.particles.id.copy()),
            TimeInterval(np.inf, start=end - window),
        )
        sim.add_callback(
            lambda s: bottom.append(profile(s, p, n=2)[1][0]),
            TimeInterval(0.05, start=end - averaged),
        )
        speeds = []  # (t, max, mean) fluid speed, for the figure

        def sample(s):
            u = np.linalg.norm(s.particles.v[s.particles.fluid], axis=1)
            speeds.append((s.t, u.max(), u.mean()))

        sim.add_callback(sample, 0.05)
        wall = _timed(sim)
        y, pr = profile(sim, p)
        scale = p.rho0 * p.g * p.H
        e_p = abs(np.mean(bottom) - scale) / scale
        pa = sim.particles
        fluid = pa.fluid
        speed = np.linalg.norm(pa.v[fluid], axis=1).max() / np.sqrt(p.g * p.H)
        x0 = np.empty_like(before["x"])
        x0[before["id"]] = before["x"]
        moved = np.linalg.norm(pa.x[fluid] - x0[pa.id[fluid]], axis=1).max() / (p.H / res)
        tol_p, tol_u = (0.02, 0.02) if quick else (0.005, 1e-3)
        resl = f"H/dx={res}"
        rows += [
            Metric(
                case,
                f"|mean p_bottom (last {averaged:g} s) - rho g H| / rho g H",
                e_p,
                tol_p,
                e_p < tol_p,
                resl,
                wall,
            ),
            Metric(case, "max|u| / sqrt(g H) at end", speed, tol_u, speed < tol_u, resl, wall),
            Metric(
                case,
                f"max displacement / dx over the last {window:g} s",
                moved,
                0.1,
                moved < 0.1,
                resl,
                wall,
            ),
        ]
        plt = pyplot()
        fig, (ax, ax_u, ax_q) = plt.subplots(1, 3, figsize=(12, 4.2), dpi=110)
        ax.plot(p.rho0 * p.g * (p.H - y) / scale, y / p.H, "k-", label="rho g (H - y)")
        ax.plot(pr / scale, y / p.H, "o", mfc="none", ms=3, label=f"smoothflow H/dx = {res}")
        ax.set_xlabel("p / rho g H")
        ax.set_ylabel("y / H")
        ax.legend(fontsize=8)
        t_u = np.array(speeds)
        ax_u.semilogy(t_u[:, 0], t_u[:, 1] / np.sqrt(p.g * p.H), label="max")
        ax_u.semilogy(t_u[:, 0], t_u[:, 2] / np.sqrt(p.g * p.H), label="mean")
        ax_u.axhline(tol_u, color="k", ls="--", lw=1, label="target for max at the end")
        ax_u.set_xlabel("t [s]")
        ax_u.set_ylabel("fluid speed / sqrt(g H)")
        ax_u.legend(fontsize=8)
        xf, vf = pa.x[fluid], pa.v[fluid]
        if p.dim == 3:  # the particles nearest the mid-plane z = W / 2
            mid = np.abs(xf[:, 2] - 0.5 * p.width * p.H) < 0.5 * p.H / res + 1e-9
            xf, vf = xf[mid], vf[mid]
        ax_q.quiver(
            xf[:, 0] / p.H,
            xf[:, 1] / p.H,
            vf[:, 0],
            vf[:, 1],
            np.linalg.norm(vf, axis=1),
            width=0.003,
        )
        ax_q.set_aspect("equal")
        ax_q.set(xlabel="x / H", ylabel="y / H", title=f"fluid velocity at t = {sim.t:g} s")
        fig.tight_layout()
        fig.savefig(out / f"{case}_{res}.png")
        plt.close(fig)
    return rows


# ---------------------------------------------------- refined hydrostatic
#: the refined tank: water depth [m], the zone of level 1 (lo, hi) [m], the
#: x of the bottom pressure readings (coarse, in the zone, coarse), the run's
#: end and the averaging window of the bottom pressure [s]
REFINED_H, REFINED_ZONE = 0.5, ([0.3, 0.1], [0.7, 0.35])
REFINED_X, REFINED_END, REFINED_WINDOW = (0.15, 0.5, 0.85), 1.0, 0.5


def _refined_tank(dx: float, refine: bool, end: float) -> dict:
    """A 1 m wide tank of water 0.5 m deep at rest (scene of spacing
    ``dx``), with the level-1 zone :data:`REFINED_ZONE` or without it."""
    pad = 3 * dx
    return {
        "dim": 2,
        "dx": dx,
        "name": "refined tank" if refine else "tank",
        "domain": {"lo": [-pad - dx, -pad - dx], "hi": [1.0 + pad + dx, 0.8]},
        "numerics": {"end_time": end, "output_interval": 0.0},
        "fluid": [{"box": {"lo": [0.0, 0.0], "hi": [1.0, REFINED_H]}}],
        "wall": [
            {
                "polyline": {
                    "points": [[0.0, 0.8], [0.0, 0.0], [1.0, 0.0], [1.0, 0.8]],
                    "thickness": pad,
                }
            }
        ],
        "refine": (
            [{"box": {"lo": REFINED_ZONE[0], "hi": REFINED_ZONE[1]}, "level": 1}] if refine else []
        ),
    }


def refined_hydrostatic(quick: bool, out: Path) -> list[Metric]:
    """Variable resolution at rest: the tank with a zone of half the
    spacing inside the water (quick: dx = H/10, full: H/20; the zone then
    holds spacing H/20 or H/40), to t = 1 s, against rho g H and
    against the same tank at the zone's spacing everywhere (the
    uniform-fine run). Targets: the bottom pressure at x = 0.15, 0.5 (under
    the zone) and 0.85 m, each the mean over the last 0.5 s, within 2 % of
    rho g H, and the largest fluid speed of the run below 2e-2 sqrt(g H):
    the quick tolerances of ``hydrostatic`` (the column has not settled in
    1 s). Reported: the uniform-fine run's speed and the ratio of the two,
    which we aim to bring to 2 or less (the level interfaces adding at most
    as much noise as the fine spacing has) and which is above it today
    (4.0 at H/dx = 10; 6.3 at H/dx = 20 to t = 0.5 s and 1.2 to 1 s, when
    the uniform-fine run's own speed has grown: measured); the largest initial fluid
    acceleration below 0.4 m, which gravity balances (an error; the theory
    page's table has it without grading and relaxation). The particle
    counts."""
    from ..diagnostics import interpolate
    from ..particles import FLUID, WALL
    from ..scene import build, load

    dx, end = REFINED_H / (10 if quick else 20), REFINED_END
    scale = 1000.0 * 9.81 * REFINED_H
    pts = np.array([[x, 0.0] for x in REFINED_X])
    runs = {}
    for refine, spacing in ((True, dx), (False, dx / 2)):
        sim = build(load(_refined_tank(spacing, refine, end), _scene_sets()))
        pa = sim.particles
        below = pa.fluid & (pa.x[:, 1] < 0.4)
        a0 = np.linalg.norm(sim.model.rhs()["dv_dt"][below], axis=1).max()
        speeds, bottom = [], []
        sim.add_callback(
            lambda s: speeds.append(
                (s.t, np.linalg.norm(s.particles.v[s.particles.fluid], axis=1).max())
            ),
            0.02,
        )
        sim.add_callback(
            lambda s: bottom.append(
                interpolate(s.particles, pts, s.particles.p, s.scheme.W, s.scheme.h, (FLUID, WALL))
            ),
            TimeInterval(0.05, start=end - REFINED_WINDOW),
        )
        wall = _timed(sim)
        runs[refine] = dict(
            sim=sim, a0=a0, speeds=np.array(speeds), bottom=np.mean(bottom, 0), wall=wall
        )
    ref, fine = runs[True], runs[False]
    e_p = np.abs(ref["bottom"] / scale - 1).max()
    u_ref, u_fine = ref["speeds"][:, 1].max(), fine["speeds"][:, 1].max()
    n_ref, n_fine = int(ref["sim"].particles.fluid.sum()), int(fine["sim"].particles.fluid.sum())
    resl = f"H/dx={REFINED_H / dx:g}, level 1 zone"
    resf = f"H/dx={REFINED_H / dx * 2:g} uniform"
    gh = np.sqrt(9.81 * REFINED_H)
    rows = [
        Metric(
            "refined_hydrostatic",
            f"max over x of |mean p_bottom (last {REFINED_WINDOW:g} s) - rho g H| / rho g H",
            e_p,
            0.02,
            e_p < 0.02,
            resl,
            ref["wall"],
        ),
        Metric(
            "refined_hydrostatic",
            "max|u| of the run / sqrt(g H)",
            u_ref / gh,
            0.02,
            u_ref / gh < 0.02,
            resl,
            ref["wall"],
        ),
        Metric(
            "refined_hydrostatic",
            "max|u| of the run / that of the uniform-fine run (aim: <= 2)",
            u_ref / u_fine,
            np.nan,
            None,
            resl,
            0,
        ),
        Metric(
            "refined_hydrostatic",
            "max|u| of the run / sqrt(g H)",
            u_fine / gh,
            np.nan,
            None,
            resf,
            0,
        ),
        Metric(
            "refined_hydrostatic",
            "initial max|a| below 0.4 m / g",
            ref["a0"] / 9.81,
            np.nan,
            None,
            resl,
            0,
        ),
        Metric(
            "refined_hydrostatic",
            "initial max|a| below 0.4 m / g",
            fine["a0"] / 9.81,
            np.nan,
            None,
            resf,
            0,
        ),
        Metric(
            "refined_hydrostatic",
            f"fluid particles / uniform-fine ({n_ref} / {n_fine})",
            n_ref / n_fine,
            np.nan,
            None,
            resl,
            0,
        ),
    ]
    plt = pyplot()
    fig, (ax, ax_u) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    pa = ref["sim"].particles
    f = pa.fluid
    sc = ax.scatter(
        pa.x[f, 0],
        pa.x[f, 1],
        c=np.linalg.norm(pa.v[f], axis=1) / gh,
        s=4 / 2.0 ** pa.level[f],
        cmap="viridis",
    )
    fig.colorbar(sc, ax=ax, label=f"|u| / sqrt(g H) at t = {end:g} s")
    ax.add_patch(
        plt.Rectangle(
            REFINED_ZONE[0], *np.subtract(REFINED_ZONE[1], REFINED_ZONE[0]), fill=False, ls="--"
        )
    )
    ax.set_aspect("equal")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="refined tank (dashed: level 1 zone)")
    for run, label in ((ref, resl), (fine, resf)):
        ax_u.semilogy(run["speeds"][:, 0], run["speeds"][:, 1] / gh, label=label)
    ax_u.set(xlabel="t [s]", ylabel="max fluid speed / sqrt(g H)")
    ax_u.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "refined_hydrostatic.png")
    plt.close(fig)
    return rows


# ---------------------------------------------------------- towed cylinder
#: the towed cylinder: diameter [m] and speed [m/s] (Re = U D / nu = 100)
TOW_D, TOW_U, TOW_RE = 0.1, 0.2, 100.0
#: per ``quick``: fine spacings per diameter, the tank (length, height), the
#: travel and the window of the averages (the end of the travel) [D], and the
#: zones travelling with the cylinder: (level, ahead, behind, half height) [D]
TOW_RUN = {
    True: (10, (12.0, 8.0), 6.0, 3.0, ((1, 3.0, 10.0, 2.5),)),
    False: (20, (44.0, 8.0), 40.0, 16.0, ((1, 3.0, 12.0, 3.0), (2, 2.0, 6.0, 2.0))),
}
#: the adaptive runs' h_slope: h reaches a level's own (h_c - h_f) / h_slope
#: inside its zone, 5 coarse spacings at 0.1 (10 at the default 0.05, which
#: left the quick zone without a particle of the fine h)
TOW_SLOPE = 0.1
#: the width of the moving average taken of the force signals [D / U]
TOW_SMOOTH = 1.0
#: uniform flow at Re = 100: Liu, Zheng & Sung (1998); Williamson (1996): St 0.166
TOW_PUBLISHED = {"Cd": 1.350, "Cl": 0.339, "St": 0.164}
#: adaptive against uniform-fine (issue 16), the least particle and wall-time
#: ratios and the least gain of the time levels
TOW_TOL, TOW_FEWER, TOW_FASTER, TOW_LEVELS = 0.03, 4.0, 3.0, 1.3


def _towed_tank(ppd: int, tank, travel: float, zones=(), time_levels: int = 0) -> dict:
    """The towing tank as a scene: a closed tank ``tank`` diameters long and
    high at rest, the cylinder (wall particles, ``name = "cylinder"``)
    starting 2 D from the left wall on the centre line and towed ``travel``
    diameters at TOW_U. Fine spacing D / ``ppd``; with ``zones`` (see
    TOW_RUN) the scene's spacing is 2^level of the finest zone times that,
    the zones travel with the cylinder and h_slope is TOW_SLOPE."""
    levels = max((z[0] for z in zones), default=0)
    D, U = TOW_D, TOW_U
    dx = D / ppd * 2**levels
    L, H, pad = tank[0] * D, tank[1] * D, 3 * dx
    x0, y0 = 2 * D, tank[1] * D / 2

    return {
        "dim": 2,
        "dx": dx,
        "name": "towed cylinder",
        "gravity": [0.0, 0.0],
        "u_ref": 2 * U,
        "domain": {"lo": [-pad, -pad], "hi": [L + pad, H + pad]},
        "material": {"mu": 1000.0 * U * D / TOW_RE},
        "numerics": {
            "alpha": 0.0,
            "shifting": "sun2017",
            "end_time": travel * D / U,
            "output_interval": 0.0,
            **({"time_levels": time_levels, "h_slope": TOW_SLOPE} if zones else {}),
        },
        "measure": {"interval": 0.02 * D / U},
        "fluid": [box([0.0, 0.0], [L, H])],
        "wall": [
            *closed_walls(L, H, pad),
            {
                "circle": {"centre": [x0, y0], "radius": D / 2},
                "velocity": [U, 0.0],
                "moving": True,
                "name": "cylinder",
            },
        ],
        "refine": [
            {
                **box([x0 - behind * D, y0 - half * D], [x0 + ahead * D, y0 + half * D]),
                "level": level,
                "velocity": [U, 0.0],
            }
            for level, ahead, behind, half in zones
        ],
    }


def shedding(t: np.ndarray, cd: np.ndarray, cl: np.ndarray, window: float) -> dict[str, float]:
    """Mean drag, lift amplitude and Strouhal number from force coefficients
    over ``t`` (in D / U, evenly sampled), over the last ``window`` of it,
    after a centred moving average TOW_SMOOTH wide (the acoustic noise of
    weakly compressible SPH; it passes a period of 6 D / U at 95 %): ``Cd``
    the mean, ``Cl`` sqrt(2) times the rms (the amplitude of a sine), ``St``
    = f D / U from the lift's upward zero crossings, each counted once the
    lift has gone from below -Cl/4 to above Cl/4 (what noise is left does
    not count twice; NaN with fewer than two)."""
    dt = t[1] - t[0]
    cd, cl = (moving_average(c, TOW_SMOOTH, dt) for c in (cd, cl))
    late = t >= t[-1] - window
    tw, cw = t[late], cl[late]
    amplitude = float(np.sqrt(2 * np.mean(cw**2)))
    cross, below, zero = [], False, None
    for k in range(1, len(cw)):
        if cw[k - 1] < 0 <= cw[k]:
            zero = tw[k - 1] - cw[k - 1] * dt / (cw[k] - cw[k - 1])
        if cw[k] < -amplitude / 4:
            below = True
        elif below and cw[k] > amplitude / 4 and zero is not None:
            cross.append(zero)
            below = False
    return {
        "Cd": float(cd[late].mean()),
        "Cl": amplitude,
        "St": float((len(cross) - 1) / (cross[-1] - cross[0])) if len(cross) > 1 else math.nan,
    }


def towed_cylinder(quick: bool, out: Path) -> list[Metric]:
    """A cylinder at Re = 100 towed through a closed tank of water at rest
    (:data:`TOW_RUN`; quick: D / dx = 10 fine, a tank 12 D x 8 D, 6 D of
    travel; full: D / dx = 20, 44 D x 8 D, 40 D), the adaptive run (zones
    of levels 1 and 2 travelling with the cylinder, the scene's spacing 2 or
    4 times the fine one, as many time levels) against the same tank at the
    fine spacing everywhere (the uniform-fine run), and in the full case the
    adaptive run on one global step. Forces from the cylinder's wall
    particles (:class:`~smoothflow.measure.Forces`), Cd = -F_x / (rho U^2 D
    / 2) (the drag against the motion) and Cl = F_y / (rho U^2 D / 2), over
    the end of the travel (:func:`shedding`).

    Judged (issue 16): the fluid mass of the adaptive run exact; its mean
    Cd within 3 % of the uniform-fine run's; full: Cl amplitude and St
    within 3 % of it too, at least 4 times fewer particles, 3 times less
    wall time, and 1.3 times less on time levels than on one step. Quick:
    the wake is still symmetric after 6 D (the shedding starts after about
    20 D at D / dx = 10), so Cd alone is judged. Reported: Cd, Cl and St of
    the runs against Liu, Zheng & Sung (1998) for an unbounded uniform flow
    (the tank's walls block 1/8 of it, which raises drag and frequency), the
    particle counts (the most during the run) and wall times, the splits and
    merges, the largest density error."""
    from ..scene import build, load

    ppd, tank, travel, window, zones = TOW_RUN[quick]
    levels = max(z[0] for z in zones)
    q = 0.5 * 1000.0 * TOW_U**2 * TOW_D
    runs = {}
    cases = [("fine", (), 0), ("adaptive", zones, levels)]
    for key, zoned, time_levels in cases + ([] if quick else [("one step", zones, 0)]):
        sim = build(load(_towed_tank(ppd, tank, travel, zoned, time_levels), _scene_sets()))
        mass = math.fsum(sim.particles.m[sim.particles.fluid])
        counts = []
        sim.add_callback(lambda s: counts.append(s.particles.fluid.sum()), 0.5 * TOW_D / TOW_U)
        wall = _timed(sim)
        F = sim.measures["forces"].array()
        t = F[:, 0] * TOW_U / TOW_D
        runs[key] = dict(
            sim=sim,
            wall=wall,
            mass=mass,
            t=t,
            cd=-F[:, 1] / q,
            cl=F[:, 2] / q,
            n=int(max(counts)),
            **shedding(t, -F[:, 1] / q, F[:, 2] / q, window),
        )
    fine, ada = runs["fine"], runs["adaptive"]
    name, nan = "towed_cylinder", float("nan")
    labels = {k: f"D/dx={ppd} {k}" for k in runs}
    resl = labels["adaptive"]
    pa = ada["sim"].particles
    dm = abs(math.fsum(pa.m[pa.fluid]) - ada["mass"]) / ada["mass"]
    rows = [Metric(name, "|fluid mass change| / mass", dm, 0.0, dm == 0.0, resl, 0)]
    for k in ("Cd", "Cl", "St"):
        err = abs(ada[k] / fine[k] - 1)
        tol = TOW_TOL if (k == "Cd" or not quick) else nan
        rows.append(
            Metric(
                name,
                f"{k} over the last {window:g} D: {ada[k]:.4f} vs uniform-fine {fine[k]:.4f} "
                "(relative difference)",
                err,
                tol,
                err < tol,
                resl,
                ada["wall"],
            )
        )
        for key in runs:
            rows.append(
                Metric(
                    name,
                    f"{k} over the last {window:g} D (Liu et al. 1998, unbounded: "
                    f"{TOW_PUBLISHED[k]:g})",
                    runs[key][k],
                    nan,
                    None,
                    labels[key],
                    runs[key]["wall"],
                )
            )
    ratios = [
        ("particles, uniform-fine / adaptive", fine["n"], ada["n"], TOW_FEWER),
        ("wall time [s], uniform-fine / adaptive", fine["wall"], ada["wall"], TOW_FASTER),
    ]
    if "one step" in runs:
        one = runs["one step"]["wall"]
        ratios.append(("wall time [s], one step / time levels", one, ada["wall"], TOW_LEVELS))
    for text, a, b, target in ratios:
        tol = nan if quick else target
        rows.append(
            Metric(
                name,
                f"{text} ({a:.0f} / {b:.0f}; target >= {target:g})",
                a / b,
                tol,
                a / b >= tol,
                resl,
                0,
            )
        )
    st = ada["sim"].stats
    rows += [
        Metric(
            name,
            f"splits and merges ({st.splits} and {st.merges})",
            st.splits + st.merges,
            nan,
            None,
            resl,
            0,
        ),
        Metric(name, "max |rho/rho0 - 1| over the run", st.max_density_error, nan, None, resl, 0),
        Metric(
            name,
            "max |rho/rho0 - 1| over the run",
            fine["sim"].stats.max_density_error,
            nan,
            None,
            labels["fine"],
            0,
        ),
    ]
    plt = pyplot()
    fig = plt.figure(figsize=(11, 7), dpi=110)
    ax_d, ax_l = fig.add_subplot(3, 1, 1), fig.add_subplot(3, 1, 2)
    for key, run in runs.items():
        dt = run["t"][1] - run["t"][0]
        ax_d.plot(run["t"], moving_average(run["cd"], TOW_SMOOTH, dt), lw=0.9, label=labels[key])
        ax_l.plot(run["t"], moving_average(run["cl"], TOW_SMOOTH, dt), lw=0.9, label=labels[key])
    for ax, k in ((ax_d, "Cd"), (ax_l, "Cl")):
        ax.axhline(TOW_PUBLISHED[k], color="k", ls=":", lw=0.8)
        ax.axvspan(travel - window, travel, color="0.9")
        ax.set(ylabel=k)
        ax.grid(alpha=0.3)
    ax_d.legend(fontsize=7)
    ax_l.set_xlabel("t U / D (shaded: the averaging window)")
    ax_p = fig.add_subplot(3, 1, 3)
    f = pa.fluid
    ax_p.scatter(
        pa.x[f, 0] / TOW_D,
        pa.x[f, 1] / TOW_D,
        c=pa.level[f],
        s=2 / 2.0 ** pa.level[f],
        cmap="viridis",
    )
    ax_p.scatter(*(pa.x[~f].T / TOW_D), s=1, c="0.4")
    ax_p.set_aspect("equal")
    ax_p.set(
        xlabel="x / D",
        ylabel="y / D",
        title=f"adaptive run at t U / D = {travel:g}, coloured by level",
    )
    fig.tight_layout()
    save_figure(fig, out / "towed_cylinder.png")
    plt.close(fig)
    return rows


# ---------------------------------------------------------- non-Newtonian
#: the channel of the Poiseuille cases (L = 1 mm, rho0 = 1000, F = 1e-4 m/s^2):
#: the driving pressure gradient rho0 F [Pa/m] and the half-width [m]
RHEO_G, RHEO_B = 0.1, 5e-4
#: the centre-line speed every model is set up for [m/s] (the Newtonian case's)
RHEO_U = 1.25e-5
#: run time [s] and the earlier sample that measures how steady the end is
RHEO_END, RHEO_EARLIER = 1.5, 1.0
#: the same for the ``--quick`` Bingham run (its plug's viscosity makes it
#: the slowest of the quick suite): the Newtonian channel of the same width
#: and viscosity is steady to e^-9.9 at 1 s (:data:`CHANNEL_TIMES`), so to
#: e^-5.9 (0.3 % of u_max, against the 6 % target) at 0.6 s; measured: the
#: error 4.1 % at 0.6 s, 4.4 % at 1 s
RHEO_QUICK_TIMES = (0.6, 0.4)


def _rheology_run(
    quick: bool, resolution: int | None = None, times=(RHEO_END, RHEO_EARLIER), **model
):
    """A channel run with a non-Newtonian model to ``times = (end,
    earlier)``: (final profile (y, u), the earlier profile's u at the same
    y, simulation, params, wall seconds)."""
    res = resolution or (20 if quick else 40)
    end, earlier = times
    sim, p, wall = _run(
        "channel",
        flow="poiseuille",
        viscosity="stress",
        resolution=res,
        end_time=end,
        sample_times=f"{earlier},{end}",
        **model,
    )
    prof = sim.recorder.profiles
    y1, u1 = prof[earlier]  # particles may have been reordered in between: match by height
    order = np.argsort(y1)
    y, u = prof[end]
    return (y, u), (y, np.interp(y, y1[order], u1[order])), sim, p, wall


def _profile_plot(ax, y, u, yy, exact, scale, label):
    ax.plot(exact / scale, yy / (2 * RHEO_B), "k-", lw=1)
    ax.plot(u / scale, y / (2 * RHEO_B), ".", ms=3, label=label)


def power_law(quick: bool, out: Path) -> list[Metric]:
    """Power-law Poiseuille flow, n = 0.5 and 1.5, against the closed form
    (:func:`~smoothflow.validation.analytic.power_law_poiseuille`), K set
    for a centre-line speed of 1.25e-5 m/s; n = 0.5 capped at 10 x its wall
    viscosity (the cap changes the exact profile by < 0.1 % of u_max: it acts
    where ``|y - b| < 0.1 b``). Target: max error < 2 % of u_max at t = 1.5 s,
    L/dx = 40; quick (L/dx = 20): 4 %, doubled as for the Newtonian channel,
    n = 1.5 only (the cap of n = 0.5 sets a step ten times smaller: 90 s of
    the test suite's time; the Carreau case keeps a shear-thinning fluid in
    the quick tier)."""
    from .analytic import power_law_poiseuille

    rows, tol = [], 0.04 if quick else 0.02
    end, earlier = RHEO_END, RHEO_EARLIER
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    for n in (1.5,) if quick else (0.5, 1.5):
        K = RHEO_G / ((RHEO_U * (n + 1) / n) / RHEO_B ** ((n + 1) / n)) ** n
        mu_wall = K * (RHEO_G * RHEO_B / K) ** ((n - 1) / n)
        (y, u), (_, u1), sim, p, wall = _rheology_run(
            quick, rheology="power_law", K=K, n_index=n, mu_max=10 * mu_wall if n < 1 else 0.0
        )
        exact = power_law_poiseuille(y, RHEO_G, K, n, p.L)
        err = np.abs(u - exact).max() / exact.max()
        drift = np.abs(u - u1).max() / exact.max()
        resl = f"L/dx={p.resolution}"
        rows += [
            Metric(
                "power_law",
                f"max|u-u_exact|/u_max, n={n:g}, t={end:g}s",
                err,
                tol,
                err < tol,
                resl,
                wall,
            ),
            Metric(
                "power_law",
                f"max|u(t={end:g}) - u(t={earlier:g})|/u_max, n={n:g}",
                drift,
                np.nan,
                True,
                resl,
                wall,
            ),
        ]
        yy = np.linspace(0, p.L, 200)
        _profile_plot(
            ax, y, u, yy, power_law_poiseuille(yy, RHEO_G, K, n, p.L), exact.max(), f"n = {n:g}"
        )
    _save(
        fig,
        ax,
        out / "power_law.png",
        "u / u_max",
        "y / L",
        "Power-law Poiseuille; lines: closed form",
    )
    return rows


def bingham(quick: bool, out: Path) -> list[Metric]:
    """Bingham Poiseuille flow against the closed form
    (:func:`~smoothflow.validation.analytic.bingham_poiseuille`): mu_p =
    1e-3 Pa s, tau0 = 0.3 G b, so the plug is 30 % of the width;
    Papanastasiou m = 50 mu_p / tau0 (the plug is 51 times as viscous as
    the rest; its velocity varies by < 0.4 % of u_max). Targets: max error
    < 3 % of u_max and the plug edges (particles with mu gamma_dot < tau0)
    within 2 dx of y0, at t = 1.5 s, L/dx = 20: the viscous step limit of
    the plug (dt ~ 0.125 h^2 / (51 nu), about 250,000 steps at L/dx = 20)
    makes finer runs hours long. Quick: L/dx = 10, 6 % and 2 dx at t = 0.6 s
    (the profile's drift from t = 0.4 s is reported: 1.7 % of u_max here)."""
    from .analytic import bingham_poiseuille

    mu_p, tau0 = 1e-3, 0.3 * RHEO_G * RHEO_B
    res = 10 if quick else 20
    end, earlier = RHEO_QUICK_TIMES if quick else (RHEO_END, RHEO_EARLIER)
    (y, u), (_, u1), sim, p, wall = _rheology_run(
        quick,
        resolution=res,
        times=(end, earlier),
        rheology="bingham",
        K=mu_p,
        tau0=tau0,
        m_reg=50 * mu_p / tau0,
    )
    exact = bingham_poiseuille(y, RHEO_G, mu_p, tau0, p.L)
    err = np.abs(u - exact).max() / exact.max()
    drift = np.abs(u - u1).max() / exact.max()
    # the plug: fluid particles whose stress mu gamma_dot is below the yield stress
    pa, work = sim.particles, sim.model.work
    f = pa.fluid
    d = 0.5 * (work.grad_v + np.swapaxes(work.grad_v, 1, 2))
    tau = work.mu * np.sqrt(2.0 * (d * d).sum(axis=(1, 2)))
    plug = f & (tau < tau0)
    s = np.abs(pa.x[:, 1] - RHEO_B)
    dx = p.L / p.resolution
    edge = s[plug].max() if plug.any() else 0.0
    off = abs(edge - tau0 / RHEO_G) / dx
    tol = 0.06 if quick else 0.03
    resl = f"L/dx={res}"
    rows = [
        Metric("bingham", f"max|u-u_exact|/u_max, t={end:g}s", err, tol, err < tol, resl, wall),
        Metric("bingham", "plug edge |y_edge - y0| / dx", off, 2.0, off <= 2.0, resl, wall),
        Metric(
            "bingham",
            f"max|u(t={end:g}) - u(t={earlier:g})|/u_max",
            drift,
            np.nan,
            True,
            resl,
            wall,
        ),
    ]
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    yy = np.linspace(0, p.L, 400)
    _profile_plot(
        ax, y, u, yy, bingham_poiseuille(yy, RHEO_G, mu_p, tau0, p.L), exact.max(), "smoothflow"
    )
    for sign in (-1, 1):
        ax.axhline(0.5 + sign * tau0 / RHEO_G / p.L, color="0.5", ls="--", lw=1)
    _save(
        fig,
        ax,
        out / "bingham.png",
        "u / u_max",
        "y / L",
        f"Bingham, L/dx = {res}; dashed: yield surfaces",
    )
    return rows


def carreau(quick: bool, out: Path) -> list[Metric]:
    """Start-up Carreau channel flow (mu0 = 2e-3, mu_inf = 2e-4 Pa s,
    lambda = 60 s, n = 0.5: shear-thinning by 40 % at the wall) against the
    finite-difference solution of the same problem
    (:func:`~smoothflow.validation.analytic.channel_fd`, 400 cells, 6000
    backward-Euler steps: within 4e-5 of u_max of the explicit march at t =
    0.5 s, 3e-7 at 1 s, in 0.7 s instead of 143 s; tested on the Newtonian
    limit) at t = 1 and 1.5 s. Target 2 % of u_max at
    L/dx = 40 (quick: 4 % at L/dx = 20), as for the power law."""
    from ..rheology import Rheology
    from .analytic import channel_fd

    model = dict(rheology="carreau", mu0=2e-3, mu_inf=2e-4, lambda_t=60.0, n_index=0.5)
    end, earlier = RHEO_END, RHEO_EARLIER
    (y, u), (_, u1), sim, p, wall = _rheology_run(quick, **model)
    r = Rheology("carreau", mu0=2e-3, mu_inf=2e-4, lambda_t=60.0, n=0.5)
    rows, tol = [], 0.04 if quick else 0.02
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    yf, refs = channel_fd(r, RHEO_G, p.rho0, p.L, [earlier, end], cells=400, steps=6000)
    for t, uu, uf in ((earlier, u1, refs[0]), (end, u, refs[1])):
        ref = np.interp(y, yf, uf)
        err = np.abs(uu - ref).max() / uf.max()
        rows.append(
            Metric(
                "carreau",
                f"max|u-u_fd|/u_max, t={t:g}s",
                err,
                tol,
                err < tol,
                f"L/dx={p.resolution}",
                wall,
            )
        )
        ax.plot(uf / uf.max(), yf / p.L, "k-", lw=1)
        ax.plot(uu / uf.max(), y / p.L, ".", ms=3, label=f"t = {t:g} s")
    _save(
        fig,
        ax,
        out / "carreau.png",
        "u / u_max",
        "y / L",
        "Carreau channel start-up; lines: finite differences",
    )
    return rows


def mendes_dutra(quick: bool, out: Path) -> list[Metric]:
    """Mendes-Dutra Poiseuille flow with ``viscosity = implicit`` against
    the backward-Euler finite-difference solution of the same problem
    (:func:`~smoothflow.validation.analytic.channel_fd`, 400 cells, 3000
    steps; its profile changes by 3e-8 of u_max when the steps are halved;
    tested on the Newtonian limit): tau0 = 0.3 G b and K = 1e-3 Pa s, n = 1,
    as in the Bingham case, with the jump number J = 50 (a plateau mu0 =
    51 K at rest, the Bingham case's rest viscosity), at t = 1.5 s. Target
    3 % of u_max at L/dx = 40, as for Bingham (measured 0.51 %, and 0.55 %
    at t = 6 s: steady); quick: 6 % at L/dx = 20 (measured 3.4 %, 3.0 % at
    6 s: the plug, 30 % of the width, is 6 particles across)."""
    from ..rheology import Rheology
    from .analytic import channel_fd

    tau0, K, J = 0.3 * RHEO_G * RHEO_B, 1e-3, 50.0
    res, tol = (20, 0.06) if quick else (40, 0.03)
    sim, p, wall = _run(
        "channel",
        flow="poiseuille",
        viscosity="implicit",
        resolution=res,
        end_time=RHEO_END,
        sample_times=f"{RHEO_END}",
        rheology="mendes_dutra",
        K=K,
        tau0=tau0,
        jump_number=J,
        n_index=1.0,
    )
    y, u = sim.recorder.profiles[RHEO_END]
    yf, uf = channel_fd(
        Rheology.mendes_dutra(tau0, K, 1.0, J), RHEO_G, p.rho0, p.L, RHEO_END, cells=400, steps=3000
    )
    err = np.abs(u - np.interp(y, yf, uf)).max() / uf.max()
    resl = f"L/dx={res}, {sim.stats.steps} steps"
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    ax.plot(uf / uf.max(), yf / p.L, "k-", lw=1, label="finite differences")
    ax.plot(u / uf.max(), y / p.L, ".", ms=3, label=f"smoothflow, implicit, L/dx = {res}")
    _save(
        fig,
        ax,
        out / "mendes_dutra.png",
        "u / u_max",
        "y / L",
        f"Mendes-Dutra channel (J = {J:g}), t = {RHEO_END:g} s",
    )
    return [
        Metric(
            "mendes_dutra", f"max|u-u_fd|/u_max, t={RHEO_END:g}s", err, tol, err < tol, resl, wall
        )
    ]


def implicit_viscosity(quick: bool, out: Path) -> list[Metric]:
    """``viscosity = implicit`` on the Poiseuille channel (Morris et al.
    1997) with water's viscosity and with 1e4 times it (mu = 10 Pa s, F
    raised 1e4-fold for the same u_max), against the series solution at
    t = 1 s (steady). Target, both: 1 % of u_max, the explicit Poiseuille
    target, at L/dx = 40 (quick: 2 % at L/dx = 20). (The 1e4 case crept
    above the solution, 2.8 % at 1 s, while the wall pressure of Adami et
    al. took the driving force for one balanced by pressure:
    :meth:`~smoothflow.scheme.Scheme.hydrostatic_g`.) Its profile settles
    over some 500 steps (1 s at L/dx = 20), not in the viscous time L^2 /
    nu = 1e-4 s: the walls' ghost velocities lag one solve behind (solving
    three times per kick with updated ghosts settles about three times
    sooner, to the same profile, measured). Reported
    too: the time step against the explicit viscous limit 0.125 h^2 / nu,
    CG iterations, and the wall time per step against the explicit Morris
    run of the water case."""
    res = 20 if quick else 40
    tol = 0.02 if quick else 0.01
    rows = []
    fig, ax = pyplot().subplots(figsize=(5, 4), dpi=110)
    explicit = None
    for mu, label in ((1e-3, "water"), (10.0, "1e4 x water")):
        F = 8 * (mu / 1000.0) * 1.25e-5 / 1e-6
        sim, p, wall = _run(
            "channel",
            flow="poiseuille",
            viscosity="implicit",
            resolution=res,
            mu=mu,
            F=F,
            sample_times="1.0",
        )
        err = sim.recorder.errors()[1.0]
        h = p.h_factor * p.L / res
        gain = sim.stats.dt_max / (0.125 * h * h / (mu / p.rho0))
        resl = f"L/dx={res}, {sim.stats.steps} steps"
        rows += [
            Metric(
                "implicit_viscosity",
                f"max|u-u_exact|/u_max steady, {label}",
                err,
                tol,
                err < tol,
                resl,
                wall,
            ),
            Metric(
                "implicit_viscosity",
                f"dt / explicit viscous limit, {label}",
                gain,
                np.nan,
                True,
                resl,
                wall,
            ),
            Metric(
                "implicit_viscosity",
                f"CG iterations per step, {label}",
                sim.stats.cg_iterations / sim.stats.steps,
                np.nan,
                True,
                resl,
                wall,
            ),
        ]
        if explicit is None:
            ref, _, ref_wall = _run(
                "channel",
                flow="poiseuille",
                viscosity="morris",
                resolution=res,
                mu=mu,
                F=F,
                sample_times="1.0",
            )
            explicit = ref_wall / ref.stats.steps
            rows.append(
                Metric(
                    "implicit_viscosity",
                    "wall time per step, implicit / explicit Morris (water)",
                    (wall / sim.stats.steps) / explicit,
                    np.nan,
                    True,
                    resl,
                    wall,
                )
            )
        y, u = sim.recorder.profiles[1.0]
        U = F * p.L**2 / (8 * mu / p.rho0)
        ax.plot(u / U, y / p.L, ".", ms=3, label=f"{label}, {sim.stats.steps} steps")
    yy = np.linspace(0, p.L, 200)
    ax.plot(4 * yy / p.L * (1 - yy / p.L), yy / p.L, "k-", lw=1, label="steady solution")
    _save(
        fig,
        ax,
        out / "implicit_viscosity.png",
        "u / u_max",
        "y / L",
        f"Implicit viscosity, Poiseuille L/dx = {res}",
    )
    return rows


def _heat_scene(res: int, periodic_y: bool, end_time: float) -> dict:
    """A fluid at rest (no gravity, no viscosity) 1 m high and 0.4 m wide,
    periodic in x; periodic in y too, or between a floor held at 350 K
    and an insulating lid. Thermal diffusivity k / (rho c_p) = 1e-3 m^2/s."""
    dx = 1.0 / res
    pad = 0.0 if periodic_y else 4 * dx
    walls = (
        []
        if periodic_y
        else [
            {"box": {"lo": [0.0, -pad], "hi": [0.4, 0.0]}, "temperature": HEAT_T_WALL},
            {"box": {"lo": [0.0, 1.0], "hi": [0.4, 1.0 + pad]}},
        ]
    )
    return {
        "dim": 2,
        "dx": dx,
        "u_ref": 0.1,
        "gravity": [0.0, 0.0],
        "name": "heat conduction",
        "domain": {"lo": [0.0, -pad], "hi": [0.4, 1.0 + pad], "periodic": [True, periodic_y]},
        "material": {
            "heat": "cleary_monaghan",
            "conductivity": 1.0,
            "heat_capacity": 1.0,
            "T0": HEAT_T0,
            "viscosity": "none",
        },
        "numerics": {
            "end_time": end_time,
            "output_interval": 0.0,
            "diffusion": "none",
            "alpha": 0.0,
        },
        "fluid": [{"box": {"lo": [0.0, 0.0], "hi": [0.4, 1.0]}}],
        "wall": walls,
    }


#: initial fluid temperature and floor temperature of the heat conduction case [K]
HEAT_T0, HEAT_T_WALL = 300.0, 350.0


def heat_conduction(quick: bool, out: Path) -> list[Metric]:
    """The heat equation (Cleary & Monaghan 1999) against two analytic
    solutions, thermal diffusivity chi = 1e-3 m^2/s, fluid at rest.
    (a) A temperature wave T = 300 + 10 sin(2 pi y) K, periodic: its
    amplitude decays as exp(-chi (2 pi)^2 t); error of the amplitude at one
    e-folding time (t = 25.3 s) relative to the initial amplitude, and the
    fluid's heat, which the pair form conserves exactly. (b) A floor held
    at 350 K under fluid at 300 K: T = 350 - 50 erf(y / (2 sqrt(chi t))),
    the semi-infinite solution (penetration sqrt(chi t) = 0.16 m of the
    1 m depth at t = 25 s), max error over the fluid relative to the 50 K
    jump; this tests the ghost temperatures of
    :func:`~smoothflow._core.physics.wall_temperature` (without them the
    floor sits on the first wall layer, half a spacing low, and the error
    is 9.6 % at 1 m / dx = 20). Targets 1 % (the SPH Laplacian's error
    falls as dx: 0.65 % and 0.33 % for the wave, 0.61 % and 0.27 % for the
    floor, at 1 m / dx = 20 and 40); quick: 1 m / dx = 20, full: 40."""
    from scipy.special import erf

    from .. import scene

    res = 20 if quick else 40
    chi, k_wave = 1e-3, 2 * np.pi
    t_wave = 1.0 / (chi * k_wave**2)
    rows = []
    fig, (ax_a, ax_b) = pyplot().subplots(1, 2, figsize=(10, 4), dpi=110)
    sim = scene.build(scene.load(_heat_scene(res, True, t_wave), _scene_sets()))
    pa = sim.particles
    pa.T[:] = HEAT_T0 + 10.0 * np.sin(k_wave * pa.x[:, 1])
    heat0 = pa.T.sum()
    samples = []
    sim.add_callback(
        lambda s: samples.append(
            (s.t, 2 * np.mean((s.particles.T - HEAT_T0) * np.sin(k_wave * s.particles.x[:, 1])))
        ),
        t_wave / 20,
    )
    wall = _timed(sim)
    t, amp = np.array(samples).T
    err = abs(amp[-1] - 10.0 * np.exp(-1.0)) / 10.0
    drift = abs(sim.particles.T.sum() / heat0 - 1.0)
    resl = f"1 m/dx={res}, {sim.stats.steps} steps"
    rows += [
        Metric(
            "heat_conduction",
            "wave amplitude error at t = 1/(chi k^2), / initial amplitude",
            err,
            0.01,
            err < 0.01,
            resl,
            wall,
        ),
        Metric(
            "heat_conduction",
            "wave: change of the fluid's heat, relative",
            drift,
            1e-12,
            drift < 1e-12,
            resl,
            wall,
        ),
    ]
    tt = np.linspace(0, t_wave, 100)
    ax_a.plot(t, amp, "o", mfc="none", label=f"smoothflow, 1 m/dx = {res}")
    ax_a.plot(tt, 10.0 * np.exp(-chi * k_wave**2 * tt), "k-", lw=1, label="10 exp(-chi k^2 t)")
    ax_a.set_xlabel("t [s]")
    ax_a.set_ylabel("amplitude [K]")
    ax_a.set_title("(a) decaying temperature wave")
    ax_a.legend(fontsize=8)
    sim = scene.build(scene.load(_heat_scene(res, False, 25.0), _scene_sets()))
    wall = _timed(sim)
    pa = sim.particles
    f = pa.fluid
    y = pa.x[f, 1]
    exact = HEAT_T_WALL - (HEAT_T_WALL - HEAT_T0) * erf(y / (2 * np.sqrt(chi * sim.t)))
    err = np.abs(pa.T[f] - exact).max() / (HEAT_T_WALL - HEAT_T0)
    rows.append(
        Metric(
            "heat_conduction",
            "heated floor: max|T - T_erf| / (T_wall - T0), t = 25 s",
            err,
            0.01,
            err < 0.01,
            f"1 m/dx={res}, {sim.stats.steps} steps",
            wall,
        )
    )
    order = np.argsort(y)
    ax_b.plot(pa.T[f][order], y[order], ".", ms=2, label=f"smoothflow, 1 m/dx = {res}")
    yy = np.linspace(0, 0.6, 200)
    ax_b.plot(
        HEAT_T_WALL - (HEAT_T_WALL - HEAT_T0) * erf(yy / (2 * np.sqrt(chi * sim.t))),
        yy,
        "k-",
        lw=1,
        label="350 - 50 erf(y / 2 sqrt(chi t))",
    )
    ax_b.set_ylim(0, 0.6)
    _save(
        fig,
        ax_b,
        out / "heat_conduction.png",
        "T [K]",
        "y [m]",
        "(b) floor held at 350 K, t = 25 s",
    )
    return rows


#: times of the melting case's pictures [s]
MELT_FRAMES = (0.0, 1.0, 2.0, 3.0)


def melting(quick: bool, out: Path) -> list[Metric]:
    """The melting demonstration (case ``melting``, a/dx = 20, quick 10, to
    t = 3 s): a Mendes-Dutra block (tau0 = 1000 Pa, K = 10 Pa s, J = 1e4,
    so mu0 = 1e5 Pa s, at 273 K) on a floor held at 373 K, its viscosity
    and yield stress falling as exp(-0.05 (T - 273 K)) (a factor 150 at
    the floor's temperature). Targets, each of which a broken coupling
    fails: the same block without heat holds its shape (height after 1 s
    >= 98 % of a: it is the heat that melts it); heated, it slumps (height
    at the end < 70 % of a); the temperature stays within the initial and
    the floor's (maximum principle, 1 % of the 100 K range). Reported: the
    final height and spread, the mean temperature gained, the time step
    against the explicit viscous limit of the cold plug."""
    res = 10 if quick else 20
    plt = pyplot()
    cold, p, cold_wall = _run(
        "melting", resolution=res, heat="none", beta_T=0.0, end_time=1.0, output_interval=0.0
    )
    h_cold = cold.recorder.array()[-1, 1] / p.a
    rows = [
        Metric(
            "melting",
            "without heat: height after 1 s / a",
            h_cold,
            0.98,
            h_cold >= 0.98,
            f"a/dx={res}",
            cold_wall,
        )
    ]
    sim, p = _build("melting", resolution=res, end_time=MELT_FRAMES[-1])
    frames = []
    for t in MELT_FRAMES:
        sim.add_callback(
            lambda s: frames.append(
                (s.t, s.particles.x.copy(), s.particles.T.copy(), s.particles.fluid.copy())
            ),
            TimeInterval(np.inf, start=t),
        )
    wall = _timed(sim)
    shape = sim.recorder.array()
    T = sim.particles.T[sim.particles.fluid]
    span = p.T_floor - p.T0
    over = max(T.max() - p.T_floor, p.T0 - T.min(), 0.0) / span
    h, spread = shape[-1, 1] / p.a, shape[-1, 2] / p.a
    resl = f"a/dx={res}, {sim.stats.steps} steps"
    dx = p.a / res
    mu0 = sim.scheme.rheology.mu0
    gain = sim.stats.dt_max / (0.125 * dx * dx / (mu0 / p.rho0))
    rows += [
        Metric("melting", "heated: height at t = 3 s / a", h, 0.7, h < 0.7, resl, wall),
        Metric(
            "melting",
            "temperature outside [T0, T_floor], / (T_floor - T0)",
            over,
            0.01,
            over < 0.01,
            resl,
            wall,
        ),
        Metric("melting", "heated: spread at t = 3 s / a", spread, np.nan, True, resl, wall),
        Metric(
            "melting", "mean temperature gained [K]", shape[-1, 3] - p.T0, np.nan, True, resl, wall
        ),
        Metric(
            "melting",
            "dt / explicit viscous limit of the cold plug (mu0)",
            gain,
            np.nan,
            True,
            resl,
            wall,
        ),
    ]
    fig, axes = plt.subplots(len(frames), 1, figsize=(8, 1.6 * len(frames)), dpi=110, sharex=True)
    for ax, (t, x, Tk, fl) in zip(axes, frames):
        size = 12.0 * (10 / res) ** 2
        ax.scatter(x[~fl, 0] / p.a, x[~fl, 1] / p.a, s=size, c="0.8", marker="s", linewidths=0)
        sc = ax.scatter(
            x[fl, 0] / p.a,
            x[fl, 1] / p.a,
            s=size,
            c=Tk[fl],
            cmap="inferno",
            vmin=p.T0,
            vmax=p.T_floor,
            linewidths=0,
        )
        ax.set_aspect("equal")
        ax.set_xlim(0.0, p.floor_length)
        ax.set_ylim(-0.3, 1.1)
        ax.set_ylabel("y / a")
        ax.text(0.01, 0.8, f"t = {t:.1f} s", transform=ax.transAxes)
    fig.colorbar(sc, ax=axes, label="T [K]", shrink=0.8)
    axes[0].set_title(f"Melting block on a floor at {p.T_floor:g} K, a/dx = {res}")
    axes[-1].set_xlabel("x / a")
    fig.savefig(out / "melting.png")
    plt.close(fig)
    return rows


#: yield stresses of the column collapse [Pa] (rho g H = 981 Pa), and the one
#: whose shallow deposit is compared with the perfectly plastic profile
COLLAPSE_TAU0, COLLAPSE_SHALLOW = (20.0, 50.0, 100.0), 20.0


def column_collapse(quick: bool, out: Path) -> list[Metric]:
    """A Bingham column (0.1 m x 0.1 m, mu_p = 1 Pa s, Papanastasiou m =
    100 s) slumps along a floor against a wall, for tau0 = 20, 50, 100 Pa,
    with ``viscosity = implicit`` (its plug, about 2,000 to 10,000 Pa s,
    would need explicit steps some 1e5 times smaller). To t = 2 s at a/dx =
    20 (quick: 10, tau0 = 20 and 100 Pa). Targets: the motion dies out (max speed at the end below
    2 % of its peak) and the run-out decreases with tau0. Reported: for tau0
    = 20 Pa (deposit about 10 times longer than high), the mean distance of
    the free surface from the perfectly plastic profile h(x) = sqrt(2 tau0
    (x_f - x) / (rho g)) of Nye (1951) with the run-out x_f of the run, over
    x in [0.1, 0.9] x_f, relative to h(0); and x_f against the plastic
    limit's own, from the area: x_f = (3 A / (2 sqrt(2 tau0 / (rho g))))^(2/3).
    At a/dx = 10, 20 and 40 (the last run once, 45,431 steps, 8.5 min on
    one core) the profile error is 15.2, 10.9 and 9.7 % and x_f / x_f,Nye
    0.89, 0.92 and 0.93: both improve but level off, so resolution is not
    the whole difference."""
    res = 10 if quick else 20
    a, rows, runouts = 0.1, [], []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5), dpi=110)
    for tau0 in COLLAPSE_TAU0[::2] if quick else COLLAPSE_TAU0:
        sim, p = _build(
            "dam_break",
            a=a,
            column_ratio=1.0,
            tank_length=6.0,
            tank_height=1.5,
            resolution=res,
            rheology="bingham",
            viscosity="implicit",
            K=1.0,
            tau0=tau0,
            m_reg=100.0,
            end_time=2.0,
        )
        peak = []
        sim.add_callback(
            lambda s: peak.append(np.linalg.norm(s.particles.v[s.particles.fluid], axis=1).max()),
            0.02,
        )
        wall = _timed(sim)
        pa = sim.particles
        xf_pts = pa.x[pa.fluid]
        dx = a / res
        x_f = xf_pts[:, 0].max() + 0.5 * dx
        runouts.append(x_f)
        rest = peak[-1] / max(peak)
        resl = f"a/dx={res}, tau0={tau0:g} Pa"
        rows.append(
            Metric(
                "column_collapse",
                f"max speed at end / peak, tau0={tau0:g} Pa",
                rest,
                0.02,
                rest < 0.02,
                resl,
                wall,
            )
        )
        edges = np.arange(0.0, x_f + dx, 2 * dx)
        idx = np.digitize(xf_pts[:, 0], edges) - 1
        top = np.array(
            [
                xf_pts[idx == k, 1].max() + 0.5 * dx if (idx == k).any() else 0.0
                for k in range(len(edges) - 1)
            ]
        )
        xc = 0.5 * (edges[:-1] + edges[1:])
        ax.plot(xc / a, top / a, "-", label=f"tau0 = {tau0:g} Pa")
        if tau0 == COLLAPSE_SHALLOW:
            k = np.sqrt(2 * tau0 / (p.rho0 * p.g))
            nye = k * np.sqrt(np.clip(x_f - xc, 0.0, None))
            sel = (xc > 0.1 * x_f) & (xc < 0.9 * x_f)
            err = np.abs(top[sel] - nye[sel]).mean() / (k * np.sqrt(x_f))
            x_nye = (3 * a * a / (2 * k)) ** (2 / 3)
            xx = np.linspace(0, x_nye, 200)
            ax.plot(
                xx / a,
                k * np.sqrt(x_nye - xx) / a,
                "k--",
                lw=1,
                label=f"Nye (1951), tau0 = {tau0:g} Pa",
            )
            rows += [
                Metric(
                    "column_collapse",
                    f"mean |h - h_Nye| / h_Nye(0), tau0={tau0:g} Pa",
                    err,
                    np.nan,
                    True,
                    resl,
                    wall,
                ),
                Metric(
                    "column_collapse",
                    f"run-out x_f / x_f,Nye, tau0={tau0:g} Pa",
                    x_f / x_nye,
                    np.nan,
                    True,
                    resl,
                    wall,
                ),
            ]
    shrinks = all(b < c for c, b in zip(runouts, runouts[1:]))
    rows.append(
        Metric(
            "column_collapse",
            "run-out decreases with tau0 (1 = yes)",
            float(shrinks),
            1.0,
            shrinks,
            f"a/dx={res}, x_f/a = " + ", ".join(f"{x / a:.2f}" for x in runouts),
            0.0,
        )
    )
    ax.set_aspect("equal")
    _save(
        fig,
        ax,
        out / "column_collapse.png",
        "x / a",
        "h / a",
        "Bingham column collapse, deposits at t = 2 s",
    )
    return rows


#: steps of the long hydrostatic run (quick: a tenth)
LONG_STEPS = 100_000


def hydrostatic_long(quick: bool, out: Path) -> list[Metric]:
    """A coarse tank at rest (H/dx = 10, default scheme and c0) for at least
    100,000 steps (quick: 10,000), the reliability issue's long run with the
    blow-up guard on. Targets: no fluid particle outside the tank (no leak;
    0 allowed); the column's centre of mass moves less than 0.1 dx between
    t = 2 s and the end (no drift); bottom pressure (mean of the last 1 s)
    within 2 % of rho g H and max speed at the end below 2e-2 sqrt(g H),
    the tolerances of the quick hydrostatic check, as the column is as
    coarse."""
    from ..cases.hydrostatic import profile

    steps = LONG_STEPS // 10 if quick else LONG_STEPS
    module, cls = RUN_CASES["hydrostatic"]
    p = _params(cls, dict(resolution=10))
    first = module.build(p)
    dt0, _ = first.policy(first.step_limits(0.0, p.g))
    end = 1.02 * steps * dt0  # the adaptive step is at most dt0 in a column at rest
    sim = module.build(replace(p, end_time=end))
    com, bottom, hist = {}, [], []

    def centre(s):
        return s.particles.x[s.particles.fluid].mean(axis=0)

    sim.add_callback(lambda s: com.update(start=centre(s)), TimeInterval(np.inf, start=2.0))
    sim.add_callback(
        lambda s: bottom.append(profile(s, p, n=2)[1][0]), TimeInterval(0.05, start=end - 1.0)
    )
    sim.add_callback(
        lambda s: hist.append(
            (
                s.t,
                s.step_count,
                centre(s)[1],
                np.linalg.norm(s.particles.v[s.particles.fluid], axis=1).max(),
            )
        ),
        end / 200,
    )
    wall = _timed(sim)
    pa, dx = sim.particles, p.H / p.resolution
    xf = pa.x[pa.fluid]
    W = p.width * p.H
    leaked = int(
        ((xf[:, 0] < 0) | (xf[:, 0] > W) | (xf[:, 1] < 0) | (xf[:, 1] > p.H + 2 * dx)).sum()
    )
    drift = np.linalg.norm(centre(sim) - com["start"]) / dx
    scale = p.rho0 * p.g * p.H
    e_p = abs(np.mean(bottom) - scale) / scale
    speed = np.linalg.norm(pa.v[pa.fluid], axis=1).max() / np.sqrt(p.g * p.H)
    resl = f"H/dx=10, {sim.step_count} steps, t={sim.t:.4g} s"
    rows = [
        Metric(
            "hydrostatic_long",
            "steps run",
            sim.step_count,
            steps,
            sim.step_count >= steps,
            resl,
            wall,
        ),
        Metric(
            "hydrostatic_long",
            "fluid particles outside the tank at the end",
            leaked,
            0,
            leaked == 0,
            resl,
            wall,
        ),
        Metric(
            "hydrostatic_long",
            "centre-of-mass drift / dx from t = 2 s to the end",
            drift,
            0.1,
            drift < 0.1,
            resl,
            wall,
        ),
        Metric(
            "hydrostatic_long",
            "|mean p_bottom (last 1 s) - rho g H| / rho g H",
            e_p,
            0.02,
            e_p < 0.02,
            resl,
            wall,
        ),
        Metric(
            "hydrostatic_long", "max|u| / sqrt(g H) at end", speed, 0.02, speed < 0.02, resl, wall
        ),
    ]
    h = np.array([(t, n, y, u) for t, n, y, u in hist])
    plt = pyplot()
    fig, (ax, ax_u) = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    ax.plot(h[:, 1], (h[:, 2] - h[0, 2]) / dx, label="centre of mass height - initial")
    ax.set(
        xlabel="step",
        ylabel="displacement / dx",
        title=f"Hydrostatic tank, H/dx = 10, {sim.step_count} steps",
    )
    ax.legend(fontsize=8)
    ax_u.semilogy(h[:, 1], h[:, 3] / np.sqrt(p.g * p.H), label="max fluid speed")
    ax_u.axhline(0.02, color="k", ls="--", lw=1, label="target at the end")
    _save(fig, ax_u, out / "hydrostatic_long.png", "step", "|u|max / sqrt(g H)")
    return rows


# -------------------------------------------------------------- dam break
def dam_break(quick: bool, out: Path) -> list[Metric]:
    """Surge front against Martin & Moyce (1952), both digitisations, T in
    [0.5, 2.5]. Target at the finest resolution (a/dx = 100; quick: 25):
    mean relative error <= 5 %, raw and with the stated time shift
    (:data:`~smoothflow.cases.dam_break.TIME_SHIFT`); the shifted error
    must shrink with resolution."""
    from ..cases.dam_break import TIME_SHIFT, front_error

    resolutions = (12, 25) if quick else (25, 50, 100)
    t_end = (2.5 + TIME_SHIFT) / np.sqrt(2 * 9.81) + 0.02
    rows, curves, shifted = [], {}, []
    for res in resolutions:
        sim, p, wall = _run("dam_break", resolution=res, end_time=t_end)
        TZ = sim.recorder.TZ()
        curves[res] = TZ
        for which in ("pysph", "lethe"):
            for shift in (0.0, TIME_SHIFT):
                e = float(front_error(TZ, which, shift=shift).mean())
                label = f"mean |Z-Z_exp|/Z_exp ({which}, time shift {shift:g})"
                # the target applies to the shifted comparison at the finest
                # resolution; the other rows are reported without a tolerance
                judged = shift > 0 and res == resolutions[-1]
                tol = 0.05 if judged else float("nan")
                rows.append(
                    Metric(
                        "dam_break",
                        label,
                        e,
                        tol,
                        e <= tol if judged else True,
                        f"a/dx={res}",
                        wall,
                    )
                )
                if shift:
                    shifted.append((res, which, e))
    for which in ("pysph", "lethe"):
        errs = [e for r, w, e in shifted if w == which]
        shrinks = all(b <= a * 1.02 for a, b in zip(errs, errs[1:]))
        rows.append(
            Metric(
                "dam_break",
                f"shifted error shrinks with resolution ({which})",
                float(shrinks),
                1.0,
                shrinks,
                ",".join(map(str, resolutions)),
                0.0,
            )
        )
    plt = pyplot()
    from ..reference import martin_moyce

    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    for res, TZ in curves.items():
        ax.plot(TZ[:, 0], TZ[:, 1], "-", label=f"a/dx = {res}")
    for which, mk in (("pysph", "o"), ("lethe", "s")):
        ref = martin_moyce(which)
        ax.plot(ref[:, 0], ref[:, 1], mk, mfc="none", label=f"Martin & Moyce ({which})")
    ax.set_xlim(0, 3.2)
    ax.set_ylim(1, 4.2)
    _save(
        fig,
        ax,
        out / "dam_break.png",
        "T = t sqrt(2g/a)",
        "Z = x/a",
        "Dam break surge front (unshifted)",
    )
    return rows


# --------------------------------------------------- dam break wall pressure
#: sensor heights on the impact wall [H]: the one judged against Buchner's P1
#: (0.2 H, as PySPH and JAX-SPH place it) and the one reported (0.267 H = 160
#: mm of 600 mm, TrixiParticles' first placement; see :func:`buchner`)
BUCHNER_SENSORS = {"P1": 0.2, "P1_160mm": 0.267}
#: sensor diameter [m] (TrixiParticles' Buchner setup)
BUCHNER_DIAMETER = 0.009
#: width of the centred moving average of the sensor signal [s] (a sensor's
#: response time), and of the one the oscillation is measured against
BUCHNER_WINDOW, BUCHNER_SLOW = 0.010, 0.050
#: sampling interval of the sensors [s]
BUCHNER_SAMPLE = 0.0025


def first_crossing(T: np.ndarray, P: np.ndarray, level: float) -> float:
    """First T at which P reaches ``level`` (linear interpolation)."""
    k = int(np.argmax(P >= level))
    if P[k] < level:
        return float("nan")
    if k == 0:
        return float(T[0])
    return float(T[k - 1] + (level - P[k - 1]) * (T[k] - T[k - 1]) / (P[k] - P[k - 1]))


def moving_average(p: np.ndarray, width: float, dt: float) -> np.ndarray:
    """Centred moving average over ``width`` seconds of a signal sampled
    every ``dt`` (edges padded with the end values)."""
    k = max(1, int(round(0.5 * width / dt)))
    return np.convolve(np.pad(p, k, mode="edge"), np.ones(2 * k + 1) / (2 * k + 1), mode="valid")


def impact_metrics(T: np.ndarray, P: np.ndarray, dt: float) -> dict[str, float]:
    """The wall-pressure figures of the violent-flow issue, from a sensor
    signal P(T) (T = t sqrt(g/H), P = p/(rho g H)) sampled every ``dt``
    seconds, against Buchner's measurement in Marrone et al.'s file:

    - ``err``: mean abs(P_10 - P_exp) over T in [2.5, 6.5], P_10 the signal
      averaged over BUCHNER_WINDOW, interpolated at the experiment's times;
    - ``plateau``: mean of P_10 over T in [3, 5] and ``plateau_err`` its
      relative difference from the experiment's;
    - ``osc``: standard deviation of P - P_50 over T in [3, 5], P_50 the
      average over BUCHNER_SLOW (the acoustic noise the average hides);
    - ``impact``: relative error of the first T with P_10 >= 0.3."""
    from ..reference import marrone_pressure

    ref = marrone_pressure()
    p10 = moving_average(P, BUCHNER_WINDOW, dt)
    p50 = moving_average(P, BUCHNER_SLOW, dt)
    win = (ref["T"] >= 2.5) & (ref["T"] <= 6.5)
    err = np.mean(np.abs(np.interp(ref["T"][win], T, p10) - ref["exp"][win]))
    plate = (T >= 3.0) & (T <= 5.0)
    plateau = p10[plate].mean()
    plateau_exp = ref["exp"][(ref["T"] >= 3.0) & (ref["T"] <= 5.0)].mean()
    t_exp = first_crossing(ref["T"], ref["exp"], 0.3)
    return {
        "err": float(err),
        "plateau": float(plateau),
        "plateau_exp": float(plateau_exp),
        "plateau_err": float(abs(plateau - plateau_exp) / plateau_exp),
        "osc": float(np.std((P - p50)[plate])),
        "impact": float(abs(first_crossing(T, p10, 0.3) - t_exp) / t_exp),
    }


def buchner(quick: bool, out: Path) -> list[Metric]:
    """Dam break H x 2H (H = 0.6 m) in a tank 5.366 H long and 3 H high,
    pressure on the impact wall against Buchner (2002) and Marrone et al.'s
    (2011) delta-SPH, in the figures of the violent-flow issue
    (:func:`impact_metrics`). Each sensor is a patch of the wall
    BUCHNER_DIAMETER across (:class:`~smoothflow.measure.Probes`), sampled
    every 2.5 ms.

    Judged at P1 = 0.2 H, at H/dx = 40 and 80: impact time within 5 %,
    mean abs(P - P_exp) <= 0.10, plateau within 5 % of the experiment's,
    residual oscillation <= 0.05, and the run reaching its end. Quick
    (H/dx = 20): the impact time within 5 % and the plateau within 10 %,
    the suite's earlier figures, the others reported.
    Reported at 0.267 H (160 mm): the experiment's curve is not that
    height's, since converged simulations of this geometry (De Courcy et al.
    2024, delta-SPH at H/dx = 400; TrixiParticles' WCSPH at H/dx = 40 and
    80) read a plateau of 0.32-0.33 there, 40 % below it (docs/validation,
    "the sensor's height")."""
    from ..guard import BlowUp
    from ..measure import Probes
    from ..reference import buchner_pressure, marrone_pressure

    H, g = 0.6, 9.81
    L = 5.366 * H
    rows, curves = [], {}
    for res in (20,) if quick else (40, 80):
        sim, _ = _build(
            "dam_break",
            a=2 * H,
            column_ratio=0.5,
            resolution=2 * res,
            tank_length=5.366 / 2,
            tank_height=1.5,
            end_time=6.6 * np.sqrt(H / g),
            front_interval=1.0,
        )
        sensors = Probes(
            sim,
            {k: [L, y * H] for k, y in BUCHNER_SENSORS.items()},
            BUCHNER_SAMPLE,
            {k: ([-1.0, 0.0], BUCHNER_DIAMETER) for k in BUCHNER_SENSORS},
        )
        sim.add_callback(sensors.sample, BUCHNER_SAMPLE, name="sensors")
        resl = f"H/dx={res}"
        try:
            wall = _timed(sim)
        except BlowUp as exc:
            wall = None
            rows.append(
                Metric(
                    "buchner",
                    f"run stopped by the {exc.check} check at T = {exc.t * np.sqrt(g / H):.2f}: "
                    "fraction of the run done",
                    exc.t / sim.t_end,
                    1.0,
                    False,
                    resl,
                    float("nan"),
                )
            )
        a = sensors.array()
        T = a[:, 0] * np.sqrt(g / H)
        signals = {
            name: np.nan_to_num(a[:, 1 + 3 * k]) / (1000.0 * g * H)
            for k, name in enumerate(BUCHNER_SENSORS)
        }
        for name, P in signals.items():
            curves[res, name] = (T, moving_average(P, BUCHNER_WINDOW, BUCHNER_SAMPLE))
        if wall is None:
            continue  # stopped: the curve so far is drawn, the figures need the whole run
        # impact time, plateau, mean error, oscillation; quick: the suite's earlier two figures
        nan = float("nan")
        tols = (0.05, 0.10, nan, nan) if quick else (0.05, 0.05, 0.10, 0.05)
        for name, P in signals.items():
            f = impact_metrics(T, P, BUCHNER_SAMPLE)
            where = f"{name} ({BUCHNER_SENSORS[name]:g} H)"
            texts = (
                f"{where}: impact time (P = 0.3) error",
                f"{where}: plateau, mean P over T in [3, 5]: sim {f['plateau']:.3f} vs exp "
                f"{f['plateau_exp']:.3f} (relative error)",
                f"{where}: mean abs(P - P_exp), T in [2.5, 6.5]",
                f"{where}: oscillation, std of P - P_50ms, T in [3, 5]",
            )
            values = (f["impact"], f["plateau_err"], f["err"], f["osc"])
            for text, value, tol in zip(texts, values, tols):
                tol = tol if name == "P1" else nan  # only P1 has the experiment's height
                rows.append(Metric("buchner", text, value, tol, value < tol, resl, wall))
        for text, value in (
            ("wall-collision corrections", sim.stats.collisions),
            ("max |rho/rho0 - 1| over the run", sim.stats.max_density_error),
        ):
            rows.append(Metric("buchner", text, value, nan, True, resl, wall))
    ref, exp = marrone_pressure(), buchner_pressure()
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7, 7), dpi=110, sharex=True)
    for ax, name in zip(axes, BUCHNER_SENSORS):
        if name == "P1":
            ax.plot(ref["T"], ref["exp"], "k.", ms=2, label="Buchner 2002 (Marrone et al.'s file)")
            ax.plot(
                exp[:, 0],
                exp[:, 1],
                "o",
                mfc="none",
                ms=3,
                color="0.5",
                label="Buchner 2002 (PySPH's file)",
            )
            for col, ls in (("h40", "-"), ("h80", "--")):
                ax.plot(
                    ref["T"],
                    ref[col],
                    "k" + ls,
                    lw=0.8,
                    label=f"Marrone et al. 2011, H/dx = {col[1:]}",
                )
        for (res, nm), (T, P) in curves.items():
            if nm == name:
                ax.plot(T, P, lw=0.9, label=f"smoothflow, H/dx = {res}")
        ax.set_ylim(-0.3, 1.5)
        ax.set_xlim(2, 6.6)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_ylabel("P = p / (rho g H)")
        ax.set_title(
            f"{name}: sensor at {BUCHNER_SENSORS[name]:g} H, {BUCHNER_DIAMETER * 1e3:g} mm, "
            f"{BUCHNER_WINDOW * 1e3:g} ms average",
            fontsize=9,
        )
    axes[-1].set_xlabel("T = t sqrt(g/H)")
    fig.tight_layout()
    save_figure(fig, out / "buchner.png")
    plt.close(fig)
    return rows


# ---------------------------------------------------------- static drop
#: the drop's radius, surface tension, viscosity and background pressure;
#: spacings and end time by ``quick`` (R / dx = 10 to 1 s; 10, 20, 40 to 2 s:
#: the viscous time R^2 / nu is 1.25 s; at R/dx = 10 the jump is 4.65 % low at
#: t = 1 s, 5.25 % at 2 s, measured)
DROP_R, DROP_SIGMA, DROP_MU, DROP_PB = 0.25, 1.0, 0.05, 40.0
DROP_RUN = {True: ((0.025,), 1.0), False: ((0.025, 0.0125, 0.00625), 2.0)}
#: the radius of the square's rounded corners, as a fraction of R. With
#: sharp corners the curvature there is about 1 / dx and so is the capillary
#: force's: at R/dx = 40 the corners were squeezed past the 10 % guard at step
#: 31 (t = 0.88 ms, the capillary speed at the grid's scale above c0); with
#: corners of radius R / 4 the largest density error is 3.5 % there (to t =
#: 0.02 s, measured), the same curvature at every spacing
DROP_CORNER = 0.25


def rounded_square(centre, area: float, rc: float, n: int = 32) -> list:
    """The corners of a polygon: a square of the given area whose corners are
    quarter circles of radius ``rc`` (``n`` segments each); its half side
    ``a`` from ``4 a^2 - (4 - pi) rc^2 = area``."""
    a = np.sqrt((area + (4 - np.pi) * rc * rc) / 4)
    pts = []
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        c = np.asarray(centre, float) + (a - rc) * np.array([sx, sy])
        th = np.linspace(k * np.pi / 2, (k + 1) * np.pi / 2, n + 1)
        pts += (c + rc * np.column_stack([np.cos(th), np.sin(th)])).tolist()
    return pts


def drop_scene(dx: float, end: float) -> dict:
    """A square of liquid with rounded corners (:data:`DROP_CORNER`; the
    area of a circle of radius R) in a liquid of the same density in a
    closed unit box, no gravity: surface tension DROP_SIGMA, viscosity
    DROP_MU in both, c0 = 10 u_ref with u_ref = 2 m/s (about the capillary
    speed sqrt(sigma / (rho R))), the background pressure DROP_PB = 0.7 rho
    c0^2 / gamma."""
    pad = 3 * dx
    square = rounded_square([0.5, 0.5], np.pi * DROP_R**2, DROP_CORNER * DROP_R)

    return {
        "name": "static drop",
        "dim": 2,
        "dx": dx,
        "u_ref": 2.0,
        "gravity": [0.0, 0.0],
        "domain": {"lo": [-pad, -pad], "hi": [1 + pad, 1 + pad]},
        "materials": {
            "liquid": {"rho0": 1.0, "mu": DROP_MU},
            "drop": {"rho0": 1.0, "mu": DROP_MU},
        },
        "material": {"viscosity": "morris", "surface_tension": DROP_SIGMA},
        "method": {"p_background": DROP_PB},
        "run": {"end_time": end, "output_interval": 0.0},
        "fluid": [
            {**box([0.0, 0.0], [1.0, 1.0]), "phase": "liquid"},
            {"polygon": square, "phase": "drop"},
        ],
        "wall": closed_walls(1.0, 1.0, pad),
    }


def static_drop(quick: bool, out: Path) -> list[Metric]:
    """A square drop relaxes into a circle under surface tension and comes
    to rest (Morris 2000; Adami et al. 2010). Judged at the finest spacing:
    the Laplace pressure jump p_in - p_out = sigma / R within 5 %, with R
    the radius of the drop's area (its particles' volume) and the pressures
    averaged over r < R / 2 and over the liquid beyond 1.5 R (away from the
    walls). Reported: the largest spurious speed at the end, as a capillary
    number mu u / sigma; the mass of each phase (particles carry their mass:
    exact by construction); wall time."""
    from .. import scene
    from ..guard import BlowUp

    rows, profiles, nan = [], {}, float("nan")
    spacings, end = DROP_RUN[quick]
    for dx in spacings:
        sim = scene.build(scene.load(drop_scene(dx, end), _scene_sets()))
        pa = sim.particles
        mass = [float(pa.m[pa.fluid & (pa.phase == k)].sum()) for k in (0, 1)]
        try:
            wall = _timed(sim)
        except BlowUp as exc:
            diagnosis = str(exc).splitlines()[0]
            text = f"stopped at t = {exc.t:.3g} s ({diagnosis}): fraction of the run done"
            rows.append(
                Metric("static_drop", text, exc.t / end, 1.0, False, f"R/dx={DROP_R / dx:g}", nan)
            )
            continue
        pa = sim.particles
        drop, liquid = pa.fluid & (pa.phase == 1), pa.fluid & (pa.phase == 0)
        R = float(np.sqrt((pa.m[drop] / pa.rho[drop]).sum() / np.pi))
        r = np.linalg.norm(pa.x - 0.5, axis=1)
        far = liquid & (r > 1.5 * R) & (np.abs(pa.x - 0.5).max(1) < 0.5 - 3 * dx)
        p_far = float(pa.p[far].mean())
        jump = float(pa.p[drop & (r < 0.5 * R)].mean()) - p_far
        err = abs(jump / (DROP_SIGMA / R) - 1)
        judged = dx == spacings[-1]
        resl = f"R/dx={DROP_R / dx:g}"
        rows.append(
            Metric(
                "static_drop",
                f"Laplace jump: sim {jump:.4g} Pa vs sigma/R = {DROP_SIGMA / R:.4g} Pa (relative error)",
                err,
                0.05 if judged else nan,
                err <= 0.05 if judged else True,
                resl,
                wall,
            )
        )
        u = float(np.linalg.norm(pa.v[pa.fluid], axis=1).max())
        after = [float(pa.m[pa.fluid & (pa.phase == k)].sum()) for k in (0, 1)]
        for text, value in (
            (
                "largest spurious speed at the end, capillary number mu u / sigma",
                DROP_MU * u / DROP_SIGMA,
            ),
            (
                "largest relative change of a phase's mass",
                max(abs(b / a - 1) for a, b in zip(mass, after)),
            ),
        ):
            rows.append(Metric("static_drop", text, value, nan, True, resl, wall))
        band = np.abs(pa.x[:, 1] - 0.5) < dx
        profiles[dx] = (pa.x[pa.fluid & band, 0], pa.p[pa.fluid & band], pa.x[drop], R, p_far)
    if not profiles:
        return rows
    plt = pyplot()
    fig, (ax, ax_p) = plt.subplots(1, 2, figsize=(10, 4.5), dpi=110)
    for dx, (xs, ps, *_) in profiles.items():
        order = np.argsort(xs)
        ax_p.plot(xs[order], ps[order], ".-", ms=3, lw=0.7, label=f"R/dx = {DROP_R / dx:g}")
    dx = min(profiles)  # the finest that ran
    _, _, xd, R, p_far = profiles[dx]
    ax.plot(xd[:, 0], xd[:, 1], ".", ms=2)
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(0.5 + R * np.cos(t), 0.5 + R * np.sin(t), "k-", lw=0.8, label="circle of the same area")
    ax.set(
        aspect="equal",
        xlim=(0, 1),
        ylim=(0, 1),
        title=f"drop at t = {end:g} s, R/dx = {DROP_R / dx:g}",
    )
    ax.legend(fontsize=7)
    ax_p.axhline(
        p_far + DROP_SIGMA / R, color="k", lw=0.8, ls="--", label="sigma / R above the liquid"
    )
    ax_p.set(xlabel="x [m] (y = 0.5 m)", ylabel="p [Pa]", title="pressure across the drop")
    ax_p.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "static_drop.png")
    plt.close(fig)
    return rows


# ------------------------------------------------------- rising bubble
#: Hysing et al. (2009), test case 1 (their TP2D group's values, reference
#: README): (value, time) of the minimum circularity and of the largest rise
#: velocity, the centroid's height at t = 3, and the issue's tolerances
HYSING = {"circularity": (0.9013, 1.90), "rise velocity": (0.2417, 0.92), "centroid": (1.0813, 3.0)}
HYSING_LABEL = {
    "circularity": "minimum circularity",
    "rise velocity": "largest rise velocity",
    "centroid": "centroid height at t = 3",
}
HYSING_TOL = {"circularity": 0.05, "rise velocity": 0.03, "centroid": 0.02}
#: spacings by ``quick`` (R / dx = 10; 10, 15, 20), background pressure, u_ref
BUBBLE_DX = {True: (0.025,), False: (0.025, 1 / 60, 0.0125)}
BUBBLE_PB, BUBBLE_UREF = 500.0, 1.0


def bubble_scene(dx: float, end: float) -> dict:
    """Hysing et al.'s test case 1: a bubble of radius 0.25 at (0.5, 0.5) in
    a 1 x 2 box of liquid; rho 1000 / 100, mu 10 / 1, sigma 24.5, g 0.98.
    The benchmark's walls: no-slip top and bottom (their bands span the
    corners), free-slip sides. The liquid's c0 = 10 u_ref, the bubble's
    sqrt(10) times that (the same Tait stiffness rho0 c0^2 / gamma: at the
    common sound speed the hydrostatic pressure squeezes the light bubble by
    9 %)."""
    pad = 3 * dx
    bottom, top, left, right = closed_walls(1.0, 2.0, pad)

    c_liquid = 10 * BUBBLE_UREF
    return {
        "name": "rising bubble (Hysing et al. 2009, case 1)",
        "dim": 2,
        "dx": dx,
        "u_ref": BUBBLE_UREF,
        "up": "y",
        "domain": {"lo": [-pad, -pad], "hi": [1 + pad, 2 + pad]},
        "materials": {
            "liquid": {"rho0": 1000.0, "mu": 10.0, "c0": c_liquid},
            "bubble": {"rho0": 100.0, "mu": 1.0, "c0": c_liquid * np.sqrt(10.0)},
        },
        "material": {"viscosity": "morris", "surface_tension": 24.5},
        "method": {"p_background": BUBBLE_PB},
        "run": {"end_time": end, "output_interval": 0.0, "g": 0.98},
        "fluid": [
            {**box([0, 0], [1, 2]), "phase": "liquid"},
            {"circle": {"centre": [0.5, 0.5], "radius": 0.25}, "phase": "bubble"},
        ],
        "wall": [
            *({**w, "slip": "no_slip"} for w in (bottom, top)),
            *({**w, "slip": "free_slip"} for w in (left, right)),
        ],
    }


def interface_perimeter(x: np.ndarray, inside: np.ndarray, V: np.ndarray, dx: float) -> float:
    """The length of the longest contour c = 1/2 of the Shepard-normalised
    colour ``c = sum_j V_j 1[inside_j] W / sum_j V_j W`` (cubic spline, h =
    1.5 dx, on a grid dx / 4) of 2D particles at ``x``: an interface's
    perimeter. Measured on lattice particles inside a circle of radius 10
    dx and an ellipse of semi-axes 12 and 8 dx: circularity 0.997 (exact 1)
    and 0.970 (exact 0.970); with h = dx the contour follows the lattice's
    staircase (0.974, 0.949), with h = 2 dx it rounds the shape (1.004)."""
    h = 1.5 * dx
    import contourpy

    from ..surface import colour_field

    lo, hi = x[inside].min(0) - 3 * h, x[inside].max(0) + 3 * h
    gx, gy = (np.arange(lo[d], hi[d], 0.25 * dx) for d in range(2))
    X, Y = np.meshgrid(gx, gy)
    pts = np.column_stack([X.ravel(), Y.ravel()])
    total = colour_field(x, pts, dx, V, h)
    part = colour_field(x[inside], pts, dx, V[inside], h)
    c = np.where(total > 0, part / np.where(total > 0, total, 1.0), 0.0).reshape(X.shape)
    lines = contourpy.contour_generator(X, Y, c).lines(0.5)
    return max(
        (float(np.linalg.norm(np.diff(ln, axis=0), axis=1).sum()) for ln in lines), default=0.0
    )


def rising_bubble(quick: bool, out: Path) -> list[Metric]:
    """Hysing et al. (2009), test case 1 (:func:`bubble_scene`) to t = 3:
    the bubble's centroid and mean rise velocity (volume-weighted over its
    particles) every 0.01 s, its circularity (the perimeter of the circle of
    its area over the perimeter of the c = 1/2 contour,
    :func:`interface_perimeter`) every 0.05 s. Judged at the finest spacing
    against the benchmark: the minimum circularity within 5 %, the largest
    rise velocity within 3 %, the centroid's height at t = 3 within 2 %;
    the times of the extremes and the coarser runs are reported."""
    from .. import scene

    rows, curves, nan = [], {}, float("nan")
    spacings = BUBBLE_DX[quick]
    for dx in spacings:
        sim = scene.build(scene.load(bubble_scene(dx, 3.0), _scene_sets()))
        samples = []

        def sample(sim, samples=samples, dx=dx):
            pa = sim.particles
            b = pa.fluid & (pa.phase == 1)
            V = pa.m / pa.rho
            vb = V[b]
            yc, vy = (vb * pa.x[b, 1]).sum() / vb.sum(), (vb * pa.v[b, 1]).sum() / vb.sum()
            circ = nan
            if len(samples) % 5 == 0:
                f = pa.fluid
                perimeter = interface_perimeter(pa.x[f], b[f], V[f], dx)
                circ = 2 * np.sqrt(np.pi * vb.sum()) / perimeter if perimeter > 0 else nan
            samples.append((sim.t, yc, vy, circ))

        sim.add_callback(sample, 0.01, name="bubble")
        wall = _timed(sim)
        a = np.array(samples)
        curves[dx] = a
        judged = dx == spacings[-1]
        ok = np.isfinite(a[:, 3])
        k_c, k_v = np.flatnonzero(ok)[np.argmin(a[ok, 3])], int(np.argmax(a[:, 2]))
        found = {
            "circularity": (a[k_c, 3], a[k_c, 0]),
            "rise velocity": (a[k_v, 2], a[k_v, 0]),
            "centroid": (float(np.interp(3.0, a[:, 0], a[:, 1])), 3.0),
        }
        resl = f"R/dx={0.25 / dx:g}"
        for key, (value, when) in found.items():
            ref, t_ref = HYSING[key]
            err = abs(value / ref - 1)
            rows.append(
                Metric(
                    "rising_bubble",
                    f"{HYSING_LABEL[key]}: sim {value:.4g} at t = {when:.2f} vs {ref:.4g} at t = {t_ref:.2f} (relative error)",
                    err,
                    HYSING_TOL[key] if judged else nan,
                    err <= HYSING_TOL[key] if judged else True,
                    resl,
                    wall,
                )
            )
        rows.append(
            Metric(
                "rising_bubble", "particles (fluid + wall)", sim.particles.n, nan, True, resl, wall
            )
        )
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), dpi=110)
    for dx, a in curves.items():
        ok = np.isfinite(a[:, 3])
        for ax, col, sel in (
            (axes[0], 1, slice(None)),
            (axes[1], 2, slice(None)),
            (axes[2], 3, ok),
        ):
            ax.plot(a[sel, 0], a[sel, col], lw=0.9, label=f"R/dx = {0.25 / dx:g}")
    for ax, key, label in zip(
        axes,
        ("centroid", "rise velocity", "circularity"),
        ("centroid y", "rise velocity", "circularity"),
    ):
        ref, t_ref = HYSING[key]
        ax.plot([t_ref], [ref], "ko", mfc="none", label="Hysing et al. (TP2D)")
        ax.set(xlabel="t", ylabel=label)
        ax.legend(fontsize=7)
    _save_panels(fig, "rising bubble, Hysing et al. (2009) test case 1", out / "rising_bubble.png")
    return rows


# ------------------------------------------------------ Rayleigh-Taylor
#: particles across the box's width (quick, full); the times of the interface
#: figure (Grenier et al. 2009, fig. 9)
RT_RES = {True: (50,), False: (50, 100, 200)}
RT_TIMES = (1.0, 3.0, 5.0)
#: Grenier et al.'s Reynolds number V L / nu with L = 2 (the box height) and
#: V = sqrt(g L / 2), and the density ratio
RT_RE, RT_RATIO = 420.0, 1.8


#: both fluids' kinematic viscosity, V L / Re with V = sqrt(g L / 2) = 1, L = 2
RT_NU = 2.0 / RT_RE


def rayleigh_taylor_fluids() -> dict:
    """The scene tables of Grenier et al.'s two fluids: the light (rho 1) and
    the heavy (:data:`RT_RATIO`), both of kinematic viscosity :data:`RT_NU`,
    the Morris viscosity."""
    return {
        "materials": {
            "light": {"rho0": 1.0, "mu": RT_NU},
            "heavy": {"rho0": RT_RATIO, "mu": RT_RATIO * RT_NU},
        },
        "material": {"viscosity": "morris"},
    }


def rayleigh_taylor_scene(res: int, end: float) -> dict:
    """Grenier et al. (2009)'s Rayleigh-Taylor instability: a 1 x 2 box, the
    heavy fluid (rho 1.8) above ``y = 1 - 0.15 sin(2 pi x)``, the light one
    (rho 1) below, g = 1, both of kinematic viscosity nu = V L / 420; no-slip
    walls, c0 = 10 V for both, a background pressure of 0.7 rho c0^2 / gamma
    (a confined flow, as the static drop's)."""
    dx, pad = 1.0 / res, 3.0 / res
    x = np.linspace(0.0, 1.0, 4 * res + 1)
    curve = np.column_stack([x, 1.0 - 0.15 * np.sin(2 * np.pi * x)])
    heavy = [*curve.tolist(), [1.0, 2.0], [0.0, 2.0]]
    return {
        "name": "Rayleigh-Taylor instability (Grenier et al. 2009)",
        "dim": 2,
        "dx": dx,
        "u_ref": 1.0,
        "domain": {"lo": [-pad, -pad], "hi": [1 + pad, 2 + pad]},
        **rayleigh_taylor_fluids(),
        "method": {"p_background": 0.7 * RT_RATIO * 10.0**2 / 7.0},
        "run": {"end_time": end, "output_interval": 0.0, "g": 1.0},
        "fluid": [{**box([0, 0], [1, 2]), "phase": "light"}, {"polygon": heavy, "phase": "heavy"}],
        "wall": closed_walls(1.0, 2.0, pad),
    }


def rayleigh_taylor(quick: bool, out: Path) -> list[Metric]:
    """The Rayleigh-Taylor instability of :func:`rayleigh_taylor_scene` to
    t = 5: the heavy fluid's spike (its lowest particle) and the light
    fluid's bubble (its highest particle) every 0.05, the interface at t =
    1, 3, 5 in a figure. Reported, not judged: the repository holds no
    digitised data of Grenier et al.'s level-set interfaces (their fig. 9),
    so the figure is to be compared with the paper's by eye; the mass of
    each phase is exact by construction."""
    from .. import scene

    rows, nan = [], float("nan")
    plt = pyplot()
    resolutions = RT_RES[quick]
    fig, axes = plt.subplots(
        len(resolutions),
        len(RT_TIMES) + 1,
        figsize=(12, 4.2 * len(resolutions)),
        dpi=110,
        squeeze=False,
    )
    for r, res in enumerate(resolutions):
        sim = scene.build(scene.load(rayleigh_taylor_scene(res, RT_TIMES[-1]), _scene_sets()))
        tips, frames = [], {}

        def sample(sim, tips=tips, frames=frames):
            pa = sim.particles
            heavy, light = pa.fluid & (pa.phase == 1), pa.fluid & (pa.phase == 0)
            tips.append((sim.t, pa.x[heavy, 1].min(), pa.x[light, 1].max()))
            for t in RT_TIMES:
                if abs(sim.t - t) < 1e-9:
                    frames[t] = (pa.x[heavy].copy(), pa.x[light].copy())

        sim.add_callback(sample, 0.05, name="tips")
        wall = _timed(sim)
        a = np.array(tips)
        resl = f"W/dx={res}"
        for t in RT_TIMES:
            k = int(np.argmin(np.abs(a[:, 0] - t)))
            for col, what in (
                (1, "spike tip (lowest heavy particle) y"),
                (2, "bubble tip (highest light particle) y"),
            ):
                rows.append(
                    Metric(
                        "rayleigh_taylor",
                        f"{what} at t = {t:g}",
                        float(a[k, col]),
                        nan,
                        True,
                        resl,
                        wall,
                    )
                )
        for c, t in enumerate(RT_TIMES):
            ax = axes[r, c]
            if t in frames:
                for xs, colour in zip(frames[t], ("tab:red", "tab:blue")):
                    ax.plot(xs[:, 0], xs[:, 1], ".", ms=1.0, color=colour)
            ax.set(xlim=(0, 1), ylim=(0, 2), aspect="equal", title=f"t = {t:g}, W/dx = {res}")
        ax = axes[r, -1]
        ax.plot(a[:, 0], a[:, 1], label="spike tip (heavy)")
        ax.plot(a[:, 0], a[:, 2], label="bubble tip (light)")
        ax.set(xlabel="t", ylabel="y", title="tips")
        ax.legend(fontsize=7)
    _save_panels(
        fig,
        "Rayleigh-Taylor, density ratio 1.8, Re = 420 (heavy red, light blue)",
        out / "rayleigh_taylor.png",
    )
    return rows


# ------------------------------------------- Rayleigh-Taylor, linear growth
#: particles across the width (quick, full), the seed amplitude of the
#: interface wave (k a0 = 0.006; k a reaches 0.12 at the end, measured) and the
#: window [t1, t2] of the fitted growth rate: it starts once the seed, the
#: inviscid eigenmode, has become the viscous one (the local rate rises from
#: 0.73 at t = 0 and levels off after 1.4, measured) and spans four periods
#: of the box's vertical acoustic mode (2 x 2 / c0 = 0.4), which the start's
#: hydrostatic imbalance at the interface excites and which modulates the rate
RT_GROWTH_RES = {True: (50,), False: (50, 100)}
RT_GROWTH_A0 = 0.001
RT_GROWTH_WINDOW = (1.4, 3.0)
#: the growth rate against Chandrasekhar's viscous one: viscosity lowers it
#: by 22 % from the inviscid sqrt(A g k) here, so 5 % tells the two apart
RT_GROWTH_TOL = 0.05


def rayleigh_taylor_growth_scene(res: int, end: float) -> dict:
    """The fluids of :func:`rayleigh_taylor_scene` with a flat interface at
    y = 1 in a box periodic along x (one wavelength, 1), closed at y = 0 and
    2, and no background pressure: a background pressure in the pressure
    term acts on the lattice as well, whose shear then grows on its own (a
    vortical mode of speed 0.003 in one fluid without gravity, periodic
    both ways: decays viscously without it, grows 2.6-fold in 1 s with
    18 Pa, measured), and at this wave's speeds (1e-3) that swamps the
    instability (the fitted rate +8 % at 2 Pa, +63 % early on at 18 Pa).
    The particles start on the hexagonal lattice: under the hydrostatic
    pressure alone the square one put the rate 3.9 % above the theory at
    W/dx = 50 and 5.9 % at 100, the error growing as the spacing shrinks;
    the hexagonal one 2.5 % below it at 50 and 0.01 % at 100 (measured)."""
    dx, pad = 1.0 / res, 3.0 / res
    return {
        "name": "Rayleigh-Taylor linear growth",
        "dim": 2,
        "dx": dx,
        "lattice": "hexagonal",
        "u_ref": 1.0,
        "domain": {"lo": [0, -pad], "hi": [1, 2 + pad], "periodic": [True, False]},
        **rayleigh_taylor_fluids(),
        "run": {"end_time": end, "output_interval": 0.0, "g": 1.0},
        "fluid": [
            {**box([0, 0], [1, 1]), "phase": "light"},
            {**box([0, 1], [1, 2]), "phase": "heavy"},
        ],
        "wall": [box([0, -pad], [1, 0]), box([0, 2], [1, 2 + pad])],
    }


def rayleigh_taylor_seed(x: np.ndarray, a0: float, k: float, n: float):
    """The displacement and velocity of an interface wave ``y = 1 - a0 sin(k
    x)`` growing at the rate n, from the stream function ``psi = (a0 / k)
    G(s) cos(k x)``, ``G = -(1 + k|s|) e^{-k|s|}``, s = y - 1: divergence
    free, with the tangential displacement continuous through the interface
    (the potential-flow mode's jump there, a vortex sheet, is no state the
    viscous fluids can hold). Returns (displacement, velocity = n
    displacement)."""
    s = x[:, 1] - 1.0
    e = np.exp(-k * np.abs(s))
    xi = a0 * np.column_stack(
        [k * s * e * np.cos(k * x[:, 0]), -(1 + k * np.abs(s)) * e * np.sin(k * x[:, 0])]
    )
    return xi, n * xi


def rayleigh_taylor_linear(quick: bool, out: Path) -> list[Metric]:
    """The linear stage of the Rayleigh-Taylor instability
    (:func:`rayleigh_taylor_growth_scene`): a wave of wavenumber k = 2 pi and
    amplitude :data:`RT_GROWTH_A0` seeded as the inviscid eigenmode
    (:func:`rayleigh_taylor_seed`); the mode's amplitude ``W = -sum m v_y
    sin(k x) / sum m`` grows as e^{n t}, and n fitted over
    :data:`RT_GROWTH_WINDOW` is judged against the viscous rate of
    Chandrasekhar (:func:`.analytic.rayleigh_taylor_growth`) within
    :data:`RT_GROWTH_TOL` at the finest spacing (Shadloo et al. 2012 judge
    their SPH's Rayleigh-Taylor growth in the same way). Reported: the
    inviscid rate's error, the amplitude k a at the end."""
    from .. import scene
    from .analytic import rayleigh_taylor_growth

    k, nu, rows = 2 * np.pi, RT_NU, []
    n_ref = rayleigh_taylor_growth(k, 1.0, RT_RATIO, 1.0, RT_RATIO * nu, nu)
    n_inv = float(np.sqrt((RT_RATIO - 1) / (RT_RATIO + 1) * k))
    t1, t2 = RT_GROWTH_WINDOW
    resolutions, curves = RT_GROWTH_RES[quick], {}
    for res in resolutions:
        sim = scene.build(scene.load(rayleigh_taylor_growth_scene(res, t2), _scene_sets()))
        pa = sim.particles
        f = pa.fluid
        xi, u = rayleigh_taylor_seed(pa.x[f], RT_GROWTH_A0, k, n_inv)
        pa.x[f] += xi
        pa.v[f] = u
        mode = []

        def sample(sim, mode=mode):
            pa = sim.particles
            f = pa.fluid
            w = -np.sum(pa.m[f] * pa.v[f, 1] * np.sin(k * pa.x[f, 0])) / pa.m[f].sum()
            mode.append((sim.t, w))

        sim.add_callback(sample, 0.02, name="mode")
        wall = _timed(sim)
        tw = np.array(mode)
        curves[res] = tw
        sel = (tw[:, 0] >= t1 - 1e-9) & (tw[:, 0] <= t2 + 1e-9)
        n = float(np.polyfit(tw[sel, 0], np.log(tw[sel, 1]), 1)[0])
        err = abs(n / n_ref - 1)
        judged = res == resolutions[-1]
        resl = f"W/dx={res}"
        rows.append(
            Metric(
                "rayleigh_taylor_linear",
                f"growth rate n = {n:.4f} vs viscous {n_ref:.4f} (t in [{t1:g}, {t2:g}]): "
                "|n/n_ref - 1|",
                err,
                RT_GROWTH_TOL if judged else float("nan"),
                err <= RT_GROWTH_TOL if judged else True,
                resl,
                wall,
            )
        )
        rows.append(
            Metric(
                "rayleigh_taylor_linear",
                f"|n/n_inviscid - 1| (inviscid sqrt(A g k) = {n_inv:.4f})",
                abs(n / n_inv - 1),
                float("nan"),
                True,
                resl,
                wall,
            )
        )
        amp = k * RT_GROWTH_A0 * tw[-1, 1] / tw[0, 1]  # the amplitude grows as its speed
        rows.append(
            Metric(
                "rayleigh_taylor_linear",
                "k a at the end, k a0 W(end) / W(0) (linear: a grows as its speed)",
                float(amp),
                float("nan"),
                True,
                resl,
                wall,
            )
        )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    for res, tw in curves.items():
        ax.semilogy(tw[:, 0], tw[:, 1] / tw[0, 1], label=f"SPH, W/dx = {res}")
    t = np.linspace(0, t2, 50)
    w1 = np.interp(t1, *curves[resolutions[-1]].T) / curves[resolutions[-1]][0, 1]
    ax.semilogy(t, w1 * np.exp(n_ref * (t - t1)), "k--", label=f"viscous, n = {n_ref:.3f}")
    ax.semilogy(t, w1 * np.exp(n_inv * (t - t1)), "k:", label=f"inviscid, n = {n_inv:.3f}")
    ax.axvspan(t1, t2, color="0.9")
    _save(
        fig,
        ax,
        out / "rayleigh_taylor_linear.png",
        "t",
        "mode amplitude W(t) / W(0)",
        "Rayleigh-Taylor growth, k = 2 pi, density ratio 1.8, Re = 420",
    )
    return rows


# ------------------------------------------------------ air-water dam break
#: a / dx of the air-water dam break (quick, full) and its end [s]: the front
#: meets the far wall (x = 4 a) at about 0.7 s and the water runs up it. Not
#: 100: 1,132 to 2,205 s on one core at 50 (measured), four times the
#: particles and twice the steps at 100, 2.5 to 5 hours
AIR_WATER_RES = {True: (25,), False: (25, 50)}
AIR_WATER_END = 0.8
#: the air's guard_density: air trapped by the water at the impact must take
#: the water's pressure there, about 1e5 Pa, which this air (B = rho0 c0^2 / 7
#: = 1,265 Pa at c0 = 15 x 6.26 m/s) reaches at (1 + 1e5 / B)^(1/7) = 1.9
#: rho0; the guard allows 3 rho0
AIR_GUARD = 2.0
#: both phases' sound speed over the largest speed, sqrt(2 g 2a): 15, not the
#: usual 10 (Mach 0.1). The front meets the far wall head-on through the air,
#: and the water hammer's density jump there is about u / c0: 10 % at 10, the
#: water's guard (measured at a/dx = 50: peaks of 8.9 % and 10.1 % in runs
#: that differ in round-off, the water alone 8.1 %)
AIR_WATER_C0_RATIO = 15.0
#: the water front against the single-phase run's, mean ``|Z_2 - Z_1| / Z_1`` over
#: T in [0.5, 2.5]: the air (1/1000 of the water's density, left out of the
#: water's continuity by ``one_way_ratio``) must not change it by more than this
AIR_WATER_TOL = 0.02


def air_water_scene(res: int, end: float) -> dict:
    """The dam break of :mod:`smoothflow.cases.dam_break` (a = 1 m, a column
    a x 2a in a tank 4a long) with air (rho 1 kg/m^3, mu 1.8e-5 Pa s) filling
    the tank, closed at 2.5 a; both phases at the sound speed
    :data:`AIR_WATER_C0_RATIO` times the largest speed, the Morris
    viscosity, no background pressure (the water's surface is free),
    ``one_way_ratio = 100`` (the water's continuity leaves the air out), the
    air's guard at :data:`AIR_GUARD`."""
    dx, pad, u = 1.0 / res, 3.0 / res, float(np.sqrt(2 * 9.81 * 2.0))
    return {
        "name": "air-water dam break",
        "dim": 2,
        "dx": dx,
        "u_ref": u,
        "domain": {"lo": [-pad, -pad], "hi": [4 + pad, 2.5 + pad]},
        "materials": {
            "water": {"rho0": 1000.0, "mu": 1e-3},
            "air": {"rho0": 1.0, "mu": 1.8e-5, "guard_density": AIR_GUARD},
        },
        "material": {"viscosity": "morris", "c0": AIR_WATER_C0_RATIO * u},
        "method": {"one_way_ratio": 100.0},
        "run": {"end_time": end, "output_interval": 0.0},
        # the later shape takes the lattice points it shares with the earlier one
        "fluid": [
            {**box([0, 0], [4, 2.5]), "phase": "air"},
            {**box([0, 0], [1, 2]), "phase": "water"},
        ],
        # planes: the impact flings air particles at up to 100 m/s, and with box walls one
        # went through the far wall at a/dx = 50 (t = 0.729 s; pressure alone stops a
        # particle); a plane also puts back a particle that would cross it
        "wall": closed_planes(4.0, 2.5, pad),
    }


def air_water_dam_break(quick: bool, out: Path) -> list[Metric]:
    """The dam break with air, density ratio 1000 (:func:`air_water_scene`),
    to t = 0.8 s, past the front's arrival at the far wall. Judged at every
    spacing: the run ends without a guard stop. At the finest: the water
    front (its particles with 3 water neighbours) against Martin & Moyce
    within 5 % shifted by :data:`~smoothflow.cases.dam_break.TIME_SHIFT` (the
    single-phase case's target) and against the single-phase run at the same
    spacing within :data:`AIR_WATER_TOL`. Reported: the unshifted errors,
    each phase's largest density error, wall time."""
    from .. import scene
    from ..cases.dam_break import TIME_SHIFT, front_error
    from ..diagnostics import front_position
    from ..guard import BlowUp
    from ..reference import martin_moyce

    rows, curves, nan = [], {}, float("nan")
    scale = np.sqrt(2 * 9.81)  # T = t sqrt(2 g / a), a = 1 m
    resolutions = AIR_WATER_RES[quick]
    for res in resolutions:
        resl, judged = f"a/dx={res}", res == resolutions[-1]
        sim = scene.build(scene.load(air_water_scene(res, AIR_WATER_END), _scene_sets()))
        fronts, errors = [], np.zeros(2)

        def sample(sim, fronts=fronts, errors=errors):
            pa = sim.particles
            for k in (0, 1):
                f = pa.fluid & (pa.phase == k)
                errors[k] = max(errors[k], np.abs(pa.rho[f] / sim.scheme.phases[k].rho0 - 1).max())
            fronts.append(
                (
                    sim.t * scale,
                    front_position(pa, sim.scheme.support, liquid=pa.fluid & (pa.phase == 0)),
                )
            )

        sim.add_callback(sample, 0.01, name="front")
        try:
            wall, stopped = _timed(sim), None
        except BlowUp as exc:
            wall, stopped = nan, exc
        done = 1.0 if stopped is None else stopped.t / AIR_WATER_END
        what = (
            f"ran to t = {AIR_WATER_END:g} s"
            if stopped is None
            else f"stopped at t = {stopped.t:.3f} s ({str(stopped).splitlines()[0]})"
        )
        rows.append(
            Metric(
                "air_water_dam_break",
                f"{what}: fraction of the run done",
                done,
                1.0,
                done == 1.0,
                resl,
                wall,
            )
        )
        TZ = np.array(fronts)
        single, _, _ = _run("dam_break", resolution=res, end_time=(2.5 + TIME_SHIFT) / scale + 0.02)
        one = single.recorder.TZ()
        curves[res] = TZ, one
        sel = (one[:, 0] >= 0.5) & (one[:, 0] <= 2.5)
        diff = float(np.mean(np.abs(np.interp(one[sel, 0], TZ[:, 0], TZ[:, 1]) / one[sel, 1] - 1)))
        rows.append(
            Metric(
                "air_water_dam_break",
                "water front vs the single-phase run, mean |Z2-Z1|/Z1 for T in [0.5, 2.5]",
                diff,
                AIR_WATER_TOL if judged else nan,
                diff <= AIR_WATER_TOL if judged else True,
                resl,
                wall,
            )
        )
        for which in ("pysph", "lethe"):
            for shift in (0.0, TIME_SHIFT):
                e = float(front_error(TZ, which, shift=shift).mean())
                ok_judged = judged and shift > 0
                rows.append(
                    Metric(
                        "air_water_dam_break",
                        f"mean |Z-Z_exp|/Z_exp ({which}, time shift {shift:g})",
                        e,
                        0.05 if ok_judged else nan,
                        e <= 0.05 if ok_judged else True,
                        resl,
                        wall,
                    )
                )
        for k, name in enumerate(("water", "air")):
            rows.append(
                Metric(
                    "air_water_dam_break",
                    f"largest |rho/rho0 - 1| of the {name} (samples every 0.01 s)",
                    float(errors[k]),
                    nan,
                    True,
                    resl,
                    wall,
                )
            )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    for res, (TZ, one) in curves.items():
        (line,) = ax.plot(TZ[:, 0], TZ[:, 1], "-", label=f"with air, a/dx = {res}")
        ax.plot(
            one[:, 0], one[:, 1], ":", color=line.get_color(), label=f"water alone, a/dx = {res}"
        )
    for which, mk in (("pysph", "o"), ("lethe", "s")):
        ref = martin_moyce(which)
        ax.plot(ref[:, 0], ref[:, 1], mk, mfc="none", label=f"Martin & Moyce ({which})")
    ax.set_xlim(0, 3.2)
    ax.set_ylim(1, 4.2)
    _save(
        fig,
        ax,
        out / "air_water_dam_break.png",
        "T = t sqrt(2g/a)",
        "Z = x/a",
        "Dam break with air (unshifted)",
    )
    return rows


# ------------------------------------------------------- SPHERIC Test 2
#: the MARIN tank (x, y, z up) [m], the water block's lower x, its height,
#: the box (lo, hi), and the pressure sensors on its face x = 0.8245 that
#: faces the water: z of P1-P4, at y = 0.295 + 0.176 (0.176 m from the
#: box's lateral edge; reference README)
SPHERIC_TANK, SPHERIC_WATER = (3.22, 1.0, 1.0), (1.992, 0.55)
SPHERIC_BOX = ([0.6635, 0.295, 0.0], [0.8245, 0.698, 0.161])
SPHERIC_SENSORS = {"P1": 0.021, "P2": 0.061, "P3": 0.101, "P4": 0.141}
SPHERIC_SENSOR_Y, SPHERIC_DIAMETER = 0.471, 0.02
#: spacings [m] and end time [s] by ``quick``; samples every SPHERIC_SAMPLE s
SPHERIC_RUN = {True: ((0.055,), 1.0), False: ((0.05, 0.04, 0.03), 6.0)}
SPHERIC_SAMPLE, SPHERIC_WINDOW = 1e-3, 5e-3


def spheric_scene(dx: float, end: float) -> dict:
    """SPHERIC Test 2 as a scene, z up: the open tank (walls three spacings
    thick), the water block at its right end, the box on the floor; default
    scheme, the density guard at 30 % (the default 10 % stops the run at
    dx = 0.04 in the splash behind the box, issue 17's trial)."""
    (L, W, H), (x0, h0), pad = SPHERIC_TANK, SPHERIC_WATER, 3 * dx

    return {
        "name": "SPHERIC Test 2",
        "dim": 3,
        "dx": dx,
        "up": "z",
        "domain": {"lo": [-pad, -pad, -pad], "hi": [L + pad, W + pad, H + 0.6]},
        "run": {"end_time": end, "output_interval": 0.0},
        "guard": {"guard_density": 0.3},
        "fluid": [box([x0, 0.0, 0.0], [L, W, h0])],
        "wall": [
            box([-pad, -pad, -pad], [L + pad, W + pad, 0.0]),
            box([-pad, -pad, 0.0], [0.0, W + pad, H]),
            box([L, -pad, 0.0], [L + pad, W + pad, H]),
            box([0.0, -pad, 0.0], [L, 0.0, H]),
            box([0.0, W, 0.0], [L, W + pad, H]),
            box(*SPHERIC_BOX),
        ],
    }


def _window_mean(t: np.ndarray, p: np.ndarray, lo: float, hi: float) -> float:
    """The mean of ``p`` over ``lo <= t <= hi``."""
    return float(p[(t >= lo) & (t <= hi)].mean())


def spheric_test2(quick: bool, out: Path) -> list[Metric]:
    """SPHERIC Test 2 (Kleefsman et al. 2005; MARIN's measurements, the
    reference README): a 3D dam break against a box, z up, at dx = 0.05,
    0.04, 0.03 m to t = 6 s (quick: 0.055 m to t = 1 s). P1-P4 are sensor
    patches SPHERIC_DIAMETER across on the box face, the gauges read the
    water level on the centre line (:class:`~smoothflow.measure.Gauges`:
    the highest wet point, so splashes count), sampled every 1 ms; the
    pressures are compared as 5 ms moving averages (the experiment's
    sensors and ours both ring at the impact).

    Judged at the finest spacing (issue 17's targets): P1's impact time
    (first P1 > 1 kPa; measured 0.394 s) within 5 %; P1's mean over t =
    0.5-1.0 s (4.09 kPa) and, full only, over 1.0-2.5 s within 15 %; the
    first P1 peak (11.2 kPa at 0.415 s) within 30 %; each gauge's RMS error
    over the run below 10 % of the water height (0.055 m). Reported: the
    coarser runs, P2-P4, wall times."""
    from .. import scene
    from ..guard import BlowUp
    from ..measure import Gauges, Probes
    from ..reference import SPHERIC_GAUGE_COLUMNS, spheric_test2

    exp = spheric_test2()
    t_exp = exp["t"]
    p1_exp = moving_average(exp["P1"], SPHERIC_WINDOW, float(np.median(np.diff(t_exp))))
    impact_exp = first_crossing(t_exp, p1_exp, 1e3)
    peak_exp = p1_exp[(t_exp > 0.3) & (t_exp < 0.5)].max()
    spacings, end = SPHERIC_RUN[quick]
    face = SPHERIC_BOX[1][0]
    rows, curves, nan = [], {}, float("nan")
    for dx in spacings:
        sim = scene.build(scene.load(spheric_scene(dx, end), _scene_sets()))
        sensors = Probes(
            sim,
            {k: [face, SPHERIC_SENSOR_Y, z] for k, z in SPHERIC_SENSORS.items()},
            SPHERIC_SAMPLE,
            {k: ([1.0, 0.0, 0.0], SPHERIC_DIAMETER) for k in SPHERIC_SENSORS},
        )
        gauges = Gauges(
            sim,
            {f"H{x:g}": ([x, 0.5, 0.0], [x, 0.5, SPHERIC_TANK[2]]) for x in SPHERIC_GAUGE_COLUMNS},
            SPHERIC_SAMPLE * 10,
        )
        sim.add_callback(sensors.sample, SPHERIC_SAMPLE, name="sensors")
        sim.add_callback(gauges.sample, SPHERIC_SAMPLE * 10, name="gauges")
        resl = f"dx={dx:g} m"
        judged = dx == spacings[-1]
        try:
            wall = _timed(sim)
        except BlowUp as exc:
            rows.append(
                Metric(
                    "spheric_test2",
                    f"run stopped by the {exc.check} check at t = {exc.t:.3f} s: fraction done",
                    exc.t / end,
                    1.0 if judged else nan,
                    False if judged else True,
                    resl,
                    nan,
                )
            )
            continue
        a, g = sensors.array(), gauges.array()
        t = a[:, 0]
        P = {k: np.nan_to_num(a[:, 1 + 4 * i]) for i, k in enumerate(SPHERIC_SENSORS)}  # p, u
        curves[dx] = (
            t,
            {k: moving_average(v, SPHERIC_WINDOW, SPHERIC_SAMPLE) for k, v in P.items()},
            g,
        )
        p1 = curves[dx][1]["P1"]
        figures = [
            ("P1 impact time (first P1 > 1 kPa)", first_crossing(t, p1, 1e3), impact_exp, 0.05),
            ("P1 first peak", p1[(t > 0.3) & (t < 0.5)].max(), peak_exp, 0.30),
            (
                "P1 mean, t = 0.5-1.0 s",
                _window_mean(t, p1, 0.5, 1.0),
                _window_mean(t_exp, p1_exp, 0.5, 1.0),
                0.15,
            ),
        ]
        if end >= 2.5:
            figures.append(
                (
                    "P1 mean, t = 1.0-2.5 s",
                    _window_mean(t, p1, 1.0, 2.5),
                    _window_mean(t_exp, p1_exp, 1.0, 2.5),
                    0.15,
                )
            )
        for text, value, ref, tol in figures:
            err = abs(value / ref - 1)
            rows.append(
                Metric(
                    "spheric_test2",
                    f"{text}: sim {value:.4g} vs exp {ref:.4g} (relative error)",
                    err,
                    tol if judged else nan,
                    err < tol if judged else True,
                    resl,
                    wall,
                )
            )
        for k, x in enumerate(SPHERIC_GAUGE_COLUMNS):
            h_exp = np.interp(g[:, 0], exp["t"], exp[f"H{x:g}"])
            rms = float(np.sqrt(np.mean((g[:, 1 + k] - h_exp) ** 2))) / SPHERIC_WATER[1]
            rows.append(
                Metric(
                    "spheric_test2",
                    f"gauge x = {x:g} m: RMS height error, t = 0-{end:g} s / water height",
                    rms,
                    0.10 if judged else nan,
                    rms < 0.10 if judged else True,
                    resl,
                    wall,
                )
            )
        for text, value in (
            ("particles (fluid + wall)", sim.particles.n),
            ("max |rho/rho0 - 1| over the run", sim.stats.max_density_error),
        ):
            rows.append(Metric("spheric_test2", text, value, nan, True, resl, wall))
    plt = pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), dpi=110)
    for ax, name in zip(axes[0], ("P1", "P3")):
        ax.plot(
            exp["t"], moving_average(exp[name], SPHERIC_WINDOW, 1e-3), "k-", lw=0.8, label="MARIN"
        )
        for dx, (t, P, _) in curves.items():
            ax.plot(t, P[name], lw=0.9, label=f"smoothflow dx = {dx:g} m")
        ax.set(xlim=(0, end), xlabel="t [s]", ylabel=f"{name} [Pa], 5 ms average", title=name)
        ax.legend(fontsize=7)
    for ax, x in zip(axes[1:].ravel(), SPHERIC_GAUGE_COLUMNS):
        ax.plot(exp["t"], exp[f"H{x:g}"], "k-", lw=0.8, label="MARIN")
        k = list(SPHERIC_GAUGE_COLUMNS).index(x)
        for dx, (_, _, g) in curves.items():
            ax.plot(g[:, 0], g[:, 1 + k], lw=0.9, label=f"smoothflow dx = {dx:g} m")
        ax.set(xlim=(0, end), xlabel="t [s]", ylabel="water height [m]", title=f"gauge x = {x:g} m")
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "spheric_test2.png")
    plt.close(fig)
    return rows


# ------------------------------------------------------ lid-driven cavity
#: cavity targets of the validation issue: L-infinity of (u - u_Ghia)/U
CAVITY_TOL = {100.0: 0.03, 1000.0: 0.08}
#: simulated time per Re (U = L = 1) and the averaged tail fraction
CAVITY_END = {100.0: 10.0, 1000.0: 30.0}
CAVITY_AVERAGE = 0.2


def cavity(quick: bool, out: Path) -> list[Metric]:
    """Lid-driven cavity against Ghia, Ghia & Shin (1982), Re = 100 and
    1000, 100 x 100 particles (quick: Re = 100 only, 40 x 40), default
    scheme with alpha = 0 and particle shifting (sun2017). Velocities along both centre
    lines are Shepard-interpolated every 0.1 s and averaged over the last
    CAVITY_AVERAGE of the run (a weakly compressible flow keeps acoustic
    noise of a few per cent of U at Mach 0.1; the steady solution is the
    mean). Targets: L-infinity of (u - u_Ghia)/U < 0.03 at Re = 100 and
    < 0.08 at Re = 1000 on each line. Quick: 0.05 at 40 x 40; first-order
    convergence (that of the viscous wall terms in the Poiseuille study)
    would scale the 0.03 target to 0.075 over the 2.5x coarser spacing,
    and the check is kept tighter than that. The unsteadiness (largest
    change of the averaged profile between the two
    halves of the averaging window) is reported."""
    from ..cases.cavity import centrelines
    from ..reference import ghia

    res = 40 if quick else 100
    rows = []
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), dpi=110)
    for Re in (100.0,) if quick else (100.0, 1000.0):
        end = CAVITY_END[Re]
        sim, params = _build("cavity", Re=Re, resolution=res, end_time=end, output_interval=0.0)
        (su, ru), (sv, rv) = ghia("u", Re), ghia("v", Re)
        samples = []

        def sample(s):
            samples.append((centrelines(s, params, su)[0], centrelines(s, params, sv)[1]))

        sim.add_callback(sample, TimeInterval(0.1, start=(1 - CAVITY_AVERAGE) * end))
        wall = _timed(sim)
        u, v = (np.mean(c, axis=0) for c in zip(*samples))
        half = len(samples) // 2
        drift = max(
            np.abs(
                np.mean([a[k] for a in samples[:half]], axis=0)
                - np.mean([a[k] for a in samples[half:]], axis=0)
            ).max()
            for k in (0, 1)
        )
        tol = 0.05 if quick else CAVITY_TOL[Re]
        label = f"{res}x{res}, Re={Re:g}, t={end:g}"
        for name, e in (("u(x=1/2)", np.abs(u - ru).max()), ("v(y=1/2)", np.abs(v - rv).max())):
            rows.append(
                Metric(
                    "cavity",
                    f"Linf (sph - Ghia)/U, {name}, Re={Re:g}",
                    e,
                    tol,
                    e < tol,
                    label,
                    wall,
                )
            )
        rows.append(
            Metric(
                "cavity",
                f"unsteadiness of the mean profiles, Re={Re:g}",
                drift,
                float("nan"),
                True,
                label,
                wall,
            )
        )
        line = axes[0].plot(u, su, "-", label=f"smoothflow Re = {Re:g}")[0]
        axes[0].plot(
            ru, su, "o", mfc="none", color=line.get_color(), label=f"Ghia et al. Re = {Re:g}"
        )
        axes[1].plot(sv, v, "-", color=line.get_color(), label=f"smoothflow Re = {Re:g}")
        axes[1].plot(
            sv, rv, "o", mfc="none", color=line.get_color(), label=f"Ghia et al. Re = {Re:g}"
        )
    axes[0].set_xlabel("u / U on x = 1/2")
    axes[0].set_ylabel("y / L")
    axes[0].legend(fontsize=8)
    _save(
        fig,
        axes[1],
        out / "cavity.png",
        "x / L",
        "v / U on y = 1/2",
        f"Lid-driven cavity, {res} x {res}",
    )
    return rows


CASES = {
    "poiseuille_stress": lambda q, o: _channel("poiseuille", "stress", q, o),
    "poiseuille_morris": lambda q, o: _channel("poiseuille", "morris", q, o),
    "couette_stress": lambda q, o: _channel("couette", "stress", q, o),
    "couette_morris": lambda q, o: _channel("couette", "morris", q, o),
    "convergence_poiseuille": convergence_poiseuille,
    "convergence_taylor_green": convergence_taylor_green,
    "taylor_green": taylor_green,
    "refined_taylor_green": refined_taylor_green,
    "taylor_green_3d": taylor_green_3d,
    "hydrostatic": hydrostatic,
    "hydrostatic_3d": hydrostatic_3d,
    "hydrostatic_long": hydrostatic_long,
    "refined_hydrostatic": refined_hydrostatic,
    "towed_cylinder": towed_cylinder,
    "power_law": power_law,
    "bingham": bingham,
    "carreau": carreau,
    "mendes_dutra": mendes_dutra,
    "implicit_viscosity": implicit_viscosity,
    "column_collapse": column_collapse,
    "heat_conduction": heat_conduction,
    "melting": melting,
    "dam_break": dam_break,
    "buchner": buchner,
    "spheric_test2": spheric_test2,
    "static_drop": static_drop,
    "rising_bubble": rising_bubble,
    "rayleigh_taylor": rayleigh_taylor,
    "rayleigh_taylor_linear": rayleigh_taylor_linear,
    "air_water_dam_break": air_water_dam_break,
    "cavity": cavity,
}


def run(
    names=None, quick: bool = False, out: Path | str = "validation", method: dict | None = None
) -> list[Metric]:
    """Run the named cases (all by default); write report.md, metrics.json
    and the figures into ``out``; return every metric. ``method`` changes
    keys of :data:`METHOD_KEYS` in every case (``tension = "bulk"``, a
    kernel): the suite then judges that method; a case's own choice of such
    a key gives way. Raises ConfigError for other keys or bad values."""
    names = list(names or CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ValueError(f"unknown validation case(s) {unknown}; cases: {', '.join(CASES)}")
    method = dict(method or {})
    problems = [
        f"--set {k}: not a method key; validate changes only {', '.join(METHOD_KEYS)}"
        for k in method
        if k not in METHOD_KEYS
    ]
    try:  # the values, before any case runs
        make(NumericsParams, {k: v for k, v in method.items() if k in METHOD_KEYS})
    except ConfigError as exc:
        problems += exc.problems
    if problems:
        raise ConfigError(problems)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    metrics: list[Metric] = []
    _method.update(method)
    try:
        for name in names:
            metrics += CASES[name](quick, out)
            write_report(metrics, out, quick)
    finally:
        _method.clear()
    return metrics


#: what each case chooses beyond the default scheme (listed in report.md)
CHOICES = {
    "poiseuille_stress": "seed stress form; alpha = 0 (viscous flow); Morris et al. 1997 parameters",
    "poiseuille_morris": "Morris viscosity; alpha = 0; Morris et al. 1997 parameters",
    "couette_stress": "seed stress form; alpha = 0; Morris et al. 1997 parameters",
    "couette_morris": "Morris viscosity; alpha = 0; Morris et al. 1997 parameters",
    "convergence_poiseuille": "as the Poiseuille cases, at three resolutions",
    "convergence_taylor_green": "as the Taylor-Green case (c0 = 20 U), at three resolutions",
    "taylor_green": "alpha = 0; particle shifting sun2017; c0 = 20 U (Mach 0.05); Morris judged, stress reported; mu from Re",
    "hydrostatic": "default scheme with c0 = 20 sqrt(2 g H) (Mach 0.05)",
    "hydrostatic_3d": "default scheme with c0 = 20 sqrt(2 g H) (Mach 0.05), 3D",
    "taylor_green_3d": "as taylor_green: Morris viscosity, c0 = 20 U, shifting sun2017, alpha = 0",
    "spheric_test2": "a scene, default scheme and c0 (10 sqrt(2 g 0.55 m)), guard_density 0.3",
    "hydrostatic_long": "default scheme and c0 (Mach 0.1), blow-up guard on; end time set for the step count",
    "refined_hydrostatic": "a scene with a [[refine]] zone of level 1 inside the water; default scheme and c0",
    "towed_cylinder": "alpha = 0 (viscous flow); particle shifting sun2017; c0 = 20 U; mu from Re; "
    "h_slope = 0.1 in the adaptive runs",
    "refined_taylor_green": "as taylor_green (Morris); a band 0.2 < y < 0.7 of level 1, particles split and merge at its edges",
    "power_law": "seed stress form with mu(gamma_dot); alpha = 0; the Poiseuille channel; n = 0.5 capped at 10 mu_wall",
    "bingham": "Papanastasiou m = 50 mu_p / tau0; alpha = 0; the Poiseuille channel",
    "carreau": "seed stress form with mu(gamma_dot); alpha = 0; reference: 1D finite differences, 400 cells",
    "mendes_dutra": "viscosity = implicit; alpha = 0; the channel of the Bingham case",
    "implicit_viscosity": "viscosity = implicit (Morris term, backward Euler, CG); alpha = 0; acoustic CFL 0.25 only",
    "column_collapse": "the dam-break case with a = 0.1 m, a square column, Bingham rheology, viscosity = implicit",
    "heat_conduction": "a scene at rest: no gravity, viscosity = none, heat = cleary_monaghan, chi = 1e-3 m^2/s",
    "melting": "the melting case: Mendes-Dutra block, viscosity = implicit, alpha = 0, heat = cleary_monaghan, "
    "beta_T = 0.05 1/K",
    "dam_break": "default scheme; comparison delayed by the stated time shift 0.175 in T",
    "cavity": "alpha = 0 (viscous flow); particle shifting sun2017; mu from Re; mean of the last 20 % of the run",
    "buchner": (
        f"default scheme; sensors {BUCHNER_DIAMETER * 1e3:g} mm across at 0.2 H (judged) and "
        f"0.267 H (reported) on the impact wall, {BUCHNER_WINDOW * 1e3:g} ms average"
    ),
}


def default_scheme() -> str:
    """The default method in words, from the shared defaults (the ones
    ``Scheme()`` and every case start from)."""
    p = NumericsParams()
    return (
        f"{p.kernel} kernel h = {p.h_factor:g} dx, {p.eos} EOS (c0 = 10 x expected max speed), "
        f"{p.viscosity} viscosity, Monaghan alpha = {p.alpha:g}, {p.diffusion} density diffusion "
        f"delta = {p.delta:g}, {p.wall} {p.slip.replace('_', '-')} walls, {p.integrator} "
        f"integrator, C = {p.cfl:g}"
    )


def write_report(metrics: list[Metric], out: Path, quick: bool) -> None:
    (out / "metrics.json").write_text(json.dumps([m.as_json() for m in metrics], indent=1))
    lines = [
        f"# smoothflow validation ({'quick' if quick else 'full'})",
        "",
        summary(metrics) + ".",
        "",
        "| case | metric | value | tolerance | status | resolution | wall s |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in metrics:
        tol = "-" if np.isnan(m.tolerance) else f"{m.tolerance:.4g}"
        metric = m.metric.replace("|", "\\|")  # a literal bar inside a table cell
        lines.append(
            f"| {m.case} | {metric} | {m.value:.4g} | {tol} | "
            f"{'**fail**' if m.status == 'fail' else m.status} | {m.resolution} | {m.wall_s:.1f} |"
        )
    changed = "".join(f"; {k} = {v} in every case (--set)" for k, v in _method.items())
    lines += ["", f"Default scheme: {default_scheme()}{changed}. Case choices:", ""]
    for case in dict.fromkeys(m.case for m in metrics):
        lines.append(f"- {case}: {CHOICES.get(case, 'default scheme')}")
    lines.append("")
    for png in sorted(out.glob("*.png")):
        lines.append(f"![{png.stem}]({png.name})")
    (out / "report.md").write_text("\n".join(lines) + "\n")
