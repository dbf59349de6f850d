"""The field pool (rankine.backend.field): a collected owner's fields go to the next allocation of the
same kind, zeroed; a live owner's never do; a Simulation on reused fields runs exactly like one on
fresh fields (kernels are compiled without fast math, which would round differently for another
combination of field trees)."""
import gc

import numpy as np
import quadrants as qd

import rankine
from rankine import backend


class Owner:
    pass


def test_collected_fields_come_back_zeroed_and_live_ones_never():
    a, b = Owner(), Owner()
    fa = backend.field(qd.f32, 7, a, 3)
    fb = backend.field(qd.f32, 7, b, 3)
    fa.from_numpy(np.full((7, 3), np.nan, np.float32))       # what a blown-up run leaves
    del a
    gc.collect()
    c = Owner()
    fc = backend.field(qd.f32, 7, c, 3)
    assert fc is fa                                           # the collected one, not b's live one
    assert np.array_equal(fc.to_numpy(), np.zeros((7, 3), np.float32))
    assert backend.field(qd.f32, 7, Owner(), 3) is not fb     # b is alive: a new field
    assert backend.field(qd.f32, 8, Owner(), 3) is not fa     # another size: a new field
    del b, c
    gc.collect()
    backend.reset()                                           # frees everything, pooled or not
    assert backend.field(qd.f32, 7, Owner(), 3) is not fb


def _run(steps=25):
    sim = rankine.build("dam_break", {"Configuration.particleRadius": 0.04})
    for _ in range(steps):
        sim.step()
    return sim, np.concatenate([sim.by_id("x").ravel(), sim.by_id("v").ravel(), sim.by_id("p")])


def test_a_simulation_on_reused_fields_runs_like_one_on_fresh_fields():
    backend.reset()
    first, fresh = _run()
    x_field = first.fluid["x"]
    alive, fresh_again = _run()              # built while the first is alive: fresh fields
    assert alive.fluid["x"] is not x_field
    assert np.array_equal(fresh, fresh_again)
    del first, alive
    reused, state = _run()                   # the earlier Simulations are gone: their fields come back
    assert reused.fluid["x"] is x_field      # the pool was used (the comparison below is not blind)
    assert np.array_equal(fresh, state)
