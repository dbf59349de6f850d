"""Instability detection: stop a run that has gone wrong, saying where.

After every step the monitor checks, in order:
* non-finite positions or velocities (NaN / inf);
* a speed above the scene's bound: ``Configuration.speedLimit`` [m/s], by default
  SPEED_FACTOR x the fastest speed the scene can explain: free fall over the domain's height
  sqrt(2 |g| H), the emitters' speeds, the animated bodies' fastest samples, the initial velocities;
* an average density error above ``Configuration.densityErrorLimit`` [% of rho0], by default
  DENSITY_FACTOR x the solver's maxError (at least 1 %);
* a density solve that hit maxIterations still NONCONVERGED_FACTOR x its maxError away, in
  ``Configuration.nonConvergedSteps`` consecutive steps (hitting the cap close to the tolerance is
  common and harmless: a settling 40-layer tank at SPlisHSPlasH's default 0.01 % does it for
  dozens of steps, ending at 0.01-0.03 %).
The error names the step, the time, the quantity, the limit and the worst particle (id, position).
"""
from __future__ import annotations

import math

import numpy as np

from .. import backend
from .timestep import _kernel_max_speed

SPEED_FACTOR = 5.0       # a speed 5x beyond anything the scene drives is a blow-up, not a splash
DENSITY_FACTOR = 20.0    # an average compression 20x the tolerance means the solve has lost control
MIN_DENSITY_LIMIT = 1.0  # % of rho0
NONCONVERGED_FACTOR = 10.0


class InstabilityError(RuntimeError):
    """The simulation produced non-finite or runaway values."""


class StabilityMonitor:
    def __init__(self, sim, config):
        lo, hi = sim.domain
        g = np.asarray(sim.gravity, float)
        height = float(hi[int(np.argmax(np.abs(g)))] - lo[int(np.argmax(np.abs(g)))]) if np.any(g) else 0.0
        drive = [math.sqrt(2.0 * float(np.linalg.norm(g)) * height)]
        if sim.fluid.n:
            drive.append(float(np.linalg.norm(sim.velocities(), axis=1).max()))
        drive += [float(np.linalg.norm(e.velocity)) for e in (sim.sources.emitters if sim.sources else [])]
        self.drive = max(drive)          # the animated bodies' speed is added per step (it changes)
        self.explicit_speed = getattr(config, "speedLimit", None)
        block = getattr(config, getattr(sim.solver, "block", ""), None)
        self.max_iterations = getattr(block, "maxIterations", None)
        tol = getattr(block, "maxError", None)
        limit = getattr(config, "densityErrorLimit", None)
        self.density_limit = limit if limit is not None else (
            max(DENSITY_FACTOR * tol, MIN_DENSITY_LIMIT) if tol is not None else None)
        self.converged_enough = NONCONVERGED_FACTOR * tol if tol is not None else None
        self.patience = int(getattr(config, "nonConvergedSteps", 25) or 0)
        self.unconverged = 0

    def state(self) -> dict:
        return {"drive": self.drive, "unconverged": self.unconverged}

    @classmethod
    def from_state(cls, sim, config, s: dict) -> "StabilityMonitor":
        """The monitor of a resumed run: the speed bound of the original start, the streak so far."""
        m = cls(sim, config)
        m.drive, m.unconverged = float(s["drive"]), int(s["unconverged"])
        return m

    def speed_limit(self, sim) -> float:
        if self.explicit_speed is not None:
            return float(self.explicit_speed)
        return SPEED_FACTOR * max(self.drive, sim.bodies.max_speed)

    def _where(self, sim, i: int) -> str:
        x = sim.positions()[i]
        return f"worst particle id {int(sim.ids()[i])} at ({x[0]:.4g}, {x[1]:.4g}, {x[2]:.4g}) m"

    def _fail(self, sim, what: str, i: int | None):
        where = f"; {self._where(sim, i)}" if i is not None else ""
        raise InstabilityError(f"step {sim.step_count}, t = {sim.t:.6g} s: {what}{where}")

    def check(self, sim, stats: dict, energies: tuple[float, float]):
        """Raise InstabilityError if this step went wrong (reads particle arrays only then)."""
        f = sim.fluid
        if f.n == 0:
            return
        if not all(math.isfinite(e) for e in energies):
            x, v = sim.positions(), sim.velocities()
            bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
            self._fail(sim, f"non-finite position or velocity in {int(bad.sum())} particles",
                       int(np.argmax(bad)) if bad.any() else None)
        fastest = float(_kernel_max_speed(f.n, f["v"], f["a"], 0.0, backend.serial(f.n)))
        limit = self.speed_limit(sim)
        if limit > 0 and fastest > limit:
            speed = np.linalg.norm(sim.velocities(), axis=1)
            self._fail(sim, f"speed {fastest:.4g} m/s is above the limit {limit:.4g} m/s (Configuration.speedLimit; "
                            f"default {SPEED_FACTOR:g}x the fastest speed the scene drives); the usual cause is a "
                            "time step too large for the scene: lower Configuration.cflMaxTimeStepSize (or "
                            "timeStepSize with cflMethod 0), a deep column at rest needs the most (README, "
                            "Troubleshooting)", int(np.argmax(speed)))
        err = stats.get("density_error_avg", 0.0)
        if self.density_limit is not None and err > self.density_limit:
            self._fail(sim, f"average density error {err:.4g} % is above the limit {self.density_limit:.4g} % "
                            "(Configuration.densityErrorLimit)", int(np.argmax(sim.densities())))
        if self.max_iterations and self.patience:
            failed = (stats.get("pressure_iterations", 0) >= self.max_iterations
                      and err > self.converged_enough)
            self.unconverged = self.unconverged + 1 if failed else 0
            if self.unconverged >= self.patience:
                self._fail(sim, f"the density solve hit maxIterations {self.max_iterations} with the error still above "
                                f"{NONCONVERGED_FACTOR:g}x maxError in {self.unconverged} consecutive steps "
                                "(Configuration.nonConvergedSteps)", int(np.argmax(sim.densities())))
