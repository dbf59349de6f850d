"""Uniform-grid neighbour search by counting sort, and per-step neighbour lists.

The grid has cell size h (the kernel support) over a fixed domain box; particles outside the box
are clamped into the border cells, which keeps the search exact (clamping is monotone, so two
particles closer than h still land in adjacent cells) and only costs speed. Each step the fluid is
counted into cells, a prefix sum gives cell ranges, and one pass over the 27 surrounding cells
builds fixed-width neighbour lists (fluid-fluid and fluid-boundary, strict r < h, no self pair).
Every solver pass then walks the lists instead of the ~200 candidates of the 27 cells. Within a
cell the particles are in index order (not the threads' order), so runs repeat bit for bit.
Lists that overflow their width are widened and rebuilt automatically.
"""
from __future__ import annotations

import numpy as np
import quadrants as qd

vec3 = qd.types.vector(3, qd.f32)
ivec3 = qd.types.vector(3, qd.i32)


@qd.func
def _cell3(p, lo, inv_cell: qd.f32, dims):
    c = qd.cast(qd.floor((p - lo) * inv_cell), qd.i32)
    return qd.max(qd.min(c, dims - 1), 0)


@qd.func
def _flat(c, dims):
    return (c[0] * dims[1] + c[1]) * dims[2] + c[2]


@qd.kernel
def _kernel_count(n: qd.i32, x: qd.template(), lo: vec3, inv_cell: qd.f32, dims: ivec3,
                  count: qd.template(), cell_of: qd.template(), slot: qd.template()):
    for c in count:
        count[c] = 0
    for i in range(n):
        c = _flat(_cell3(x[i], lo, inv_cell, dims), dims)
        cell_of[i] = c
        slot[i] = qd.atomic_add(count[c], 1)


@qd.kernel
def _kernel_scan(ncell: qd.i32, count: qd.template(), start: qd.template()):
    start[0] = 0
    qd.loop_config(serialize=True)
    for c in range(ncell):
        start[c + 1] = start[c] + count[c]


@qd.kernel
def _kernel_place(n: qd.i32, cell_of: qd.template(), slot: qd.template(), start: qd.template(),
                  order: qd.template()):
    for i in range(n):
        order[start[cell_of[i]] + slot[i]] = i


@qd.kernel
def _kernel_sort_cells(ncell: qd.i32, start: qd.template(), order: qd.template()):
    # the atomic slots leave a cell's particles in thread order; insertion-sort each cell's few
    # entries by index so the lists (and every sum over them) are the same in every run
    for c in range(ncell):
        for s in range(start[c] + 1, start[c + 1]):
            key = order[s]
            t = s - 1
            while t >= start[c] and order[t] > key:
                order[t + 1] = order[t]
                t -= 1
            order[t + 1] = key


@qd.kernel
def _kernel_neighbor_list(n: qd.i32, x: qd.template(), y: qd.template(), same: qd.i32, h: qd.f32,
                          lo: vec3, inv_cell: qd.f32, dims: ivec3, start: qd.template(),
                          order: qd.template(), nbr: qd.template(), cnt: qd.template(),
                          width: qd.i32) -> qd.i32:
    """Neighbours of x[i] among y (same = 1: y is x, skip self); returns the largest count."""
    h2 = h * h
    most = 0
    for i in range(n):
        xi = x[i]
        c = _cell3(xi, lo, inv_cell, dims)
        k = 0
        for gx in range(qd.max(c[0] - 1, 0), qd.min(c[0] + 2, dims[0])):
            for gy in range(qd.max(c[1] - 1, 0), qd.min(c[1] + 2, dims[1])):
                base = (gx * dims[1] + gy) * dims[2]
                z0 = qd.max(c[2] - 1, 0)
                z1 = qd.min(c[2] + 1, dims[2] - 1)
                for s in range(start[base + z0], start[base + z1 + 1]):
                    j = order[s]
                    d = xi - y[j]
                    if d.dot(d) < h2 and (same == 0 or j != i):
                        if k < width:
                            nbr[i, k] = j
                        k += 1
        cnt[i] = k
        qd.atomic_max(most, k)
    return most


class UniformGrid:
    """Counting-sort grid of cell size h over the box [lo, hi]."""

    def __init__(self, lo, hi, h: float, capacity: int):
        self.h = float(h)
        self.lo = np.asarray(lo, dtype=np.float64)
        dims = np.floor((np.asarray(hi, dtype=np.float64) - self.lo) / self.h).astype(np.int64) + 1
        dims = np.maximum(dims, 1)
        if int(np.prod(dims)) > 200_000_000:
            raise ValueError(f"the simulation domain needs {int(np.prod(dims)):,} grid cells "
                             f"(box {self.lo} .. {hi}, cell {h} m); shrink the domain or enlarge particleRadius")
        self.dims = [int(d) for d in dims]
        self.ncell = int(np.prod(dims))
        self.count = qd.field(qd.i32, shape=self.ncell)
        self.start = qd.field(qd.i32, shape=self.ncell + 1)
        self._alloc(capacity)

    def _alloc(self, capacity: int):
        self.capacity = max(int(capacity), 1)
        self.cell_of = qd.field(qd.i32, shape=self.capacity)
        self.slot = qd.field(qd.i32, shape=self.capacity)
        self.order = qd.field(qd.i32, shape=self.capacity)

    @property
    def args(self):
        return (vec3(*[float(v) for v in self.lo]), 1.0 / self.h, ivec3(*self.dims))

    def build(self, n: int, x):
        if n > self.capacity:
            self._alloc(int(n * 1.5) + 16)
        lo, inv, dims = self.args
        _kernel_count(n, x, lo, inv, dims, self.count, self.cell_of, self.slot)
        _kernel_scan(self.ncell, self.count, self.start)
        _kernel_place(n, self.cell_of, self.slot, self.start, self.order)
        _kernel_sort_cells(self.ncell, self.start, self.order)


class NeighborList:
    """Fixed-width neighbour list of the first n particles of x among the particles of a grid."""

    def __init__(self, capacity: int, width: int):
        self.width = int(width)
        self._alloc(capacity)

    def _alloc(self, capacity: int):
        self.capacity = max(int(capacity), 1)
        self.nbr = qd.field(qd.i32, shape=(self.capacity, self.width))
        self.cnt = qd.field(qd.i32, shape=self.capacity)

    def build(self, n: int, x, y, grid: UniformGrid, same: bool):
        if n > self.capacity:
            self._alloc(int(n * 1.5) + 16)
        lo, inv, dims = grid.args
        most = _kernel_neighbor_list(n, x, y, int(same), grid.h, lo, inv, dims, grid.start, grid.order,
                                     self.nbr, self.cnt, self.width)
        if most > self.width:
            self.width = int(most * 1.25) + 4
            self._alloc(self.capacity)
            _kernel_neighbor_list(n, x, y, int(same), grid.h, lo, inv, dims, grid.start, grid.order,
                                  self.nbr, self.cnt, self.width)
        self.max_count = int(most)

    def numpy_pairs(self, n: int):
        """(i, j) arrays of all listed pairs, for tests."""
        nbr = self.nbr.to_numpy()[:n]
        cnt = self.cnt.to_numpy()[:n]
        i = np.repeat(np.arange(n), cnt)
        j = np.concatenate([nbr[k, : cnt[k]] for k in range(n)]) if n else np.zeros(0, np.int32)
        return i, j
