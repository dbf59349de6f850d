"""quadrants caches each kernel launch by the id() of every argument, floats included, and drops an
entry only when a field argument dies; a time step is a new float at a new address most of the time,
so a long run's caches grew without bound (a 20,000-step soak: 162 -> 229 MB). Simulation.step empties
them every backend.TRIM_EVERY steps (backend.trim_launch_caches); these check that it does, and that
it changes nothing in the results."""
import numpy as np

import rankine
from rankine import backend


def _tank():
    return rankine.build("hydrostatic_tank", {"Configuration.particleRadius": 0.05})


def test_the_step_empties_the_launch_caches_every_trim_interval(monkeypatch):
    monkeypatch.setattr(backend, "TRIM_EVERY", 10)
    sim = _tank()
    for _ in range(19):
        sim.step()
    before = sum(len(m._mapping_cache) for m in backend.launch_caches())
    sim.step()                                   # step 20: trimmed before the step's diagnostics run
    after = sum(len(m._mapping_cache) for m in backend.launch_caches())
    assert len(list(backend.launch_caches())) > 20           # the simulator's kernels are found
    assert before > after and after <= 10, (before, after)
    backend.trim_launch_caches()
    assert sum(len(m._mapping_cache) for m in backend.launch_caches()) == 0


def test_trimming_leaves_the_results_bit_for_bit(monkeypatch):
    runs = []
    for every in (3, 10 ** 9):
        monkeypatch.setattr(backend, "TRIM_EVERY", every)
        sim = _tank()
        for _ in range(30):
            sim.step()
        runs.append((sim.positions().copy(), sim.velocities().copy()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
