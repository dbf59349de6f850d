"""Methods by category and string name. Scenes name methods; unknown names list the choices."""
from __future__ import annotations

from typing import Callable

_REGISTRY: dict[str, dict[str, object]] = {}


class UnknownMethodError(KeyError):
    def __str__(self) -> str:  # KeyError quotes its message; people read this one
        return str(self.args[0])


def register(category: str, name: str) -> Callable:
    """Class decorator: ``@register("pressure", "dfsph")``."""
    def deco(obj):
        _REGISTRY.setdefault(category, {})[name] = obj
        return obj
    return deco


def get(category: str, name: str):
    entries = _REGISTRY.get(category, {})
    if name not in entries:
        raise UnknownMethodError(
            f"unknown {category} method {name!r}; choose one of: {', '.join(sorted(entries)) or '(none)'}")
    return entries[name]


def names(category: str) -> list[str]:
    return sorted(_REGISTRY.get(category, {}))
