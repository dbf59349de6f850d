"""Cubic spline kernel in 3-D with support radius h (h = 4 r_particle).

[Mon92] J. J. Monaghan, "Smoothed particle hydrodynamics", ARAA 30 (1992), in the support-radius
form used by SPlisHSPlasH (``CubicKernel`` in SPHKernels.h): q = r / h,
W(q) = k (6q^3 - 6q^2 + 1) for q <= 1/2, 2k (1-q)^3 for q <= 1, k = 8 / (pi h^3).

Both quadrants functions (used inside kernels) and numpy twins (for tests and references) live
here; they implement the same formula and are tested against each other.
"""
from __future__ import annotations

import math

import numpy as np
import quadrants as qd

PI = math.pi


@qd.func
def w(r: qd.f32, h: qd.f32) -> qd.f32:
    q = r / h
    k = 8.0 / (PI * h * h * h)
    res = 0.0
    if q <= 0.5:
        res = k * (6.0 * q * q * q - 6.0 * q * q + 1.0)
    elif q <= 1.0:
        t = 1.0 - q
        res = k * 2.0 * t * t * t
    return res


@qd.func
def grad_w_factor(r: qd.f32, h: qd.f32) -> qd.f32:
    """f with grad_{x_i} W(x_i - x_j) = f (x_i - x_j), r = |x_i - x_j| (0 at r = 0 and beyond h)."""
    q = r / h
    l = 48.0 / (PI * h * h * h)
    f = 0.0
    if r > 1.0e-9 and q <= 1.0:
        if q <= 0.5:
            f = l * q * (3.0 * q - 2.0)
        else:
            t = 1.0 - q
            f = -l * t * t
        f = f / (r * h)
    return f


@qd.func
def grad_w_factor_inv(r2: qd.f32, inv_h: qd.f32, gl: qd.f32) -> qd.f32:
    """grad_w_factor from r^2 with 1 / h and gl = 48 / (pi h^4) precomputed: one square root and, outside
    the inner half of the support, one division (f = gl (3q - 2) for q <= 1/2 needs none)."""
    r = qd.sqrt(r2)
    q = r * inv_h
    f = 0.0
    if r > 1.0e-9 and q <= 1.0:
        if q <= 0.5:
            f = gl * (3.0 * q - 2.0) * inv_h
        else:
            t = 1.0 - q
            f = -gl * t * t / r
    return f


@qd.func
def grad_w(rij, r: qd.f32, h: qd.f32):
    """grad_{x_i} W(x_i - x_j): rij = x_i - x_j, r = |rij|."""
    return grad_w_factor(r, h) * rij


# The SPH Laplacians (Monaghan's first-derivative form, [Mon05]) divide by |x_ij|^2 + LAPLACIAN_EPS h^2.
LAPLACIAN_EPS = 0.01


@qd.func
def laplacian_term(weight_f: qd.f32, a_ij, x_ij, eps: qd.f32):
    """One pair's weight (a_ij . x_ij) / (|x_ij|^2 + eps) gradW_ij of Monaghan's first-derivative
    Laplacian [Mon05], with gradW_ij = f x_ij and weight_f = weight f (eps = LAPLACIAN_EPS h^2; the
    caller multiplies the sum by 2 (d + 2))."""
    return weight_f * a_ij.dot(x_ij) / (x_ij.dot(x_ij) + eps) * x_ij


def w_np(r, h):
    r = np.asarray(r, dtype=np.float64)
    q = r / h
    k = 8.0 / (PI * h ** 3)
    return np.where(q <= 0.5, k * (6 * q ** 3 - 6 * q ** 2 + 1), np.where(q <= 1.0, 2 * k * (1 - q) ** 3, 0.0))


def grad_w_np(rij, h):
    """rij: (..., 3) array of x_i - x_j."""
    rij = np.asarray(rij, dtype=np.float64)
    r = np.linalg.norm(rij, axis=-1)
    q = r / h
    l = 48.0 / (PI * h ** 3)
    f = np.where(q <= 0.5, l * q * (3 * q - 2), -l * (1 - q) ** 2)
    ok = (r > 1e-9) & (q <= 1.0)
    f = np.where(ok, f / np.where(ok, r * h, 1.0), 0.0)
    return f[..., None] * rij
