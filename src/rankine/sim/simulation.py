"""The Simulation: state, the step skeleton, and a run loop with callbacks.

Nothing here parses arguments or prints: callbacks (writers, progress bars, checkpoints) see each
step's stats and decide what to do. Two Simulations can live in one process (they share only the
quadrants backend).
"""
from __future__ import annotations

import math
import time
from typing import Iterable

import numpy as np

from .. import backend
from ..boundary.akinci2012 import Boundary
from ..diagnostics.energy import fluid_diagnostics
from ..turbulence.vorticity import enstrophy
from ..neighbors.search import NeighborSearch
from ..particles.container import FieldSpec, ParticleSet
from . import pipeline
from .stability import InstabilityError, StabilityMonitor  # noqa: F401  (InstabilityError: public here)
from .stage import TurbulenceModel, check_stages
from .timestep import TimeStepper

STATS_COLUMNS = ["step", "time", "dt", "n_fluid", "n_emitted", "n_removed", "n_out_of_domain", "kinetic_energy",
                 "potential_energy", "density_error_avg", "density_error_max", "pressure_iterations",
                 "divergence_iterations", "divergence_error", "max_speed", "enstrophy", "angular_momentum_x",
                 "angular_momentum_y", "angular_momentum_z", "turbulence_energy", "turbulence_ms", "step_ms"]



CORE_FIELDS = (
    FieldSpec("x", dim=3, persistent=True, export=None, unit="m", doc="position"),
    FieldSpec("v", dim=3, persistent=True, export="velocity", unit="m/s", doc="velocity"),
    FieldSpec("a", dim=3, unit="m/s^2", doc="non-pressure acceleration"),
    FieldSpec("m", persistent=True, unit="kg", doc="mass"),
    FieldSpec("rho", export="density", unit="kg/m^3", doc="SPH density"),
    FieldSpec("V", unit="m^3", doc="particle volume m / rho, set with the density"),
    FieldSpec("p", export="pressure", unit="Pa", doc="the step's pressure (for DFSPH both solves' share)"),
    FieldSpec("id", dtype="i32", persistent=True, export="id", doc="particle id (stable across sorting)"),
)


class Simulation:
    def __init__(self, *, x: np.ndarray, v: np.ndarray, particle_radius: float, rho0: float, gravity,
                 boundary_points: np.ndarray, boundary_body: np.ndarray, solver, stages: list, config,
                 domain, meshes=None, sort_interval: int = 25, scene=None, boundary_group=None,
                 capacity: int | None = None, mass_factor: float = 1.0):
        from ..boundary.rigid import KinematicBodies
        if backend.arch() is None:
            backend.init("cpu")
        self.r = float(particle_radius)
        self.h = 4.0 * self.r                      # support radius [DF]: 4 r
        self.rho0 = float(rho0)
        self.mass = mass_factor * self.rho0 * (2.0 * self.r) ** 3     # 1: the 2r lattice is at rest density
        self.gravity = [float(c) for c in gravity]
        self.scene = scene
        self.meshes = meshes or []
        self.config = config
        n = len(x)
        capacity = max(n, capacity or 0)            # room for emitted particles, allocated once
        self.fluid = ParticleSet(capacity)
        for spec in CORE_FIELDS:
            self.fluid.add_field(spec)
        self.solver = solver
        check_stages(stages)
        self.stages = stages
        for part in [solver, *stages]:
            part.declare(self.fluid)
        self.fluid.resize(n)
        self.fluid.set_numpy("x", x.astype(np.float32))
        self.fluid.set_numpy("v", v.astype(np.float32))
        self.fluid.set_numpy("m", np.full(n, self.mass, np.float32))
        self.fluid.set_numpy("id", np.arange(n, dtype=np.int32))
        self.next_id = n
        lo, hi = np.asarray(domain[0], float), np.asarray(domain[1], float)
        self.domain = (lo, hi)
        self.boundary = Boundary(boundary_points, boundary_body, self.h, lo, hi, boundary_group)
        self.bodies = KinematicBodies(self.boundary, [], self.meshes)   # animated bodies (build sets them)
        self.sources = None                                              # emitters and sinks (build sets them)
        self.sensors: list[dict] = []                                    # PressureSensors (build sets them)
        self.neighbors = NeighborSearch(lo, hi, self.h, capacity, sort_interval)
        self.timestep = TimeStepper(config)
        self.dt = float(config.timeStepSize)
        self.t = 0.0
        self.step_count = 0
        self.sync = backend.sync
        self.last_stats: dict = {}
        self.monitor = None          # StabilityMonitor, made at the first step (after build set bodies, sources)

    # -- stepping ------------------------------------------------------------------------------
    def step(self) -> dict:
        t0 = time.perf_counter()
        with backend.stepping():
            ms = pipeline.step(self)
        total = (time.perf_counter() - t0) * 1e3
        if self.step_count % backend.TRIM_EVERY == 0:
            backend.trim_launch_caches()         # kernels' launch caches grow with every new float's address
        ek, ep, (lx, ly, lz) = fluid_diagnostics(self)
        src = self.sources
        st = {"step": self.step_count, "time": self.t, "dt": self.dt, "n_fluid": self.fluid.n,
              "n_emitted": src.n_emitted if src else 0, "n_removed": src.n_removed if src else 0,
              "n_out_of_domain": src.n_out_of_domain if src else 0,
              "kinetic_energy": ek, "potential_energy": ep, "max_speed": self.timestep.max_speed,
              "density_error_avg": 0.0, "density_error_max": 0.0, "pressure_iterations": 0,
              "divergence_iterations": 0, "divergence_error": 0.0, "enstrophy": math.nan,
              "angular_momentum_x": lx, "angular_momentum_y": ly, "angular_momentum_z": lz,
              "turbulence_energy": 0.0, "turbulence_ms": 0.0, "step_ms": total}
        st.update(self.solver.stats)
        model = self.turbulence
        if model is not None:
            st.update(model.stats)
            st["turbulence_energy"] = model.energy(self.dt)
            st["turbulence_ms"] = ms[model.name]
        if self.vorticity_field is not None:
            st["enstrophy"] = enstrophy(self, self.vorticity_field)
        for name, v in ms.items():
            st[f"ms_{name}"] = v
        if self.monitor is None:
            self.monitor = StabilityMonitor(self, self.config)
        self.monitor.check(self, st, (ek, ep))
        self.last_stats = st
        return st

    def stats_columns(self) -> list[str]:
        extra = [k for k in getattr(self.turbulence, "stats", {}) if k not in STATS_COLUMNS]
        return STATS_COLUMNS + extra + [f"ms_{s}" for s in pipeline.stage_names(self)]

    @property
    def turbulence(self):
        """The turbulence model stage (vorticityMethod), or None."""
        return next((s for s in self.stages if isinstance(s, TurbulenceModel)), None)

    @property
    def vorticity_field(self) -> str | None:
        """The fluid field holding this step's SPH curl (a turbulence model's, or the diagnostic's)."""
        return next((s.vorticity_field for s in self.stages if s.vorticity_field is not None), None)

    def run(self, until: float | None = None, steps: int | None = None, callbacks: Iterable = ()) -> None:
        """Step until simulated time ``until`` [s] or for ``steps`` steps, calling the callbacks'
        methods where they have them: ``on_start(sim)``, ``on_step(sim, stats)`` after every step,
        ``on_error(sim, exc)`` when the run stops with an exception, ``on_end(sim)`` always, last."""
        if until is None and steps is None:
            raise ValueError("run() needs until= or steps=")
        callbacks = list(callbacks)
        for cb in callbacks:
            getattr(cb, "on_start", lambda s: None)(self)
        stepping = [cb.on_step for cb in callbacks if hasattr(cb, "on_step")]
        done = 0
        try:
            while True:
                if steps is not None and done >= steps:
                    break
                if until is not None and self.t >= until - 1e-9:
                    break
                st = self.step()
                done += 1
                for on_step in stepping:
                    on_step(self, st)
        except BaseException as exc:
            for cb in callbacks:
                getattr(cb, "on_error", lambda s, e: None)(self, exc)
            raise
        finally:
            for cb in callbacks:
                getattr(cb, "on_end", lambda s: None)(self)

    # -- state (checkpoints) -------------------------------------------------------------------
    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """Everything the next step depends on: every persistent fluid field (in internal order)
        and the scalars of the run, its emitters, its stability monitor and MuJoCo's state of the dynamic bodies.
        The boundary is not stored: static samples are rebuilt by build(), animated ones are posed in closed
        form at t, dynamic ones from their bodies' state."""
        arrays = {f"fluid.{k}": a for k, a in self.fluid.state().items()}
        meta = {"t": self.t, "dt": self.dt, "step_count": self.step_count, "next_id": self.next_id,
                "pressure_iterations": int(self.solver.stats.get("pressure_iterations", 0)),
                "n_fluid": self.fluid.n, "n_boundary": self.boundary.n, "sort_steps": self.neighbors.steps,
                "sources": self.sources.state() if self.sources is not None else None,
                "monitor": self.monitor.state() if self.monitor is not None else None,
                "turbulence": self.turbulence.state() if self.turbulence is not None else None,
                "bodies": self.bodies.dynamic.state() if self.bodies.dynamic is not None else None}
        return arrays, meta

    def load_state(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Continue from ``state()`` of a Simulation built from the same scene."""
        want = {f"fluid.{k}" for k, s in self.fluid.specs.items() if s.persistent}
        if set(arrays) != want:
            missing, extra = sorted(want - set(arrays)), sorted(set(arrays) - want)
            raise ValueError("the checkpoint does not fit this scene's methods"
                             + (f"; it lacks {', '.join(missing)}" if missing else "")
                             + (f"; it has {', '.join(extra)} the scene does not use" if extra else ""))
        if meta["n_boundary"] != self.boundary.n:
            raise ValueError(f"the checkpoint has {meta['n_boundary']} boundary samples, this scene builds "
                             f"{self.boundary.n} (a mesh or the resolution changed)")
        n = int(meta["n_fluid"])
        if n > self.fluid.capacity:
            raise ValueError(f"the checkpoint has {n} fluid particles, more than this scene's capacity "
                             f"{self.fluid.capacity}")
        self.fluid.resize(n)
        for key, a in arrays.items():
            self.fluid.set_numpy(key.split(".", 1)[1], a)
        self.t, self.dt = float(meta["t"]), float(meta["dt"])
        self.step_count, self.next_id = int(meta["step_count"]), int(meta["next_id"])
        self.neighbors.steps = int(meta["sort_steps"])
        self.solver.stats["pressure_iterations"] = int(meta.get("pressure_iterations", 0))   # cflMethod 2 reads it
        if self.sources is not None and meta["sources"] is not None:
            self.sources.load_state(meta["sources"])
        self.monitor = StabilityMonitor.from_state(self, self.config, meta["monitor"]) if meta["monitor"] else None
        if self.turbulence is not None:
            self.turbulence.load_state(meta.get("turbulence") or {})
        if self.bodies.dynamic is not None:
            if not meta.get("bodies"):
                raise ValueError("the checkpoint has no rigid-body state, and this scene has dynamic bodies")
            self.bodies.dynamic.load_state(meta["bodies"])
        self.bodies.move(self.t)

    def pair_args(self) -> tuple:
        """The leading arguments of a non-pressure pair kernel: n, fluid x v m rho, the fluid-fluid
        list, boundary x v volume, the fluid-boundary list, h, rho0."""
        f, b, nb = self.fluid, self.boundary.set, self.neighbors
        return (f.n, f["x"], f["v"], f["m"], f["rho"], nb.ff.nbr, nb.ff.span, b["x"], b["v"], b["volume"],
                nb.fb.nbr, nb.fb.span, self.h, self.rho0)

    # -- reading state -------------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        return self.fluid.numpy("x")

    def velocities(self) -> np.ndarray:
        return self.fluid.numpy("v")

    def densities(self) -> np.ndarray:
        return self.fluid.numpy("rho")

    def pressures(self) -> np.ndarray:
        return self.fluid.numpy("p")

    def fluid_pressure(self, points) -> np.ndarray:
        """The fluid's pressure [Pa] at each point ((n, 3), m): the Shepard average over the kernel support,
        0 where no fluid is within it. Next to a wall it reads high; use wall_pressure there (post.probes)."""
        from ..post.probes import fluid_pressure_at
        volume = self.fluid.numpy("m") / self.fluid.numpy("rho")
        return fluid_pressure_at(self.positions(), self.pressures(), volume, points, self.h)

    def wall_pressure(self, centers, normals, radius=None) -> np.ndarray:
        """What pressure sensors flush with a wall read [Pa]: the fluid's normal force on the wall's boundary
        samples within ``radius`` [m] (default h / 2) of each of ``centers`` ((n, 3), points on the walls' faces;
        ``normals`` (3,) or (n, 3) pointing into the fluid) over their area (post.probes)."""
        from ..post.probes import wall_sensor
        centers = np.atleast_2d(np.asarray(centers, dtype=np.float64))
        normals = np.broadcast_to(np.asarray(normals, dtype=np.float64), centers.shape)
        xb = self.boundary.set.numpy("x")
        r = self.h / 2 if radius is None else radius
        return self._wall_readings([wall_sensor(xb, c, n, r, self.h) for c, n in zip(centers, normals)])

    def _wall_readings(self, sensors) -> np.ndarray:
        from ..post.probes import wall_pressure_at
        f, b = self.fluid, self.boundary.set
        return wall_pressure_at(self.positions(), f.numpy("m"), f.numpy("rho"), self.pressures(), b.numpy("x"),
                                b.numpy("volume"), self.rho0, sensors, self.h)

    def read_sensors(self) -> np.ndarray:
        """The scene's PressureSensors now [Pa], in their order (what sensors.csv gets every step)."""
        out = np.zeros(len(self.sensors))
        wall = [k for k, s in enumerate(self.sensors) if s["wall"] is not None]
        fluid = [k for k, s in enumerate(self.sensors) if s["wall"] is None]
        if wall:
            out[wall] = self._wall_readings([self.sensors[k]["wall"] for k in wall])
        if fluid:
            out[fluid] = self.fluid_pressure([self.sensors[k]["position"] for k in fluid])
        return out

    def ids(self) -> np.ndarray:
        return self.fluid.numpy("id")

    def by_id(self, name: str) -> np.ndarray:
        """A field ordered by particle id (the container re-sorts particles internally)."""
        order = np.argsort(self.ids(), kind="stable")
        return self.fluid.numpy(name)[order]

    def boundary_positions(self) -> np.ndarray:
        return self.boundary.set.numpy("x")

    def refresh_density(self):
        """Recompute neighbours and densities for the current positions (e.g. before step 0 output)."""
        self.neighbors.update(self.fluid, self.boundary, self.rho0)
