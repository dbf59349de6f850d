"""Uniform-grid neighbour search by counting sort, and per-step neighbour lists.

The grid has cell size h (the kernel support) over a fixed domain box; particles outside the box
are clamped into the border cells, which keeps the search exact (clamping is monotone, so two
particles closer than h still land in adjacent cells) and only costs speed. Each step the fluid is
counted into cells, a prefix sum gives cell ranges, and walks over the 27 surrounding cells build
compressed neighbour lists (fluid-fluid and fluid-boundary, strict r < h, no self pair) with the
kernel gradient factor f of every pair (gradW_ij = f x_ij): each particle's neighbours sit in one
run of the list. The fluid-fluid list gives each run room for its count at the last build plus a
little, so one walk counts and fills; the others count first, place the runs by a prefix sum and
fill. Every solver pass then walks the lists instead of the ~200 candidates of the 27 cells, and
forms gradW_ij = f x_ij from the stored factor (``pair_gradient``) instead of recomputing the
kernel: 8 bytes a pair, where the gradient vector itself would take 12 more (at 115K: 47 MB of
pair storage). Within a cell the particles are in index order (not the threads' order), so runs
repeat bit for bit. The walks that fill the lists also sum the fluid's densities over the pairs
they write (the distances are at hand; the same bits as a plain pass over the finished lists,
tests/unit/test_pressure_passes.py).
"""
from __future__ import annotations

import numpy as np
import quadrants as qd

from .. import backend
from ..kernels.cubic_spline import PI, grad_w_factor_inv, w
from ..kernels.reduce import ExclusiveScan
from ..particles.container import kernel_copy, kernel_gather

vec3 = qd.types.vector(3, qd.f32)
ivec3 = qd.types.vector(3, qd.i32)
ivec2 = qd.types.vector(2, qd.i32)
# The pair storage (neighbour indices, gradient factors) is ndarrays, not fields: a kernel compiles
# once for ndarrays of any size, where every new field would compile its own instance of every kernel
# that reads the lists (the fluid-boundary list grows 3 times in the first 200 steps of the 115K dam
# break), and an outgrown ndarray is freed, where a field lives as long as the process.
PairIndex = qd.types.ndarray(dtype=qd.i32, ndim=1)
PairFactor = qd.types.ndarray(dtype=qd.f32, ndim=1)


@qd.func
def cell3(p, lo, inv_cell: qd.f32, dims):
    """The (clamped) cell of point p."""
    c = qd.cast(qd.floor((p - lo) * inv_cell), qd.i32)
    return qd.max(qd.min(c, dims - 1), 0)


@qd.func
def column(gx, gy, c, dims, cstart):
    """The grid slots [s0, s1) of the three cells (gx, gy, c_z - 1 .. c_z + 1), clipped to the grid:
    a walk over the 27 cells around c is a loop over gx, gy in c_x - 1 .. c_x + 1, c_y - 1 .. c_y + 1
    (clipped) and over each column's slots, in cell order."""
    base = (gx * dims[1] + gy) * dims[2]
    z0 = qd.max(c[2] - 1, 0)
    z1 = qd.min(c[2] + 1, dims[2] - 1)
    return ivec2(cstart[base + z0], cstart[base + z1 + 1])


@qd.func
def pair_gradient(xi, y, nbr: qd.template(), fw: qd.template(), k):
    """gradW(x_i - y_j) of the list's k-th pair, j = nbr[k], for particle i at xi among the positions y
    the list was built from: the stored factor times x_i - y_j."""
    return fw[k] * (xi - y[nbr[k]])


@qd.func
def _flat(c, dims):
    return (c[0] * dims[1] + c[1]) * dims[2] + c[2]


@qd.kernel
def _kernel_count(n: qd.i32, x: qd.template(), lo: vec3, inv_cell: qd.f32, dims: ivec3,
                  count: qd.template(), cell_of: qd.template(), slot: qd.template(), serial: qd.template()):
    qd.loop_config(serialize=serial)
    for c in range(count.shape[0]):
        count[c] = 0
    qd.loop_config(serialize=serial)
    for i in range(n):
        c = _flat(cell3(x[i], lo, inv_cell, dims), dims)
        cell_of[i] = c
        slot[i] = qd.atomic_add(count[c], 1)


@qd.kernel
def _kernel_place(n: qd.i32, cell_of: qd.template(), slot: qd.template(), start: qd.template(),
                  order: qd.template(), serial: qd.template()):
    qd.loop_config(serialize=serial)
    for i in range(n):
        order[start[cell_of[i]] + slot[i]] = i


@qd.kernel
def _kernel_sort_cells(ncell: qd.i32, start: qd.template(), order: qd.template(), serial: qd.template()):
    # the atomic slots leave a cell's particles in thread order; insertion-sort each cell's few
    # entries by index so the lists (and every sum over them) are the same in every run
    qd.loop_config(serialize=serial)
    for c in range(ncell):
        for s in range(start[c] + 1, start[c + 1]):
            key = order[s]
            t = s - 1
            while t >= start[c] and order[t] > key:
                order[t + 1] = order[t]
                t -= 1
            order[t + 1] = key


@qd.kernel
def _kernel_gather_sorted(n: qd.i32, x: qd.template(), order: qd.template(), xs: qd.template(),
                          serial: qd.template()):
    qd.loop_config(serialize=serial)
    for s in range(n):
        xs[s] = x[order[s]]


@qd.kernel
def _kernel_walk(n: qd.i32, x: qd.template(), ys: qd.template(), same: qd.i32, h: qd.f32,
                 lo: vec3, inv_cell: qd.f32, dims: ivec3, cstart: qd.template(), order: qd.template(),
                 cnt: qd.template(), start: qd.template(), span: qd.template(), nbr: PairIndex,
                 fw: PairFactor, tail: qd.template(), mode: qd.template(), m: qd.template(),
                 weight: qd.template(), scale: qd.f32, rho: qd.template(), vol_f: qd.template()) -> ivec2:
    """Walk the 27 cells around each x[i] over the grid's particles (ys: their positions in cell
    order; same = 1: the grid holds x itself, skip self). mode 0: cnt[i] = the number of neighbours
    (r < h), branch-free (self is counted and taken off). mode 1: write the neighbours of i into its
    room start[i] .. start[i + 1], as many as fit, cnt[i] = how many there are (all of them), span[i] =
    the part written, with fw = f, gradW(x_i - y_j) = f x_ij. mode 2: the same for only the particles
    whose room was short in the mode-1 walk before (cnt[i] longer than span[i]), each into a run of
    exactly cnt[i] entries taken from tail[0] on (the free end of the storage).
    Modes 1 and 2 also sum the density over the pairs they write (the distances are at hand):
    rho[i] = (same: m_i W(0), else rho[i]) + sum_j scale weight_j W_ij and vol_f[i] = m_i / rho[i]
    (a particle whose room was short gets its whole sum from its mode-2 walk or the full second walk).
    Returns (the largest count, the number of particles whose room was short)."""
    h2 = h * h
    inv_h = 1.0 / h
    gl = 48.0 / (PI * h2 * h2)          # the gradient's constant 48 / (pi h^3), over h
    most = 0
    short = 0
    dump = nbr.shape[0] - 1
    for i in range(n):
        if qd.static(mode == 2):
            if cnt[i] <= span[i][1] - span[i][0]:
                continue
        xi = x[i]
        c = cell3(xi, lo, inv_cell, dims)
        k0 = 0
        room = 0
        if qd.static(mode == 1):
            k0 = start[i]
            room = start[i + 1]
        if qd.static(mode == 2):
            k0 = qd.atomic_add(tail[0], cnt[i])     # where a run sits does not matter: its order does
            room = k0 + cnt[i]
        k = k0
        for gx in range(qd.max(c[0] - 1, 0), qd.min(c[0] + 2, dims[0])):
            for gy in range(qd.max(c[1] - 1, 0), qd.min(c[1] + 2, dims[1])):
                cr = column(gx, gy, c, dims, cstart)
                for s in range(cr[0], cr[1]):
                    d = xi - ys[s]
                    r2 = d.dot(d)
                    if qd.static(mode == 0):
                        k += qd.select(r2 < h2, 1, 0)
                    else:
                        # branch-free: every candidate's slot is written where the next neighbour goes
                        # (past the room: the guard entry at the end of the storage)
                        ok = qd.select(r2 < h2, 1, 0) * qd.select(same == 0 or order[s] != i, 1, 0)
                        nbr[qd.select(k < room, k, dump)] = s
                        k += ok
        if qd.static(mode == 0):
            k -= same
        if qd.static(mode > 0):
            # the slots written become neighbour indices with their gradient factors
            # (and the density summed over them, in list order)
            acc = rho[i]
            if same:
                acc = m[i] * w(0.0, h)
            for kk in range(k0, qd.min(k, room)):
                s = nbr[kk]
                d = xi - ys[s]
                j = order[s]
                nbr[kk] = j
                r2 = d.dot(d)
                fw[kk] = grad_w_factor_inv(r2, inv_h, gl)
                acc += scale * weight[j] * w(qd.sqrt(r2), h)
            rho[i] = acc
            vol_f[i] = m[i] / acc
        count = k - k0
        cnt[i] = count
        qd.atomic_max(most, count)
        if qd.static(mode > 0):
            span[i] = ivec2(k0, k0 + qd.min(count, room - k0))
            if count > room - k0:
                short += 1
    return ivec2(most, short)


@qd.kernel
def _kernel_room(n: qd.i32, known: qd.i32, cnt: qd.template(), fallback: qd.i32, slack: qd.i32,
                 room: qd.template(), serial: qd.template()):
    # the room of each particle's run: its count at the last build plus slack (fallback for new particles)
    qd.loop_config(serialize=serial)
    for i in range(n):
        c = fallback
        if i < known:
            c = cnt[i]
        room[i] = c + slack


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
        self.count = backend.field(qd.i32, self.ncell, self)
        self.start = backend.field(qd.i32, self.ncell + 1, self)
        self.scan = ExclusiveScan()
        self._alloc(capacity)

    def _alloc(self, capacity: int):
        self.capacity = max(int(capacity), 1)
        self.sorted_x = backend.field(qd.f32, self.capacity, self, 3)   # positions in cell order
        self.cell_of = backend.field(qd.i32, self.capacity, self)
        self.slot = backend.field(qd.i32, self.capacity, self)
        self.order = backend.field(qd.i32, self.capacity, self)

    @property
    def args(self):
        return (vec3(*[float(v) for v in self.lo]), 1.0 / self.h, ivec3(*self.dims))

    def build(self, n: int, x):
        if n > self.capacity:
            self._alloc(int(n * 1.5) + 16)
        lo, inv, dims = self.args
        light = backend.serial(max(n, self.ncell))
        _kernel_count(n, x, lo, inv, dims, self.count, self.cell_of, self.slot, light)
        self.scan(self.count, self.start, self.ncell)
        _kernel_place(n, self.cell_of, self.slot, self.start, self.order, light)
        _kernel_sort_cells(self.ncell, self.start, self.order, light)
        _kernel_gather_sorted(n, x, self.order, self.sorted_x, light)


class NeighborList:
    """Compressed neighbour list of the first n particles of x among the particles of a grid.

    The neighbours of particle i are nbr[span[i][0] .. span[i][1]), and fw[k], the factor with
    gradW(x_i - y_nbr[k]) = fw[k] (x_i - y_nbr[k]) at the positions the list was built from, is stored
    with them; every pass of a step reuses it (positions do not change between the neighbour search
    and the advection) through ``pair_gradient``. Each particle's run has room for its count at
    the last build plus ``slack`` entries (fluid-fluid counts change little from one step to the
    next), so one walk over the 27 cells both counts and fills. The few particles whose room was
    short (measured in the 115K dam break: 2-10 a step, counts up by 5-6, in 87 % of the steps) are
    walked again, alone, into runs at the free end of the storage; only when that is too small does
    a prefix sum of the true counts place all runs again for a second full walk (``permute`` keeps
    the counts with their particles when the particles are reordered). A run lists its neighbours
    in the same order either way, wherever it sits. With ``slack`` None every build counts first (a
    walk without writes), then fills: for lists whose counts jump, like the fluid-boundary list (a
    particle reaching a wall). The pair storage (8 bytes a pair, ndarrays) grows by a quarter when
    a build needs more, and the outgrown storage is freed.
    """

    def __init__(self, capacity: int, slack: int | None = 4):
        self.slack = slack
        self.scan = ExclusiveScan()
        self.max_count = 0
        self.known = 0               # particles whose count of the last build is in cnt
        self.refills = 0             # builds that needed the second walk
        self.relocated = 0           # particles walked again into the free end of the storage
        self.tail = backend.field(qd.i32, 1, self)
        self._alloc_particles(capacity)
        self._alloc_pairs(16)

    def _alloc_particles(self, capacity: int):
        self.capacity = max(int(capacity), 1)
        self.cnt = backend.field(qd.i32, self.capacity, self)
        self.room = backend.field(qd.i32, self.capacity if self.slack is not None else 1, self)
        self.start = backend.field(qd.i32, self.capacity + 1, self)
        self.span = backend.field(qd.i32, self.capacity, self, 2)
        self.known = 0

    def _alloc_pairs(self, pairs: int):
        self.pair_capacity = max(int(pairs), 1)
        self.nbr = self.fw = None                      # the outgrown storage goes before the new comes
        self.nbr = qd.ndarray(qd.i32, shape=self.pair_capacity + 1)   # + the walk's guard entry
        self.fw = qd.ndarray(qd.f32, shape=self.pair_capacity)

    def _fit(self, total: int):
        if total > self.pair_capacity:
            self._alloc_pairs(int(total * 1.25) + 1024)

    def build(self, n: int, x, grid: UniformGrid, same: bool, density):
        """Neighbours of x[0..n) among the particles the grid was built from (same: the grid holds x), and
        their density sum: ``density`` = (m, weight, scale, rho, V), the fluid's masses, the grid particles'
        weights (fluid: their masses, scale 1; boundary samples: their volumes, scale rho0) and the fields
        rho and V = m / rho. The fluid-fluid list (same) starts rho_i at m_i W(0); any other adds to it, and
        is built with ``slack`` None (a partial sum re-walked would be counted twice)."""
        if not same and self.slack is not None:
            raise ValueError("a list of another particle set adds to the density: it must count first (slack None)")
        if n > self.capacity:
            self._alloc_particles(int(n * 1.25) + 16)
        lo, inv, dims = grid.args

        def walk(mode: int) -> tuple[int, int]:
            r = _kernel_walk(n, x, grid.sorted_x, int(same), grid.h, lo, inv, dims, grid.start, grid.order,
                             self.cnt, self.start, self.span, self.nbr, self.fw, self.tail, mode, *density)
            return int(r[0]), int(r[1])

        short = 1
        if self.slack is not None and self.known:
            _kernel_room(n, min(self.known, n), self.cnt, self.max_count, self.slack, self.room, backend.serial(n))
            rooms = self.scan(self.room, self.start, n)
            self._fit(rooms)
            self.max_count, short = walk(1)
            if short and rooms + short * self.max_count <= self.pair_capacity:
                # a few particles outgrew their rooms (a splash): walk those again into the free end
                self.tail[0] = rooms
                walk(2)
                self.relocated += short
                short = 0
            self.refills += short > 0
        if short:
            if self.slack is None or not self.known:
                self.max_count, _ = walk(0)
            self._fit(self.scan(self.cnt, self.start, n))
            walk(1)
        self.known = n

    def permute(self, n: int, perm):
        """The particles were reordered (new[k] = old[perm[k]]): reorder the last build's counts with
        them, so that the next build's rooms still fit their particles."""
        if self.slack is not None and self.known:
            kernel_gather(min(self.known, n), self.cnt, self.room, perm)
            kernel_copy(min(self.known, n), self.room, self.cnt)

    def clear(self):
        """No particle has neighbours (a scene without boundary samples)."""
        self.span.fill(0)
        self.cnt.fill(0)
        self.max_count = self.known = 0

    def numpy_slots(self, n: int):
        """(i, k): every listed pair's particle and its slot in nbr / fw, for tests."""
        span = self.span.to_numpy()[:n].astype(np.int64).reshape(n, 2)
        length = span[:, 1] - span[:, 0]
        i = np.repeat(np.arange(n), length)
        first = np.repeat(span[:, 0] - np.concatenate([[0], np.cumsum(length)[:-1]]), length)
        return i, first + np.arange(int(length.sum()))

    def numpy_pairs(self, n: int):
        """(i, j) arrays of all listed pairs, for tests."""
        i, k = self.numpy_slots(n)
        return i, (self.nbr.to_numpy()[k] if len(k) else np.zeros(0, np.int32))
