"""The per-step neighbourhood: fluid grid, fluid-fluid and fluid-boundary lists (with the densities they sum),
periodic re-sort."""
from __future__ import annotations

from .grid import NeighborList, UniformGrid


class NeighborSearch:
    def __init__(self, lo, hi, h: float, capacity: int, sort_interval: int = 25):
        self.grid = UniformGrid(lo, hi, h, capacity)
        self.ff = NeighborList(capacity)
        self.fb = NeighborList(capacity, slack=None)   # counts jump when a particle reaches a wall
        self.sort_interval = int(sort_interval)
        self.steps = 0             # updates so far (the re-sort schedule; checkpointed)

    def update(self, fluid, boundary, rho0: float):
        """Re-sort the fluid by cell every sort_interval steps, then rebuild both lists, which also sum the
        fluid's densities rho and volumes V = m / rho."""
        n = fluid.n
        self.grid.build(n, fluid["x"])
        if self.steps % self.sort_interval == 0:
            fluid.permute(self.grid.order)
            self.ff.permute(n, self.grid.order)
            self.grid.build(n, fluid["x"])
        self.steps += 1
        m, rho, vol = fluid["m"], fluid["rho"], fluid["V"]
        self.ff.build(n, fluid["x"], self.grid, True, (m, m, 1.0, rho, vol))
        if boundary.n:
            self.fb.build(n, fluid["x"], boundary.grid, False, (m, boundary.set["volume"], rho0, rho, vol))
        else:
            self.fb.clear()
