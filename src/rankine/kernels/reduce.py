"""Deterministic sums: per-particle errors accumulated in fixed point.

A parallel float sum depends on the order the threads combine their partial sums, so two runs of
one scene can differ in the last bit of a solver's average error, stop after a different number of
iterations and drift apart. The solvers' convergence sums are therefore accumulated as 64-bit
integers in units of 2^-20 kg/m^3 (integer addition is associative: every order gives the same
sum, on CPU threads and on the GPU). floor(e 2^20) is exact in f32 (a power-of-two scale), the
resolution (1e-6 kg/m^3) is 1e-5 of SPlisHSPlasH's 0.01 % tolerance, and 1.5M particles with errors
up to 1e4 kg/m^3 stay far below 2^63. Diagnostics (energies, enstrophy) are f64 sums and only feed
stats.csv, never the state.
"""
from __future__ import annotations

import quadrants as qd

FIXED_SCALE = 2.0 ** 20          # fixed-point units per kg/m^3


@qd.func
def fixed(e):
    """floor(e 2^20) as i64 (e >= 0, in kg/m^3)."""
    return qd.cast(e * FIXED_SCALE, qd.i64)


def from_fixed(s) -> float:
    return float(s) / FIXED_SCALE
