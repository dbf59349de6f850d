"""Runs repeat bit for bit whatever the thread count: the neighbour lists are in cell order with
each cell in index order, their runs placed by a prefix sum, and the solvers' convergence sums are
fixed point (kernels/reduce.py), so 1 and 2 threads give the same state after 150 steps of a dam
break with DFSPH and the Rankine refinement."""
import subprocess
import sys

CODE = r'''
import hashlib, sys
from rankine import backend
backend.init("cpu", threads=int(sys.argv[1]))
import rankine
sim = rankine.build("dam_break", {"Configuration.particleRadius": 0.025, "Materials.0.vorticityMethod": "rankine"})
for _ in range(150):
    sim.step()
h = hashlib.sha256()
for name in ("x", "v", "omega_prev", "kappa_density"):
    h.update(sim.by_id(name).tobytes())
print("STATE", h.hexdigest(), sim.fluid.n, sim.step_count)
'''


def _state(threads: int) -> str:
    p = subprocess.run([sys.executable, "-c", CODE, str(threads)], capture_output=True, text=True, timeout=600)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("STATE ")]
    assert p.returncode == 0 and lines, p.stderr[-2000:]
    return lines[0]


def test_one_and_two_threads_give_the_same_state():
    assert _state(1) == _state(2)
