"""SPlisHSPlasH's integer method ids mean in rankine what they mean in SPlisHSPlasH 2.19.

The expected tables are written out here, not imported: they are SPlisHSPlasH 2.19's, as its own
parameter list reports them (pysplishsplash 2.19, the ENUM values of the Simulation and FluidModel
parameters: ``SimulationMethod``, ``BoundaryHandlingMethod``, ``ViscosityMethod``,
``VorticityMethod``, ``SurfaceTensionMethod``, ``DragMethod``, ``ElasticityMethod``). An id either
runs the method SPlisHSPlasH means by it or is refused with SPlisHSPlasH's name for it, never another.
"""
import json
from pathlib import Path

import pytest

from rankine.scene.load import SceneError, load_scene

DATA = Path(__file__).resolve().parents[1] / "data" / "scenes"

SPLISHSPLASH_219 = {
    "simulationMethod": ["WCSPH", "PCISPH", "PBF", "IISPH", "DFSPH", "Projective Fluids", "ICSPH"],
    "boundaryHandlingMethod": ["Akinci et al. 2012", "Koschier and Bender 2017", "Bender et al. 2019",
                               "Nogina and Sellan 2026"],
    "viscosityMethod": ["None", "Standard", "Bender and Koschier 2017", "Peer et al. 2015", "Peer et al. 2016",
                        "Takahashi et al. 2015 (improved)", "Weiler et al. 2018"],
    "vorticityMethod": ["None", "Bender et al. 2017", "Vorticity confinement", "Liu et al. 2021"],
    "surfaceTensionMethod": ["None", "Becker & Teschner 2007", "Akinci et al. 2013", "He et al. 2014",
                             "Jeske et al. 2023", "Zorilla, Ritter, et al. 2020"],
    "dragMethod": ["None", "Macklin et al. 2014", "Gissler et al. 2017"],
    "elasticityMethod": ["None", "Becker et al. 2009", "Peer et al. 2018", "Kugelstadt et al. 2021", "Kee et al. 2023"],
}
# what rankine runs for the ids it implements
RUNS = {("simulationMethod", 0): "wcsph", ("simulationMethod", 3): "iisph", ("simulationMethod", 4): "dfsph",
        ("boundaryHandlingMethod", 0): "akinci2012",
        ("viscosityMethod", 0): "none", ("viscosityMethod", 1): "standard",
        ("vorticityMethod", 0): "none", ("vorticityMethod", 1): "micropolar",
        ("vorticityMethod", 2): "vorticity_confinement", ("vorticityMethod", 3): "vorticity_refinement",
        ("surfaceTensionMethod", 0): "none", ("dragMethod", 0): "none", ("elasticityMethod", 0): "none"}
CASES = [(key, i, name) for key, names in SPLISHSPLASH_219.items() for i, name in enumerate(names)]


def _scene(key, value):
    s = {"Configuration": {"particleRadius": 0.05, "boundaryHandlingMethod": 0},
         "Materials": [{"id": "Fluid"}],
         "RigidBodies": [{"shape": "box", "translation": [0.5, 0.5, 0.5], "isWall": True}],
         "FluidBlocks": [{"start": [0, 0, 0], "end": [0.4, 0.4, 0.4]}]}
    (s["Configuration"] if key in ("simulationMethod", "boundaryHandlingMethod") else s["Materials"][0])[key] = value
    return s


def _selected(ld, key):
    return getattr(ld.scene.Configuration if key in ("simulationMethod", "boundaryHandlingMethod")
                   else ld.scene.Materials[0], key)


@pytest.mark.parametrize("key, ident, name", CASES)
def test_every_id_and_name_means_what_splishsplash_219_means(key, ident, name):
    ours = RUNS.get((key, ident))
    for value in (ident, name, name.upper()):              # the id, SPlisHSPlasH's name, any case
        if ours is not None:
            ld = load_scene(_scene(key, value))
            assert _selected(ld, key) == ours
        elif key == "boundaryHandlingMethod":              # walls: Akinci samples instead, and it says so
            ld = load_scene(_scene(key, value))
            assert any(f"boundaryHandlingMethod {ident} {name} is not implemented" in w and "Akinci" in w
                       for w in ld.warnings), ld.warnings
        else:
            with pytest.raises(SceneError) as e:
                load_scene(_scene(key, value))
            msg = str(e.value)
            assert f"{key} {ident} ({name}) is not supported yet; supported:" in msg, msg


def test_unknown_ids_are_refused_with_the_table():
    with pytest.raises(SceneError) as e:
        load_scene(_scene("viscosityMethod", 7))
    assert "unknown viscosityMethod 7" in str(e.value) and "6 'Weiler et al. 2018'" in str(e.value)


def test_xsph_and_rankine_are_names_only():
    assert load_scene(_scene("viscosityMethod", "xsph")).scene.Materials[0].viscosityMethod == "xsph"
    assert load_scene(_scene("vorticityMethod", "rankine")).scene.Materials[0].vorticityMethod == "rankine"
    # id 2 is Bender and Koschier 2017 in SPlisHSPlasH 2.19, never XSPH
    with pytest.raises(SceneError, match=r"viscosityMethod 2 \(Bender and Koschier 2017\)"):
        load_scene(_scene("viscosityMethod", 2))


@pytest.mark.parametrize("name, ident, method", [("BucklingModel_Bender2017", 2, "Bender and Koschier 2017"),
                                                 ("CoilingModel_Bender2017", 2, "Bender and Koschier 2017"),
                                                 ("CoilingModel_Weiler2018", 6, "Weiler et al. 2018")])
def test_shipped_viscous_scenes_are_refused_by_their_methods_name(name, ident, method):
    with pytest.raises(SceneError) as e:
        load_scene(DATA / f"{name}.json")
    assert f"Materials.0.viscosityMethod {ident} ({method}) is not supported yet" in str(e.value)


def test_a_block_of_a_method_not_selected_is_a_warning_that_names_it():
    s = _scene("viscosityMethod", 1)
    s["Materials"][0]["Weiler et al. 2018"] = {"viscosity": 5}
    s["Materials"][0]["Bender et al. 2017"] = {"vorticity": 0.2}
    w = load_scene(s).warnings
    assert any("Weiler et al. 2018: the parameters of viscosityMethod 6 Weiler et al. 2018 have no effect" in x
               and "selects viscosityMethod 1 Standard" in x for x in w), w
    assert any("Bender et al. 2017: the parameters of vorticityMethod 1 Bender et al. 2017 have no effect" in x
               for x in w), w
    assert not any("unknown key" in x for x in w), w


def test_the_run_says_which_method_of_each_kind_runs(tmp_path):
    from rankine.cli import main
    out = tmp_path / "run"
    assert main(["run", str(DATA / "DamBreakModel.json"), "-o", str(out), "--steps", "1", "--quiet", "--no-preview",
                 "--set", "Configuration.particleRadius=0.05"]) == 0
    methods = json.loads((out / "run.json").read_text())["methods"]
    assert methods["simulationMethod"] == "4 DFSPH"
    assert methods["boundaryHandlingMethod"].startswith("0 Akinci et al. 2012")
    assert methods["viscosityMethod"] == "1 Standard" and methods["vorticityMethod"] == "0 None"
