"""Time step: fixed, or the CFL condition as SPlisHSPlasH applies it.

dt = cflFactor * 0.4 * (2 r) / (max(max_i |v_i + dt a_i|, max_b |v_b|) + c), clamped to [cflMinTimeStepSize,
cflMaxTimeStepSize] ([DF] TimeStep::computeTimeStepSize); v_b are the animated bodies' sample
velocities (so a fast body cannot pass through fluid in one step). c is the solver's signal speed: 0 for
DFSPH and IISPH (exactly SPlisHSPlasH's rule), the speed of sound for WCSPH, whose explicit pressure
must resolve sound (SPlisHSPlasH leaves that to the user; a too-large step explodes). For WCSPH the
acoustic bound wins over cflMinTimeStepSize. cflMethod 0 keeps timeStepSize.

cflMethod 2 is SPlisHSPlasH's step adapted to the pressure solver's effort ([DF]
Simulation::updateTimeStepSize): the last step's dt is scaled by 0.9 when the last density (pressure)
solve took more than 10 iterations and by 1.1 when it took fewer than 5, and the CFL step above caps it.
So dt starts at timeStepSize and grows by 10 % a step while the solver converges quickly; a scene whose
solver needs many iterations runs at a smaller step than CFL alone would give it.
"""
from __future__ import annotations

import math

import quadrants as qd

from .. import backend

CFL_CONSTANT = 0.4   # [DF] TimeStep.cpp
# cflMethod 2 ([DF] Simulation::updateTimeStepSize): shrink above, grow below these iteration counts
ITERATIONS_HIGH, ITERATIONS_LOW = 10, 5
SHRINK, GROW = 0.9, 1.1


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
        return self._adapt(sim, min(self._cfl(c), self.dt_max) if c > 0 else self.dt_max)

    def _adapt(self, sim, dt: float) -> float:
        """cflMethod 2: at most the last dt scaled by the last density solve's iteration count; else dt."""
        if self.method != 2:
            return dt
        its = sim.solver.stats.get("pressure_iterations", 0)
        return min(dt, sim.dt * (SHRINK if its > ITERATIONS_HIGH else GROW if its < ITERATIONS_LOW else 1.0))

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
            dt = self.dt_max
        else:
            floor = 0.0 if c > 0 else self.dt_min    # sound is never under-resolved
            dt = min(max(self._cfl(speed), floor), self.dt_max)
        return self._adapt(sim, dt)
