"""Scene keys of the turbulence models: SPlisHSPlasH's flat keys and ids, per-method blocks, our
"Wang et al. 2020" block, overrides of dotted block names, errors, outputs and stats columns."""
import csv
import json

import numpy as np
import pytest

import rankine
from rankine.cli import main
from rankine.scene.load import SceneError, load_scene

BASE = {"Configuration": {"particleRadius": 0.05, "boundaryHandlingMethod": 0},
        "RigidBodies": [{"shape": "box", "translation": [0.5, 0.5, 0.5], "isWall": True}],
        "FluidBlocks": [{"start": [0, 0, 0], "end": [0.4, 0.4, 0.4]}]}


def _scene(material):
    s = json.loads(json.dumps(BASE))
    s["Materials"] = [dict({"id": "Fluid"}, **material)]
    return s


def test_splishsplash_flat_micropolar_keys_run_unchanged():
    # the "Fluid" block of SPlisHSPlasH's file format documentation, in a Materials entry
    ld = load_scene(_scene({"viscosity": 0.01, "viscosityMethod": 1, "vorticityMethod": 1, "vorticity": 0.15,
                            "viscosityOmega": 0.05, "inertiaInverse": 0.5}))
    assert not any("unknown key" in w for w in ld.warnings), ld.warnings
    m = ld.scene.Materials[0]
    assert m.vorticityMethod == "micropolar"
    assert (m.micropolar.vorticity, m.micropolar.viscosityOmega, m.micropolar.inertiaInverse) == (0.15, 0.05, 0.5)
    sim = rankine.build(ld)
    assert sim.turbulence.name == "micropolar" and sim.turbulence.nu_t == 0.15
    st = sim.step()
    assert np.isfinite(st["enstrophy"]) and "angular_velocity" in rankine.io.output.frame_arrays(sim)


@pytest.mark.parametrize("method, name, stage, block, params, attr, value", [
    (1, "micropolar", "micropolar", "Bender et al. 2017", {"vorticity": 0.2}, "nu_t", 0.2),
    (2, "vorticity_confinement", "vorticity_confinement", "Vorticity confinement",
     {"vorticity": 0.3, "splishsplashSign": True}, "sign", -1.0),
    (3, "vorticity_refinement", "vorticity_refinement", "Liu et al. 2021", {"kinetmaticViscosity": 0.02}, "nu_ideal",
     0.02),
    ("rankine", "rankine", "rankine", "Wang et al. 2020", {"beta": 0.4, "kinematicViscosity": 0.03}, "beta", 0.4),
])
def test_methods_by_id_or_name_with_their_blocks(method, name, stage, block, params, attr, value):
    for sel in (method, name):
        ld = load_scene(_scene({"vorticityMethod": sel, block: params}))
        assert ld.scene.Materials[0].vorticityMethod == name
        assert not any("unknown key" in w for w in ld.warnings), ld.warnings
    sim = rankine.build(ld)
    assert sim.turbulence.name == stage and getattr(sim.turbulence, attr) == value
    assert f"ms_{stage}" in sim.stats_columns()


def test_block_entry_wins_over_flat_key_and_defaults_are_the_papers():
    ld = load_scene(_scene({"vorticityMethod": "rankine", "beta": 0.2, "Wang et al. 2020": {"beta": 0.3}}))
    p = ld.scene.Materials[0].rankine
    assert p.beta == 0.3
    d = load_scene(_scene({"vorticityMethod": "rankine"})).scene.Materials[0].rankine
    assert (d.beta, d.kinematicViscosity, d.core, d.idealModel, d.limitCoreRadius, d.limitDiffusion) == \
        (0.6, 0.05, True, "eq2", True, True)
    assert (d.deltaOmega, d.idealViscosity) == ("lost", "material")


def test_dotted_block_names_can_be_overridden():
    ld = load_scene(_scene({"vorticityMethod": "rankine"}), ["Materials.0.Wang et al. 2020.beta=0.25",
                                                             "Materials.0.Wang et al. 2020.core=false"])
    p = ld.scene.Materials[0].rankine
    assert (p.beta, p.core) == (0.25, False)


@pytest.mark.parametrize("material, expected", [
    ({"vorticityMethod": 7}, "unknown vorticityMethod 7"),
    ({"vorticityMethod": "rankine", "Wang et al. 2020": {"beta": 1.5}}, "Wang et al. 2020.beta"),
    ({"vorticityMethod": "rankine", "Wang et al. 2020": {"idealModel": "eq3"}}, "Wang et al. 2020.idealModel"),
    ({"vorticityMethod": 1, "Bender et al. 2017": {"inertiaInverse": -1}}, "Bender et al. 2017.inertiaInverse"),
])
def test_bad_turbulence_keys_name_the_place(material, expected):
    with pytest.raises(SceneError) as e:
        load_scene(_scene(material))
    assert expected in str(e.value) and "Materials.0" in str(e.value)


def test_fine_resolution_defaults_are_limited_with_a_warning():
    s = _scene({"vorticityMethod": "rankine"})                  # standard viscosity 0.01 m^2/s (the default)
    s["Configuration"].update(particleRadius=0.01, cflMaxTimeStepSize=0.005)
    ld = load_scene(s)
    w = [x for x in ld.warnings if "Wang et al. 2020" in x]
    # r_c = 0.6 sqrt(4 1.25643 0.05 0.005) = 21.3 mm against d = 20 mm: largest gain 4.42 (21.3/20)^2 = 5.0
    assert len(w) == 2 and "put back up to 5.0" in w[0] and "r_c is limited to 9.51 mm" in w[0], w
    # eq. 2 with the material's nu = 0.01: nu dt / d^2 = 0.125 > 0.067
    assert "nu dt / d^2 = 0.125" in w[1] and "limited to 0.00536 m^2/s" in w[1], w
    model = rankine.build(ld).turbulence
    assert model.core_radius(0.005) == pytest.approx(0.02 / np.sqrt(4.42), rel=1e-6)
    assert model.ideal_nu(0.005) == pytest.approx(0.067 * 0.02 ** 2 / 0.005, rel=1e-6)
    assert model.ideal_nu(0.0005) == 0.01                        # small dt: the material's nu, unlimited
    s["Configuration"]["particleRadius"] = 0.025     # d = 0.05: gain 0.80, nu dt / d^2 = 0.02, nothing limited
    assert not any("Wang et al. 2020" in x for x in load_scene(s).warnings)
    s["Materials"][0]["Wang et al. 2020"] = {"beta": 1.0}              # gain 2.2 at dt 5 ms
    w = [x for x in load_scene(s).warnings if "Wang et al. 2020" in x]
    assert len(w) == 1 and "put back up to 2.22x" in w[0], w


def test_ideal_viscosity_is_the_materials_unless_given():
    for material, expected in [({"viscosityMethod": 1, "viscosity": 0.003}, 0.003), ({"viscosityMethod": 0}, 0.0),
                               ({"viscosityMethod": "xsph", "viscosity": 0.1}, 0.0),
                               ({"viscosity": 0.003, "Wang et al. 2020": {"idealViscosity": 0.02}}, 0.02)]:
        sim = rankine.build(load_scene(_scene(dict({"vorticityMethod": "rankine"}, **material))))
        assert sim.turbulence.nu_ideal == expected, material
    with pytest.raises(SceneError, match="idealViscosity"):
        load_scene(_scene({"vorticityMethod": "rankine", "Wang et al. 2020": {"idealViscosity": -1}}))


def test_cli_run_writes_vorticity_frames_and_turbulence_stats(tmp_path):
    out = tmp_path / "run"
    rc = main(["run", "dam_break", "-o", str(out), "--steps", "6", "--quiet", "--no-preview",
               "--set", "Configuration.particleRadius=0.04", "--set", "Materials.0.vorticityMethod=\"rankine\"",
               "--set", "Configuration.dataExportFPS=1000", "--set", "FluidBlocks.0.initialAngularVelocity=[0,0,4]"])
    assert rc == 0
    import meshio
    frames = sorted((out / "frames").glob("*.vtu"))
    assert len(frames) >= 2
    pd = meshio.read(frames[-1]).point_data
    for name in ("vorticity", "delta_omega", "delta_u"):
        assert name in pd and pd[name].shape[1] == 3
    assert np.abs(pd["delta_u"]).max() > 0
    with open(out / "stats.csv") as fh:
        rows = list(csv.DictReader(fh))
    for col in ("enstrophy", "angular_momentum_x", "angular_momentum_y", "angular_momentum_z",
                "turbulence_energy", "turbulence_ms", "rankine_core_radius", "ms_rankine"):
        assert col in rows[-1], col
    assert float(rows[-1]["enstrophy"]) > 0 and float(rows[-1]["turbulence_ms"]) > 0
    resolved = json.loads((out / "scene.json").read_text())
    assert resolved["Materials"][0]["Wang et al. 2020"]["beta"] == 0.6
