"""Time step: fixed, or the CFL condition as SPlisHSPlasH applies it.

dt = cflFactor * 0.4 * (2 r) / (max(max_i |v_i + dt a_i|, max_b |v_b|) + c), clamped to [cflMinTimeStepSize,
cflMaxTimeStepSize] ([DF] TimeStep::computeTimeStepSize); v_b are the animated bodies' sample
velocities (so a fast body cannot pass through fluid in one step). c is the solver's signal speed: 0 for
DFSPH and IISPH (exactly SPlisHSPlasH's rule), the speed of sound for WCSPH, whose explicit pressure
must resolve sound (SPlisHSPlasH leaves that to the user; a too-large step explodes). For WCSPH the
acoustic bound wins over cflMinTimeStepSize. cflMethod 0 keeps timeStepSize.
"""
from __future__ import annotations

import math

import quadrants as qd

from .. import backend

CFL_CONSTANT = 0.4   # [DF] TimeStep.cpp


@qd.kernel
def _kernel_max_speed(n: qd.i32, v: qd.template(), a: qd.template(), dt: qd.f32, serial: qd.template()) -> qd.f32:
    most = 0.0
    qd.loop_config(serialize=serial)
    for i in range(n):
        qd.atomic_max(most, (v[i] + dt * a[i]).norm())
    return most


@qd.kernel
def _kernel_predict(n: qd.i32, v: qd.template(), a: qd.template(), dt: qd.f32, serial: qd.template()):
    qd.loop_config(serialize=serial)
    for i in range(n):
        v[i] += dt * a[i]


@qd.kernel
def _kernel_advect(n: qd.i32, x: qd.template(), v: qd.template(), dt: qd.f32, serial: qd.template()):
    qd.loop_config(serialize=serial)
    for i in range(n):
        x[i] += dt * v[i]


class TimeStepper:
    def __init__(self, cfg):
        self.method = cfg.cflMethod
        self.factor = cfg.cflFactor
        self.dt_min = cfg.cflMinTimeStepSize
        self.dt_max = cfg.cflMaxTimeStepSize
        self.diameter = 2.0 * cfg.particleRadius
        self.max_speed = 0.0

    def upper_bound(self, sim) -> float:
        """The largest dt the next call of next_dt can return (the stages before it need one)."""
        if self.method == 0:
            return sim.dt
        c = sim.solver.sound_speed(sim)
        return min(self._cfl(c), self.dt_max) if c > 0 else self.dt_max

    def _cfl(self, speed: float) -> float:
        return self.factor * CFL_CONSTANT * self.diameter / speed

    def next_dt(self, sim) -> float:
        f = sim.fluid
        self.max_speed = float(_kernel_max_speed(f.n, f["v"], f["a"], sim.dt, backend.serial(f.n))) if f.n else 0.0
        if not math.isfinite(self.max_speed):
            from .stability import InstabilityError
            raise InstabilityError(f"non-finite velocity at step {sim.step_count}, t = {sim.t:.6g} s")
        if self.method == 0:
            return sim.dt
        c = sim.solver.sound_speed(sim)
        speed = max(self.max_speed, sim.bodies.max_speed) + c
        if speed < 1e-12:
            return self.dt_max
        cfl = self._cfl(speed)
        floor = 0.0 if c > 0 else self.dt_min        # sound is never under-resolved
        return min(max(cfl, floor), self.dt_max)
