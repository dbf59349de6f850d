"""Procedural closed meshes for scenes (unit size; a body's ``scale`` sizes them).

sphere      radius 1 about the origin
hemisphere  radius 1, flat side on y = 0, dome towards +y (the tunnel scene's obstacle)
cylinder    radius 1, y in [-0.5, 0.5] (the stirring stick)
propeller   a hub and N pitched blades about the y axis, radius 1 (the propeller scene)
box         [-0.5, 0.5]^3
All are watertight with outward normals, so they can be sampled as obstacles or filled with fluid.
"""
from __future__ import annotations

import math

import numpy as np

from . import triangles
from .sampling import rotation_matrix

SEGMENTS = 64           # around the circumference
PROPELLER_DEFAULTS = {"blades": 3, "pitch": 0.5, "hubRadius": 0.2, "hubHeight": 0.3, "bladeWidth": 0.35,
                      "bladeThickness": 0.06}


def _trimesh(v, f):
    import trimesh
    return trimesh.Trimesh(vertices=v, faces=f, process=True)


def hemisphere(segments: int = SEGMENTS):
    rings = max(segments // 4, 4)
    verts = [[0.0, 1.0, 0.0]]                        # pole
    for k in range(1, rings + 1):                    # rings from the pole down to the equator
        th = 0.5 * math.pi * k / rings
        y, rr = math.cos(th), math.sin(th)
        for s in range(segments):
            ph = 2 * math.pi * s / segments
            verts.append([rr * math.cos(ph), y, -rr * math.sin(ph)])
    verts.append([0.0, 0.0, 0.0])                    # centre of the flat side
    ring = lambda k, s: 1 + (k - 1) * segments + (s % segments)  # noqa: E731
    faces = []
    for s in range(segments):
        faces.append([0, ring(1, s), ring(1, s + 1)])
        for k in range(1, rings):
            a, b = ring(k, s), ring(k, s + 1)
            c, d = ring(k + 1, s), ring(k + 1, s + 1)
            faces += [[a, c, d], [a, d, b]]
        faces.append([len(verts) - 1, ring(rings, s + 1), ring(rings, s)])
    m = _trimesh(np.array(verts), np.array(faces))
    if m.volume < 0:
        m.invert()
    return np.asarray(m.vertices), np.asarray(m.faces)


def sphere():
    import trimesh
    m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    return np.asarray(m.vertices), np.asarray(m.faces)


def cylinder(segments: int = SEGMENTS):
    import trimesh
    m = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=segments)
    R = rotation_matrix([1, 0, 0], -0.5 * math.pi)   # z axis -> y axis
    return np.asarray(m.vertices) @ R.T, np.asarray(m.faces)


def box():
    return triangles.box([-0.5] * 3, [0.5] * 3)


def propeller(blades: int = 3, pitch: float = 0.5, hubRadius: float = 0.2, hubHeight: float = 0.3,
              bladeWidth: float = 0.35, bladeThickness: float = 0.06):
    """Hub (cylinder along y) and ``blades`` flat blades from the hub to radius 1, each turned by
    ``pitch`` radians about its own radial axis. The parts overlap inside the hub (the surface
    sampler drops samples buried inside another part)."""
    import trimesh
    if blades < 1 or not (0 < hubRadius < 1) or hubHeight <= 0 or bladeWidth <= 0 or bladeThickness <= 0:
        raise ValueError("propeller: needs blades >= 1, 0 < hubRadius < 1 and positive sizes")
    hub = trimesh.creation.cylinder(radius=hubRadius, height=hubHeight, sections=SEGMENTS)
    hub.apply_transform(_affine(rotation_matrix([1, 0, 0], -0.5 * math.pi)))
    parts = [hub]
    inner = 0.5 * hubRadius
    length = 1.0 - inner
    for k in range(int(blades)):
        b = trimesh.creation.box(extents=[length, bladeThickness, bladeWidth])
        b.apply_translation([inner + 0.5 * length, 0.0, 0.0])
        b.apply_transform(_affine(rotation_matrix([1, 0, 0], pitch)))              # pitch about the radial axis
        b.apply_transform(_affine(rotation_matrix([0, 1, 0], 2 * math.pi * k / blades)))
        parts.append(b)
    m = trimesh.util.concatenate(parts)
    return np.asarray(m.vertices), np.asarray(m.faces)


def _affine(R):
    T = np.eye(4)
    T[:3, :3] = R
    return T


def make(name: str, params: dict):
    """The shape ``name`` with ``params`` (only the propeller takes any)."""
    if name == "propeller":
        unknown = set(params) - set(PROPELLER_DEFAULTS)
        if unknown:
            raise ValueError(f"shapeParameters: unknown key(s) {', '.join(sorted(unknown))} for the propeller; "
                             f"known: {', '.join(PROPELLER_DEFAULTS)}")
        return propeller(**{**PROPELLER_DEFAULTS, **params})
    if params:
        raise ValueError(f"shapeParameters: the {name} takes none (scale sizes it)")
    return {"box": box, "sphere": sphere, "hemisphere": hemisphere, "cylinder": cylinder}[name]()
