"""Pressure probes: the pressure an experiment's sensors read, in the fluid or flush with a wall.

* ``fluid_pressure_at``: the Shepard average of the particles' pressure over the kernel support,
  p(y) = sum_j p_j V_j W(y - x_j) / sum_j V_j W(y - x_j), V_j = m_j / rho_j; 0 where no fluid is within h.
  Inside the fluid it reads the water's pressure (in a settled tank within 3 % of rho g (H - y) more than h
  from a wall). Next to a wall it does not: with Akinci boundaries the first layer of particles carries about
  1.5x the hydrostatic pressure, because a boundary sample mirrors the particle's pressure only once
  [AIA+12] (in SPlisHSPlasH too), and the second layer less.
* ``wall_pressure_at``: what a sensor flush with a wall measures, the normal force the fluid exerts on the
  wall's boundary samples within ``radius`` of the sensor's centre, divided by the area of those samples
  (their number times the square of their spacing). The force on sample b is [AIA+12] eq. 11,
  F_b = sum_i m_i rho0 V_b (p_i / rho_i^2) gradW(x_i - x_b), the reaction of the pressure force the sample
  exerts on the fluid, so the loads on the walls balance what holds the fluid up: in a settled tank the
  floor reads 1.00 rho g H and a side wall 0.97-1.04 rho g (H - y) above 2 r (docs/validation.md). Only the
  samples of the sensor's own wall count (those at the wall's sample offset behind its face), and a
  sensor within a spacing of a corner reads low (0.7x at 0.3 r above the floor).

Units: m, Pa. ``Simulation.fluid_pressure`` and ``Simulation.wall_pressure`` apply them to the current state;
the scene's PressureSensors find their wall samples once, at build (``wall_sensor``).
"""
from __future__ import annotations

import numpy as np

from ..kernels.cubic_spline import grad_w_np, w_np


def _near(x: np.ndarray, points: np.ndarray, reach: float) -> np.ndarray:
    """Indices of the particles within the bounding box of ``points`` grown by ``reach`` (so that the tree is
    built on the few particles around the sensors, not on all of them)."""
    lo, hi = points.min(0) - reach, points.max(0) + reach
    return np.where(np.all((x >= lo) & (x <= hi), axis=1))[0]


def fluid_pressure_at(x: np.ndarray, p: np.ndarray, volume: np.ndarray, points, h: float) -> np.ndarray:
    from scipy.spatial import cKDTree
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    out = np.zeros(len(points))
    idx = _near(x, points, h)
    if len(idx) == 0:
        return out
    x, p, volume = x[idx], p[idx], volume[idx]
    for k, near in enumerate(cKDTree(x).query_ball_point(points, h)):
        if near:
            wv = w_np(np.linalg.norm(x[near] - points[k], axis=1), h) * volume[near]
            if wv.sum() > 0.0:
                out[k] = float((wv * p[near]).sum() / wv.sum())
    return out


def wall_samples(xb: np.ndarray, center, normal, radius: float, depth: float) -> np.ndarray:
    """Indices of the boundary samples of the wall a sensor at ``center`` (on the wall's face, ``normal``
    pointing into the fluid) sits on, within ``radius`` of it along the face: of the samples up to ``depth``
    behind the face, those in the most populated layer parallel to it (the wall's own samples; another
    face's samples near a corner spread over many layers)."""
    c = np.asarray(center, dtype=np.float64)
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    d = (xb - c) @ n
    along = np.linalg.norm(xb - c - np.outer(d, n), axis=1)
    near = np.where((d <= 0.05 * depth) & (d >= -depth) & (along <= radius))[0]
    if len(near) == 0:
        return near
    step = 0.05 * depth
    bins = np.round(d[near] / step).astype(np.int64)
    values, counts = np.unique(bins, return_counts=True)
    layer = values[np.argmax(counts)]
    return near[np.abs(bins - layer) <= 1]


def wall_sensor(xb: np.ndarray, center, normal, radius: float, h: float) -> tuple[np.ndarray, float, np.ndarray]:
    """A sensor flush with a wall: (the indices of the wall's samples under it, their spacing [m], the unit
    normal). The samples are found once: boundary samples keep their order, so a sensor on a static wall keeps
    them (and one on a moving body follows them, its normal fixed). ValueError with fewer than 2 samples."""
    from scipy.spatial import cKDTree
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    sel = wall_samples(xb, center, n, radius, depth=h / 2)
    if len(sel) < 2:
        raise ValueError(f"no wall under the sensor at {list(center)}: fewer than 2 boundary samples within "
                         f"{radius:g} m of it, up to h / 2 behind a face with normal {n.tolist()}")
    spacing = float(np.median(cKDTree(xb[sel]).query(xb[sel], k=2)[0][:, 1]))
    return sel, spacing, n


def wall_pressure_at(x, m, rho, p, xb, volume_b, rho0: float, sensors, h: float) -> np.ndarray:
    """One reading [Pa] per sensor of ``sensors`` (wall_sensor's triples)."""
    from scipy.spatial import cKDTree
    out = np.zeros(len(sensors))
    if not sensors or len(x) == 0:
        return out
    idx = _near(x, xb[np.concatenate([sel for sel, _, _ in sensors])], h)
    x, m, kappa = x[idx], m[idx], p[idx] / (rho[idx] * rho[idx])
    tree = cKDTree(x) if len(x) else None
    for k, (sel, spacing, n) in enumerate(sensors):
        force = np.zeros(3)
        for b, near in zip(sel, tree.query_ball_point(xb[sel], h) if tree is not None else []):
            if near:
                g = grad_w_np(x[near] - xb[b], h)
                force += ((m[near] * rho0 * volume_b[b] * kappa[near])[:, None] * g).sum(0)
        out[k] = -(force @ n) / (len(sel) * spacing * spacing)
    return out
