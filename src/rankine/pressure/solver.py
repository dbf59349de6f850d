"""What a pressure solver provides to the step skeleton (``sim/pipeline.py``).

A solver is a set of hooks, never a copy of the loop:
  declare(fluid)     add its per-particle fields to the container;
  pre_forces(sim)    after neighbours and densities, before the non-pressure forces (DFSPH: the
                     divergence solve);
  solve(sim)         after v* = v + dt a (non-pressure): make v* satisfy the pressure condition;
  applied_kappa(sim) the kappa = p / rho^2 that the step's pressure applied over dt, as two weighted
                     fields (w1 k1 + w2 k2): its reaction on the boundary moves dynamic bodies;
  sound_speed(sim)   a signal speed [m/s] the CFL condition adds to the fastest particle's speed
                     (0 for the incompressible solvers; the speed of sound for WCSPH).
``stats`` holds the last step's pressure_iterations, divergence_iterations, density_error_avg/max
and divergence_error (percent of rho0) for the stats columns. ``block`` names the scene's
``Configuration`` block that holds its parameters.
"""
from __future__ import annotations


class PressureSolver:
    name = ""
    block = ""

    def __init__(self, params):
        self.p = params
        self.stats: dict = {}

    def declare(self, fluid):
        pass

    def pre_forces(self, sim):
        pass

    def solve(self, sim):
        raise NotImplementedError

    def applied_kappa(self, sim) -> tuple:
        k = sim.fluid["kappa"]
        return k, 1.0, k, 0.0

    def sound_speed(self, sim) -> float:
        return 0.0
