"""Struct-of-arrays particle container with a field registry.

Every method declares the per-particle fields it owns (``FieldSpec``): dtype, components,
whether the field is persistent (carried from step to step: permuted when particles are re-sorted,
kept when the container grows, written to checkpoints) and whether it is exported to frames.
The container allocates quadrants fields with a capacity and keeps ``n`` active particles in the
prefix [0, n). No method keeps a private twin buffer of per-particle data.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import quadrants as qd

from .. import backend


@dataclass(frozen=True)
class FieldSpec:
    name: str
    dtype: str = "f32"          # "f32" | "i32"
    dim: int = 1                # 1 = scalar, 3 = vector, 9 = 3x3 matrix
    persistent: bool = False
    export: str | None = None   # name of the exported point array, None = not exported
    owner: str = "core"
    doc: str = ""
    unit: str = ""
    initial: float = 0.0        # value of every particle's field when allocated or appended (emitters)


_DT = {"f32": qd.f32, "i32": qd.i32}
_NP = {"f32": np.float32, "i32": np.int32}


@qd.kernel
def kernel_gather(n: qd.i32, src: qd.template(), dst: qd.template(), perm: qd.template()):
    for k in range(n):
        dst[k] = src[perm[k]]


@qd.kernel
def kernel_copy(n: qd.i32, src: qd.template(), dst: qd.template()):
    for k in range(n):
        dst[k] = src[k]


@qd.kernel
def _kernel_put_vector(start: qd.i32, src: qd.types.ndarray(), dst: qd.template()):
    for k in range(src.shape[0]):
        for c in qd.static(range(3)):
            dst[start + k][c] = src[k, c]


@qd.kernel
def _kernel_put_scalar(start: qd.i32, src: qd.types.ndarray(), dst: qd.template()):
    for k in range(src.shape[0]):
        dst[start + k] = src[k]


@qd.kernel
def _kernel_keep_order(n: qd.i32, keep: qd.template(), perm: qd.template()) -> qd.i32:
    """perm[0..m) = indices i < n with keep[i] != 0, in order; returns m (serial: order is kept)."""
    m = 0
    qd.loop_config(serialize=True)
    for i in range(n):
        if keep[i] != 0:
            perm[m] = i
            m += 1
    return m


def _alloc(spec: FieldSpec, capacity: int, owner):
    field = backend.field(_DT[spec.dtype], capacity, owner, spec.dim)
    if spec.initial:
        field.fill(spec.initial)
    return field


class ParticleSet:
    """Particles of one kind (fluid, or boundary samples) as named quadrants fields."""

    def __init__(self, capacity: int):
        self.capacity = max(int(capacity), 1)
        self.n = 0
        self.specs: dict[str, FieldSpec] = {}
        self.fields: dict[str, object] = {}
        self._scratch: dict[tuple, object] = {}

    # -- registry ---------------------------------------------------------------------------
    def add_field(self, spec: FieldSpec):
        old = self.specs.get(spec.name)
        if old is not None:
            if (old.dtype, old.dim) != (spec.dtype, spec.dim):
                raise ValueError(f"field {spec.name!r} declared twice with different shapes "
                                 f"({old.owner}: {old.dtype}x{old.dim}, {spec.owner}: {spec.dtype}x{spec.dim})")
            return self.fields[spec.name]
        self.specs[spec.name] = spec
        self.fields[spec.name] = _alloc(spec, self.capacity, self)
        return self.fields[spec.name]

    def __getitem__(self, name: str):
        return self.fields[name]

    def __contains__(self, name: str) -> bool:
        return name in self.fields

    # -- data in and out -----------------------------------------------------------------------
    def numpy(self, name: str) -> np.ndarray:
        """Copy of the active part of a field as a numpy array."""
        a = self.fields[name].to_numpy()[: self.n]
        if self.specs[name].dim == 9:
            a = a.reshape(-1, 3, 3)
        return a

    def set_numpy(self, name: str, values: np.ndarray):
        spec = self.specs[name]
        full = self.fields[name].to_numpy()
        values = np.asarray(values, dtype=_NP[spec.dtype])
        full[: len(values)] = values.reshape(full[: len(values)].shape)
        self.fields[name].from_numpy(full)

    def resize(self, n: int):
        """Set the active count, growing the capacity (persistent fields kept) when needed."""
        if n > self.capacity:
            new_cap = max(n, int(self.capacity * 1.5) + 16)
            keep = {k: self.fields[k].to_numpy()[: self.n] for k, s in self.specs.items() if s.persistent}
            self.capacity = new_cap
            for name, spec in self.specs.items():
                self.fields[name] = _alloc(spec, new_cap, self)
            self._scratch.clear()
            for name, arr in keep.items():
                self.set_numpy(name, arr)
        self.n = int(n)

    def append(self, values: dict[str, np.ndarray]) -> tuple[int, int]:
        """Add particles at the end: ``values`` gives some persistent fields (all the same length);
        every other persistent field gets its spec's ``initial`` value. Returns (first index, count)."""
        count = len(next(iter(values.values())))
        start = self.n
        self.resize(start + count)
        for name, spec in self.specs.items():
            if not spec.persistent:
                continue
            a = values.get(name)
            if a is None:
                a = np.full((count, spec.dim) if spec.dim > 1 else count, spec.initial, _NP[spec.dtype])
            a = np.ascontiguousarray(a, dtype=_NP[spec.dtype])
            if spec.dim == 1:
                _kernel_put_scalar(start, a, self.fields[name])
            elif spec.dim == 3:
                _kernel_put_vector(start, a.reshape(count, 3), self.fields[name])
            else:
                full = self.fields[name].to_numpy()
                full[start:start + count] = a.reshape(full[start:start + count].shape)
                self.fields[name].from_numpy(full)
        return start, count

    def compact(self, keep) -> int:
        """Drop the particles whose i32 field ``keep`` is 0, keeping the others' order; returns how
        many were dropped. Every persistent field moves together."""
        key = ("compact-order",)          # not a (dtype, dim) key: permute() uses those as its buffers
        if key not in self._scratch:
            self._scratch[key] = _alloc(FieldSpec("perm", dtype="i32"), self.capacity, self)
        perm = self._scratch[key]
        kept = int(_kernel_keep_order(self.n, keep, perm))
        dropped = self.n - kept
        if dropped:
            self.n = kept
            self.permute(perm)
        return dropped

    def state(self) -> dict[str, np.ndarray]:
        """Every persistent field (for checkpoints and tests)."""
        return {k: self.numpy(k) for k, s in self.specs.items() if s.persistent}

    # -- sorting ------------------------------------------------------------------------------
    def permute(self, perm):
        """Reorder every persistent field: new[k] = old[perm[k]] for k < n (perm: qd i32 field)."""
        for name, spec in self.specs.items():
            if not spec.persistent:
                continue
            key = (spec.dtype, spec.dim)
            if key not in self._scratch:
                self._scratch[key] = _alloc(spec, self.capacity, self)
            tmp = self._scratch[key]
            kernel_gather(self.n, self.fields[name], tmp, perm)
            kernel_copy(self.n, tmp, self.fields[name])
