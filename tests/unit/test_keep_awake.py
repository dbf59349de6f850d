"""The CPU wake-up latency request (backend.py): a 0 us request is written while a Simulation steps
on the CPU and dropped once stepping has stopped; without access to the device, or turned off,
nothing is requested and the run is unchanged."""
import os
import struct
import time

import numpy as np
import pytest

import rankine
from rankine import backend

SMALL = {"Configuration.particleRadius": 0.04}


@pytest.fixture
def awake(monkeypatch):
    """A fresh request state (enabled), dropped 0.2 s after the last step."""
    state = backend._KeepAwake()
    state.enabled = True
    monkeypatch.setattr(backend, "_awake", state)
    monkeypatch.setattr(backend, "KEEP_AWAKE_IDLE_S", 0.2)
    yield state
    with state.lock:
        state.release()


def _open_to(path) -> bool:
    """Whether this process has a file descriptor open on ``path``."""
    fds = os.listdir("/proc/self/fd")
    return any(os.path.realpath(f"/proc/self/fd/{fd}") == str(path) for fd in fds
               if os.path.exists(f"/proc/self/fd/{fd}"))


def _released_within(path, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if not _open_to(path):
            return True
        time.sleep(0.02)
    return False


@pytest.mark.skipif(backend.arch() != "cpu", reason="the request is made on the CPU backend only")
def test_a_zero_latency_request_is_held_while_stepping_and_dropped_after(awake, monkeypatch, tmp_path):
    device = tmp_path / "cpu_dma_latency"          # a stand-in file shows what is written and when
    device.write_bytes(b"")
    monkeypatch.setattr(backend, "KEEP_AWAKE_DEVICE", str(device))
    sim = rankine.build("dam_break", SMALL)
    assert backend.keep_awake_status() == "not requested yet" and not _open_to(device)
    for _ in range(3):
        sim.step()
    assert _open_to(device)                        # held between steps
    assert struct.unpack("i", device.read_bytes()) == (0,)
    assert backend.keep_awake_status() == "held while stepping"
    assert _released_within(device, 2.0)           # dropped once stepping stops
    sim.step()                                     # and requested again by the next step
    assert _open_to(device)
    assert _released_within(device, 2.0)


@pytest.mark.skipif(backend.arch() != "cpu", reason="the request is made on the CPU backend only")
def test_without_access_or_turned_off_nothing_is_requested_and_results_are_the_same(awake, monkeypatch, tmp_path):
    sim_a = rankine.build("dam_break", SMALL)
    for _ in range(5):
        sim_a.step()
    monkeypatch.setattr(backend, "KEEP_AWAKE_DEVICE", str(tmp_path / "missing" / "cpu_dma_latency"))
    fresh = backend._KeepAwake()
    fresh.enabled = True                           # asked for, but the device is missing
    monkeypatch.setattr(backend, "_awake", fresh)
    sim_b = rankine.build("dam_break", SMALL)
    for _ in range(5):
        sim_b.step()
    assert backend.keep_awake_status().startswith("unavailable (") and "No such file" in backend.keep_awake_status()
    np.testing.assert_array_equal(sim_a.positions(), sim_b.positions())
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    monkeypatch.setattr(backend, "KEEP_AWAKE_DEVICE", str(device))
    monkeypatch.delenv("RANKINE_KEEP_AWAKE", raising=False)
    off = backend._KeepAwake()                     # the default: off (a machine-wide setting, only when asked)
    monkeypatch.setattr(backend, "_awake", off)
    backend.init("cpu")                            # as `rankine run` without --keep-awake does
    rankine.build("dam_break", SMALL).step()
    assert backend.keep_awake_status() == "off" and not _open_to(device) and device.read_bytes() == b""


def test_the_cli_reports_the_request(awake, tmp_path, capsys):
    from rankine.cli import main
    awake.enabled = False
    rc = main(["run", "dam_break", "-o", str(tmp_path / "o"), "--steps", "2", "--quiet", "--no-preview",
               "--set", "Configuration.particleRadius=0.04"])
    out = capsys.readouterr().out
    assert rc == 0
    expected = "CPU wake-up latency request: off" if backend.arch() == "cpu" else "output in"
    assert expected in out
    rc = main(["run", "dam_break", "-o", str(tmp_path / "o2"), "--steps", "2", "--quiet", "--no-preview",
               "--keep-awake", "--set", "Configuration.particleRadius=0.04"])
    assert rc == 0 and awake.enabled                # --keep-awake asks for it
