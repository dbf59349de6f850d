"""A paddle spinning in a closed tank of fluid: the fluid spins up in the paddle's direction, its
angular momentum grows with the sign of the rotation, and no fluid ends up inside the paddle."""
import numpy as np
import pytest

import rankine
from rankine.geometry.sampling import inside_mesh


def paddle_tank(omega):
    return {"Configuration": {"particleRadius": 0.025, "timeStepSize": 0.004, "cflMethod": 1,
                              "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 0},
            "Materials": [{"id": "Fluid", "viscosity": 0.01}],
            "FluidBlocks": [{"start": [-0.4, 0.0, -0.4], "end": [0.4, 0.3, 0.4]}],
            "RigidBodies": [
                {"shape": "box", "scale": [0.8, 0.5, 0.8], "translation": [0, 0.25, 0], "isWall": True},
                {"shape": "box", "scale": [0.5, 0.2, 0.06], "translation": [0, 0.15, 0],
                 "animation": {"phases": [{"angularVelocity": omega, "axis": [0, 1, 0]}]}}]}


@pytest.mark.parametrize("omega", [3.0, -3.0])
def test_spinning_paddle_spins_the_fluid_up(omega):
    sim = rankine.build(paddle_tank(omega))
    L = {}
    while sim.t < 0.6:
        st = sim.step()
        for mark in (0.2, 0.4, 0.6):
            if mark not in L and sim.t >= mark - 1e-9:
                L[mark] = st["angular_momentum_y"]
    s = np.sign(omega)
    assert s * L[0.2] > 0 and s * L[0.4] > s * L[0.2] and s * L[0.6] > s * L[0.4]
    # the x and z components stay small next to the driven one
    assert abs(st["angular_momentum_x"]) < 0.1 * abs(L[0.6]) and abs(st["angular_momentum_z"]) < 0.1 * abs(L[0.6])
    # the fluid near the paddle tip moves with it: mean azimuthal velocity has the paddle's sign
    x, v = sim.positions(), sim.velocities()
    rad = np.hypot(x[:, 0], x[:, 2])
    ring = (rad > 0.15) & (rad < 0.3) & (x[:, 1] > 0.05) & (x[:, 1] < 0.25)
    e_phi = np.stack([-x[:, 2], np.zeros(len(x)), x[:, 0]], axis=1) / np.maximum(rad, 1e-9)[:, None]
    v_phi = -(v * e_phi).sum(axis=1)      # e_phi above is clockwise about +y; flip to right-handed
    assert s * v_phi[ring].mean() > 0.05
    v_mesh, f_mesh = sim.bodies.posed_meshes(sim.t)[1]
    assert inside_mesh(x, v_mesh, f_mesh).min() > 0
