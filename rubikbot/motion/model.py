"""The robot model that planners and backends share: a profile and its compiled transition table."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

from rubikbot.motion.compiler import TransitionTable, compile_table
from rubikbot.motion.profile import Profile, load_profile


class RobotModel:
    """A robot profile plus its transition table (compiled or loaded from the cache on first use)."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile

    @property
    def name(self) -> str:
        return self.profile.name

    @cached_property
    def table(self) -> TransitionTable:
        return compile_table(self.profile)

    def __repr__(self) -> str:
        return f"RobotModel({self.profile.name!r}, source={self.profile.source!r})"


_MODELS: dict[str, RobotModel] = {}


def load_model(path: str | Path | None = None) -> RobotModel:
    """The model of a profile file (default: the PR2); memoised per resolved path and file contents."""
    profile = load_profile(path)
    key = f"{Path(profile.source).resolve()}:{profile.definition()}:{profile.start}"
    model = _MODELS.get(key)
    if model is None or model.profile != profile:
        model = _MODELS[key] = RobotModel(profile)
    return model
