"""Optional dependencies (pyproject extras): import one, or fail in one line naming the extra."""

from __future__ import annotations

import importlib
from types import ModuleType


class MissingExtra(RuntimeError):
    """An optional dependency is not installed; the message names the extra that installs it."""


def require(module: str, extra: str, feature: str, what: str) -> ModuleType:
    """`module` imported, or MissingExtra: "<feature> needs <what>: pip install 'rubikbot[<extra>]'"."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(f"{feature} needs {what}: pip install 'rubikbot[{extra}]'") from None
