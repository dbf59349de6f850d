"""The per-step neighbourhood: fluid grid, fluid-fluid and fluid-boundary lists, periodic re-sort."""
from __future__ import annotations

from .grid import NeighborList, UniformGrid


class NeighborSearch:
    def __init__(self, lo, hi, h: float, capacity: int, sort_interval: int = 25):
        self.grid = UniformGrid(lo, hi, h, capacity)
        self.ff = NeighborList(capacity)
        self.fb = NeighborList(capacity, slack=None)   # counts jump when a particle reaches a wall
        self.sort_interval = int(sort_interval)
        self.steps = 0             # updates so far (the re-sort schedule; checkpointed)

    def update(self, fluid, boundary):
        """Re-sort the fluid by cell every sort_interval steps, then rebuild both lists."""
        n = fluid.n
        self.grid.build(n, fluid["x"])
        if self.steps % self.sort_interval == 0:
            fluid.permute(self.grid.order)
            self.ff.permute(n, self.grid.order)
            self.grid.build(n, fluid["x"])
        self.steps += 1
        self.ff.build(n, fluid["x"], self.grid, same=True)
        if boundary.n:
            self.fb.build(n, fluid["x"], boundary.grid, same=False)
        else:
            self.fb.clear()
