"""The field pool (rankine.backend.field): a collected owner's fields go to the next allocation of the
same kind, zeroed; a live owner's never do; a Simulation on reused fields runs exactly like one on
fresh fields (kernels are compiled without fast math, which would round differently for another
combination of field trees)."""
import gc

import numpy as np
import pytest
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


def _fill_trees(upto: int) -> list:
    """Make field trees until the process holds ``upto``, cheaply: one new field of a new size per
    tree, materialized without a kernel (quadrants starts a tree at each materialization). Returns
    their owners (alive)."""
    from quadrants.lang import impl

    owners = []
    while backend.trees() < upto:
        owners.append(Owner())
        backend.field(qd.f32, 1000 + len(owners), owners[-1])
        impl.get_runtime().materialize()
    return owners


def _small(size: float):
    return rankine.build("hydrostatic_tank", {"Configuration.particleRadius": size})


def test_simulations_of_new_sizes_build_across_the_field_tree_limit():
    """quadrants crashes the process at its 513th field tree. Here the process goes past that
    count: trees of dropped owners fill it to 8 under the limit, then Simulations of sizes not seen
    before are built and stepped, one after another (each makes about 11 trees): the build starts
    afresh when nothing alive holds fields, so every one runs."""
    backend.reset()
    del _fill_trees(backend.TREE_LIMIT - 8)[:]
    before = backend.trees()
    made = 0
    for size in (0.047, 0.049, 0.051):
        sim = _small(size)
        sim.run(steps=2)
        assert np.isfinite(sim.fluid.numpy("x")).all() and sim.step_count == 2
        made += 1
        del sim
    assert before + 11 * made > backend.TREE_LIMIT          # more trees than the limit were needed
    assert backend.trees() < backend.TREE_LIMIT - backend.TREE_RESERVE


def test_the_field_tree_limit_with_live_simulations_is_one_clear_error_not_a_crash():
    backend.reset()
    alive = _small(0.05)
    alive.run(steps=1)
    owners = _fill_trees(backend.TREE_LIMIT - 8)
    with pytest.raises(backend.BackendError, match="field trees.*del sim"):
        _small(0.053)
    owners += _fill_trees(backend.TREE_LIMIT)             # up to the limit itself: the next tree is refused
    with pytest.raises(backend.BackendError, match="limit of 512 field trees"):
        backend.field(qd.f32, 77, Owner())
    alive.run(steps=1)                                    # the live Simulation is untouched
    assert alive.step_count == 2
    del alive, owners
    sim = _small(0.053)                                   # nothing alive: the build starts afresh
    sim.run(steps=1)
    assert sim.step_count == 1
