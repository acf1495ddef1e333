"""The pybullet backend: a physical cube of 26 cubies, two constraint-driven parallel-jaw grippers,
pre-touch by ray casts and a head camera. See docs/pybullet.md.

`PybulletBackend` is loaded lazily by the backend registry (`rubikbot.backends.get("pybullet")`).
"""

from __future__ import annotations


def __getattr__(name: str):
    if name in ("PybulletBackend", "BackendUnavailable"):
        from rubikbot.backends.pybullet import backend

        return getattr(backend, name)
    raise AttributeError(name)
