import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("RANKINE_KERNEL_CACHE", str(Path(__file__).resolve().parent.parent / ".qd_cache"))

from rankine import backend  # noqa: E402

backend.init("cpu")

DATA = Path(__file__).parent / "data"
SHARED = Path(__file__).resolve().parents[2] / "shared"


@pytest.fixture
def data_dir():
    return DATA


def shared_dir() -> Path:
    """../shared beside the checkout (CI lays it out the same way)."""
    for cand in (SHARED, Path(__file__).resolve().parents[1] / "shared"):
        if cand.is_dir():
            return cand
    pytest.skip("shared/ validation data not found beside the checkout")
