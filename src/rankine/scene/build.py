"""Scene -> Simulation: sample the fluid and the walls, pick the solver and the stages."""
from __future__ import annotations

import numpy as np

from .. import registry
from ..forces.gravity import Gravity
from ..forces.viscosity_standard import StandardViscosity
from ..forces.xsph import XSPH
from ..geometry.mesh import GeometryError, box_mesh, load_mesh, offset_surface, place
from ..geometry.sampling import lattice_box, sample_surface
from .. import pressure  # noqa: F401  (registers the pressure solvers)
from .load import LoadedScene, SceneError, load_scene

MAX_PARTICLES = 50_000_000
# Akinci samples are placed this many particle radii behind a wall's surface (into the solid).
# A lattice of spacing 2r whose first layer is r from a flat single-layer Akinci wall reaches rest
# density when that layer is 2.2 r from the samples (the boundary sum equals the one missing
# lattice layer, 150 of 1000 kg/m^3; tests/unit/test_boundary.py), so fluid that fills a container
# up to its walls, as SPlisHSPlasH scenes do, starts at rest density and rests on the surface.
WALL_OFFSET_RADII = 1.2


def fluid_particles(scene, r: float):
    xs, vs = [], []
    for i, b in enumerate(scene.FluidBlocks):
        s, t = np.asarray(b.scale, float), np.asarray(b.translation, float)
        lo, hi = np.asarray(b.start, float) * s + t, np.asarray(b.end, float) * s + t
        est = np.prod(np.maximum(np.floor((hi - lo) / (2 * r)), 1))
        if est > MAX_PARTICLES:
            raise SceneError(f"FluidBlocks.{i}: {est:,.0f} particles at particleRadius {r} m is more than "
                             f"this machine can hold ({MAX_PARTICLES:,}); enlarge particleRadius")
        x = lattice_box(lo, hi, 2 * r)
        c = 0.5 * (lo + hi)
        v = np.asarray(b.initialVelocity, float) + np.cross(np.asarray(b.initialAngularVelocity, float), x - c)
        xs.append(x)
        vs.append(v)
    return np.concatenate(xs), np.concatenate(vs)


def boundary_geometry(loaded: LoadedScene, r: float):
    pts, body, meshes = [], [], []
    for i, rb in enumerate(loaded.scene.RigidBodies):
        where = f"RigidBodies.{i}.geometryFile"
        try:
            if rb.shape == "box":
                v, f = box_mesh([-0.5] * 3, [0.5] * 3)
            else:
                v, f = load_mesh(loaded.base_dir / rb.geometryFile, where)
        except GeometryError as exc:
            raise SceneError(f"{loaded.source}: {exc}") from None
        v = place(v, rb.translation, rb.scale, rb.rotationAxis, rb.rotationAngle)
        if np.linalg.det(np.diag(rb.scale)) < 0:
            f = f[:, ::-1]                   # a mirroring scale flips the winding
        offset = rb.boundaryOffset if rb.boundaryOffset is not None else (
            WALL_OFFSET_RADII * r if (rb.isWall or rb.mapInvert) else 0.0)
        # walls hold fluid inside (solid outside: move out); obstacles hold it outside (move in)
        vs = offset_surface(v, f, offset if (rb.isWall or rb.mapInvert) else -offset)
        p = sample_surface(vs, f, rb.samplingSpacing or r)
        pts.append(p)
        body.append(np.full(len(p), i))
        meshes.append((v, f))
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, int), meshes
    return np.concatenate(pts), np.concatenate(body), meshes


def turbulence_model(material, spacing: float):
    """The material's vorticity method as a stage, or None."""
    from ..turbulence.micropolar_bender2017 import Micropolar
    from ..turbulence.rankine_wang2020 import RankineRefinement
    from ..turbulence.vorticity_confinement import VorticityConfinement
    from ..turbulence.vorticity_refinement_liu2021 import VorticityRefinement

    method, p = material.vorticityMethod, material.vorticity_params()
    if method == "none":
        return None
    if method == "rankine":
        return RankineRefinement(p, spacing)
    return {"micropolar": Micropolar, "vorticity_confinement": VorticityConfinement,
            "vorticity_refinement": VorticityRefinement}[method](p)


def stages_for(scene, material) -> list:
    """Gravity (it starts the accelerations), the turbulence model (the first non-pressure model, as
    in SPlisHSPlasH), viscosity, XSPH."""
    stages = [Gravity(scene.Configuration.gravitation)]
    model = turbulence_model(material, 2.0 * scene.Configuration.particleRadius)
    if model is not None:
        stages.append(model)
    elif scene.Configuration.computeVorticity:
        from ..diagnostics.vorticity import VorticityDiagnostic
        stages.append(VorticityDiagnostic())
    if material.viscosityMethod == "standard" and (material.viscosity > 0 or material.viscosityBoundary > 0):
        stages.append(StandardViscosity(material.viscosity, material.viscosityBoundary))
    if material.viscosityMethod == "xsph" and (material.viscosity > 0 or material.viscosityBoundary > 0):
        stages.append(XSPH(material.viscosity, material.viscosityBoundary))
    if material.xsph > 0 or material.xsphBoundary > 0:
        stages.append(XSPH(material.xsph, material.xsphBoundary))
    return stages


def build(loaded: LoadedScene | dict | str, overrides=None):
    """Make a Simulation from a loaded scene (or anything load_scene accepts)."""
    from ..sim.simulation import Simulation

    if not isinstance(loaded, LoadedScene):
        loaded = load_scene(loaded, overrides)
    scene = loaded.scene
    cfg = scene.Configuration
    r = cfg.particleRadius
    material = scene.material(scene.FluidBlocks[0].id)
    x, v = fluid_particles(scene, r)
    bx, bbody, meshes = boundary_geometry(loaded, r)
    if cfg.domain is not None:
        lo, hi = np.asarray(cfg.domain[0], float), np.asarray(cfg.domain[1], float)
    else:
        allp = np.concatenate([x, bx]) if len(bx) else x
        margin = 8 * r
        lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    solver_cls = registry.get("pressure", cfg.simulationMethod)
    solver = solver_cls(getattr(cfg, solver_cls.block))
    return Simulation(x=x, v=v, particle_radius=r, rho0=material.density0, gravity=cfg.gravitation,
                      boundary_points=bx, boundary_body=bbody, solver=solver, stages=stages_for(scene, material),
                      config=cfg, domain=(lo, hi), meshes=meshes, sort_interval=cfg.sortInterval, scene=loaded)
