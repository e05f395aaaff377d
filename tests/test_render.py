"""``smoothflow render``: frames, movie and picture formats, the SPH vorticity."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import imageio.v2 as imageio
import numpy as np
import pytest
from PIL import Image

from smoothflow import render
from smoothflow.cli import main
from smoothflow.kernels import Kernel
from smoothflow.output import read_h5


def _run(out, case, *sets):
    args = ["run", case, "--quiet", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    return out


@pytest.fixture(scope="module")
def run2d(tmp_path_factory):
    return _run(
        tmp_path_factory.mktemp("run2d"),
        "dam_break",
        "resolution=8",
        "end_time=0.1",
        "output_interval=0.02",
    )


@pytest.fixture(scope="module")
def first_frame(run2d):
    """Size (height, width) of the frames of run2d."""
    return next(render.frames(run2d, "speed")).shape[:2]


def test_gif_has_one_frame_per_snapshot(run2d, first_frame, capsys):
    n = len(render.snapshots(run2d))
    assert n == 6  # t = 0, 0.02, ..., 0.1
    assert main(["render", str(run2d), "--format", "gif", "--field", "pressure"]) == 0
    path = run2d / "render" / "pressure.gif"
    assert str(path) in capsys.readouterr().out
    with Image.open(path) as gif:
        assert gif.n_frames == n
        assert gif.size == (first_frame[1], first_frame[0])
    assert first_frame[0] % 2 == 0 and first_frame[1] % 2 == 0


def test_png_one_picture_per_snapshot(run2d, first_frame, tmp_path):
    out = tmp_path / "pictures"
    out.mkdir()
    (out / "frame_00099.png").write_bytes(b"stale")  # left from a longer render: must go
    assert (
        main(["render", str(run2d), "--format", "png", "--field", "density", "--out", str(out)])
        == 0
    )
    files = sorted(p.name for p in out.iterdir())
    assert files == [f"frame_{k:05d}.png" for k in range(len(render.snapshots(run2d)))]
    with Image.open(out / "frame_00003.png") as im:
        assert im.size == (first_frame[1], first_frame[0])
        # fluid and wall discs are drawn: far from a blank picture
        assert np.asarray(im.convert("L")).std() > 20


def test_mp4_reads_back_with_every_frame(run2d, first_frame):
    assert main(["render", str(run2d), "--field", "vorticity", "--fps", "5"]) == 0
    path = run2d / "render" / "vorticity.mp4"
    assert path.stat().st_size > 1000
    reader = imageio.get_reader(path)
    try:
        images = [img for img in reader]
        assert reader.get_meta_data()["fps"] == pytest.approx(5)
    finally:
        reader.close()
    assert len(images) == len(render.snapshots(run2d))
    assert images[0].shape[:2] == first_frame
    assert not list(path.parent.glob(".*tmp*"))  # no temporary left behind


def test_frames_fixed_limits_cover_every_particle(run2d):
    series, attrs, box, note = render.load_frames(render.snapshots(run2d), "speed")
    assert note == ""
    for frame in series:
        for xy in (frame.fluid_xy, frame.wall_xy):
            assert np.all(xy >= box[0] - 1e-6) and np.all(xy <= box[1] + 1e-6)
    values = np.concatenate([f.values for f in series])
    lo, hi = render.colour_limits("speed", values, 1000.0)
    assert lo == 0.0 and 0 < hi <= values.max()
    lo, hi = render.colour_limits("density", values + 1000.0, 1000.0)
    assert lo + hi == pytest.approx(2000.0)  # centred on rho0


@pytest.mark.parametrize("dim", [2, 3])
def test_vorticity_of_rigid_rotation_is_twice_omega(dim):
    """On a regular lattice the interior sum reproduces the curl of a linear
    field up to the lattice-sum error of the kernel's second moment, under
    0.1% for the quintic kernel at h = dx (the cases' setting); 1% catches
    a wrong sign, a missing volume factor or a missing neighbour shell
    (each off by 10% or more). Particles within one support of the edge
    lack neighbours and are left out."""
    n, dx, omega = 20 if dim == 2 else 12, 0.05, 1.5
    axes = np.meshgrid(*[np.arange(n) * dx] * dim, indexing="ij")
    x = np.stack([a.ravel() for a in axes], 1)
    x -= x.mean(0)
    v = np.zeros_like(x)
    v[:, 0], v[:, 1] = -omega * x[:, 1], omega * x[:, 0]  # Omega e_z x r
    m, rho = np.full(len(x), 1000.0 * dx**dim), np.full(len(x), 1000.0)
    h = dx
    w = render.vorticity(x, v, m, rho, h, "quintic")
    inner = np.all(np.abs(x) < x.max() - Kernel("quintic", dim).kappa * h + 1e-9, axis=1)
    assert inner.sum() >= 64
    np.testing.assert_allclose(w[inner], 2 * omega, rtol=0.01)
    # a uniform translation has no vorticity anywhere, edges included
    still = render.vorticity(x, v * 0 + [0.3] * dim, m, rho, h, "quintic")
    assert np.abs(still).max() < 1e-9


def test_vorticity_in_chunks_matches_one_pass():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (400, 2))
    v = rng.normal(size=(400, 2))
    m, rho = np.full(400, 2.5), rng.uniform(990, 1010, 400)
    whole = render.vorticity(x, v, m, rho, 0.08, "wendland_c2")
    np.testing.assert_allclose(
        render.vorticity(x, v, m, rho, 0.08, "wendland_c2", chunk=97), whole, atol=1e-12
    )
    assert np.abs(whole).max() > 0


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--field", "colour"],
            "--field 'colour' is not known; allowed: speed, pressure, density, vorticity, temperature",
        ),
        (["--format", "avi"], "--format 'avi' is not known; allowed: mp4, gif, png"),
        (["--fps", "0"], "--fps 0: must be at least 1"),
    ],
)
def test_bad_request_exits_2_before_rendering(run2d, tmp_path, capsys, argv, message):
    out = tmp_path / "never.gif"
    assert main(["render", str(run2d), "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert not out.exists()


def test_bad_run_folder_exits_2(tmp_path, capsys):
    assert main(["render", str(tmp_path / "missing")]) == 2
    assert "no such folder" in capsys.readouterr().err
    assert main(["render", str(tmp_path)]) == 2
    assert "no snapshots" in capsys.readouterr().err


def test_mp4_falls_back_to_gif_without_ffmpeg(run2d, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(render, "ffmpeg_problem", lambda: "no ffmpeg here")
    path = render.render(run2d, "speed", "mp4", 10, tmp_path / "movie.mp4")
    assert path == tmp_path / "movie.gif"
    assert "writing a GIF instead" in capsys.readouterr().err
    with Image.open(path) as gif:
        assert gif.n_frames == len(render.snapshots(run2d))


def test_3d_run_renders_a_slice(tmp_path):
    run = _run(
        tmp_path / "run3d", "dam_break_3d", "resolution=5", "end_time=0.01", "output_interval=0.005"
    )
    series, attrs, box, note = render.load_frames(render.snapshots(run), "vorticity")
    assert "viewed along z" in note
    fields, _ = read_h5(render.snapshots(run)[0])
    n_fluid = int((fields["kind"] == 0).sum())
    assert 0 < len(series[0].fluid_xy) < n_fluid / 2  # one layer of the fluid, not all of it
    assert main(["render", str(run), "--format", "gif"]) == 0
    with Image.open(run / "render" / "speed.gif") as gif:
        assert gif.n_frames == len(render.snapshots(run)) == 3


# ------------------------------------------------ surfaces (graphics extra)
#: half an open-topped tank of water, z up: the fluid x < 0.5 of x < 1
POOL = """
name = "pool"
dim = 3
dx = 0.05
up = "z"
[domain]
lo = [-0.15, -0.15, -0.15]
hi = [1.15, 0.65, 0.8]
[run]
end_time = 0.002
output_interval = 0.001
[[fluid]]
box = { lo = [0.0, 0.0, 0.0], hi = [0.5, 0.5, 0.3] }
[[wall]]
box = { lo = [-0.15, -0.15, -0.15], hi = [1.15, 0.65, 0.0] }
[[wall]]
box = { lo = [-0.15, -0.15, 0.0], hi = [0.0, 0.65, 0.6] }
[[wall]]
box = { lo = [1.0, -0.15, 0.0], hi = [1.15, 0.65, 0.6] }
[[wall]]
box = { lo = [0.0, -0.15, 0.0], hi = [1.0, 0.0, 0.6] }
[[wall]]
box = { lo = [0.0, 0.5, 0.0], hi = [1.0, 0.65, 0.6] }
"""


@pytest.fixture(scope="module")
def pool(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pool")
    (folder / "pool.toml").write_text(POOL)
    assert main(["run", str(folder / "pool.toml"), "--quiet", "--out", str(folder / "run")]) == 0
    return folder / "run"


def test_surface_meshes_enclose_the_fluid(pool, capsys):
    """One .ply and .vtp per snapshot and a .pvd series with their times; the
    mesh bounds the water block 0.5 x 0.5 x 0.3 m to within a particle
    spacing (the colour-field level 0.6 lies about dx / 2 beyond the outer
    particles' centres, which are dx / 2 inside the block)."""
    import pyvista as pv

    assert main(["surface", str(pool)]) == 0
    assert "3 surfaces from 600 fluid particles" in capsys.readouterr().out
    folder = pool / "surface"
    entries = ET.parse(folder / "surface.pvd").getroot().findall(".//DataSet")
    assert [float(e.get("timestep")) for e in entries] == pytest.approx([0.0, 0.001, 0.002])
    for e in entries:
        assert (folder / e.get("file")).exists()
        assert (folder / e.get("file")).with_suffix(".ply").exists()
    mesh = pv.read(folder / "surface_00000.ply")
    assert mesh.n_cells > 100 and mesh.is_all_triangles
    lo, hi = np.array(mesh.bounds).reshape(3, 2).T
    assert np.abs(lo - [0.0, 0.0, 0.0]).max() < 0.05 and np.abs(hi - [0.5, 0.5, 0.3]).max() < 0.05


def test_render_surface_shows_the_liquid_where_the_particles_are(pool, tmp_path):
    """Seen from the front (along +y), the water fills the left half of the
    tank: the liquid-coloured pixels (blue above red by 40) make up more than
    2 % of a frame and sit left of the tank's middle; the frame is not blank."""
    out = tmp_path / "frames"
    argv = ["render", str(pool), "--surface", "--format", "png", "--out", str(out)]
    assert main([*argv, "--camera=0.5,-3,0.3", "--focus=0.5,0.25,0.3", "--size=320,200"]) == 0
    frames = sorted(out.glob("frame_*.png"))
    assert len(frames) == 3
    img = np.asarray(Image.open(frames[-1]).convert("RGB")).astype(int)
    assert img.shape == (200, 320, 3) and img.std() > 10
    liquid = img[:, :, 2] > img[:, :, 0] + 40
    assert liquid.mean() > 0.02
    assert np.nonzero(liquid)[1].mean() < 160  # the tank's middle x = 0.5 is the frame's


def test_render_surface_of_a_2d_run_says_what_to_do(run2d, capsys):
    assert main(["render", str(run2d), "--surface"]) == 2
    assert "smoothflow surface RUN_DIR" in capsys.readouterr().err


def test_surface_of_a_2d_run_writes_its_free_surface_lines(run2d):
    """2D: contour lines of the colour field, closed around the column, all
    inside the tank, and one .vtp per snapshot."""
    import pyvista as pv

    assert main(["surface", str(run2d), "--every", "2"]) == 0
    files = sorted((run2d / "surface").glob("surface_*.vtp"))
    assert len(files) == 3  # snapshots 0, 2, 4 of 6
    lines = pv.read(files[0])
    assert lines.n_lines >= 1
    fields, _ = read_h5(run2d / "h5" / "snap_00000.h5")
    fluid = fields["x"][fields["kind"] == 0]
    pts = lines.points[:, :2]
    # the contour of the column lies within 1.5 dx of its outer particles
    assert np.all(pts.min(0) > fluid.min(0) - 0.15) and np.all(pts.max(0) < fluid.max(0) + 0.15)
