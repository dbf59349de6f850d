"""SPlisHSPlasH 2.19's integer method ids, and what rankine runs for each.

A SPlisHSPlasH scene names its methods by integer ids (``"viscosityMethod": 2``). The tables below
are SPlisHSPlasH 2.19's, read from the ENUM values of its own parameter list (pysplishsplash 2.19,
``Simulation`` and ``FluidModel`` parameters; the same numbers are in its ``doc/file_format.md``).
Older SPlisHSPlasH versions numbered some differently (XSPH was once viscosity method 2); 2.19 is
the reference, so an id means the same method in both codes.

Each entry is ``id: (SPlisHSPlasH's name, rankine's name or None)``. ``None`` means not
implemented: the scene's method is then held under SPlisHSPlasH's name, and the loader refuses the
scene with that name and id (``refusal``), never running another method in its place. A method's parameters sit in a
material block named after the method (``BLOCKS``).
rankine's own methods that SPlisHSPlasH 2.19 has no id for (the Rankine refinement, XSPH as a
viscosity) are selected by name only (``NAMES_ONLY``).
"""
from __future__ import annotations

from typing import Any

IDS: dict[str, dict[int, tuple[str, str | None]]] = {
    "simulationMethod": {0: ("WCSPH", "wcsph"), 1: ("PCISPH", None), 2: ("PBF", None), 3: ("IISPH", "iisph"),
                         4: ("DFSPH", "dfsph"), 5: ("Projective Fluids", None), 6: ("ICSPH", None)},
    "boundaryHandlingMethod": {0: ("Akinci et al. 2012", "akinci2012"),
                               1: ("Koschier and Bender 2017", None),
                               2: ("Bender et al. 2019", None),
                               3: ("Nogina and Sellan 2026", None)},
    "viscosityMethod": {0: ("None", "none"), 1: ("Standard", "standard"), 2: ("Bender and Koschier 2017", None),
                        3: ("Peer et al. 2015", None), 4: ("Peer et al. 2016", None),
                        5: ("Takahashi et al. 2015 (improved)", None), 6: ("Weiler et al. 2018", None)},
    "vorticityMethod": {0: ("None", "none"), 1: ("Bender et al. 2017", "micropolar"),
                        2: ("Vorticity confinement", "vorticity_confinement"),
                        3: ("Liu et al. 2021", "vorticity_refinement")},
    "surfaceTensionMethod": {0: ("None", "none"), 1: ("Becker & Teschner 2007", None), 2: ("Akinci et al. 2013", None),
                             3: ("He et al. 2014", None), 4: ("Jeske et al. 2023", None),
                             5: ("Zorilla, Ritter, et al. 2020", None)},
    "dragMethod": {0: ("None", "none"), 1: ("Macklin et al. 2014", None), 2: ("Gissler et al. 2017", None)},
    "elasticityMethod": {0: ("None", "none"), 1: ("Becker et al. 2009", None), 2: ("Peer et al. 2018", None),
                         3: ("Kugelstadt et al. 2021", None), 4: ("Kee et al. 2023", None)},
}

# methods of rankine's with no SPlisHSPlasH 2.19 id: a scene selects them by name
NAMES_ONLY: dict[str, tuple[str, ...]] = {"viscosityMethod": ("xsph",), "vorticityMethod": ("rankine",)}

# which method a material-level parameter block belongs to: block name -> (key, SPlisHSPlasH id or
# rankine name). SPlisHSPlasH names each block after its method; "Standard viscosity" is the one
# whose block name is not the method's enum name.
BLOCKS: dict[str, tuple[str, int | str]] = {}
for _key in ("viscosityMethod", "vorticityMethod", "surfaceTensionMethod", "dragMethod", "elasticityMethod"):
    for _id, (_name, _) in IDS[_key].items():
        if _id:
            _block = "Standard viscosity" if (_key, _id) == ("viscosityMethod", 1) else _name
            BLOCKS[_block] = (_key, _id)
BLOCKS["Wang et al. 2020"] = ("vorticityMethod", "rankine")

# names that were accepted before 2.19's numbering was followed, still accepted as names
ALIASES: dict[str, dict[str, str]] = {"viscosityMethod": {"bender2017": "Bender and Koschier 2017",
                                                          "peer2015": "Peer et al. 2015",
                                                          "peer2016": "Peer et al. 2016",
                                                          "takahashi2015": "Takahashi et al. 2015 (improved)",
                                                          "weiler2018": "Weiler et al. 2018"},
                                      "boundaryHandlingMethod": {"density_maps": "Koschier and Bender 2017",
                                                                 "volume_maps": "Bender et al. 2019"}}


def implemented(key: str) -> list[str]:
    """rankine's names for ``key``, the implemented ones, with their ids: "1 'standard'", ..."""
    out = [f"{i} {ours!r}" for i, (_, ours) in IDS[key].items() if ours is not None]
    return out + [repr(n) for n in NAMES_ONLY.get(key, ())]


def method_name(value: Any, key: str) -> str:
    """The method an id or a name selects: rankine's name, or SPlisHSPlasH's name where rankine does not
    implement it (``is_implemented`` tells which). Names are
    rankine's (``'standard'``), SPlisHSPlasH's (``'Standard'``, ``'Weiler et al. 2018'``) or the aliases
    above, case-insensitive. Raises ValueError for anything else."""
    table = IDS[key]
    if isinstance(value, bool):
        raise ValueError(f"{key} must be an id or a name, got {value!r}")
    if isinstance(value, (int, float)) and float(value).is_integer():
        ident = int(value)
        if ident in table:
            name, ours = table[ident]
            return ours if ours is not None else name
    elif isinstance(value, str):
        low = value.strip().lower()
        for ident, (name, ours) in table.items():
            if low == name.lower() or (ours is not None and low == ours):
                return ours if ours is not None else name
        if low in NAMES_ONLY.get(key, ()):
            return low
        alias = ALIASES.get(key, {}).get(low)
        if alias is not None:
            return method_name(next(i for i, (n, _) in table.items() if n == alias), key)
    choices = ", ".join(f"{i} {name!r}" for i, (name, _) in table.items())
    extra = NAMES_ONLY.get(key, ())
    raise ValueError(f"unknown {key} {value!r}; SPlisHSPlasH 2.19 defines {choices}"
                     + (f"; rankine also has {', '.join(repr(e) for e in extra)}" if extra else ""))


def is_implemented(key: str, name: str) -> bool:
    return any(ours == name for _, ours in IDS[key].values()) or name in NAMES_ONLY.get(key, ())


def ident(key: str, name: str) -> int | None:
    """SPlisHSPlasH's id of a method, by rankine's or SPlisHSPlasH's name (None for rankine's own)."""
    return next((i for i, (spl, ours) in IDS[key].items() if name in (spl, ours)), None)


def describe(key: str, name: str) -> str:
    """A method as the run's first lines and run.json show it: "4 DFSPH", "rankine (Wang et al. 2020)"."""
    i = ident(key, name)
    if i is None:
        return {"rankine": "rankine (Wang et al. 2020, no SPlisHSPlasH id)",
                "xsph": "xsph (XSPH, no SPlisHSPlasH id)"}.get(name, name)
    return f"{i} {IDS[key][i][0]}"


def refusal(key: str, name: str) -> str:
    """The message for a method SPlisHSPlasH defines and rankine does not implement."""
    return (f"{key} {ident(key, name)} ({name}) is not supported yet; supported: {', '.join(implemented(key))}")


CONFIG_KEYS = ("simulationMethod", "boundaryHandlingMethod")
MATERIAL_KEYS = ("viscosityMethod", "vorticityMethod", "surfaceTensionMethod", "dragMethod", "elasticityMethod")


def methods_in_use(scene) -> dict[str, str]:
    """Which method of each kind runs, by key: "4 DFSPH", "1 Standard", ... (run.json, the run's first lines)."""
    cfg, mat = scene.Configuration, scene.material(scene.fluid_id())
    out = {key: describe(key, getattr(cfg, key)) for key in CONFIG_KEYS}
    if cfg.boundaryHandlingMethod != "akinci2012":
        out["boundaryHandlingMethod"] = (f"{describe('boundaryHandlingMethod', 'akinci2012')} (the scene asks for "
                                         f"{describe('boundaryHandlingMethod', cfg.boundaryHandlingMethod)}, not "
                                         f"implemented)")
    out.update({key: describe(key, getattr(mat, key)) for key in MATERIAL_KEYS})
    return out
