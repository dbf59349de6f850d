"""Optional parts of rankine, installed as extras: a plain ``pip install rankine`` simulates and writes
frames, stats and the preview picture; pictures and movies, surface meshes and Dask sweeps need
their extra, and say which."""
from __future__ import annotations

import importlib

EXTRAS = {"render": "pictures and movies (rankine render, compare)", "surface": "surface meshes (rankine surface)",
          "sweep": "parameter sweeps on Dask (rankine sweep)",
          "bodies": "convex decompositions of concave rigid bodies (RigidBodies collisionShape 'parts')"}


class MissingExtra(RuntimeError):
    """An optional part is not installed; the message names the extra that brings it."""


def require(module: str, extra: str):
    """Import ``module``, or raise MissingExtra naming ``extra``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtra(f"{EXTRAS[extra]} need the '{extra}' extra ({exc.name or module} is not installed): "
                           f"pip install 'rankine[{extra}]'") from None
