"""Gravity: a_i = g (the stage that starts every step's non-pressure accelerations)."""
from __future__ import annotations

import quadrants as qd

from .. import backend
from ..neighbors.grid import vec3
from ..sim.stage import Stage


@qd.kernel
def _kernel_set_acceleration(n: qd.i32, a: qd.template(), g: vec3, serial: qd.template()):
    qd.loop_config(serialize=serial)
    for i in range(n):
        a[i] = g


class Gravity(Stage):
    name = "gravity"
    writes = "acceleration"

    def __init__(self, g):
        self.g = vec3(*[float(c) for c in g])

    def declare(self, fluid):
        pass

    def apply(self, sim):
        _kernel_set_acceleration(sim.fluid.n, sim.fluid["a"], self.g, backend.serial(sim.fluid.n))
