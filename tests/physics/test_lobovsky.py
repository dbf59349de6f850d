"""Lobovsky et al. (2014) dam break, H = 300 mm: the pressure on the downstream wall against the experiment.

The data and their source: tests/data/validation/README.md. The built-in scene ``lobovsky_2014`` is the
experiment's tank (1610 x 600 x 150 mm, the column 600 x 300 x 150 mm), run here at r = 7.5 mm (8,000 particles,
20 across the column's height), with DFSPH (IISPH meets the same criteria at r = 7.5 mm and 5 mm:
docs/validation.md, ``python -m benchmarks lobovsky``). The sensors are read as an experiment's flush sensors
read: the fluid's normal force on the wall's boundary samples around each sensor over their area (the scene's
PressureSensors, ``Simulation.read_sensors``; a fluid-side Shepard average reads about 3x too high here, because
the particles next to an Akinci wall carry more than the water's pressure). The criteria, in
T = t sqrt(g / H) and P = p / (rho g H):

* the impact: the sensors stay dry until the front arrives, and the first time the signal (a moving mean over
  0.1 in T, as the experiment's curves are drawn from many repetitions) passes P = 0.3 at sensors 1 and 3 is
  within 0.15 of the experiment's, the uncertainty of the gate's release (as for Martin & Moyce); sensor 4
  rises slowly (2.7 < T < 3.2) as the run-up climbs past it, so its crossing time measures its level, which
  the next item checks, more than the front's timing;
* the level after the impact: the mean P over 3 <= T <= 5.7 (until the reflected wave returns) within 30 % of
  the experiment's at sensors 1, 3 and 4, and its RMS difference from the experiment's curve over 3 <= T <= 7
  below 0.2. The tolerances are ours: measured at r = 7.5 mm and 5 mm, sensor 1 reads -4 to +14 %, sensor 3
  reads 22-28 % high and sensor 4 22-24 % low, with RMS differences of 0.12-0.17 (docs/validation.md); the
  level of the fluid-side reading (+190 % at sensor 1) or a unit error fail them.
The impact's peak is not compared: the experiment's peaks scatter widely between repetitions and the
simulation's are resolution-limited.
"""
import numpy as np
import pytest

import rankine

from ..conftest import DATA

H, G = 0.3, 9.81
SENSORS = {1: 0.003, 3: 0.03, 4: 0.08}          # heights above the bed [m]


def _experiment():
    d = np.genfromtxt(DATA / "validation" / "lobovsky_2014_h300_pressure.csv", delimiter=",", comments="#",
                      skip_header=5)
    return {s: d[d[:, 0] == s, 1:] for s in SENSORS}


def _smoothed(T, P, grid):
    k = np.ones(int(round(0.1 / (grid[1] - grid[0]))))          # a moving mean over 0.1 in T
    return np.convolve(np.interp(grid, T, P), k, mode="same") / np.convolve(np.ones(len(grid)), k, mode="same")


@pytest.mark.slow
def test_wall_pressure_matches_lobovsky():
    exp = _experiment()                                                      # missing data fail
    sim = rankine.build("lobovsky_2014", {"Configuration.particleRadius": 0.0075,
                                          "Configuration.simulationMethod": "dfsph"})
    assert [(s["name"], s["position"][1]) for s in sim.sensors] == [
        ("sensor1", 0.003), ("sensor2", 0.015), ("sensor3", 0.03), ("sensor4", 0.08)]      # the scene's sensors
    T, P = [], []
    while sim.t < 7.0 * np.sqrt(H / G):
        sim.step()
        if sim.step_count % 2 == 0:                  # every 2 ms: 8 readings in the 0.1-in-T average
            T.append(sim.t * np.sqrt(G / H))
            P.append(sim.read_sensors()[[0, 2, 3]] / (1000.0 * G * H))
    T, P = np.array(T), np.array(P)
    grid = np.arange(0.05, 7.0, 0.01)
    for k, s in enumerate(SENSORS):
        Te, Pe = exp[s][:, 0], exp[s][:, 1]
        sm = _smoothed(T, P[:, k], grid)
        assert np.abs(P[T < 2.0, k]).max() < 0.02, f"sensor {s} wet before the front arrived"
        if s in (1, 3):
            arrival, arrival_exp = grid[np.argmax(sm > 0.3)], Te[np.argmax(Pe > 0.3)]
            assert abs(arrival - arrival_exp) < 0.15, f"sensor {s}: impact at T = {arrival:.2f}, exp {arrival_exp:.2f}"
        after = (grid >= 3.0) & (grid <= 5.7)
        level, level_exp = sm[after].mean(), np.interp(grid[after], Te, Pe).mean()
        assert abs(level / level_exp - 1.0) < 0.30, f"sensor {s}: mean P {level:.3f} against {level_exp:.3f}"
        late = (grid >= 3.0) & (grid <= 7.0)
        rms = np.sqrt(np.mean((sm[late] - np.interp(grid[late], Te, Pe)) ** 2))
        assert rms < 0.2, f"sensor {s}: RMS difference {rms:.3f} rho g H"
