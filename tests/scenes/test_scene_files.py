"""Scene files: SPlisHSPlasH files run unchanged; every built-in scene runs; bad files fail clearly."""
import json

import numpy as np
import pytest

import rankine
from rankine.scene.load import SceneError, builtin_scenes, load_scene

CI_RADIUS = {"dam_break": 0.04, "hydrostatic_tank": 0.025, "martin_moyce": 0.00476, "lobovsky_2014": 0.015}
PAPER_SCENES = {"tunnel_hemisphere", "propeller", "stirring"}     # tests/scenes/test_paper_scenes.py


def test_splishsplash_scene_runs_unchanged(data_dir):
    loaded = load_scene(data_dir / "scenes" / "DamBreakModel.json")
    cfg = loaded.scene.Configuration
    assert cfg.simulationMethod == "dfsph" and cfg.DFSPH.maxError == 0.05 and cfg.cflFactor == 1
    assert any("boundaryHandlingMethod 2 Bender et al. 2019 is not implemented" in w and "Akinci" in w
               for w in loaded.warnings)
    assert not any("unknown key" in w for w in loaded.warnings)
    sim = rankine.build(loaded)
    assert sim.fluid.n == 10 * 16 * 12 and sim.boundary.n > 0
    for _ in range(20):
        st = sim.step()
    assert np.isfinite(sim.positions()).all() and st["density_error_avg"] < 1.0
    lo, hi = np.array([-1, 0, -0.3]), np.array([1, 2, 0.3])
    x = sim.positions()
    assert np.all(x > lo - 1e-3) and np.all(x < hi + 1e-3), "fluid left the box"


def test_splishsplash_emitter_scene_runs(data_dir):
    """SPlisHSPlasH's emitter format (integer-ish width/height, fractional height dropped as there,
    start and end times, the material's reserve) runs; a body marked isAnimated without our
    'animation' block (SPlisHSPlasH would move it from a script) stays put, with a warning."""
    loaded = load_scene(data_dir / "scenes" / "EmitterModel.json")
    assert any("isAnimated" in w and "animation" in w for w in loaded.warnings)
    assert not any("unknown key" in w for w in loaded.warnings)
    sim = rankine.build(loaded)
    assert sim.fluid.n == 0 and not sim.bodies
    while sim.t < 0.4:
        st = sim.step()
    layers = int(0.2 * 2 / 0.05 + 1e-9) + 1                 # due at 0.1, 0.125, ..., 0.3
    assert st["n_emitted"] == layers * 5 * 4 == sim.fluid.n
    assert np.isfinite(sim.positions()).all()
    x = sim.positions()
    assert np.all(x[:, 0] > -1.0) and np.all(x[:, 0] < 1.0)


@pytest.mark.parametrize("name", sorted(set(builtin_scenes()) - PAPER_SCENES))
def test_builtin_scene_runs_at_ci_scale(name):
    sim = rankine.build(name, {"Configuration.particleRadius": CI_RADIUS[name]})
    for _ in range(30):
        st = sim.step()
    assert np.isfinite(sim.positions()).all()
    assert st["density_error_avg"] < 0.5


def test_readable_names_and_overrides():
    ld = load_scene("dam_break", ["Configuration.particleRadius=0.03", "Configuration.simulationMethod=\"dfsph\"",
                                  "FluidBlocks.0.end=[0.4,0.5,0.6]"])
    assert ld.scene.Configuration.particleRadius == 0.03
    assert ld.scene.FluidBlocks[0].end == [0.4, 0.5, 0.6]


@pytest.mark.parametrize("method, name, block", [(4, "dfsph", "DFSPH"), (3, "iisph", "IISPH"), (0, "wcsph", "WCSPH")])
def test_solver_selection_by_id_or_name_with_flat_and_block_settings(method, name, block):
    """SPlisHSPlasH writes solver settings flat in Configuration; a per-solver block wins over them."""
    cfg = {"particleRadius": 0.05, "boundaryHandlingMethod": 0, "simulationMethod": method,
           "maxError": 0.07, "maxIterations": 33, "stiffness": 20000.0, block: {"minIterations": 3, "exponent": 2}}
    scene = dict(_with(), Configuration=cfg)
    for sel in (method, name, name.upper()):
        scene["Configuration"]["simulationMethod"] = sel
        assert load_scene(scene).scene.Configuration.simulationMethod == name
    sim = rankine.build(scene)
    assert sim.solver.name == name
    p = sim.solver.p
    if name == "wcsph":
        assert (p.stiffness, p.exponent) == (20000.0, 2)
    else:
        assert (p.maxError, p.maxIterations, p.minIterations) == (0.07, 33, 3)
    st = sim.step()
    assert st["n_fluid"] == sim.fluid.n and np.isfinite(sim.positions()).all()


def test_wcsph_fixed_step_above_acoustic_limit_is_warned():
    cfg = {"particleRadius": 0.05, "boundaryHandlingMethod": 0, "simulationMethod": "wcsph", "cflMethod": 0,
           "timeStepSize": 0.005}
    ld = load_scene(dict(_with(), Configuration=cfg))
    assert any("acoustic limit" in w and "timeStepSize" in w for w in ld.warnings)
    cfg["timeStepSize"] = 0.0005                     # 0.4 * 0.1 / 18.7 = 2.1 ms
    assert not any("acoustic" in w for w in load_scene(dict(_with(), Configuration=cfg)).warnings)


def test_particle_mass_factor_scales_the_mass_and_the_lattice_density():
    """particleMassFactor scales the particle mass: with 0.8 the 2r lattice (whose cubic-spline sum is
    1 / (2r)^3 in the bulk) starts at 0.8 rho0 instead of rho0."""
    r, rho0 = 0.05, 1000.0
    scene = _with(FluidBlocks__0__end=[0.8, 0.8, 0.8], RigidBodies__0__scale=[1.6, 1.6, 1.6],
                  RigidBodies__0__translation=[0.4, 0.4, 0.4])
    for factor in (1.0, 0.8):
        scene["Configuration"]["particleMassFactor"] = factor
        sim = rankine.build(scene)
        assert np.allclose(sim.fluid.numpy("m"), factor * rho0 * (2 * r) ** 3)
        sim.step()
        x, rho = sim.positions(), sim.densities()
        bulk = np.all(np.abs(x - 0.4) < 0.4 - 2.1 * 2 * r, axis=1)       # full kernel support in fluid
        assert bulk.sum() >= 8
        assert np.allclose(rho[bulk], factor * rho0, rtol=2e-3), rho[bulk]


def _write(tmp_path, scene, name="s.json"):
    p = tmp_path / name
    p.write_text(json.dumps(scene) if not isinstance(scene, str) else scene)
    return p


BASE = {"Configuration": {"particleRadius": 0.05, "boundaryHandlingMethod": 0},
        "RigidBodies": [{"shape": "box", "translation": [0.5, 0.5, 0.5], "isWall": True}],
        "FluidBlocks": [{"start": [0, 0, 0], "end": [0.4, 0.4, 0.4]}]}


def _with(**changes):
    s = json.loads(json.dumps(BASE))
    for path, v in changes.items():
        node = s
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        node[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = v
    return s


@pytest.mark.parametrize("scene, expected", [
    (_with(Configuration__particleRadius=-1), "Configuration.particleRadius"),
    (_with(Configuration__particleRadius="big"), "Configuration.particleRadius"),
    (_with(Configuration__simulationMethod=2), "simulationMethod 2 (PBF) is not supported yet"),
    (_with(Configuration__simulationMethod=1), "supported: 0 'wcsph', 3 'iisph', 4 'dfsph'"),
    (_with(Configuration__WCSPH={"stiffness": -5}), "Configuration.WCSPH.stiffness"),
    (_with(Configuration__IISPH={"maxIterations": 0}), "Configuration.IISPH.maxIterations"),
    (_with(Configuration__simulationMethod="sph9"), "unknown simulationMethod 'sph9'"),
    (_with(RigidBodies__0={"geometryFile": "nope.obj", "isWall": True}), "mesh file not found"),
    (_with(Materials=[{"viscosityMethod": 5}]),
     "viscosityMethod 5 (Takahashi et al. 2015 (improved)) is not supported"),
    (_with(AnimationFields=[{"particleField": "velocity"}]), "AnimationFields: not supported"),
    (_with(Emitters=[{"type": 3}]), "Emitters.0.type"),
    (_with(RigidBodies=[{"shape": "hemisphere", "animation": {"phases": [{"type": "circle"}]}}]), "circleCenter"),
    (_with(RigidBodies=[{"shape": "sphere", "animation": {"phases": [{"velocity": [1, 0, 0]}, {}]}}]),
     "only the last phase may leave out its duration"),
    (_with(Configuration__particleMassFactor=0), "Configuration.particleMassFactor"),
    (_with(FluidBlocks=[]), "the scene has no fluid"),
    (_with(FluidBlocks__0__end=[-1, 0.4, 0.4]), "FluidBlocks.0"),
])
def test_bad_scenes_name_the_key(tmp_path, scene, expected):
    p = _write(tmp_path, scene)
    with pytest.raises(SceneError) as e:
        rankine.build(load_scene(p))
    assert expected in str(e.value) and str(p) in str(e.value)


def test_invalid_json_names_line_and_column(tmp_path):
    p = _write(tmp_path, '{\n  "Configuration": {\n    "particleRadius": 0.05,,\n  }\n}')
    with pytest.raises(SceneError, match=r"line 3, column"):
        load_scene(p)


def test_broken_mesh_file_is_a_clear_error(tmp_path):
    (tmp_path / "broken.obj").write_text("this is not a mesh\n")
    p = _write(tmp_path, _with(RigidBodies__0={"geometryFile": "broken.obj", "isWall": True}))
    with pytest.raises(SceneError, match="broken.obj"):
        rankine.build(load_scene(p))


def test_unknown_keys_are_warned(tmp_path):
    ld = load_scene(_write(tmp_path, _with(Configuration__particleRadiuss=0.1)))
    assert any("Configuration.particleRadiuss" in w for w in ld.warnings)
