"""Surfaces, pictures, movies, comparisons and sweeps of real (tiny) runs."""
import csv
import json
import math

import numpy as np
import pytest
import trimesh
from PIL import Image

import rankine
from rankine.cli import main
from rankine.post.render import default_camera, render_run
from rankine.post.rundir import RunDir, differences
from rankine.post.surface import reconstruct

TINY = {"Configuration.particleRadius": 0.04, "Configuration.dataExportFPS": 40.0}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two 0.2 s dam breaks that differ in one key (the turbulence model)."""
    root = tmp_path_factory.mktemp("post")
    a, b = root / "none", root / "rankine"
    rankine.run_to_directory(rankine.load_scene("dam_break", TINY), a, until=0.2, preview=False)
    rankine.run_to_directory(rankine.load_scene("dam_break", {**TINY, "Materials.0.vorticityMethod": "rankine"}),
                             b, until=0.2, preview=False)
    return a, b


def project(cam, points, w, h):
    """Pixel (column, row) of world points for a pinhole camera (VTK's view angle is vertical)."""
    f = cam.focal - cam.position
    f /= np.linalg.norm(f)
    right = np.cross(f, cam.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    rel = points - cam.position
    z = rel @ f
    scale = (h / 2) / math.tan(math.radians(cam.view_angle) / 2)
    col = w / 2 + scale * (rel @ right) / z
    row = h / 2 - scale * (rel @ up) / z
    return np.stack([col, row], 1)


def viridis_like(pixels, tol=40.0):
    """Whether each RGB pixel is near a colour of the viridis map (the fluid's colours)."""
    import matplotlib

    lut = (np.asarray(matplotlib.colormaps["viridis"](np.linspace(0, 1, 256)))[:, :3] * 255)
    shaded = np.concatenate([lut * s for s in (0.5, 0.65, 0.8, 1.0)])     # sphere shading darkens
    d = np.linalg.norm(pixels[:, None, :].astype(float) - shaded[None], axis=2).min(axis=1)
    grey = np.ptp(pixels.astype(float), axis=1) < 12                       # walls, background, text
    return (d < tol) & ~grey


def test_render_pictures_and_movie(runs, tmp_path):
    a, _ = runs
    w, h = 480, 320
    pngs, mp4 = render_run(a, size=(w, h), outdir=tmp_path)
    run = RunDir(a)
    assert len(pngs) == len(run.frames) >= 8
    img = np.asarray(Image.open(pngs[-1]).convert("RGB"))
    assert img.shape == (h, w, 3)
    assert img.std() > 20                                                 # not blank
    # fluid colours where the particles project, not where the empty half of the tank does
    x, _ = run.read_points(run.frames[-1])
    lo, hi = run.bounds()
    cam = default_camera(lo, hi, run.gravity, "iso", w / h)
    px = project(cam, x, w, h).round().astype(int)
    inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0.1 * h) & (px[:, 1] < 0.85 * h)
    hits = viridis_like(img[px[inside, 1], px[inside, 0]])
    assert inside.mean() > 0.9 and hits.mean() > 0.9, hits.mean()
    empty = np.array([[hi[0] - 0.05, lo[1] + 0.9 * (hi[1] - lo[1]), 0.5 * (lo[2] + hi[2])]])   # top right: air
    e = project(cam, empty, w, h).round().astype(int)[0]
    assert not viridis_like(img[e[1], e[0]][None])[0]
    import imageio_ffmpeg
    nframes, _ = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert nframes == len(pngs)
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    assert tuple(meta["size"]) == (w, h)


def test_render_surface_and_colour_choices_through_the_cli(runs, tmp_path, capsys):
    _, b = runs
    assert main(["render", str(b), "--surface", "--color", "vorticity", "--frames", "8", "--size", "320x240",
                 "-o", str(tmp_path / "s"), "--no-movie", "--quiet"]) == 0
    img = np.asarray(Image.open(tmp_path / "s" / "frame_00008.png").convert("RGB"))
    assert img.shape == (240, 320, 3) and viridis_like(img.reshape(-1, 3)).mean() > 0.02
    assert (b / "surface" / "surface_00008.ply").exists()               # made on the way
    assert main(["render", str(b), "--color", "density", "--camera", "top", "--frames", "0:3", "--size", "320x240",
                 "-o", str(tmp_path / "d"), "--quiet"]) == 0
    assert len(list((tmp_path / "d").glob("frame_*.png"))) == 3 and (tmp_path / "d" / "movie.mp4").exists()
    capsys.readouterr()
    for bad, msg in ((["--color", "vorticity"], "no 'vorticity' array"), (["--size", "301x200"], "must be even"),
                     (["--camera", "1,2"], "--camera '1,2'"), (["--color", "pressure"], "invalid choice: 'pressure'")):
        assert main(["render", str(runs[0]), "--quiet", *bad]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, err
    # compare checks its colour before it reads any run (it exited 3, an internal error, before)
    assert main(["compare", str(runs[0]), str(runs[1]), "-o", str(tmp_path / "c"), "--color", "pressure"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'pressure'" in err and "Traceback" not in err, err
    assert main(["render", str(tmp_path / "nothing")]) == 2
    assert "not a rankine run directory" in capsys.readouterr().err


def sphere_of_particles(r, radius):
    g = np.arange(-radius, radius + 1e-9, 2 * r)
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return x[np.linalg.norm(x, axis=1) <= radius]


def test_surface_of_a_sphere_of_particles_is_closed_with_its_volume():
    r, radius = 0.01, 0.2
    x = sphere_of_particles(r, radius) + [0.3, 0.5, 0.1]
    v, f, data = reconstruct(x, r, {"velocity": np.tile([0.5, -1.0, 0.25], (len(x), 1))})
    mesh = trimesh.Trimesh(v, f, process=True)
    assert mesh.is_watertight
    exact = 4 / 3 * math.pi * radius ** 3
    assert abs(mesh.volume / exact - 1) < 0.03, mesh.volume / exact
    assert np.allclose(mesh.center_mass, [0.3, 0.5, 0.1], atol=0.2 * r)
    d = np.linalg.norm(v - [0.3, 0.5, 0.1], axis=1)
    assert np.abs(d - radius).max() < 1.5 * r                              # on the sphere
    assert np.allclose(data["velocity"], [0.5, -1.0, 0.25], rtol=0.02, atol=0.02)   # interpolated


@pytest.mark.parametrize("fmt", ["ply", "obj", "vtk", "vtu"])
def test_surface_command_writes_each_format(runs, fmt):
    import meshio

    a, _ = runs
    assert main(["surface", str(a), "--format", fmt, "--frames", "4", "--quiet"]) == 0
    m = meshio.read(a / "surface" / f"surface_00004.{fmt}")
    tris = next(c.data for c in m.cells if c.type == "triangle")
    assert len(m.points) > 100 and len(tris) > 100
    if fmt == "ply":
        assert {"vx", "vy", "vz", "speed", "nx", "density"} <= set(m.point_data)
    if fmt in ("vtk", "vtu"):
        assert m.point_data["velocity"].shape == (len(m.points), 3)
    # a time index for ParaView in every format: a .pvd for VTK XML, its JSON file series for the rest
    frame_time = next(f.time for f in RunDir(a).frames if f.index == 4)
    if fmt == "vtu":
        from rankine.io.vtk import read_pvd
        entries = read_pvd(a / "surface" / "surface.pvd")
    else:
        series = json.loads((a / "surface" / f"surface.{fmt}.series").read_text())
        assert series["file-series-version"] == "1.0"
        entries = [(e["time"], e["name"]) for e in series["files"]]
    assert entries == [(pytest.approx(frame_time, abs=1e-9), f"surface_00004.{fmt}")]


def test_frames_have_a_paraview_time_index(runs):
    a, _ = runs
    run = RunDir(a)
    times = [f.time for f in run.frames]
    assert times[0] == 0.0 and all(np.diff(times) > 0)
    assert all(abs(f.time - f.index / 40.0) < 0.006 for f in run.frames)    # at the first step after k/fps


def test_compare_two_runs_writes_grid_curves_and_labels(runs, tmp_path):
    a, b = runs
    assert main(["compare", str(a), str(b), "-o", str(tmp_path), "--columns", "3"]) == 0
    grid = Image.open(tmp_path / "grid.png")
    assert grid.size[0] > grid.size[1] > 300 and np.asarray(grid.convert("L")).std() > 10
    assert (tmp_path / "curves.png").stat().st_size > 20_000
    assert not (tmp_path / "sensors.png").exists()                  # no PressureSensors in these runs
    rows = list(csv.DictReader(open(tmp_path / "summary.csv")))
    assert [r["label"] for r in rows] == ["vorticityMethod=none", "vorticityMethod=rankine"]
    assert rows[0]["enstrophy"] == "nan" and float(rows[1]["enstrophy"]) > 0


def test_labels_name_only_what_differs_and_skip_unused_model_blocks(tmp_path):
    import json

    scenes = {"rk02": ("rankine", {"Wang et al. 2020": {"beta": 0.2}}), "rk04": ("rankine",
                                                                                 {"Wang et al. 2020": {"beta": 0.4}}),
              "mp02": ("micropolar", {"Bender et al. 2017": {"vorticity": 0.2}}),
              "mp04": ("micropolar", {"Bender et al. 2017": {"vorticity": 0.4}})}
    dirs = []
    for name, (method, block) in scenes.items():
        d = tmp_path / name
        d.mkdir()
        scene = rankine.load_scene("dam_break", {"Materials.0.vorticityMethod": method,
                                                 **{f"Materials.0.{b}.{k}": v for b, kv in block.items() for k,
                                                    v in kv.items()}})
        (d / "scene.json").write_text(json.dumps(scene.scene.model_dump(mode="json", by_alias=True)))
        dirs.append(RunDir(d))
    assert differences(dirs) == ["beta=0.2, vorticityMethod=rankine", "beta=0.4, vorticityMethod=rankine",
                                 "vorticity=0.2, vorticityMethod=micropolar", "vorticity=0.4, "
                                                                              "vorticityMethod=micropolar"]


@pytest.mark.slow
def test_sweep_on_a_local_dask_cluster(tmp_path, capsys):
    rc = main(["sweep", "dam_break", "--vary", "Materials.0.viscosity=0.01,0.02", "--vary",
               "Configuration.speedLimit=0,0.05",
               "-o", str(tmp_path), "--set", "Configuration.particleRadius=0.05", "--until", "0.1", "--workers", "2"])
    err = capsys.readouterr().err
    assert rc == 1                                           # two of the four variants fail, and say so
    runs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert runs == ["viscosity=0.01_speedLimit=0", "viscosity=0.01_speedLimit=0.05",
                    "viscosity=0.02_speedLimit=0", "viscosity=0.02_speedLimit=0.05"]
    table = {r["run"].split("/")[-1]: r for r in csv.DictReader(open(tmp_path / "sweep.csv"))}
    for name, r in table.items():
        assert r["status"] == ("failed" if name.endswith("0.05") else "ok"), r
        if r["status"] == "failed":
            assert r["exit_code"] == "1" and "above the limit 0.05 m/s" in r["message"]
    assert err.count("FAILED (exit 1)") == 2 and err.count(": finished in") == 2
    labels = [r["label"] for r in csv.DictReader(open(tmp_path / "compare" / "summary.csv"))]
    assert labels == ["viscosity=0.01", "viscosity=0.02"]
    assert (tmp_path / "compare" / "grid.png").exists() and (tmp_path / "compare" / "curves.png").exists()
    for r in ("viscosity=0.01_speedLimit=0", "viscosity=0.02_speedLimit=0"):
        assert float(list(csv.DictReader(open(tmp_path / "runs" / r / "stats.csv")))[-1]["time"]) >= 0.1 - 1e-9
    assert "sweep: 100%" in err and "4/4" in err                # the progress bar counted every run

    # --quiet: no bar and no per-run lines; a failed run is still reported
    rc = main(["sweep", "dam_break", "--vary", "Configuration.speedLimit=0,0.05", "-o", str(tmp_path / "quiet"),
               "--set", "Configuration.particleRadius=0.05", "--until", "0.05", "--workers", "2", "--quiet",
               "--no-compare"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.count("FAILED (exit 1)") == 1 and ": finished in" not in err and "sweep:" not in err, err


def test_sweep_refuses_a_bad_key_before_running(tmp_path, capsys):
    assert main(["sweep", "dam_break", "--vary", "Configuration.particleRadius=abc,0.05", "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "Configuration.particleRadius" in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()
    assert main(["sweep", "dam_break", "--vary", "nothing", "-o", str(tmp_path)]) == 2
