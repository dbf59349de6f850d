"""CLI end to end, and the output files read back by their real readers."""
import csv
import subprocess
import sys

import numpy as np
import pytest

from rankine.cli import main
from rankine.io.bgeo import read_bgeo, write_bgeo

REQUIRED = ["step", "time", "dt", "n_fluid", "kinetic_energy", "potential_energy", "density_error_avg",
            "density_error_max", "pressure_iterations", "divergence_iterations", "step_ms"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "dam"
    rc = main(["run", "dam_break", "-o", str(out), "--until", "0.1", "--quiet",
               "--set", "Configuration.particleRadius=0.04", "--set", "Configuration.dataExportFPS=50",
               "--set", "Configuration.enablePartioExport=true", "--set", "Configuration.enablePLYExport=true"])
    assert rc == 0
    return out


def test_run_writes_documented_outputs(run_dir):
    for name in ("scene.json", "stats.csv", "boundary.vtu", "boundary_particles.vtu", "preview.png"):
        assert (run_dir / name).stat().st_size > 0, name
    rows = list(csv.DictReader(open(run_dir / "stats.csv")))
    assert set(REQUIRED) <= set(rows[0])
    assert [int(r["step"]) for r in rows] == list(range(1, len(rows) + 1))
    assert float(rows[-1]["time"]) >= 0.1 - 1e-9
    frames = sorted((run_dir / "frames").glob("particles_*.vtu"))
    assert len(frames) == 6                    # t = 0, 0.02, ..., 0.1 at 50 fps
    assert len(list((run_dir / "frames").glob("*.bgeo"))) == 6 and len(list((run_dir / "frames").glob("*.ply"))) == 6


def test_vtu_reads_back_with_meshio_and_vtk(run_dir):
    import meshio
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    f = run_dir / "frames" / "particles_00003.vtu"
    m = meshio.read(f)
    for name in ("velocity", "density", "pressure", "id"):
        assert name in m.point_data
    assert m.point_data["velocity"].shape == (len(m.points), 3)
    r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(str(f)); r.Update()
    g = r.GetOutput()
    assert g.GetNumberOfPoints() == len(m.points)
    np.testing.assert_allclose(vtk_to_numpy(g.GetPointData().GetArray("density")), m.point_data["density"])
    first = meshio.read(run_dir / "frames" / "particles_00000.vtu")
    assert np.allclose(first.point_data["velocity"], 0)     # frame 0 is the initial state


def test_bgeo_and_ply_layouts(run_dir, tmp_path):
    pts, attrs = read_bgeo(run_dir / "frames" / "particles_00002.bgeo")
    import meshio
    m = meshio.read(run_dir / "frames" / "particles_00002.vtu")
    np.testing.assert_allclose(pts, m.points, atol=1e-6)
    np.testing.assert_allclose(attrs["velocity"], m.point_data["velocity"], atol=1e-6)
    raw = (run_dir / "frames" / "particles_00002.bgeo").read_bytes()
    assert raw[:5] == b"BgeoV" and raw[-2:] == b"\x00\xff"
    ply = meshio.read(run_dir / "frames" / "particles_00002.ply")
    np.testing.assert_allclose(ply.points, m.points, atol=1e-6)
    assert "vx" in ply.point_data and "density" in ply.point_data
    # hand-made file with integer and vector attributes round-trips
    x = np.random.default_rng(0).random((5, 3)).astype(np.float32)
    write_bgeo(tmp_path / "t.bgeo", x, {"id": np.arange(5), "v": x * 2})
    p2, a2 = read_bgeo(tmp_path / "t.bgeo")
    np.testing.assert_array_equal(a2["id"], np.arange(5)); np.testing.assert_allclose(a2["v"], x * 2)


def test_scenes_lists_builtins(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name in ("dam_break", "hydrostatic_tank", "martin_moyce"):
        assert name in out


@pytest.mark.parametrize("argv, msg", [
    (["run", "no_such_scene", "-o", "x"], "not a built-in scene"),
    (["run", "dam_break", "-o", "x", "--set", "Configuration.particleRadius"], "expected KEY=VALUE"),
    (["run", "dam_break", "-o", "x", "--set", "Configuration.particleRadius=-2"], "particleRadius"),
    (["run", "dam_break", "-o", "x", "--steps", "abc"], "invalid int value"),
    (["run", "dam_break", "-o", "x", "--arch", "tpu"], "invalid choice"),
])
def test_bad_input_exits_2_with_one_clear_line(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err


def test_existing_output_of_other_scene_needs_force(run_dir, capsys):
    rc = main(["run", "hydrostatic_tank", "-o", str(run_dir), "--steps", "1", "--quiet"])
    assert rc == 2 and "--force" in capsys.readouterr().err


def test_cuda_without_gpu_fails_clearly():
    r = subprocess.run([sys.executable, "-m", "rankine.cli", "run", "dam_break", "-o", "/tmp/rk_cuda", "--steps", "1",
                        "--arch", "cuda", "--set", "Configuration.particleRadius=0.05"],
                       capture_output=True, text=True, timeout=120)
    try:
        has_gpu = subprocess.run(["nvidia-smi"], capture_output=True).returncode == 0
    except FileNotFoundError:
        has_gpu = False
    if has_gpu:
        pytest.skip("a GPU is present")
    assert r.returncode == 2 and "no usable CUDA GPU" in r.stderr and "Traceback" not in r.stderr


def test_a_command_that_needs_an_extra_names_it(tmp_path, capsys, monkeypatch):
    """A plain install has no pyvista, pysplashsurf or dask: render, surface and sweep say which extra
    brings them (exit 2), and `rankine run` needs none of them."""
    import sys

    from rankine.cli import main

    out = tmp_path / "run"
    assert main(["run", "dam_break", "-o", str(out), "--steps", "2", "--quiet",
                 "--set", "Configuration.particleRadius=0.04", "--set", "Configuration.dataExportFPS=1000"]) == 0
    assert (out / "preview.png").exists()                  # the preview is matplotlib's, in the core
    capsys.readouterr()
    for module, argv, extra in (("pyvista", ["render", str(out), "--frames", "0", "--no-movie"], "render"),
                                ("pysplashsurf", ["surface", str(out), "--frames", "0"], "surface")):
        monkeypatch.setitem(sys.modules, module, None)     # as if not installed
        assert main(argv + ["--quiet"]) == 2
        err = capsys.readouterr().err
        assert f"pip install 'rankine[{extra}]'" in err and "Traceback" not in err, err
