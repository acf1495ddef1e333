"""rubikbot: plan, simulate and benchmark a two-handed robot that solves the Rubik's cube."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["Cube", "Move", "InvalidCubeError", "solve", "__version__"]


def __getattr__(name: str):
    # Lazy re-exports keep `import rubikbot` (and so `rubikbot --help`) fast.
    if name in ("Cube", "Move", "InvalidCubeError"):
        from rubikbot import cube

        return getattr(cube, name)
    if name == "solve":
        from rubikbot.solver import solve

        return solve
    raise AttributeError(f"module 'rubikbot' has no attribute {name!r}")
