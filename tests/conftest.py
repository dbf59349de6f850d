import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("RANKINE_KERNEL_CACHE", str(Path(__file__).resolve().parent.parent / ".qd_cache"))

from rankine import backend  # noqa: E402

# RANKINE_TEST_ARCH=cuda runs the tests on the GPU (benchmarks/gpu.sh does, for the physics tests)
backend.init(os.environ.get("RANKINE_TEST_ARCH", "cpu"))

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
