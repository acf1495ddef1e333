"""Backends execute plans: a registry by name. `get(name)` returns the backend class.

Every backend subclasses `rubikbot.backends.base.Backend` (open / reset / execute / close, plus the
shared `run(plan) -> Report`). Modules load only when their backend is asked for.
"""

from __future__ import annotations

import importlib

BACKENDS: dict[str, str] = {
    "dryrun": "rubikbot.backends.dryrun:DryRunBackend",
    "pybullet": "rubikbot.backends.pybullet.backend:PybulletBackend",
}


class UnknownBackendError(ValueError):
    """No backend of that name."""


def names() -> list[str]:
    return sorted(BACKENDS)


def get(name: str):
    """The backend class registered as `name`; UnknownBackendError (a ValueError) otherwise."""
    target = BACKENDS.get(name)
    if target is None:
        raise UnknownBackendError(f"unknown backend {name!r} (known: {', '.join(names())})")
    module_name, attr = target.split(":")
    return getattr(importlib.import_module(module_name), attr)
