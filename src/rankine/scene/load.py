"""Reading scene files: JSON (SPlisHSPlasH-compatible), built-in scenes, ``--set`` overrides.

Every problem is a ``SceneError`` whose message names the file, the key path and what was found;
problems that do not stop a run (ignored keys, substituted methods) are collected as warnings.
"""
from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

from pydantic import ValidationError

from . import splishsplash as spl
from .schema import JOINT_BLOCKS, Scene


class SceneError(ValueError):
    """A scene that cannot be run, with a message for people."""


# SPlisHSPlasH keys that mean something there but nothing (yet) here: accepted, and listed in one
# warning ("keys without effect") so that a scene never seems to do what it does not.
KNOWN_IGNORED = {
    "Configuration": {"numberOfStepsPerRenderUpdate", "velocityUpdateMethod",
                      "enableZSort", "enableRigidBodyExport", "enableRigidBodyVTKExport", "renderWalls",
                      "cameraPosition", "cameraLookat", "pause", "pauseAt",
                      "enableAsyncExport", "enableObjectSplitting", "sim2D"},
    "Materials": {"colorMapType", "colorField", "renderMinValue", "renderMaxValue", "vorticity", "viscosityOmega",
                  "inertiaInverse", "kinematicViscosity", "kinetmaticViscosity"},
    "RigidBodies": {"color", "mapThickness", "mapResolution", "samplingMode", "invertSDF", "isStatic",
                    "collisionObjectType", "collisionObjectScale", "testMesh", "particleFile"},
    "FluidBlocks": {"visMesh", "mode"},
    "FluidModels": {"visMesh", "mode", "resolutionSDF", "denseMode"},
    "Emitters": {"useBoundary"},
    "": {"Simulation", "cameraPosition", "cameraLookat"},
}
# flat solver keys that SPlisHSPlasH puts straight into Configuration


@dataclass
class LoadedScene:
    scene: Scene
    base_dir: Path
    source: str
    warnings: list[str] = field(default_factory=list)
    raw: dict = field(default_factory=dict)          # the JSON with the overrides applied


def builtin_dir() -> Path:
    return Path(str(resources.files("rankine") / "scenes"))


def builtin_scenes() -> dict[str, Path]:
    return {p.stem: p for p in sorted(builtin_dir().glob("*.json"))}


class _NonFinite(ValueError):
    def __init__(self, token):
        self.token = token


def _no_constant(token):
    raise _NonFinite(token)


def read_json(path: Path) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read scene file ({exc.strerror})") from None
    try:
        data = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}: line {exc.lineno}, column {exc.colno}: not valid JSON ({exc.msg})") from None
    except _NonFinite as exc:
        pos = re.search(rf"(?<![\w\"]){re.escape(exc.token)}", text)
        line = text.count("\n", 0, pos.start()) + 1 if pos else "?"
        raise SceneError(f"{path}: line {line}: {exc.token} is not a number a scene may hold") from None
    except RecursionError:
        raise SceneError(f"{path}: nested too deeply to be a scene file") from None
    if not isinstance(data, dict):
        raise SceneError(f"{path}: a scene file must hold a JSON object, found {type(data).__name__}")
    return data


def parse_value(text: str) -> Any:
    """A --set value: JSON if it parses (numbers, lists, true/false), else the plain string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _key_parts(key: str) -> list[str]:
    """Split a --set path at dots, keeping block names that contain dots ("Wang et al. 2020") whole."""
    from .schema import VORTICITY_BLOCKS

    dotted = sorted(VORTICITY_BLOCKS.values(), key=len, reverse=True)
    parts, rest = [], key
    while rest:
        name = next((d for d in dotted if rest == d or rest.startswith(d + ".")), None)
        if name is None:
            name = rest.split(".", 1)[0]
        parts.append(name)
        rest = rest[len(name) + 1:]
    if key.endswith("."):
        parts.append("")
    return parts


def apply_override(data: dict, key: str, value: Any) -> None:
    """Set ``Configuration.particleRadius``, ``FluidBlocks.0.end`` or
    ``Materials.0.Wang et al. 2020.beta`` style paths in place."""
    parts = _key_parts(key)
    if not key or any(p == "" for p in parts):
        raise SceneError(f"--set {key}: not a key path (use Block.key or Block.index.key)")
    node: Any = data
    for depth, p in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not p.isdigit() or int(p) >= len(node):
                raise SceneError(f"--set {key}: {where} is not an index of a list of {len(node)}")
            if last:
                node[int(p)] = value
            else:
                node = node[int(p)]
        elif isinstance(node, dict):
            if last:
                node[p] = value
            else:
                if p not in node:
                    node[p] = {}
                node = node[p]
        else:
            raise SceneError(f"--set {key}: {'.'.join(parts[:depth])} is a value, not a block")


def parse_overrides(items: Iterable[str] | dict | None) -> list[tuple[str, Any]]:
    if not items:
        return []
    if isinstance(items, dict):
        return list(items.items())
    out = []
    for it in items:
        if "=" not in it:
            raise SceneError(f"--set {it!r}: expected KEY=VALUE, e.g. Configuration.particleRadius=0.03")
        k, v = it.split("=", 1)
        out.append((k.strip(), parse_value(v.strip())))
    return out


def _into_block(parent: dict, name: str, entries: dict):
    """Merge ``entries`` into the block parent[name]; an entry already in the block wins."""
    block = parent.setdefault(name, {})
    if isinstance(block, dict):
        for k, v in entries.items():
            block.setdefault(k, v)


def _normalise(data: dict) -> dict:
    """SPlisHSPlasH writes solver and vorticity-method settings flat in Configuration and in the
    material; they go into their blocks (an entry in the block wins). A flat solver key goes to
    every solver block that has it, so one scene runs with any simulationMethod; a flat material key
    goes to the selected vorticity method's block ("vorticity" means nu_t, epsilon or the refinement
    coefficient depending on the method)."""
    from .schema import ConfigBlock, VORTICITY_BLOCKS, VORTICITY_PARAMS, block_keys
    from .splishsplash import method_name

    data = copy.deepcopy(data)
    cfg = data.get("Configuration")
    if isinstance(cfg, dict):
        solvers = {name: block_keys(ConfigBlock.model_fields[name].annotation) for name in ("DFSPH", "IISPH", "WCSPH")}
        flat = {k: cfg.pop(k) for k in list(cfg) if any(k in keys for keys in solvers.values())}
        for name, keys in solvers.items():
            mine = {k: v for k, v in flat.items() if k in keys}
            if mine:
                _into_block(cfg, name, mine)
        rho0 = cfg.get("density0")
        if rho0 is not None and "Materials" not in data:           # the default material gets it
            ids = [b.get("id", "Fluid") for k in ("FluidBlocks", "FluidModels", "Emitters")
                   for b in (data.get(k) or []) if isinstance(b, dict)]
            data["Materials"] = [{"id": ids[0] if ids else "Fluid"}]
        if rho0 is not None and isinstance(data.get("Materials"), list):
            for m in data["Materials"]:
                if isinstance(m, dict):
                    m.setdefault("density0", rho0)
    mats = data.get("Materials")
    if isinstance(mats, list):
        for m in mats:
            if not isinstance(m, dict):
                continue
            block = m.get("Standard viscosity")
            if isinstance(block, dict):
                for k in ("viscosity", "viscosityBoundary"):
                    if k in block:
                        m.setdefault(k, block[k])
            try:
                method = method_name(m.get("vorticityMethod", 0), "vorticityMethod")
            except ValueError:
                continue                         # reported by validation, with its place
            if method in VORTICITY_PARAMS:
                keys = block_keys(VORTICITY_PARAMS[method])
                flat = {k: m.pop(k) for k in list(m) if k in keys}
                if flat:
                    _into_block(m, VORTICITY_BLOCKS[method], flat)
    return data


def _format_validation(exc: ValidationError, source: str) -> str:
    lines = []
    for e in exc.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"].removeprefix("Value error, ")
        found = e.get("input")
        text = json.dumps(found, default=str)
        shown = "" if isinstance(found, (dict, list)) and len(text) > 60 else f" (found {text})"
        if e["type"] == "missing":
            shown = ""
        lines.append(f"{loc}: {msg}{shown}")
    return f"{source}: " + "; ".join(lines)         # one line, every problem of the file


def _unknown_keys(model, path: str, section: str, out: list[str], no_effect: list[str]):
    """Warn about keys no model field explains: unknown ones, and SPlisHSPlasH's (KNOWN_IGNORED) that
    have no effect here (collected in ``no_effect``)."""
    from pydantic import BaseModel

    ignored = KNOWN_IGNORED.get(section, set())
    blocks = set(spl.BLOCKS) if section == "Materials" else set()      # warned about by _unselected_blocks
    for k in getattr(model, "model_extra", None) or {}:
        where = f"{path + '.' if path else ''}{k}"
        if k in ignored:
            no_effect.append(where)
        elif k not in blocks and k not in ("comment", "description", "variants"):   # free text anywhere
            out.append(f"unknown key {where} (ignored)")
    for name in type(model).model_fields:
        val = getattr(model, name)
        sub = f"{path}.{name}" if path else name
        items = list(enumerate(val)) if isinstance(val, list) else [(None, val)]
        for i, item in items:
            if isinstance(item, BaseModel):
                _unknown_keys(item, sub if i is None else f"{sub}.{i}", name, out, no_effect)


# SPlisHSPlasH joint and spring blocks rankine does not model: refused, never run without them
REFUSED_JOINTS = ("RigidBodyParticleBallJoints", "RigidBodySprings", "DistanceJoints", "DamperJoints", "SpringJoints")


def body_index(scene: Scene, ref) -> int | None:
    """The RigidBodies index a joint's bodyID names: the body with that ``id``, or (no body has an id) the
    index itself."""
    ids = [rb.id for rb in scene.RigidBodies]
    if any(i is not None for i in ids):
        hits = [k for k, i in enumerate(ids) if i is not None and str(i) == str(ref)]
        return hits[0] if hits else None
    return int(ref) if isinstance(ref, int) and 0 <= ref < len(ids) else None


def _bodies_and_joints(scene: Scene, source: str, warnings: list[str]):
    """Dynamic bodies and joints: what cannot run is refused; keys that do nothing are named."""
    for name in REFUSED_JOINTS:
        if (scene.model_extra or {}).get(name):
            raise SceneError(f"{source}: {name}: not supported (supported joints: {', '.join(JOINT_BLOCKS)})")
    for i, rb in enumerate(scene.RigidBodies):
        if rb.isDynamic and rb.animated:
            raise SceneError(f"{source}: RigidBodies.{i}: a body is either dynamic (isDynamic, moved by the fluid) "
                             "or animated (animation), not both")
        if rb.isDynamic and (rb.isWall or rb.mapInvert):
            raise SceneError(f"{source}: RigidBodies.{i}.isDynamic: a wall (isWall / mapInvert: the fluid inside it) "
                             "cannot be dynamic")
    for block, k, j in scene.joints():
        for key in ("bodyID1", "bodyID2"):
            if body_index(scene, getattr(j, key)) is None:
                raise SceneError(f"{source}: {block}.{k}.{key}: no RigidBodies entry has id {getattr(j, key)!r}")
        if body_index(scene, j.bodyID1) == body_index(scene, j.bodyID2):
            raise SceneError(f"{source}: {block}.{k}: bodyID1 and bodyID2 name the same body")
    dynamic = any(rb.isDynamic for rb in scene.RigidBodies)
    idle = []
    for i, rb in enumerate(scene.RigidBodies):
        keys = () if rb.isDynamic else ("density", "velocity", "angularVelocity")
        keys += () if dynamic else ("friction", "restitution")
        idle += [f"RigidBodies.{i}.{key}" for key in keys if key in rb.model_fields_set]
    if idle:
        warnings.append("keys without effect (only dynamic bodies have a mass, a velocity and contacts; friction and "
                        "restitution act in contacts with dynamic bodies): " + ", ".join(idle))


def _unsupported(scene: Scene, source: str, warnings: list[str]):
    from .. import pressure, registry  # noqa: F401  (importing pressure registers the solvers)
    from ..pressure.wcsph_becker2007 import sound_speed

    cfg = scene.Configuration
    if cfg.simulationMethod not in registry.names("pressure"):
        raise SceneError(f"{source}: Configuration.{spl.refusal('simulationMethod', cfg.simulationMethod)}")
    if cfg.boundaryHandlingMethod != "akinci2012":
        warnings.append(f"Configuration.boundaryHandlingMethod "
                        f"{spl.describe('boundaryHandlingMethod', cfg.boundaryHandlingMethod)}"
                        " is not implemented; the walls are sampled with Akinci et al. 2012 boundary particles "
                        "(boundaryHandlingMethod 0) instead")
    if (cfg.model_extra or {}).get("sim2D"):
        raise SceneError(f"{source}: Configuration.sim2D: 2-D simulation is not supported")
    if cfg.simulationMethod == "wcsph" and cfg.cflMethod == 0 and scene.FluidBlocks:
        c = sound_speed(cfg.WCSPH.stiffness, cfg.WCSPH.exponent, scene.material(scene.fluid_id()).density0)
        limit = 0.4 * 2 * cfg.particleRadius / c
        if cfg.timeStepSize > limit:
            warnings.append(f"Configuration.timeStepSize {cfg.timeStepSize:g} s is above WCSPH's acoustic limit "
                            f"0.4 (2r) / c = {limit:.3g} s (speed of sound c = {c:.3g} m/s); it will likely blow up "
                            "(use cflMethod 1, which accounts for c)")
    if scene.AnimationFields:
        raise SceneError(f"{source}: AnimationFields: not supported (use Emitters, or an animated RigidBody)")
    _bodies_and_joints(scene, source, warnings)
    for i, m in enumerate(scene.Materials):
        for key in METHOD_KEYS:
            name = getattr(m, key)
            if not spl.is_implemented(key, name):
                raise SceneError(f"{source}: Materials.{i}.{spl.refusal(key, name)}")
        _unselected_blocks(m, i, warnings)
        if m.vorticityMethod == "rankine":
            _rankine_stability(scene, m, i, warnings)
    ids = {b.id for b in [*scene.FluidBlocks, *scene.FluidModels, *scene.Emitters]}
    if len(ids) > 1:
        raise SceneError(f"{source}: FluidBlocks/FluidModels/Emitters: several fluid phases ({', '.join(sorted(ids))}) "
                         "are not supported; give every block the same id")
    for i, b in enumerate(scene.FluidBlocks):
        if b.denseMode != 0:
            warnings.append(f"FluidBlocks.{i}.denseMode {b.denseMode} is sampled as the regular lattice (0)")
    for i, rb in enumerate(scene.RigidBodies):
        if rb.isAnimated and rb.animation is None:
            warnings.append(f"RigidBodies.{i}.isAnimated: no 'animation' block; SPlisHSPlasH moves such bodies from a "
                            "script, which rankine does not run, so the body stays where it is (add an 'animation')")
    if not (scene.FluidBlocks or scene.FluidModels or scene.Emitters):
        raise SceneError(f"{source}: the scene has no fluid (no FluidBlocks, FluidModels or Emitters)")


METHOD_KEYS = ("viscosityMethod", "vorticityMethod", "surfaceTensionMethod", "dragMethod", "elasticityMethod")


def _unselected_blocks(m, i: int, warnings: list[str]):
    """A material's parameter block of a method it does not select has no effect: say so."""
    fields = type(m).model_fields
    given = set(m.model_extra or {}) | {fields[n].alias for n in m.model_fields_set if n in fields and fields[n].alias}
    for block in sorted(given & set(spl.BLOCKS)):
        key, method = spl.BLOCKS[block]
        wanted, chosen = spl.method_name(method, key), getattr(m, key)
        if chosen != wanted:
            warnings.append(f"Materials.{i}.{block}: the parameters of {key} {spl.describe(key, wanted)} have no "
                            f"effect: the material selects {key} {spl.describe(key, chosen)}")


def _rankine_stability(scene: Scene, m, i: int, warnings: list[str]):
    """Warn when the Rankine refinement's stability limits act at the largest step the scene can take
    (turbulence/rankine_wang2020.py: the largest per-step gain and the eq. 2 diffusion number)."""
    from ..turbulence.rankine_wang2020 import (GAIN_BOUND, GAIN_TARGET, core_radius, gain_bound,
                                               ideal_viscosity, stable_core_radius)
    from ..turbulence.vorticity import stable_diffusion

    cfg = scene.Configuration
    p = m.rankine
    dt = cfg.timeStepSize if cfg.cflMethod == 0 else max(cfg.cflMaxTimeStepSize, cfg.timeStepSize)
    d = 2.0 * cfg.particleRadius
    where = f"Materials.{i}.Wang et al. 2020"
    rc = core_radius(p.beta, p.kinematicViscosity, dt)
    g = gain_bound(rc, d)
    if g > GAIN_TARGET:
        stable = stable_core_radius(d)
        head = (f"{where}: r_c = beta sqrt(4 alpha nu dt) = {rc * 1e3:.3g} mm at dt = {dt:g} s would put back up to "
                f"{g:.2f}x the vorticity lost per step (largest gain {GAIN_BOUND} (r_c/d)^2, d = {d:g} m)")
        if p.limitCoreRadius:
            warnings.append(f"{head}; r_c is limited to {stable * 1e3:.3g} mm, where it is {GAIN_TARGET:g} "
                            f"({stable / rc:.0%} of r_c, as if beta = {p.beta * stable / rc:.3g}). "
                            "limitCoreRadius: false turns the limit off")
        else:
            warnings.append(f"{head} and limitCoreRadius is false: above {GAIN_TARGET:g} more is put back than was "
                            f"lost (the signed deltaOmega grows above 2; r_c <= {stable * 1e3:.3g} mm keeps it at "
                            f"{GAIN_TARGET:g})")
    viscous = (m.viscosityMethod in ("standard", "xsph") and m.viscosity > 0) or m.xsph > 0
    if p.deltaOmega == "lost" and p.limitEnergy == "none" and not viscous:
        warnings.append(f"{where}: the material has no viscosity: the large-scale energy SPH loses then stays in "
                        "particle-scale motion that nothing damps, and giving the vorticity back adds energy (a closed "
                        "vortex box gained 30 % in 0.6 s at beta 0.6). Give the material a viscosity (SPlisHSPlasH's "
                        "scenes use 0.01 m^2/s) or keep limitEnergy's budget ('step' or 'particle')")
    nu = ideal_viscosity(p, m.viscosity if m.viscosityMethod == "standard" else 0.0)
    nu_max = stable_diffusion(d, dt)
    if p.idealModel == "eq2" and nu > nu_max:
        ratio = nu * dt / d ** 2
        head = (f"{where}: eq. 2's explicit diffusion nu dt / d^2 = {ratio:.3g} (nu = {nu:g} m^2/s, dt = {dt:g} s) "
                "is above the stable 0.134")
        if p.limitDiffusion:
            warnings.append(f"{head} (with a margin: 0.067); nu in eq. 2 is limited to {nu_max:.3g} m^2/s. "
                            "limitDiffusion: false turns the limit off")
        else:
            warnings.append(f"{head} and limitDiffusion is false: the ideal vorticity can oscillate and grow")


def load_scene(source: str | Path | dict, overrides: Iterable[str] | dict | None = None,
               base_dir: str | Path | None = None, name: str | None = None) -> LoadedScene:
    """Load a scene from a file path, a built-in scene name or a dict, with overrides applied.
    For a dict, mesh paths are relative to ``base_dir`` (default: the working directory) and
    messages call it ``name``."""
    if isinstance(source, dict):
        data, base, name = copy.deepcopy(source), Path(base_dir or Path.cwd()), name or "<scene>"
    else:
        p = Path(source)
        builtins = builtin_scenes()
        if not p.exists() and str(source) in builtins:
            p = builtins[str(source)]
        elif not p.exists():
            raise SceneError(f"{source}: no such scene file, and not a built-in scene "
                             f"(built-in: {', '.join(builtins)})")
        data, base, name = read_json(p), p.resolve().parent, str(p)
    for k, v in parse_overrides(overrides):
        apply_override(data, k, v)
    warnings: list[str] = []
    norm = _normalise(data)
    try:
        scene = Scene.model_validate(norm)
    except ValidationError as exc:
        raise SceneError(_format_validation(exc, name)) from None
    no_effect: list[str] = []
    _unknown_keys(scene, "", "", warnings, no_effect)
    if no_effect:
        warnings.append("SPlisHSPlasH keys without effect in rankine (accepted, ignored): " + ", ".join(no_effect))
    _unsupported(scene, name, warnings)
    return LoadedScene(scene=scene, base_dir=base, source=name, warnings=warnings, raw=data)
