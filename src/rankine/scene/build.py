"""Scene -> Simulation: sample the fluid and the walls, pick the solver and the stages."""
from __future__ import annotations

import numpy as np

from .. import backend, registry
from ..forces.gravity import Gravity
from ..forces.viscosity_standard import StandardViscosity
from ..forces.xsph import XSPH
from ..geometry import shapes
from ..geometry.mesh import GeometryError, load_mesh, offset_surface, place
from ..geometry.sampling import inside_mesh, lattice_box, lattice_in_mesh, rotation_matrix, sample_surface
from ..geometry.triangles import close_pairs, is_watertight, merge_vertices
from ..io.points import PointFileError, is_particle_file, read_points
from .. import pressure  # noqa: F401  (registers the pressure solvers)
from .load import LoadedScene, SceneError, load_scene

# Peak resident memory per fluid particle, measured: the stirring scene (1.48M fluid particles,
# 0.44M boundary samples) peaks at 1.97 GB RSS (benchmarks/results_2026-12-14_cpu2_scenes.txt).
# 1.3 kB measured on the 1.48M stirring scene, plus the fluid-fluid list's room (4 entries, 92 B)
BYTES_PER_PARTICLE = 1400
BYTES_PER_SAMPLE = 200           # a boundary sample: 6 fields, its grid entry, mesh sampling
# Akinci samples are placed this many particle radii behind a wall's surface (into the solid).
# A lattice of spacing 2r whose first layer is r from a flat single-layer Akinci wall reaches rest
# density when that layer is 2.2 r from the samples (the boundary sum equals the one missing
# lattice layer, 150 of 1000 kg/m^3; tests/unit/test_boundary.py), so fluid that fills a container
# up to its walls, as SPlisHSPlasH scenes do, starts at rest density and rests on the surface.
WALL_OFFSET_RADII = 1.2
# No fluid is generated closer than this many radii to a boundary sample. The lattice then leaves
# gaps between 1.2 r and 3.2 r, on average the 2.2 r at which a flat Akinci wall holds a lattice at
# rest density. A wider clearance leaves voids along submerged obstacles that the hydrostatic head
# collapses at sqrt(2 g depth) (measured: 2 m/s under a stick 0.5 m deep with a 2 r clearance).
FLUID_CLEARANCE_RADII = 1.2
# Walls (isWall / mapInvert) are sampled this many particle radii apart unless samplingSpacing says
# otherwise, as SPlisHSPlasH samples its Akinci boundaries (maxDistance 1.5 r): on a flat wall the
# boundary sum at 2.2 r is the same as at spacing r (within 0.1 % of rho0 at every lateral position,
# tests/unit/test_boundary.py), with 2.2x fewer samples to walk. Obstacles keep spacing r: at 1.5 r the
# gaps between the samples of a curved surface let the clearance rule below keep fluid 0.75 r from it.
WALL_SPACING_RADII = 1.5
# Dynamic bodies' samples sit WALL_OFFSET_RADII r inside their surface too, for the same reason: fluid at rest
# density then rests on the body's surface, so the volume the body displaces is its mesh's and Archimedes'
# buoyancy comes out right (at offset 0 the fluid keeps about r away and a submerged box of 0.2 x 0.1 x
# 0.12 m got 1.54x its buoyancy at r = 0.01 m; at 1.2 r, 0.97x). A thin body keeps at least half its
# thickness: the offset is at most this share of its smallest extent.
DYNAMIC_OFFSET_SHARE = 0.25


def available_memory() -> int:
    """Bytes this process can still allocate: MemAvailable (Linux), else physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        import os
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 40


class MemoryBudget:
    """Refuses, before anything is allocated, a scene whose particles would not fit in memory
    (MemAvailable, or the environment's RANKINE_MEMORY_LIMIT_GB when smaller)."""

    def __init__(self, loaded: LoadedScene, r: float):
        import os

        self.loaded, self.r = loaded, r
        self.available = available_memory()
        cap = os.environ.get("RANKINE_MEMORY_LIMIT_GB")
        if cap:
            try:
                self.available = min(self.available, int(float(cap) * 2**30))
            except ValueError:
                raise SceneError(f"RANKINE_MEMORY_LIMIT_GB={cap!r} is not a number of GiB") from None
        self.bytes = 0.0

    def add(self, count: float, where: str, per: int = BYTES_PER_PARTICLE, what: str = "particles"):
        if not np.isfinite(count):
            raise SceneError(f"{self.loaded.source}: {where}: the particle count is not finite (check its size and "
                             f"particleRadius {self.r} m)")
        self.bytes += float(count) * per
        if self.bytes > self.available:
            raise SceneError(f"{self.loaded.source}: {where}: {count:,.0f} {what} at particleRadius {self.r} m; the "
                             f"scene needs about {self.bytes / 2**30:,.3g} GiB of memory, "
                             f"{self.available / 2**30:,.3g} GiB are available; enlarge particleRadius or shrink "
                             "the scene")


def _spin(x, v0, w, centre):
    return np.asarray(v0, float) + np.cross(np.asarray(w, float), x - centre)


# A block face this close to a wall's surface (in particle radii) is taken to be against it: a gap
# narrower than a particle cannot hold fluid, and the water would fall or spread into it at the start.
SNAP_RADII = 2.0


def wall_surfaces(loaded: LoadedScene, bx: np.ndarray, bbody: np.ndarray, r: float):
    """(samples, outward offset [m]) of the walls: where their surface is, sample by sample."""
    offsets = np.zeros(len(bx))
    is_wall = np.zeros(len(bx), dtype=bool)
    for i, rb in enumerate(loaded.scene.RigidBodies):
        if rb.isWall or rb.mapInvert:
            mine = bbody == i
            is_wall |= mine
            offsets[mine] = rb.boundaryOffset if rb.boundaryOffset is not None else WALL_OFFSET_RADII * r
    return bx[is_wall], offsets[is_wall]


def snap_to_walls(lo, hi, walls, r: float):
    """Move each face of the box [lo, hi] that lies within SNAP_RADII r of a wall's surface onto that
    surface (the samples must cover the face's middle part). Returns (lo, hi, anchor, moved): the
    lattice is anchored to a face at a wall (anchor -1 / +1 per axis; 0: centred, both or neither)
    and ``moved`` lists the faces that moved, as (axis, side, old, new)."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    anchor, moved = [0, 0, 0], []
    samples, offsets = walls
    if len(samples) == 0:
        return lo, hi, anchor, moved
    at_wall = {}
    for k in range(3):
        j = [a for a in range(3) if a != k]
        mid_lo = np.where(hi[j] - lo[j] > 4 * r, lo[j] + 2 * r, 0.5 * (lo[j] + hi[j]))
        mid_hi = np.where(hi[j] - lo[j] > 4 * r, hi[j] - 2 * r, 0.5 * (lo[j] + hi[j]))
        lateral = np.all((samples[:, j] >= mid_lo - r) & (samples[:, j] <= mid_hi + r), axis=1)
        for side, face, sign in ((-1, lo[k], -1.0), (1, hi[k], 1.0)):
            surface = samples[:, k] - sign * offsets          # walls' samples lie behind their surface
            near = lateral & (sign * (surface - face) > -r) & (sign * (surface - face) <= SNAP_RADII * r)
            if not near.any():
                continue
            # the samples must cover the face: every 2r cell of its middle part has one
            cells = np.floor((samples[near][:, j] - (mid_lo - r)) / (2 * r)).astype(np.int64)
            need = np.maximum(np.floor((mid_hi - mid_lo + 2 * r) / (2 * r)).astype(np.int64), 1)
            have = len({tuple(c) for c in cells if np.all((c >= 0) & (c < need))})
            if have < 0.9 * np.prod(need):
                continue
            wall = float(np.median(surface[near]))
            at_wall[(k, side)] = wall
            if abs(wall - face) > 1e-9:
                moved.append((k, side, float(face), wall))
    for (k, side), wall in at_wall.items():
        (lo if side < 0 else hi)[k] = wall
    for k in range(3):
        low, high = (k, -1) in at_wall, (k, 1) in at_wall
        anchor[k] = -1 if low and not high else 1 if high and not low else 0
    return lo, hi, anchor, moved


def fluid_particles(loaded: LoadedScene, r: float, budget: MemoryBudget | None = None, walls=None):
    """The lattice of every FluidBlock and the inside of every FluidModel mesh, with velocities.
    ``walls`` (wall_surfaces): a block face within SNAP_RADII r of a wall is moved onto it unless
    the block's snapToWalls is false, so that the block starts in contact (see docs/scene-format.md)."""
    scene = loaded.scene
    budget = budget or MemoryBudget(loaded, r)
    xs, vs = [], []
    for i, b in enumerate(scene.FluidBlocks):
        s, t = np.asarray(b.scale, float), np.asarray(b.translation, float)
        lo, hi = np.asarray(b.start, float) * s + t, np.asarray(b.end, float) * s + t
        if np.any(hi - lo <= 0):
            raise SceneError(f"{loaded.source}: FluidBlocks.{i}: the block has no volume (start {b.start}, "
                             f"end {b.end}, scale {b.scale})")
        anchor = (0, 0, 0)
        if walls is not None and b.snapToWalls:
            lo, hi, anchor, moved = snap_to_walls(lo, hi, walls, r)
            if moved:
                faces = ", ".join(f"{'-+'[side > 0]}{'xyz'[k]} {old:.6g} -> {new:.6g} m" for k, side, old, new in moved)
                loaded.warnings.append(f"FluidBlocks.{i}: faces within {SNAP_RADII:g} r of a wall were moved onto it "
                                       f"({faces}), so that the block starts in contact with the wall instead of "
                                       "falling or spreading into the gap; snapToWalls: false keeps the block as given")
        budget.add(np.prod(np.maximum(np.floor((hi - lo) / (2 * r)), 1)), f"FluidBlocks.{i}")
        x = lattice_box(lo, hi, 2 * r, anchor)
        xs.append(x)
        vs.append(_spin(x, b.initialVelocity, b.initialAngularVelocity, 0.5 * (lo + hi)))
    for i, fm in enumerate(scene.FluidModels):
        where = f"{loaded.source}: FluidModels.{i}.particleFile"
        path = loaded.base_dir / fm.particleFile
        if is_particle_file(path):
            x, v = _particles_from_file(loaded, i, fm, path, r, budget)
            xs.append(x)
            vs.append(v)
            continue
        try:
            v, f = load_mesh(path, where)
        except GeometryError as exc:
            raise SceneError(str(exc)) from None
        v = place(v, fm.translation, fm.scale, fm.rotationAxis, fm.rotationAngle)
        if not _watertight(v, f):
            raise SceneError(f"{where}: the mesh {fm.particleFile} is not closed (watertight), so its inside "
                             "is undefined; close it or use a FluidBlock")
        budget.add(np.prod((v.max(axis=0) - v.min(axis=0)) / (2 * r)), f"FluidModels.{i}")
        x = lattice_in_mesh(v, f, 2 * r, invert=fm.invert)
        if len(x) == 0:
            raise SceneError(f"{where}: no lattice site of spacing 2r = {2 * r:g} m lies inside the mesh; "
                             "it is smaller than a particle (check scale and particleRadius)")
        xs.append(x)
        vs.append(_spin(x, fm.initialVelocity, fm.initialAngularVelocity, x.mean(axis=0)))
    if not xs:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.concatenate(xs), np.concatenate(vs)


# A particle file whose particles lie closer than this share of 2r (median nearest neighbour) is thinned to
# the particle radius: one particle per cube of side 2r, at the mean position and velocity of those in it.
DENSE_FILE = 0.9


def _particles_from_file(loaded: LoadedScene, i: int, fm, path, r: float, budget):
    """The particles of a particle file, placed as SPlisHSPlasH places them (x' = R (S x) + t; a velocity in
    the file is rotated with them; initialVelocity and initialAngularVelocity are added)."""
    where = f"{loaded.source}: FluidModels.{i}.particleFile"
    if fm.invert:
        raise SceneError(f"{loaded.source}: FluidModels.{i}.invert: {fm.particleFile} is a particle file, which "
                         "has no inside to invert (invert applies to a closed mesh)")
    try:
        x, v = read_points(path)
    except PointFileError as exc:
        raise SceneError(f"{where}: {exc}") from None
    budget.add(len(x), f"FluidModels.{i}")
    x = place(x, fm.translation, fm.scale, fm.rotationAxis, fm.rotationAngle)
    R = rotation_matrix(fm.rotationAxis, fm.rotationAngle)
    v = (v @ R.T) if v is not None else np.zeros_like(x)
    if len(x) > 1:
        from scipy.spatial import cKDTree
        gap = float(np.median(cKDTree(x).query(x, 2)[0][:, 1]))
        if gap < DENSE_FILE * 2 * r:
            n0 = len(x)
            # cube faces half a gap before the first particle: on a regular file they fall between particles
            cell = np.floor((x - x.min(axis=0) + 0.5 * gap) / (2 * r)).astype(np.int64)
            _, inv, count = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
            inv = inv.reshape(-1)
            x = np.stack([np.bincount(inv, x[:, k]) for k in range(3)], 1) / count[:, None]
            v = np.stack([np.bincount(inv, v[:, k]) for k in range(3)], 1) / count[:, None]
            loaded.warnings.append(f"FluidModels.{i}: the particles of {fm.particleFile} lie {gap:.4g} m apart "
                                   f"(median nearest neighbour, after scale), closer than 2 particleRadius = "
                                   f"{2 * r:.4g} m; thinned from {n0:,} to {len(x):,} particles (one per cube "
                                   f"of side 2r) so that the fluid starts at about its rest density")
    v = v + _spin(x, fm.initialVelocity, fm.initialAngularVelocity, x.mean(axis=0))
    return x, v


def _watertight(v, f) -> bool:
    return is_watertight(merge_vertices(v, f)[1])


def body_mesh(loaded: LoadedScene, i: int, rb):
    """Body i's triangles as placed in the scene."""
    try:
        if rb.shape is not None:
            try:
                v, f = shapes.make(rb.shape, rb.shapeParameters)
            except (TypeError, ValueError) as exc:
                raise SceneError(f"{loaded.source}: RigidBodies.{i}.{exc}") from None
        else:
            v, f = load_mesh(loaded.base_dir / rb.geometryFile, f"RigidBodies.{i}.geometryFile")
    except GeometryError as exc:
        raise SceneError(f"{loaded.source}: {exc}") from None
    v = place(v, rb.translation, rb.scale, rb.rotationAxis, rb.rotationAngle)
    if np.linalg.det(np.diag(rb.scale)) < 0:
        f = f[:, ::-1]                   # a mirroring scale flips the winding
    return v, f


def boundary_geometry(loaded: LoadedScene, r: float, budget: MemoryBudget | None = None):
    """Samples of every body (contiguous per body), their body index and volume group, the meshes."""
    budget = budget or MemoryBudget(loaded, r)
    pts, body, group, meshes = [], [], [], []
    for i, rb in enumerate(loaded.scene.RigidBodies):
        wall = rb.isWall or rb.mapInvert
        spacing = rb.samplingSpacing or (WALL_SPACING_RADII * r if wall else r)
        v, f = body_mesh(loaded, i, rb)
        tri = v[f]
        with np.errstate(over="ignore", invalid="ignore"):     # an absurd scale: budget.add names it
            area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
        budget.add(area / spacing ** 2, f"RigidBodies.{i}", BYTES_PER_SAMPLE, "boundary samples")
        offset = rb.boundaryOffset if rb.boundaryOffset is not None else (
            WALL_OFFSET_RADII * r if wall else
            min(WALL_OFFSET_RADII * r, DYNAMIC_OFFSET_SHARE * float(np.ptp(v, axis=0).min())) if rb.isDynamic else 0.0)
        # walls hold fluid inside (solid outside: move out); obstacles hold it outside (move in)
        vs = offset_surface(v, f, offset if wall else -offset)
        p = sample_surface(vs, f, spacing, rb.sampling)
        if len(p) == 0:
            loaded.warnings.append(f"RigidBodies.{i} got no boundary samples: it is smaller than the sample spacing "
                                   f"{spacing:g} m, so the fluid will not feel it (lower particleRadius "
                                   "or enlarge the body)")
        pts.append(p)
        body.append(np.full(len(p), i))
        group.append(np.full(len(p), i + 1 if rb.animated or rb.isDynamic else 0))
        meshes.append((v, f))
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, int), np.zeros(0, int), meshes
    return np.concatenate(pts), np.concatenate(body), np.concatenate(group), meshes


def remove_fluid_in_bodies(loaded: LoadedScene, x, v, bx, meshes, r: float):
    """Drop fluid inside a closed obstacle or closer than FLUID_CLEARANCE_RADII r to a boundary
    sample (walls hold fluid 2.2 r from their samples, so fluid filling a container is kept)."""
    keep = np.ones(len(x), dtype=bool)
    clearance = FLUID_CLEARANCE_RADII * r
    if len(bx):
        fi, bj = close_pairs(x, bx, clearance)              # |x - bx| <= clearance; the rule is < clearance
        d = x[fi] - bx[bj]
        keep[fi[np.einsum("ij,ij->i", d, d) < clearance * clearance]] = False
    for i, rb in enumerate(loaded.scene.RigidBodies):
        vm, fm = meshes[i]
        if rb.isWall or rb.mapInvert or not _watertight(vm, fm):
            continue
        lo, hi = vm.min(axis=0), vm.max(axis=0)
        near = np.all((x >= lo - r) & (x <= hi + r), axis=1) & keep
        if near.any():
            keep[np.nonzero(near)[0][inside_mesh(x[near], vm, fm) < 0]] = False
    return x[keep], v[keep], int((~keep).sum())


def bodies_and_sources(loaded: LoadedScene, boundary, body_of, meshes, domain, capacity: int, material):
    """The kinematic bodies (animated RigidBodies) and the emitters and sinks of a scene; ``capacity``
    is the most fluid particles alive at once (the initial fluid plus the emitter reserve)."""
    from ..boundary.rigid import KinematicBodies, Motion, MotionError
    from ..emit.sources import Emitter, Sources

    scene, cfg = loaded.scene, loaded.scene.Configuration
    moving = []
    for i, rb in enumerate(scene.RigidBodies):
        if not rb.animated:
            continue
        idx = np.nonzero(body_of == i)[0]
        if len(idx) == 0:
            continue
        try:
            motion = Motion(rb.animation, rb.translation, f"RigidBodies.{i}.animation")
        except MotionError as exc:
            raise SceneError(f"{loaded.source}: {exc}") from None
        moving.append((i, int(idx[0]), len(idx), motion))
    placements = [(np.asarray(rb.translation, float), rotation_matrix(rb.rotationAxis, rb.rotationAngle))
                  for rb in scene.RigidBodies]
    bodies = KinematicBodies(boundary, moving, meshes, placements)
    dynamic = any(rb.isDynamic for rb in scene.RigidBodies)
    idle = [f"RigidBodies.{i}.collisionShape" for i, rb in enumerate(scene.RigidBodies)
            if rb.collisionShape != "auto" and (not dynamic or rb.isWall or rb.mapInvert)]
    if idle:
        loaded.warnings.append(f"{', '.join(idle)}: has no effect (collision shapes matter only for the contacts of "
                               "dynamic bodies, and walls collide as their triangles)")
    if dynamic:
        bodies.dynamic = dynamic_bodies(loaded, boundary, body_of, meshes, {i: m for i, _, _, m in moving})
    bodies.move(0.0)
    h = 4.0 * cfg.particleRadius
    emitters = []
    for i, e in enumerate(scene.Emitters):
        try:
            emitters.append(Emitter(e, cfg.particleRadius, h, f"Emitters.{i}", material.maxEmitterParticles))
        except ValueError as exc:
            raise SceneError(f"{loaded.source}: {exc}") from None
    reuse = (material.emitterBoxMin, material.emitterBoxMax) if material.emitterReuseParticles else None
    sources = Sources(emitters, scene.Sinks, reuse, domain, capacity)
    return bodies, sources


def dynamic_bodies(loaded: LoadedScene, boundary, body_of, meshes, motions):
    """The scene's dynamic bodies, their joints and motors, as a MuJoCo model (boundary/dynamic.py)."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise SceneError(f"{loaded.source}: RigidBodies: dynamic bodies need the 'mujoco' package, which is not "
                         "installed (pip install mujoco)") from None
    from ..boundary.dynamic import BodyModelError, DynamicBodies
    from .load import body_index

    scene = loaded.scene
    for i, rb in enumerate(scene.RigidBodies):
        if rb.isDynamic and not _watertight(*meshes[i]):
            raise SceneError(f"{loaded.source}: RigidBodies.{i}.isDynamic: the mesh is not closed (watertight), so "
                             "the body has no volume, mass or inertia; close it")
        if rb.isDynamic and not np.any(body_of == i):
            raise SceneError(f"{loaded.source}: RigidBodies.{i}.isDynamic: the body got no boundary samples, so the "
                             "fluid cannot move it (lower particleRadius or enlarge the body)")
    joints = [(block, k, j, body_index(scene, j.bodyID1), body_index(scene, j.bodyID2))
              for block, k, j in scene.joints()]
    try:
        return DynamicBodies(loaded, boundary, body_of, meshes, motions, scene.Configuration.particleRadius, joints)
    except BodyModelError as exc:
        raise SceneError(str(exc)) from None


def default_domain(x, bx, r: float, gravity):
    """Bounds of the fluid and the walls plus 8 r, and half the height again against gravity
    (room for splashes; particles leaving the domain are removed and counted)."""
    allp = np.concatenate([x, bx]) if len(bx) else x
    margin = 8 * r
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    g = np.asarray(gravity, float)
    if np.linalg.norm(g) > 0:
        k = int(np.argmax(np.abs(g)))
        room = 0.5 * (hi[k] - lo[k])
        if g[k] < 0:
            hi[k] += room
        else:
            lo[k] -= room
    return lo, hi


def turbulence_model(material, spacing: float):
    """The material's vorticity method as a stage (registered by name in turbulence/), or None."""
    from .. import turbulence  # noqa: F401  (importing it registers the models)

    if material.vorticityMethod == "none":
        return None
    return registry.get("turbulence", material.vorticityMethod).from_material(material, spacing)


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
    material = scene.material(scene.fluid_id())
    budget = MemoryBudget(loaded, r)
    if scene.Emitters:
        budget.add(material.maxEmitterParticles, f"maxEmitterParticles of material {material.id!r}")
    bx, bbody, bgroup, meshes = boundary_geometry(loaded, r, budget)
    x, v = fluid_particles(loaded, r, budget, wall_surfaces(loaded, bx, bbody, r))
    x, v, dropped = remove_fluid_in_bodies(loaded, x, v, bx, meshes, r)
    if dropped:
        loaded.warnings.append(f"{dropped} fluid particles inside a body or closer than {FLUID_CLEARANCE_RADII:g} r "
                               "to its boundary samples were not generated")
    if len(x) == 0 and not scene.Emitters:
        raise SceneError(f"{loaded.source}: no fluid particle is left outside the bodies")
    if cfg.domain is not None:
        lo, hi = np.asarray(cfg.domain[0], float), np.asarray(cfg.domain[1], float)
    else:
        extra = [np.asarray(e.translation, float)[None] for e in scene.Emitters]
        lo, hi = default_domain(np.concatenate([x, *extra]), bx, r, cfg.gravitation)
    cells = np.prod(np.floor((hi - lo) / (4 * r)) + 1)
    budget.add(2 * cells, "Configuration.domain (the search grid of the fluid and of the boundary)", 8, "grid cells")
    backend.ensure_room()      # quadrants' field-tree limit: start afresh when nothing alive holds fields
    solver_cls = registry.get("pressure", cfg.simulationMethod)
    solver = solver_cls(getattr(cfg, solver_cls.block))
    capacity = len(x) + (material.maxEmitterParticles if scene.Emitters else 0)
    backend.collect()          # earlier Simulations' fields back to the pool (their compiled kernels with them)
    sim = Simulation(x=x, v=v, particle_radius=r, rho0=material.density0, gravity=cfg.gravitation,
                     boundary_points=bx, boundary_body=bbody, boundary_group=bgroup, solver=solver,
                     stages=stages_for(scene, material), config=cfg, domain=(lo, hi), meshes=meshes,
                     sort_interval=cfg.sortInterval, scene=loaded, capacity=capacity,
                     mass_factor=cfg.particleMassFactor)
    sim.bodies, sim.sources = bodies_and_sources(loaded, sim.boundary, bbody, meshes, (lo, hi), capacity, material)
    sim.sensors = pressure_sensors(loaded, sim)
    return sim


def pressure_sensors(loaded: LoadedScene, sim) -> list[dict]:
    """The scene's PressureSensors, each wall sensor with its wall's samples (post.probes.wall_sensor)."""
    if not loaded.scene.PressureSensors:
        return []
    from ..post.probes import wall_sensor
    out, xb = [], sim.boundary.set.numpy("x")
    for k, s in enumerate(loaded.scene.PressureSensors):
        name = s.name or f"S{k}"
        if any(name == o["name"] for o in out) or "," in name or '"' in name:
            raise SceneError(f"{loaded.source}: PressureSensors.{k}.name: {name!r} is used twice or holds a comma "
                             "or a quote (it names a column of sensors.csv)")
        wall = None
        if s.normal is not None:
            if np.linalg.norm(s.normal) == 0:
                raise SceneError(f"{loaded.source}: PressureSensors.{k}.normal: the normal is zero")
            try:
                wall = wall_sensor(xb, s.position, s.normal, s.radius if s.radius is not None else sim.h / 2, sim.h)
            except ValueError as exc:
                raise SceneError(f"{loaded.source}: PressureSensors.{k}: {exc}; put it on a wall's face, or leave "
                                 "out normal for a point in the fluid") from None
        out.append({"name": name, "position": list(s.position), "wall": wall})
    return out
