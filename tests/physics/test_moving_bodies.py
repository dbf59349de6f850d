"""A paddle spinning in a closed tank of fluid: the fluid spins up in the paddle's direction, its
angular momentum grows with the sign of the rotation, and no fluid ends up inside the paddle."""
import numpy as np
import pytest

import rankine
from rankine.geometry.sampling import inside_mesh


def paddle_tank(omega):
    return {"Configuration": {"particleRadius": 0.025, "timeStepSize": 0.004, "cflMethod": 1,
                              "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 0},
            "Materials": [{"id": "Fluid", "viscosity": 0.01}],
            "FluidBlocks": [{"start": [-0.4, 0.0, -0.4], "end": [0.4, 0.3, 0.4]}],
            "RigidBodies": [
                {"shape": "box", "scale": [0.8, 0.5, 0.8], "translation": [0, 0.25, 0], "isWall": True},
                {"shape": "box", "scale": [0.5, 0.2, 0.06], "translation": [0, 0.15, 0],
                 "animation": {"phases": [{"angularVelocity": omega, "axis": [0, 1, 0]}]}}]}


@pytest.mark.parametrize("omega", [3.0, -3.0])
def test_spinning_paddle_spins_the_fluid_up(omega):
    sim = rankine.build(paddle_tank(omega))
    L = {}
    while sim.t < 0.6:
        st = sim.step()
        for mark in (0.2, 0.4, 0.6):
            if mark not in L and sim.t >= mark - 1e-9:
                L[mark] = st["angular_momentum_y"]
    s = np.sign(omega)
    assert s * L[0.2] > 0 and s * L[0.4] > s * L[0.2] and s * L[0.6] > s * L[0.4]
    # the x and z components stay small next to the driven one
    assert abs(st["angular_momentum_x"]) < 0.1 * abs(L[0.6]) and abs(st["angular_momentum_z"]) < 0.1 * abs(L[0.6])
    # the fluid near the paddle tip moves with it: mean azimuthal velocity has the paddle's sign
    x, v = sim.positions(), sim.velocities()
    rad = np.hypot(x[:, 0], x[:, 2])
    ring = (rad > 0.15) & (rad < 0.3) & (x[:, 1] > 0.05) & (x[:, 1] < 0.25)
    e_phi = np.stack([-x[:, 2], np.zeros(len(x)), x[:, 0]], axis=1) / np.maximum(rad, 1e-9)[:, None]
    v_phi = -(v * e_phi).sum(axis=1)      # e_phi above is clockwise about +y; flip to right-handed
    assert s * v_phi[ring].mean() > 0.05
    v_mesh, f_mesh = sim.bodies.posed_meshes(sim.t)[1]
    assert inside_mesh(x, v_mesh, f_mesh).min() > 0


def _bodies_csv(path):
    import csv
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return rows


def test_bodies_csv_holds_every_body_s_pose_and_velocity_per_frame_and_survives_a_resume(tmp_path):
    from rankine.api import resume, run_to_directory
    scene = paddle_tank(3.0)
    scene["Configuration"].update(dataExportFPS=50, checkpointInterval=0.05)
    scene["RigidBodies"][1]["translation"] = [0.05, 0.15, 0.0]       # the reference point off the spin axis
    scene["RigidBodies"][1]["animation"]["center"] = [0.0, 0.15, 0.0]
    run_to_directory(scene, tmp_path / "a", until=0.1, preview=False)
    rows = _bodies_csv(tmp_path / "a" / "bodies.csv")
    assert list(rows[0]) == ["time", "body", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy",
                             "wz"]
    frames = sorted({r["time"] for r in rows})
    assert len(frames) == 6 and len(rows) == 2 * len(frames)         # frames 0 .. 5 at 50 fps, both bodies
    for r in rows:
        t = float(r["time"])
        x, q = np.array([float(r[k]) for k in "xyz"]), np.array([float(r[k]) for k in ("qw", "qx", "qy", "qz")])
        v, w = np.array([float(r[k]) for k in ("vx", "vy", "vz")]), np.array([float(r[k]) for k in ("wx", "wy", "wz")])
        if r["body"] == "0":                                         # the tank: static, as placed
            np.testing.assert_allclose(x, [0, 0.25, 0], atol=1e-9)
            np.testing.assert_allclose(q, [1, 0, 0, 0], atol=1e-9)
            assert not v.any() and not w.any()
            continue
        phi = 3.0 * t                                                # about +y through (0, 0.15, 0)
        np.testing.assert_allclose(q, [np.cos(phi / 2), 0, np.sin(phi / 2), 0], atol=1e-6)
        np.testing.assert_allclose(x, [0.05 * np.cos(phi), 0.15, -0.05 * np.sin(phi)], atol=1e-6)
        np.testing.assert_allclose(w, [0, 3.0, 0], atol=1e-9)
        np.testing.assert_allclose(v, np.cross(w, x - [0, 0.15, 0]), atol=1e-6)
    run_to_directory(scene, tmp_path / "b", until=0.07, preview=False)
    resume(tmp_path / "b", until=0.1, preview=False)
    assert (tmp_path / "b" / "bodies.csv").read_text() == (tmp_path / "a" / "bodies.csv").read_text()
