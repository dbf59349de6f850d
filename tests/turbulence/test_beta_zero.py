"""beta = 0 is bit-identical to the base solver (r_c = 0 skips the refinement), with DFSPH and IISPH.

Parallel float reductions (the solvers' error sums, the CFL maximum) and the counting sort's atomic
slots make two runs with several threads differ in the last bits, so both runs go in one subprocess
with a single thread, where every run is deterministic. beta = 0.6 in the same process must differ
(the positive control)."""
import json
import os
import subprocess
import sys

import pytest

SCRIPT = r'''
import json, sys, numpy as np
from rankine import backend
backend.init("cpu", threads=1)
import rankine
solver = sys.argv[1]
def run(model, beta=0.0):
    over = {"Configuration.particleRadius": 0.04, "Configuration.simulationMethod": solver,
            "Materials.0.vorticityMethod": model, "Materials.0.Wang et al. 2020.beta": beta}
    sim = rankine.build("dam_break", over)
    for _ in range(40):
        sim.step()
    return np.concatenate([sim.by_id("x").ravel(), sim.by_id("v").ravel(), sim.by_id("p")])
base = run("none")
print(json.dumps({"same": bool(np.array_equal(base, run("rankine", 0.0))),
                  "differs_at_06": bool(not np.array_equal(base, run("rankine", 0.6)))}))
'''


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["dfsph", "iisph"])
def test_beta_zero_is_bit_identical_to_no_model(solver):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", SCRIPT, solver], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["same"], "beta = 0 changed the run"
    assert out["differs_at_06"], "beta = 0.6 did not change the run (the comparison is blind)"
