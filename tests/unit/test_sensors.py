"""PressureSensors: the scene's sensors read every step into OUT/sensors.csv, checked against hydrostatics; a
resumed run writes the same rows as an uninterrupted one; a sensor with no wall under it is refused by key."""
import numpy as np
import pytest

import rankine

R, G, RHO0 = 0.02, 9.81, 1000.0


def tank(sensors, checkpoint=None) -> dict:
    cfg = {"particleRadius": R, "simulationMethod": "dfsph", "cflMethod": 1, "cflMaxTimeStepSize": 0.005,
           "maxError": 0.05, "maxIterations": 100, "dataExportFPS": 10}
    if checkpoint:
        cfg["checkpointInterval"] = checkpoint
    return {"Configuration": cfg,
            "Materials": [{"id": "Fluid", "viscosityMethod": "standard", "viscosity": 0.01}],
            "RigidBodies": [{"shape": "box", "translation": [0, 0.4, 0], "scale": [0.6, 0.8, 0.4], "isWall": True}],
            "FluidBlocks": [{"start": [-0.3, 0.0, -0.2], "end": [0.3, 0.4, 0.2]}],
            "PressureSensors": sensors}


SENSORS = [{"name": "floor", "position": [0.0, 0.0, 0.0], "normal": [0, 1, 0]},
           {"name": "side", "position": [0.3, 0.12, 0.0], "normal": [-1, 0, 0], "radius": 0.05},
           {"position": [0.0, 0.2, 0.0]}]


def _read(path):
    lines = path.read_text().splitlines()
    return lines[0].split(","), np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]])


def test_sensors_read_the_water_at_rest_every_step(tmp_path):
    """Over 0.7-1.5 s the floor's centre carries the water's weight per floor area, the side wall and the point
    at mid-depth rho g (H - y). Measured at this coarse r (10 layers): +2.6 %, +2.6 % and +1.3 % (the readings
    swing +-2 % as the tank settles; a floor sensor reads low within a spacing of a corner, so its centre reads
    a little above the mean load); at r = 0.01 m the floor reads 1.00 and the side wall 0.97-1.04
    (tests/physics/test_still_water.py)."""
    sim = rankine.run_to_directory(tank(SENSORS), tmp_path / "out", until=1.5, preview=False)
    header, rows = _read(tmp_path / "out" / "sensors.csv")
    assert header == ["time", "floor", "side", "S2"]
    assert len(rows) == sim.step_count and np.allclose(rows[-1, 0], sim.t)
    assert np.allclose(sim.read_sensors(), rows[-1, 1:], rtol=1e-6)
    H = sim.positions()[:, 1].max() + R
    p = rows[rows[:, 0] > 0.7, 1:].mean(0)
    assert p[0] == pytest.approx(sim.fluid.numpy("m").sum() * G / (0.6 * 0.4), rel=0.04)
    assert p[1] == pytest.approx(RHO0 * G * (H - 0.12), rel=0.05)
    assert p[2] == pytest.approx(RHO0 * G * (H - 0.2), rel=0.05)


def test_a_resumed_run_writes_the_same_sensor_rows(tmp_path):
    scene = tank(SENSORS[:1], checkpoint=0.1)
    rankine.run_to_directory(scene, tmp_path / "ref", until=0.3, preview=False)
    rankine.run_to_directory(scene, tmp_path / "cut", until=0.25, preview=False)    # stops after its 0.2 s checkpoint
    rankine.resume(tmp_path / "cut", until=0.3, preview=False)
    assert (tmp_path / "cut" / "sensors.csv").read_text() == (tmp_path / "ref" / "sensors.csv").read_text()


@pytest.mark.parametrize("sensor, expected", [
    ({"position": [0.0, 0.2, 0.0], "normal": [0, 1, 0]}, "PressureSensors.0: no wall under the sensor"),
    ({"position": [0.0, 0.0, 0.0], "normal": [0, 0, 0]}, "PressureSensors.0.normal"),
])
def test_a_sensor_without_a_wall_is_refused_by_key(tmp_path, sensor, expected):
    with pytest.raises(rankine.SceneError, match=expected):
        rankine.build(tank([sensor]))


def test_sensor_names_name_distinct_columns():
    with pytest.raises(rankine.SceneError, match="PressureSensors.1.name"):
        rankine.build(tank([{"name": "a", "position": [0, 0.1, 0]}, {"name": "a", "position": [0, 0.2, 0]}]))


def test_compare_draws_each_sensor_of_the_runs_that_have_it(tmp_path):
    from PIL import Image

    from rankine.post.compare import sensor_curves
    from rankine.post.rundir import RunDir
    rankine.run_to_directory(tank(SENSORS[:2]), tmp_path / "a", until=0.1, preview=False)
    rankine.run_to_directory(tank(SENSORS[1:2]), tmp_path / "b", until=0.1, preview=False)
    runs = [RunDir(tmp_path / "a"), RunDir(tmp_path / "b")]
    assert sorted(runs[0].stats("sensors.csv")) == ["floor", "side", "time"]
    png = sensor_curves(runs, ["a", "b"], tmp_path / "sensors.png")
    img = np.asarray(Image.open(png).convert("L"))
    assert img.shape[0] > img.shape[1] * 0.4 and img.std() > 10          # two panels, drawn
    rankine.run_to_directory(tank([]), tmp_path / "c", until=0.05, preview=False)
    assert sensor_curves([RunDir(tmp_path / "c")], ["c"], tmp_path / "none.png") is None
