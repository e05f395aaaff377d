"""Movies and pictures of a run's snapshot series (``smoothflow render``).

Each snapshot ``RUN_DIR/h5/snap_*.h5`` becomes one frame drawn with
matplotlib (Agg): fluid particles as discs of diameter ``dx`` coloured by a
field, wall particles in light grey. Axis and colour limits are fixed over
the whole series, so the frames can be played one after another. 3D runs
show a slice one particle spacing thick through the middle of the fluid's
``z`` extent, viewed along ``z``.

Every file is written under a temporary name and renamed into place.
"""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .domain import Domain
from .kernels import Kernel
from .neighbours import CellList
from .output import read_h5

#: field name -> (unit, colour map, fallback colour map for older matplotlib)
FIELDS = {
    "speed": ("m/s", "viridis", "viridis"),
    "pressure": ("Pa", "plasma", "plasma"),
    "density": ("kg/m^3", "berlin", "coolwarm"),
    "vorticity": ("1/s", "berlin", "coolwarm"),
    "temperature": ("K", "inferno", "inferno"),
    "level": ("", "viridis", "viridis"),
    "phase": ("", "tab10", "tab10"),
}
FORMATS = ("mp4", "gif", "png")
WALL_COLOUR = "0.82"
DPI = 100


def snapshots(run_dir: Path) -> list[Path]:
    """The snapshot files ``RUN_DIR/h5/snap_NNNNN.h5`` in the order written."""
    found = [
        (int(m.group(1)), p)
        for p in Path(run_dir, "h5").glob("snap_*.h5")
        if (m := re.fullmatch(r"snap_(\d+)\.h5", p.name))
    ]
    return [p for _, p in sorted(found)]


def problems(run_dir, field: str, fmt: str, fps: int, surface: bool = False) -> list[str]:
    """What is wrong with a render request, one message per problem
    (empty when it can go ahead)."""
    out = []
    if surface:
        from .surface import missing

        if why := missing():
            out.append(f"--surface: {why}")
        elif Path(run_dir).is_dir() and snapshots(run_dir):
            import h5py

            with h5py.File(snapshots(run_dir)[0], "r") as f:
                if int(f.attrs["dim"]) != 3:
                    out.append(
                        "--surface renders a 3D run's surface meshes; a 2D run's free surface "
                        "is lines: 'smoothflow surface RUN_DIR' writes them for ParaView"
                    )
        field = "speed"
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        out.append(f"run folder {run_dir}: no such folder")
    elif not snapshots(run_dir):
        out.append(
            f"run folder {run_dir}: no snapshots (expected h5/snap_00000.h5, ... written by 'smoothflow run')"
        )
    if field not in FIELDS:
        out.append(f"--field {field!r} is not known; allowed: {', '.join(FIELDS)}")
    elif field == "temperature" and not out:
        import h5py

        with h5py.File(snapshots(run_dir)[0], "r") as f:
            if "T" not in f:
                out.append(
                    f"--field temperature: the run {run_dir} has no temperature (it ran with heat = none)"
                )
    if fmt not in FORMATS:
        out.append(f"--format {fmt!r} is not known; allowed: {', '.join(FORMATS)}")
    if fps < 1:
        out.append(f"--fps {fps}: must be at least 1")
    return out


def default_output(run_dir, field: str, fmt: str) -> Path:
    """``RUN_DIR/render/<field>.mp4`` (or ``.gif``), or the folder
    ``RUN_DIR/render/<field>`` for PNG frames."""
    base = Path(run_dir) / "render" / field
    return base if fmt == "png" else base.with_suffix("." + fmt)


# ------------------------------------------------------------------ fields
def vorticity(
    x: np.ndarray,
    v: np.ndarray,
    m: np.ndarray,
    rho: np.ndarray,
    h: float,
    kernel: str,
    chunk: int = 1 << 21,
    domain: Domain | None = None,
) -> np.ndarray:
    """SPH vorticity (2D: dv/dx - du/dy; 3D: its z component) of each particle.

    ``omega_i = sum_j V_j (u_i - u_j) x grad_i W_ij`` with ``V_j = m_j / rho_j``
    and ``grad_i W_ij = F(r_ij) (x_i - x_j)``, summed over the particles given
    (pass only the fluid). Near a free surface the sum lacks neighbours and
    underestimates the vorticity. Neighbours across the periodic axes of
    ``domain`` are their images (None: an open box around the particles).

    Parameters
    ----------
    x, v : ndarray (N, dim)
        Positions [m] and velocities [m/s], dim 2 or 3.
    m, rho : ndarray (N,)
        Masses and densities.
    h : float
        Smoothing length [m].
    kernel : str
        Kernel name (see :data:`smoothflow.kernels.KERNELS`).
    chunk : int
        Most neighbour pairs handled at once (bounds the memory used).
    domain : Domain or None
        The run's box, for its periodic axes.

    Returns
    -------
    ndarray (N,)
        Vorticity [1/s].
    """
    n, dim = x.shape
    omega = np.zeros(n)
    if n < 2:
        return omega
    kern = Kernel(kernel, dim)
    radius = kern.kappa * h
    x = np.ascontiguousarray(x, dtype=np.float64)
    if domain is None or not any(domain.periodic):
        domain = Domain(x.min(0) - radius, x.max(0) + radius, (False,) * dim)
    cells = CellList(domain, radius)
    cells.update(x)
    start, nbr, halo = cells.nbr_start, cells.nbr_j, cells.halo
    xe, ve, vol = halo.append("x", x), halo.append("v", v), halo.append("vol", m / rho)
    i0 = 0
    while i0 < n:  # rows i0..i1-1, about `chunk` pairs at a time
        i1 = max(int(np.searchsorted(start, start[i0] + chunk, side="right")) - 1, i0 + 1)
        i1 = min(i1, n)
        i = np.repeat(np.arange(i0, i1), np.diff(start[i0 : i1 + 1]))
        j = nbr[start[i0] : start[i1]]
        xij = x[i] - xe[j]
        _, f = kern(np.sqrt((xij**2).sum(1)), h)
        grad = f[:, None] * xij
        uij = v[i] - ve[j]
        cross = uij[:, 0] * grad[:, 1] - uij[:, 1] * grad[:, 0]
        omega[i0:i1] = np.bincount(i - i0, vol[j] * cross, minlength=i1 - i0)
        i0 = i1
    return omega


def field_values(fields: dict, attrs: dict, field: str) -> np.ndarray:
    """The fluid particles' values of ``field`` in one snapshot."""
    fluid = fields["kind"] == 0
    if field == "speed":
        return np.linalg.norm(fields["v"][fluid], axis=1)
    if field == "pressure":
        return fields["p"][fluid]
    if field == "density":
        return fields["rho"][fluid]
    if field == "temperature":
        return fields["T"][fluid]
    if field in ("level", "phase"):
        return fields[field][fluid] if field in fields else np.zeros(fluid.sum())
    domain = Domain(attrs["lo"], attrs["hi"], attrs["periodic"]) if "periodic" in attrs else None
    return vorticity(
        fields["x"][fluid],
        fields["v"][fluid],
        fields["m"][fluid],
        fields["rho"][fluid],
        float(attrs["h"]),
        str(attrs["kernel"]),
        domain=domain,
    )


def colour_limits(field: str, values: np.ndarray, rho0: float) -> tuple[float, float]:
    """Robust colour range of ``values`` (all frames together): 0 to the
    99th percentile of speed, 1st to 99th percentile of pressure, symmetric
    about 0 for vorticity and about ``rho0`` for density, the whole range
    of temperature."""
    if values.size == 0:
        return 0.0, 1.0
    if field in ("temperature", "level", "phase"):
        lo, hi = values.min(), values.max()
    elif field == "vorticity":
        half = np.percentile(np.abs(values), 99)
        lo, hi = -half, half
    elif field == "density":
        half = np.percentile(np.abs(values - rho0), 99)
        lo, hi = rho0 - half, rho0 + half
    else:
        lo, hi = np.percentile(values, [1, 99])
        if field == "speed":
            lo = 0.0
    if not hi > lo:  # a uniform field: any small range around it
        pad = max(abs(hi), 1.0) * 1e-3
        lo, hi = lo - pad, hi + pad
    return float(lo), float(hi)


# ------------------------------------------------------------------ frames
@dataclass
class Frame:
    """What one frame draws: in-plane positions (N, 2) of the fluid and wall
    particles shown, the fluid's values, the snapshot's time and, at
    variable resolution, each shown particle's spacing over dx (fluid,
    walls; 1 otherwise)."""

    fluid_xy: np.ndarray
    values: np.ndarray
    wall_xy: np.ndarray
    t: float
    fluid_scale: np.ndarray | float = 1.0
    wall_scale: np.ndarray | float = 1.0


def load_frames(files: list[Path], field: str) -> tuple[list[Frame], dict, np.ndarray, str]:
    """Every snapshot reduced to what its frame draws.

    Returns the frames, the first snapshot's attributes, the axis box
    ``[[xmin, ymin], [xmax, ymax]]`` covering every particle of every
    snapshot, and a note for the title (the slice, for 3D runs).
    """
    frames, box, attrs0, z_slice = [], None, None, None
    for path in files:
        fields, attrs = read_h5(path)
        attrs0 = attrs0 or attrs
        x, fluid = fields["x"], fields["kind"] == 0
        values = field_values(fields, attrs, field)
        shown = np.ones(len(x), bool)
        if x.shape[1] == 3:
            if z_slice is None:  # the fluid layer nearest the middle of the fluid's z extent
                z = x[fluid, 2] if fluid.any() else x[:, 2]
                z_slice = z[np.argmin(np.abs(z - 0.5 * (z.min() + z.max())))]
            shown = np.abs(x[:, 2] - z_slice) < 0.5 * float(attrs["dx"])
            values = values[shown[fluid]]
        xy = x[:, :2]
        lo_hi = np.array([xy.min(0), xy.max(0)])
        box = (
            lo_hi
            if box is None
            else np.array([np.minimum(box[0], lo_hi[0]), np.maximum(box[1], lo_hi[1])])
        )
        scale = 0.5 ** fields["level"] if "level" in fields else np.ones(len(x))
        frames.append(
            Frame(
                xy[fluid & shown].astype(np.float32),
                values.astype(np.float32),
                xy[~fluid & shown].astype(np.float32),
                float(attrs["t"]),
                scale[fluid & shown],
                scale[~fluid & shown],
            )
        )
    note = "" if z_slice is None else f" (slice z = {z_slice:.3g} m, viewed along z)"
    return frames, attrs0, box, note


class Painter:
    """A figure laid out once for a series and redrawn frame by frame.

    The axes box has the data's aspect ratio (no empty bands), the figure's
    pixel sizes are even (as yuv420p video needs), and the disc size follows
    from ``dx`` and the axes' points per metre.
    """

    def __init__(
        self,
        box: np.ndarray,
        dx: float,
        field: str,
        clim: tuple[float, float],
        title: str,
        extend: str = "neither",
        width_in: float = 7.0,
        max_height_in: float = 6.0,
    ):
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        lo, hi = box[0] - dx, box[1] + dx  # room for the discs' radius and a little margin
        span = hi - lo
        aw = width_in
        ah = aw * span[1] / span[0]
        if ah > max_height_in:
            ah, aw = max_height_in, max_height_in * span[0] / span[1]
        left, right, bottom, top = 0.75, 1.25, 0.55, 0.4  # inches around the axes
        w_px = 2 * int(np.ceil((left + aw + right) * DPI / 2))
        h_px = 2 * int(np.ceil((bottom + ah + top) * DPI / 2))
        W, H = w_px / DPI, h_px / DPI
        self.fig = Figure(figsize=(W, H), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)  # Agg, without touching pyplot's backend
        ax = self.fig.add_axes((left / W, bottom / H, aw / W, ah / H))
        cax = self.fig.add_axes(((left + aw + 0.15) / W, bottom / H, 0.18 / W, ah / H))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(title, loc="left", fontsize=11)
        self.stamp = ax.set_title("", loc="right", fontsize=11, family="monospace")
        # points^2 of a disc whose area is the particle's dx^2 (diameter 1.13 dx): neighbours overlap a
        # little, so the fluid looks continuous and a disc's extent still shows its particle's
        size = (2 / np.sqrt(np.pi) * dx * aw * 72.0 / span[0]) ** 2
        self.size = size
        unit, cmap, fallback = FIELDS[field]
        cmap = cmap if cmap in matplotlib.colormaps else fallback
        empty = np.zeros((0, 2))
        self.walls = ax.scatter(empty[:, 0], empty[:, 1], s=size, c=WALL_COLOUR, linewidths=0)
        self.fluid = ax.scatter(
            empty[:, 0],
            empty[:, 1],
            s=size,
            c=np.zeros(0),
            cmap=cmap,
            vmin=clim[0],
            vmax=clim[1],
            linewidths=0,
        )
        bar = self.fig.colorbar(self.fluid, cax=cax, extend=extend)
        bar.set_label(f"{field} [{unit}]" if unit else field)

    def __call__(self, frame: Frame, decimals: int = 3) -> np.ndarray:
        """The frame as an RGB array (height, width, 3) of uint8, its time
        stamp with ``decimals`` digits after the point."""
        self.walls.set_offsets(frame.wall_xy)
        self.fluid.set_offsets(frame.fluid_xy)
        self.walls.set_sizes(np.broadcast_to(self.size * frame.wall_scale**2, len(frame.wall_xy)))
        self.fluid.set_sizes(np.broadcast_to(self.size * frame.fluid_scale**2, len(frame.fluid_xy)))
        self.fluid.set_array(frame.values)
        self.stamp.set_text(f"t = {frame.t:.{decimals}f} s")
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()


def frames(run_dir, field: str = "speed"):
    """RGB arrays of every snapshot of ``run_dir``, in order (a generator)."""
    series, attrs, box, note = load_frames(snapshots(run_dir), field)
    values = np.concatenate([f.values for f in series])
    clim = colour_limits(field, values, float(attrs["rho0"]))
    clipped = int(values.size > 0 and values.min() < clim[0]) + 2 * int(
        values.size > 0 and values.max() > clim[1]
    )
    extend = ("neither", "min", "max", "both")[
        clipped
    ]  # colour-bar arrows where values lie beyond the limits
    paint = Painter(box, float(attrs["dx"]), field, clim, str(attrs.get("name", "")) + note, extend)
    gaps = np.diff([f.t for f in series])
    gaps = gaps[gaps > 0]  # enough digits for consecutive time stamps to differ
    decimals = int(np.clip(np.ceil(-np.log10(gaps.min())), 3, 9)) if gaps.size else 3
    for frame in series:
        yield paint(frame, decimals)


# ------------------------------------------------------------- surfaces
#: colours of the liquid and of the walls in a surface rendering
LIQUID_COLOUR, SOLID_COLOUR = "#2a7fd4", "#c8c8c8"


def camera(box: np.ndarray, up: np.ndarray, position=None, focus=None) -> list:
    """pyvista's camera ``[position, focus, view up]``: by default the
    middle of ``box`` (2, 3) seen from the front left and 35 degrees above,
    from 1.6 times the box's diagonal."""
    centre = box.mean(0) if focus is None else np.asarray(focus, float)
    if position is None:
        axis = int(np.argmax(np.abs(up)))
        side, depth = [a for a in range(3) if a != axis]
        d = np.zeros(3)
        d[side], d[depth], d[axis] = -0.55, -1.0, 0.8
        position = centre + 1.6 * np.linalg.norm(np.ptp(box, axis=0)) * d / np.linalg.norm(d)
    return [tuple(np.asarray(position, float)), tuple(centre), tuple(np.asarray(up, float))]


def surface_frames(run_dir, position=None, focus=None, size=(960, 540)):
    """RGB arrays of each snapshot's free surface (``RUN_DIR/surface``, made
    by :func:`smoothflow.surface.surface` where missing), shaded, with the
    walls of the first snapshot as a translucent surface, from one fixed
    camera (:func:`camera`), time stamped; offscreen through VTK (pyvista),
    no display needed."""
    if not os.environ.get("DISPLAY"):  # headless: VTK's EGL window, without trying X first
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import h5py
    import pyvista as pv

    from . import surface as sf

    run_dir = Path(run_dir)
    files = snapshots(run_dir)
    meshes = [sf.mesh_path(f) for f in files]
    if not all(m.exists() for m in meshes):
        sf.surface(run_dir, echo=lambda *a: None)
    fields, attrs = read_h5(files[0])
    g = np.asarray(attrs.get("gravity", [0.0, -1.0, 0.0]), float)
    up = -g / np.linalg.norm(g) if g.any() else np.array([0.0, 1.0, 0.0])
    box = np.array([fields["x"].min(0), fields["x"].max(0)])
    view = camera(box, up, position, focus)
    walls = fields["x"][fields["kind"] != 0]
    solid = sf.mesh_3d(walls, float(attrs["dx"])) if len(walls) else None
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        for path, mesh_path in zip(files, meshes):
            with h5py.File(path, "r") as f:  # the time only, not the particles again
                t = float(f.attrs["t"])
            plotter.clear()
            plotter.set_background("white")
            liquid = pv.read(mesh_path)
            if liquid.n_points:
                plotter.add_mesh(
                    liquid,
                    color=LIQUID_COLOUR,
                    smooth_shading=True,
                    specular=0.4,
                    specular_power=30,
                )
            if solid is not None and solid.n_points:
                plotter.add_mesh(solid, color=SOLID_COLOUR, opacity=0.2, smooth_shading=True)
            plotter.add_text(f"t = {t:.3f} s", position="upper_left", font_size=12, color="black")
            plotter.camera_position = view
            yield plotter.screenshot(return_img=True)[:, :, :3].copy()
    finally:
        plotter.close()


# ------------------------------------------------------------------ writers
def _tmp(path: Path) -> Path:
    """A hidden temporary name beside ``path`` that keeps its suffix."""
    return path.with_name("." + path.stem + ".tmp" + path.suffix)


def ffmpeg_problem() -> str | None:
    """Why mp4 cannot be written here, or None when it can."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        return str(exc) or type(exc).__name__
    return None


def write_mp4(path: Path, images, fps: int) -> None:
    """H.264 video (libx264, yuv420p) through imageio's ffmpeg plugin."""
    import imageio.v2 as imageio

    tmp = _tmp(path)
    try:
        with imageio.get_writer(
            tmp,
            format="FFMPEG",
            mode="I",
            fps=fps,
            codec="libx264",
            pixelformat="yuv420p",
            macro_block_size=2,
            ffmpeg_log_level="error",
        ) as w:
            for img in images:
                w.append_data(img)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_gif(path: Path, images, fps: int) -> None:
    """Looping GIF through Pillow (each frame with its own 256-colour palette)."""
    from PIL import Image

    pictures = [Image.fromarray(img).convert("P", palette=Image.Palette.ADAPTIVE) for img in images]
    tmp = _tmp(path)
    try:
        pictures[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=pictures[1:],
            duration=max(int(round(1000 / fps)), 20),
            loop=0,
        )
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_pngs(folder: Path, images) -> None:
    """``folder/frame_00000.png``, ...; frames left from a longer earlier
    render are removed, so the folder holds exactly this series."""
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    n = 0
    for n, img in enumerate(images, 1):
        path = folder / f"frame_{n - 1:05d}.png"
        tmp = _tmp(path)
        try:
            Image.fromarray(img).save(tmp, format="PNG")
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
    for old in folder.glob("frame_*.png"):
        m = re.fullmatch(r"frame_(\d+)\.png", old.name)
        if m and int(m.group(1)) >= n:
            old.unlink()


def render(
    run_dir,
    field: str = "speed",
    fmt: str = "mp4",
    fps: int = 10,
    out=None,
    surface: bool = False,
    position=None,
    focus=None,
    size=(960, 540),
) -> Path:
    """Render the snapshot series of ``run_dir``; returns the path written.

    Parameters
    ----------
    run_dir : path
        A run folder written by ``smoothflow run``.
    field : str
        One of :data:`FIELDS`.
    fmt : str
        ``mp4``, ``gif`` or ``png`` (one picture per snapshot in a folder).
        Without ffmpeg an mp4 request writes a GIF instead, and says so.
    fps : int
        Frames per second of a movie.
    out : path, optional
        The file (a folder for ``png``); default :func:`default_output`.
    surface : bool
        Render the free-surface meshes of a 3D run (:func:`surface_frames`)
        instead of coloured particles (``field`` is then not used).
    position, focus : 3 floats, optional
        The camera's position and the point it looks at (default: :func:`camera`).
    size : (int, int)
        Width and height of a surface frame in pixels.
    """
    bad = problems(run_dir, field, fmt, fps, surface)
    if bad:
        raise ValueError("; ".join(bad))
    name = "surface" if surface else field
    path = Path(out) if out is not None else default_output(run_dir, name, fmt)
    if fmt == "mp4" and (why := ffmpeg_problem()):
        path = path.with_suffix(".gif")
        print(
            f"smoothflow: note: ffmpeg is not available ({why}); writing a GIF instead: {path}",
            file=sys.stderr,
        )
        fmt = "gif"
    images = surface_frames(run_dir, position, focus, size) if surface else frames(run_dir, field)
    if fmt == "png":
        write_pngs(path, images)
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    (write_mp4 if fmt == "mp4" else write_gif)(path, images, fps)
    return path
