"""Free surfaces of a run's snapshots (``smoothflow surface``).

3D: each snapshot's fluid particles become a triangle mesh through
splashsurf (``pysplashsurf``; Löschner, Böttcher, Jeske & Bender, "Weighted
Laplacian smoothing for surface reconstruction of particle-based fluids",
VMV 2023): the iso-surface c = :data:`ISO` of the colour field c(x) =
sum_j V_j W(x - x_j, h) on a marching-cubes grid of :data:`CUBE` particle
radii, then weighted Laplacian smoothing of the mesh and its normals. 2D:
the contour lines c = :data:`ISO` of the same colour field (cubic spline
kernel, h = ``SMOOTHING`` dx / 2) on a grid of dx / 4.

Written under ``RUN_DIR/surface``: ``surface_NNNNN.ply`` (Blender, Houdini;
3D) and ``surface_NNNNN.vtp`` (ParaView) per snapshot, and ``surface.pvd``,
the ParaView series with the snapshot times. Needs the graphics extra
(``pip install 'smoothflow[graphics]'``: pysplashsurf and pyvista).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from .output import read_h5
from .particles import FLUID
from .render import snapshots

#: the colour-field level of the surface: 1 inside the fluid, about 1/2 on
#: its surface (splashsurf's default is 0.6)
ISO = 0.6
#: kernel smoothing length and marching-cubes cell, in particle radii dx / 2
#: (splashsurf's recommended 2.0 and 0.5 to 1.0)
SMOOTHING, CUBE = 2.0, 0.75
#: smoothing iterations of the mesh and of its normals (splashsurf's
#: recommendation for SPH data)
SMOOTHING_ITERS = 25


def missing() -> str | None:
    """Why surfaces cannot be made here (the graphics extra is missing), or None."""
    try:
        import pysplashsurf  # noqa: F401
        import pyvista  # noqa: F401
    except ImportError as exc:
        return (
            f"{exc.name} is not installed: surfaces need the graphics extra, "
            "pip install 'smoothflow[graphics]'"
        )
    return None


def mesh_3d(x: np.ndarray, dx: float, rho0: float = 1000.0):
    """The free surface of fluid particles at ``x`` (N, 3) of spacing ``dx``
    as a :class:`pyvista.PolyData` of triangles, with vertex normals."""
    import pysplashsurf
    import pyvista as pv

    # splashsurf reads the buffer as it is: a strided array gives a wrong mesh
    x = np.ascontiguousarray(x, dtype=np.float64)
    mesh, _ = pysplashsurf.reconstruction_pipeline(
        x,
        particle_radius=0.5 * dx,
        rest_density=rho0,
        smoothing_length=SMOOTHING,
        cube_size=CUBE,
        iso_surface_threshold=ISO,
        mesh_cleanup=True,
        mesh_smoothing_weights=True,
        mesh_smoothing_iters=SMOOTHING_ITERS,
        normals_smoothing_iters=SMOOTHING_ITERS // 2,
        compute_normals=True,
        subdomain_grid=True,
    )
    vertices = np.asarray(mesh.mesh.vertices)
    triangles = np.asarray(mesh.mesh.triangles, dtype=np.int64)
    faces = np.column_stack([np.full(len(triangles), 3), triangles]).ravel()
    poly = pv.PolyData(vertices, faces)
    if "normals" in mesh.point_attributes:
        poly.point_data["Normals"] = np.asarray(mesh.point_attributes["normals"])
    return poly


def colour_field(
    x: np.ndarray, points: np.ndarray, dx: float, V=None, h: float | None = None
) -> np.ndarray:
    """c(p) = sum_j V_j W(p - x_j, h), cubic spline, at ``points`` (M, 2)
    from particles at ``x`` (N, 2) with volumes ``V`` (default dx^2) and
    smoothing length ``h`` (default SMOOTHING dx / 2)."""
    from scipy.spatial import cKDTree

    from .kernels import Kernel

    kernel = Kernel("cubic", 2)
    h = 0.5 * SMOOTHING * dx if h is None else h
    pairs = cKDTree(points).sparse_distance_matrix(
        cKDTree(x), kernel.kappa * h, output_type="coo_matrix"
    )
    w, _ = kernel(pairs.data, h)
    V = dx**2 if V is None else np.asarray(V)[pairs.col]
    return np.bincount(pairs.row, weights=w * V, minlength=len(points))


def lines_2d(x: np.ndarray, dx: float):
    """The free-surface contour lines c = ISO of fluid particles at ``x``
    (N, 2) as a :class:`pyvista.PolyData` of polylines (z = 0)."""
    import contourpy
    import pyvista as pv

    pad = 2 * SMOOTHING * dx
    lo, hi = x.min(0) - pad, x.max(0) + pad
    gx, gy = (np.arange(lo[i], hi[i] + 0.25 * dx, 0.25 * dx) for i in range(2))
    X, Y = np.meshgrid(gx, gy)
    c = colour_field(x, np.column_stack([X.ravel(), Y.ravel()]), dx).reshape(X.shape)
    lines = contourpy.contour_generator(X, Y, c).lines(ISO)
    points, cells, n = [], [], 0
    for line in lines:
        points.append(np.column_stack([line, np.zeros(len(line))]))
        cells += [len(line), *range(n, n + len(line))]
        n += len(line)
    if not points:
        return pv.PolyData()
    return pv.PolyData(np.vstack(points), lines=np.array(cells))


def mesh_path(snapshot: Path) -> Path:
    """The ``.vtp`` of a snapshot's surface: ``h5/snap_00007.h5`` ->
    ``surface/surface_00007.vtp`` (the ``.ply`` beside it)."""
    return (
        snapshot.parent.parent
        / "surface"
        / snapshot.name.replace("snap", "surface", 1).replace(".h5", ".vtp")
    )


def surface(run_dir, every: int = 1, echo=print) -> Path:
    """Reconstruct the free surface of every ``every``-th snapshot of
    ``run_dir``; returns the ``.pvd`` series written. Raises
    :class:`ValueError` when the run has no snapshots or ``every`` < 1, and
    :class:`ImportError` without the graphics extra."""
    from pyevtk.vtk import VtkGroup

    run_dir = Path(run_dir)
    if every < 1:
        raise ValueError(f"--every {every}: must be at least 1")
    files = snapshots(run_dir)
    if not files:
        raise ValueError(f"run folder {run_dir}: no snapshots (expected h5/snap_00000.h5, ...)")
    if why := missing():
        raise ImportError(why)
    folder = run_dir / "surface"
    folder.mkdir(exist_ok=True)
    tmp = folder / ".surface.tmp"
    group = VtkGroup(str(tmp))  # paths relative to the folder of the .pvd
    seconds = []
    for path in files[::every]:
        fields, attrs = read_h5(path)
        x = fields["x"][fields["kind"] == FLUID]
        dx, dim = float(attrs["dx"]), int(attrs["dim"])
        start = time.perf_counter()
        mesh = mesh_3d(x, dx, float(attrs["rho0"])) if dim == 3 else lines_2d(x, dx)
        seconds.append(time.perf_counter() - start)
        vtp = mesh_path(path)
        for out in (vtp, vtp.with_suffix(".ply")) if dim == 3 else (vtp,):
            part = out.with_name("." + out.stem + ".tmp" + out.suffix)
            mesh.save(part)
            os.replace(part, out)
        group.addFile(filepath=str(vtp), sim_time=float(attrs["t"]))
    group.save()
    series = folder / "surface.pvd"
    os.replace(tmp.with_suffix(".tmp.pvd"), series)
    echo(
        f"{len(seconds)} surfaces from {len(x)} fluid particles in the last frame, "
        f"{np.mean(seconds):.2f} s per frame; series: {series}"
    )
    return series
