"""The robot model that planners and backends share: a profile and its compiled transition table."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

from rubikbot.motion.compiler import TransitionTable, compile_table
from rubikbot.motion.profile import Profile, ProfileError, load_profile


TABLES = ("rules", "validated")
"""`rules`: the table compiled from the profile's rules; `validated`: the rules' candidates kept only
where IK, collision checks and the arm motion planner validate them (profiles with a `kinematics`
section; docs/kinematics.md)."""


class RobotModel:
    """A robot profile plus its transition table (compiled or loaded from the cache on first use).

    With `table="validated"` the table is the kinematically validated one (`rubikbot.kinematics`):
    loaded from the cache, else validated with `workers` processes and `progress` bars (minutes).
    """

    def __init__(self, profile: Profile, table: str = "rules", workers: int = 1, progress=None) -> None:
        if table not in TABLES:
            raise ValueError(f"unknown table {table!r} (known: {', '.join(TABLES)})")
        if table == "validated" and profile.kinematics is None:
            raise ProfileError(f"{profile.source}: --table validated needs a kinematics section in the profile")
        self.profile = profile
        self.table_kind = table
        self._workers = workers
        self._progress = progress

    @classmethod
    def with_table(cls, profile: Profile, table_kind: str, table: TransitionTable) -> "RobotModel":
        """A model on a table already at hand (e.g. just validated with progress bars)."""
        model = cls(profile, table_kind)
        model.__dict__["table"] = table      # what the cached property would have computed
        return model

    @property
    def name(self) -> str:
        return self.profile.name

    @cached_property
    def table(self) -> TransitionTable:
        if self.table_kind == "validated":
            from rubikbot.kinematics.table import validated_table

            return validated_table(self.profile, workers=self._workers, progress=self._progress)
        return compile_table(self.profile)

    def __repr__(self) -> str:
        return f"RobotModel({self.profile.name!r}, source={self.profile.source!r}, table={self.table_kind!r})"


_MODELS: dict[str, RobotModel] = {}


def load_model(path: str | Path | None = None, table: str = "rules") -> RobotModel:
    """The model of a profile file (default: the PR2); memoised per resolved path, file contents and
    table kind."""
    profile = load_profile(path)
    key = f"{Path(profile.source).resolve()}:{profile.definition()}:{profile.start}:{table}"
    model = _MODELS.get(key)
    if model is None or model.profile != profile:
        model = _MODELS[key] = RobotModel(profile, table=table)
    return model
