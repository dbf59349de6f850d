"""Deterministic sums: per-particle errors accumulated in fixed point; prefix sums.

A parallel float sum depends on the order the threads combine their partial sums, so two runs of
one scene can differ in the last bit of a solver's average error, stop after a different number of
iterations and drift apart. The solvers' convergence sums are therefore accumulated as 64-bit
integers in units of 2^-20 kg/m^3 (integer addition is associative: every order gives the same
sum, on CPU threads and on the GPU). floor(e 2^20) is exact in f32 (a power-of-two scale), the
resolution (1e-6 kg/m^3) is 1e-5 of SPlisHSPlasH's 0.01 % tolerance, and 1.5M particles with errors
up to 1e4 kg/m^3 stay far below 2^63. Diagnostics (energies, enstrophy) are f64 sums and only feed
stats.csv, never the state. Energies that do feed the state (the Rankine refinement's energy budget)
are accumulated the same way in units of 2^-40 J (``fixed_energy``: 1e-12 J resolution, totals up to
8e6 J).
"""
from __future__ import annotations

import quadrants as qd

from .. import backend

FIXED_SCALE = 2.0 ** 20          # fixed-point units per kg/m^3


@qd.func
def fixed(e):
    """floor(e 2^20) as i64 (e >= 0, in kg/m^3)."""
    return qd.cast(e * FIXED_SCALE, qd.i64)


def from_fixed(s) -> float:
    return float(s) / FIXED_SCALE


ENERGY_SCALE = 2.0 ** 40         # fixed-point units per J


@qd.func
def fixed_energy(e):
    """e 2^40 truncated to i64 (e in J, either sign)."""
    return qd.cast(e * ENERGY_SCALE, qd.i64)


def from_fixed_energy(s) -> float:
    return float(s) / ENERGY_SCALE


SCAN_BLOCK = 1024                # entries per block of the two-level prefix sum


@qd.kernel
def _kernel_scan_blocks(n: qd.i32, cnt: qd.template(), out: qd.template(), block_sum: qd.template(),
                        serial: qd.template()):
    # each block's own exclusive prefix sum, and its total
    qd.loop_config(serialize=serial)
    for b in range((n + SCAN_BLOCK - 1) // SCAN_BLOCK):
        s = 0
        for k in range(b * SCAN_BLOCK, qd.min((b + 1) * SCAN_BLOCK, n)):
            out[k] = s
            s += cnt[k]
        block_sum[b] = s


@qd.kernel
def _kernel_scan_offsets(n: qd.i32, block_sum: qd.template(), out: qd.template(), serial: qd.template()) -> qd.i32:
    # the blocks' totals scanned in place (few: n / 1024), then added to every entry
    nb = (n + SCAN_BLOCK - 1) // SCAN_BLOCK
    total = 0
    qd.loop_config(serialize=True)
    for b in range(nb):
        s = block_sum[b]
        block_sum[b] = total
        total += s
    qd.loop_config(serialize=serial)
    for k in range(n):
        out[k] += block_sum[k // SCAN_BLOCK]
    out[n] = total
    return total


class ExclusiveScan:
    """out[k] = cnt[0] + ... + cnt[k-1] for k <= n (out has n + 1 entries); returns the total.
    Two levels (blocks of 1024 in parallel, their few totals serially), so it is parallel on the GPU too."""

    def __init__(self):
        self.block_sum = None

    def __call__(self, cnt, out, n: int) -> int:
        blocks = (int(n) + SCAN_BLOCK - 1) // SCAN_BLOCK
        if self.block_sum is None or self.block_sum.shape[0] < max(blocks, 1):
            self.block_sum = backend.field(qd.i32, max(int(blocks * 1.25) + 4, 1), self)
        light = backend.serial(n)
        _kernel_scan_blocks(n, cnt, out, self.block_sum, light)
        return int(_kernel_scan_offsets(n, self.block_sum, out, light))
