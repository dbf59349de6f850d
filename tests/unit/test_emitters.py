"""Emitters and sinks: the emitted volume against width x height x speed x time, layer spacing,
sinks that remove exactly what enters them, and persistent fields that stay together when the
particle count grows and shrinks."""
import numpy as np
import pytest

import rankine

R = 0.01
D = 2 * R


def jet(emitter, sinks=(), t_end=1.0, material=None, domain=((-0.2, -0.5, -0.5), (3.0, 0.5, 0.5))):
    """Particles shot into empty space without gravity or viscosity: they fly ballistically."""
    mat = {"id": "Fluid", "viscosityMethod": 0, "maxEmitterParticles": 100000, **(material or {})}
    scene = {"Configuration": {"particleRadius": R, "timeStepSize": 0.002, "cflMethod": 0,
                               "gravitation": [0, 0, 0], "boundaryHandlingMethod": 0,
                               "domain": [list(domain[0]), list(domain[1])]},
             "Materials": [mat], "Emitters": [emitter], "Sinks": list(sinks)}
    sim = rankine.build(scene)
    while sim.t < t_end - 1e-9:
        st = sim.step()
    return sim, st


def test_box_emitter_volume_and_spacing():
    U, W, H, T = 1.0, 0.2, 0.12, 0.5
    sim, st = jet({"type": 0, "size": [W, H], "translation": [0, 0, 0], "velocity": U, "emitEndTime": T},
                  t_end=T + 0.05)
    per_layer = round(W / D) * round(H / D)
    layers = int(np.floor(U * T / D + 1e-9)) + 1              # layers due at 0, d/U, ..., <= T
    assert st["n_emitted"] == layers * per_layer == sim.fluid.n
    volume = sim.fluid.n * D ** 3
    assert volume == pytest.approx(W * H * U * T, rel=0.05)   # one layer of 26: 4 %
    x = sim.positions()
    from scipy.spatial import cKDTree
    d, _ = cKDTree(x).query(x, k=2)
    assert d[:, 1].min() > 0.99 * D and d[:, 1].max() < 1.01 * D   # a clean lattice, no overlap
    # the layers move along +x at U: the first one is U * t from the emitter
    assert x[:, 0].max() == pytest.approx(U * sim.t, abs=1e-4)


def test_circle_emitter_rotated_upwards():
    sim, st = jet({"type": 1, "width": 8, "translation": [0, 0, 0], "velocity": 0.5,
                   "rotationAxis": [0, 0, 1], "rotationAngle": np.pi / 2, "emitEndTime": 0.2}, t_end=0.25,
                  domain=((-0.5, -0.2, -0.5), (0.5, 1.0, 0.5)))
    x, v = sim.positions(), sim.velocities()
    assert np.allclose(v, [0, 0.5, 0], atol=1e-5)                # local x turned to +y
    rad = np.hypot(x[:, 0], x[:, 2])
    assert rad.max() <= 0.5 * 8 * D + 1e-6
    per_layer = st["n_emitted"] // (int(0.2 * 0.5 / D + 1e-9) + 1)
    assert 40 <= per_layer <= 64                                   # pi 4^2 ~ 50 of the 8 x 8 sites


def test_sink_removes_what_enters_and_nothing_else():
    U, T = 1.0, 1.0
    sink = {"start": [0.5, -1, -1], "end": [2.0, 1, 1]}
    sim, st = jet({"type": 0, "width": 4, "height": 3, "velocity": U}, sinks=[sink], t_end=T)
    x = sim.positions()
    assert not np.any(x[:, 0] >= 0.5)
    # ballistic: the particle with id k was emitted in layer k // 12 at time layer * d / U
    ids = sim.ids()
    emit_time = (ids // 12) * D / U
    expect_x = U * (sim.t - emit_time)
    # every persistent field moved together through the compactions (position matches id)
    assert np.abs(x[:, 0] - expect_x).max() < 1e-4
    # nothing removed early: the survivors are exactly the layers still short of the sink
    emitted = st["n_emitted"]
    all_x = U * (sim.t - (np.arange(emitted) // 12) * D / U)
    assert st["n_removed"] == int(np.sum(all_x >= 0.5 + 1e-6)) or st["n_removed"] == int(np.sum(all_x > 0.5 - 1e-6))
    assert st["n_removed"] + sim.fluid.n == emitted
    assert len(np.unique(ids)) == len(ids)


def test_reuse_box_and_reserve():
    """emitterReuseParticles removes what leaves the emitter box; the reserve caps the live count."""
    sim, st = jet({"type": 0, "width": 4, "height": 3, "velocity": 1.0}, t_end=1.0,
                  material={"maxEmitterParticles": 240, "emitterReuseParticles": True,
                            "emitterBoxMin": [-0.1, -0.5, -0.5], "emitterBoxMax": [0.6, 0.5, 0.5]})
    assert sim.fluid.n <= 240
    assert np.all(sim.positions()[:, 0] <= 0.6)
    assert st["n_removed"] > 0 and st["n_emitted"] - st["n_removed"] == sim.fluid.n


def test_emitted_particles_start_their_vorticity_history():
    """An emitted particle's omega_prev is the curl of its velocity at its
    first refinement (not zero); the flag that says so is cleared after that step."""
    mat = {"vorticityMethod": "rankine", "Wang et al. 2020": {"beta": 0.6, "kinematicViscosity": 0.001}}
    sim, _ = jet({"type": 0, "width": 6, "height": 6, "velocity": 1.0}, t_end=0.2, material=mat)
    f = sim.fluid
    fresh = f.numpy("vorticity_fresh")
    newest = sim.ids() >= sim.next_id - 36            # the layer emitted at the end of the last step
    assert np.all(fresh[~newest] == 0) and np.all(fresh[newest] == 1)
    before = sim.next_id
    sim.step()
    fresh = f.numpy("vorticity_fresh")
    assert np.array_equal(fresh == 1, sim.ids() >= before)    # only a layer emitted in this step, if any
