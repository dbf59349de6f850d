"""A quick picture of a state: particles projected on the plane normal to gravity's horizontal
axis (a side view), coloured by speed, with the boundary samples in grey (matplotlib, no GPU)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def side_view_axes(gravity) -> tuple[int, int]:
    g = np.abs(np.asarray(gravity, float))
    up = int(np.argmax(g)) if g.max() > 0 else 1
    horiz = [k for k in range(3) if k != up]
    return horiz[0], up


def write_preview(path: Path, sim, title: str = "") -> None:
    from matplotlib.figure import Figure         # no pyplot: no backend switch, no global state

    a, b = side_view_axes(sim.gravity)
    x = sim.positions()
    speed = np.linalg.norm(sim.velocities(), axis=1)
    fig = Figure(figsize=(8, 5), dpi=120)
    ax = fig.subplots()
    bx = sim.boundary_positions()
    if len(bx):
        ax.scatter(bx[:, a], bx[:, b], s=0.2, c="0.75", linewidths=0)
    order = np.argsort(x[:, 3 - a - b])
    sc = ax.scatter(x[order, a], x[order, b], s=1.5, c=speed[order], cmap="viridis", linewidths=0)
    fig.colorbar(sc, ax=ax, label="speed [m/s]")
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[a] + " [m]")
    ax.set_ylabel("xyz"[b] + " [m]")
    ax.set_title(title or f"t = {sim.t:.3f} s, {sim.fluid.n} particles")
    fig.tight_layout()
    fig.savefig(path, format="png")
