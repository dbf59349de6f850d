import os
from pathlib import Path

import pytest

# The suite runs on pytest-xdist workers (pyproject: -n auto, whole files per worker so that a file's
# cached runs are computed once). Each worker has its own kernel cache (no two processes write one) and
# an equal share of the cores.
WORKER = os.environ.get("PYTEST_XDIST_WORKER", "main")
WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
os.environ.setdefault("RANKINE_KERNEL_CACHE", str(Path(__file__).resolve().parent.parent / ".qd_cache" / WORKER))

from rankine import backend  # noqa: E402

# RANKINE_TEST_ARCH=cuda runs the tests on the GPU (benchmarks/gpu.sh does, for the physics tests)
backend.init(os.environ.get("RANKINE_TEST_ARCH", "cpu"), threads=max(1, (os.cpu_count() or 1) // WORKERS))


def pytest_xdist_auto_num_workers(config):
    """-n auto: one worker per core, at most 4 (each holds a few Simulations' memory)."""
    return max(1, min(os.cpu_count() or 1, 4))

DATA = Path(__file__).parent / "data"


@pytest.fixture(autouse=True, scope="module")
def _fresh_backend():
    """Each test module starts with a fresh quadrants program: a process holds at most 512 field
    trees (about ten per Simulation), and the whole suite builds far more Simulations than that.
    Module-level caches of Simulations (functools.cache) are only used within their module."""
    backend.reset()
    yield


@pytest.fixture
def data_dir():
    return DATA
