"""Hostile input is refused cleanly: bad scene files, impossible sizes, missing or broken meshes and
unparsable options give one line naming the problem and exit code 2, never a traceback. A
property-based fuzz (hypothesis) of scene files and --set values checks that every outcome is a
success, a clean error (2) or a detected instability (1)."""
import contextlib
import io
import json
import os
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rankine import backend
from rankine.cli import main

# CI draws the same examples every run (a fuzz must not make CI pass or fail by chance);
# RANKINE_FUZZ=random explores new ones (the way the tiny-obstacle crash below was found)
FIXED_EXAMPLES = os.environ.get("RANKINE_FUZZ", "fixed") != "random"

BASE = {
    "Configuration": {"particleRadius": 0.05, "timeStepSize": 0.005, "stopAt": 0.01},
    "Materials": [{"id": "Fluid", "density0": 1000.0, "viscosity": 0.01}],
    "RigidBodies": [{"shape": "box", "translation": [0.3, 0.3, 0.3], "scale": [0.6, 0.6, 0.6], "isWall": True}],
    "FluidBlocks": [{"start": [0.05, 0.05, 0.05], "end": [0.3, 0.3, 0.3]}],
}
EMITTER = {"width": 2, "height": 2, "velocity": 0.5, "translation": [0.1, 0.4, 0.3]}
PATHS = ["Configuration.particleRadius", "Configuration.timeStepSize", "Configuration.simulationMethod",
         "Configuration.cflMethod", "Configuration.gravitation", "Configuration.domain", "Configuration.stopAt",
         "Configuration.dataExportFPS", "Configuration.sortInterval", "Configuration.DFSPH.maxIterations",
         "Configuration.boundaryHandlingMethod", "Configuration.speedLimit", "Configuration.checkpointInterval",
         "Materials.0.density0", "Materials.0.vorticityMethod", "Materials.0.viscosityMethod",
         "Materials.0.maxEmitterParticles", "Materials.0.Wang et al. 2020.beta", "Materials.0.id",
         "RigidBodies.0.shape", "RigidBodies.0.scale", "RigidBodies.0.geometryFile", "RigidBodies.0.isWall",
         "RigidBodies.0.animation", "RigidBodies.0.shapeParameters", "RigidBodies.0.rotationAxis",
         "FluidBlocks.0.start", "FluidBlocks.0.end", "FluidBlocks.0.initialVelocity", "FluidBlocks.0.scale",
         "Emitters.0.width", "Emitters.0.velocity", "Emitters.0.type", "Emitters.0.size", "Sinks",
         "FluidModels", "Configuration", "Materials", "FluidBlocks.0", "nothing.here"]
NAMES = ["dfsph", "iisph", "wcsph", "pbf", "rankine", "micropolar", "none", "box", "sphere", "propeller",
         "Fluid", "twist", "circle", "missing.obj", ""]

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.floats(-2.0, 2.0),
                    st.sampled_from(NAMES), st.text(max_size=6))
garbage = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                        st.dictionaries(st.sampled_from(["type", "start", "end",
                                                                                         "phases", "x", "id"]),
                                                                        inner, max_size=3)),
                       max_leaves=8)
# values a scene could hold: most such scenes build and run, so the fuzz reaches the solver too
small = st.floats(0.02, 0.4)
plausible = st.one_of(small, st.integers(0, 6), st.sampled_from(NAMES[:12]), st.booleans(),
                      st.lists(st.floats(-0.5, 1.0), min_size=3, max_size=3),
                      st.lists(st.lists(st.floats(-1.0, 1.5), min_size=3, max_size=3), min_size=2, max_size=2),
                      st.fixed_dictionaries({"phases": st.lists(st.fixed_dictionaries(
                          {"type": st.sampled_from(["twist", "circle", "keyframes", "spin"]),
                           "duration": st.one_of(st.none(), small), "angularVelocity": st.floats(-10,
                                                                                                 10)}), max_size=2)}))
values = st.one_of(plausible, plausible, garbage)


def put(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        if isinstance(d, list):
            d = d[int(k)] if k.isdigit() and int(k) < len(d) else {}
        elif isinstance(d, dict):
            d = d.setdefault(k, {}) if isinstance(d.get(k, {}), (dict, list)) else {}
        else:
            return
    if isinstance(d, dict):
        d[keys[-1]] = value


@st.composite
def scenes(draw):
    scene = json.loads(json.dumps(BASE))
    if draw(st.booleans()):
        scene["Emitters"] = [dict(EMITTER)]
    for _ in range(draw(st.sampled_from([1, 1, 2, 3]))):
        put(scene, draw(st.sampled_from(PATHS)), draw(values))
    text = json.dumps(scene)
    damage = draw(st.sampled_from(["none"] * 8 + ["cut", "char"]))
    if damage == "cut":                            # a file cut short
        text = text[: draw(st.integers(0, len(text)))]
    elif damage == "char":                         # a stray character
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from(["{", "]", ",", "\"", "\\", "\x00"])) + text[at:]
    return text


assignment = st.builds(lambda k, v: f"{k}={v}", st.sampled_from(PATHS), st.one_of(
    st.sampled_from(["0", "-1", "1e9", "nan", "[1,2]", "[0,0,0]", "{}", "\"dfsph\"", "true", "abc", "", "0.1",
                     "[[0,0,0],[1,1,1]]", "\"rankine\"", "3"]),
    st.text(max_size=5)))
sets = st.lists(st.one_of(assignment, assignment, assignment, st.text(max_size=12)), max_size=2)


def run_cli(args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(args)
    return rc, err.getvalue()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    old = os.environ.get("RANKINE_MEMORY_LIMIT_GB")
    os.environ["RANKINE_MEMORY_LIMIT_GB"] = "0.1"      # a fuzzed size must not take the machine down
    yield d
    if old is None:
        os.environ.pop("RANKINE_MEMORY_LIMIT_GB")
    else:
        os.environ["RANKINE_MEMORY_LIMIT_GB"] = old


def assert_clean(rc, err):
    assert "Traceback" not in err and "internal error" not in err, err
    assert rc in (0, 1, 2), (rc, err)
    if rc == 2:
        assert err.strip().splitlines()[-1].startswith("rankine: error: "), err
    if rc == 1:
        assert "rankine: simulation failed: " in err, err


# 50 fixed examples (about 0.7 s each; the suite has a 20-minute budget): RANKINE_FUZZ=random draws new ones
@pytest.mark.slow
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=FIXED_EXAMPLES)
@given(text=scenes(), overrides=sets)
def test_fuzzed_scene_files_and_set_values_give_success_or_a_clean_error(workdir, text, overrides):
    path = workdir / "scene.json"
    path.write_text(text)
    args = ["run", str(path), "-o", str(workdir / "out"), "--steps", "2", "--quiet", "--no-preview", "--force"]
    for o in overrides:
        args += ["--set", o]
    rc, err = run_cli(args)
    backend.reset()              # a fuzz run builds hundreds of Simulations (quadrants' field limit)
    assert_clean(rc, err)


vec = st.lists(st.floats(-0.2, 0.8), min_size=3, max_size=3)
TYPED = {   # type-correct values over wide ranges: these scenes mostly build and run
    "Configuration.particleRadius": st.floats(0.02, 0.2),
    "Configuration.timeStepSize": st.floats(1e-4, 0.05),
    "Configuration.cflMethod": st.sampled_from([0, 1, 2]),
    "Configuration.simulationMethod": st.sampled_from(["dfsph", "iisph", "wcsph", 0, 3, 4]),
    "Configuration.gravitation": st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    "Configuration.domain": st.lists(vec, min_size=2, max_size=2),
    "Configuration.DFSPH.maxIterations": st.integers(1, 5),
    "Materials.0.vorticityMethod": st.sampled_from(["none", "rankine", "micropolar", "vorticity_confinement",
                                                    "vorticity_refinement"]),
    "Materials.0.viscosity": st.floats(0, 5),
    "Materials.0.Wang et al. 2020.beta": st.floats(0, 1),
    "Materials.0.maxEmitterParticles": st.integers(0, 500),
    "RigidBodies.0.shape": st.sampled_from(["box", "sphere", "hemisphere", "cylinder", "propeller"]),
    "RigidBodies.0.isWall": st.booleans(),
    "RigidBodies.0.scale": st.lists(st.floats(0.01, 1.0), min_size=3, max_size=3),
    "RigidBodies.0.animation": st.fixed_dictionaries({"phases": st.lists(st.fixed_dictionaries(
        {"type": st.just("twist"), "duration": st.floats(0.001, 0.1), "angularVelocity": st.floats(-20, 20),
         "velocity": vec}), min_size=1, max_size=2)}),
    "FluidBlocks.0.start": vec,
    "FluidBlocks.0.end": vec,
    "FluidBlocks.0.initialVelocity": st.lists(st.floats(-20, 20), min_size=3, max_size=3),
    "Emitters.0.velocity": st.floats(0.01, 5),
    "Emitters.0.width": st.integers(1, 8),
    "Sinks": st.lists(st.fixed_dictionaries({"start": vec, "end": vec}), max_size=2),
}


@st.composite
def typed_scenes(draw):
    scene = json.loads(json.dumps(BASE))
    if draw(st.booleans()):
        scene["Emitters"] = [dict(EMITTER)]
    for key in draw(st.lists(st.sampled_from(sorted(TYPED)), min_size=1, max_size=4, unique=True)):
        put(scene, key, draw(TYPED[key]))
    return json.dumps(scene)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=FIXED_EXAMPLES)
@given(text=typed_scenes())
def test_fuzzed_well_typed_scenes_run_or_stop_cleanly(workdir, text):
    path = workdir / "typed.json"
    path.write_text(text)
    rc, err = run_cli(["run", str(path), "-o", str(workdir / "typed"), "--steps", "3", "--quiet", "--no-preview",
                       "--force"])
    backend.reset()
    assert_clean(rc, err)


CASES = {
    "not JSON": ("{\"Configuration\": {\"particleRadius\": 0.05,}", "line 1, column"),
    "a list": ("[1, 2]", "must hold a JSON object"),
    "NaN": ("{\"Configuration\": {\"particleRadius\": NaN}}", "line 1: NaN is not a number"),
    "wrong type": ("{\"Configuration\": {\"particleRadius\": \"big\"}}", "Configuration.particleRadius"),
    "negative radius": ("{\"Configuration\": {\"particleRadius\": -0.1}}", "greater than 0"),
    "zero-volume block": ("{\"FluidBlocks\": [{\"start\": [0,0,0], \"end\": [0,1,1]}]}", "FluidBlocks.0: the block "
                                                                                         "has no volume"),
    "too many particles": ("{\"Configuration\": {\"particleRadius\": 0.0001}, \"FluidBlocks\": [{\"start\": [0,0,0], "
                           "\"end\": [1,1,1]}]}",
                           "FluidBlocks.0: 125,000,000,000 particles"),
    "missing mesh": ("{\"RigidBodies\": [{\"geometryFile\": \"nope.obj\"}], \"FluidBlocks\": [{\"start\": [0,0,0], "
                     "\"end\": [0.2,0.2,0.2]}]}",
                     "RigidBodies.0.geometryFile: mesh file not found"),
    "fluid only inside a body": ("{\"RigidBodies\": [{\"shape\": \"box\"}], \"FluidBlocks\": [{\"start\": "
                                 "[-0.1,-0.1,-0.1], \"end\": [0.1,0.1,0.1]}]}",
                                 "no fluid particle is left outside the bodies"),
    "emitter layer beyond the reserve": ("{\"Materials\": [{\"id\": \"Fluid\", \"maxEmitterParticles\": 10}], "
                                         "\"Emitters\": [{\"width\": 5, \"height\": 5}], "
                                         "\"FluidBlocks\": [{\"start\": [0,0,0], \"end\": [0.2,0.2,0.2]}]}",
                                         "Emitters.0: a layer of 25 particles"),
}


@pytest.mark.parametrize("case", CASES)
def test_each_hostile_scene_names_its_problem(case, workdir):
    text, expected = CASES[case]
    path = workdir / "hostile.json"
    path.write_text(text)
    rc, err = run_cli(["run", str(path), "-o", str(workdir / "h"), "--steps", "1", "--quiet", "--force"])
    assert rc == 2 and expected in err and "Traceback" not in err, err
    assert err.count("rankine: error:") == 1


def test_an_obstacle_smaller_than_the_sample_spacing_runs(workdir):
    """Found by the fuzz in CI: point-cloud-utils returns a scalar for a surface smaller than one
    Poisson disk, which crashed the sampler; such a body now gets what samples fit (maybe none,
    with a warning) and the run goes on."""
    path = workdir / "tiny_body.json"
    path.write_text(json.dumps({**BASE, "RigidBodies": [{"shape": "box", "translation": [0.3, 0.3, 0.3],
                                                         "scale": [0.03125, 0.015625, 0.03125], "isWall": False}]}))
    rc, err = run_cli(["run", str(path), "-o", str(workdir / "tiny"), "--steps", "2", "--quiet", "--no-preview",
                       "--force"])
    backend.reset()
    assert rc == 0 and "Traceback" not in err and "internal error" not in err, err


@pytest.mark.parametrize("scale,rc_expected,expected", [
    ([1e-200, 1e-200, 1.0], 0, "RigidBodies.0 got no boundary samples"),
    ([1e308, 1.0, 1.0], 2, "RigidBodies.0: the particle count is not finite"),
])
def test_a_body_scaled_to_nothing_or_beyond_floats_is_named_without_numpy_warnings(scale, rc_expected, expected,
                                                                                   workdir):
    """Found by the fuzz: a body scaled to 1e-200 gave zero-length facet edges (numpy divided 0 by 0
    while sampling them) and one scaled to 1e308 overflowed its area before the clean error."""
    path = workdir / "scaled_body.json"
    path.write_text(json.dumps({**BASE, "RigidBodies": [{"shape": "box", "translation": [0.3, 0.3, 0.3],
                                                         "scale": scale, "isWall": True}]}))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc, err = run_cli(["run", str(path), "-o", str(workdir / "scaled"), "--steps", "1", "--quiet", "--no-preview",
                           "--force"])
    backend.reset()
    assert rc == rc_expected and expected in err and "Traceback" not in err, err
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in caught]


def test_broken_mesh_file_is_named(workdir):
    (workdir / "broken.obj").write_text("v 0 0 0\nv 1 0\nf 1 2 3\n")
    (workdir / "binary.stl").write_bytes(os.urandom(300))
    for mesh in ("broken.obj", "binary.stl"):
        path = workdir / "mesh.json"
        path.write_text(json.dumps({"RigidBodies": [{"geometryFile": mesh}],
                                    "FluidBlocks": [{"start": [0, 0, 0], "end": [0.2, 0.2, 0.2]}]}))
        rc, err = run_cli(["run", str(path), "-o", str(workdir / "m"), "--steps", "1", "--quiet", "--force"])
        assert rc == 2 and "RigidBodies.0.geometryFile" in err and mesh in err and "Traceback" not in err, err


@pytest.mark.parametrize("args,expected", [
    (["--until", "abc"], "argument --until: invalid float value"),
    (["--threads", "0"], "argument --threads: must be at least 1"),
    (["--set", "foo"], "expected KEY=VALUE"),
    (["--set", "FluidBlocks.7.start=[0,0,0]"], "FluidBlocks.7 is not an index"),
    (["--set", "Configuration.particleRadius=abc"], "Configuration.particleRadius"),
    (["--set", "Configuration.gravitation=[0,Infinity,0]"], "finite number"),
    (["--steps", "-3"], "--steps must be positive"),
])
def test_unparsable_cli_values(args, expected, workdir):
    rc, err = run_cli(["run", "dam_break", "-o", str(workdir / "c"), "--quiet", "--force", *args])
    assert rc == 2 and expected in err and "Traceback" not in err, err
