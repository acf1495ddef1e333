"""The study file: a YAML grid of cells, checked completely before any trial runs.

A study is planners × robot profiles × error scales × pre-touch on/off × cube sets × backends, with
`trials` trials per cube of each cell::

    name: noise-sweep
    seed: 7                          # every cube and trial seed derives from it
    planners: [fsm, joint]
    robots: [pr2]                    # pr2 = the built-in profile; else YAML files (relative to this file)
    error_scales: [0.5, 1, 2, 3]     # multiplies every motion error sigma (ErrorModel.scaled)
    pretouch: [true, false]
    cubes:
      - {random: 100}                # 100 uniformly random states (seed: the study's, or its own)
      - {file: scrambles.txt}        # one scramble or 54 facelets per line (# comments)
      - {protocol: 200-50}           # Rubiks-M-N: M trials of one sequence of N random turns
    trials: 1                        # trials per cube (a protocol set has its own M)
    backends: [dryrun]
    planner_options: {joint: {time_budget: 0.5}}
    errors: true                     # false: nominal execution (error_scales must then be [1])

Every axis takes one value or a list. `load_study` refuses an unknown key, an empty axis, a bad
value or a cell that cannot run (a planner that cannot serve a profile, a backend that cannot
execute it) with one `StudyError` line naming the file, the key or the cell.
"""

from __future__ import annotations

import hashlib
import inspect
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from rubikbot.fields import is_finite

KEYS = ("name", "description", "seed", "planners", "robots", "error_scales", "pretouch", "cubes", "trials",
        "backends", "planner_options", "errors")
DEFAULT_ROBOT = "pr2"
MAX_CELLS = 10_000
MAX_ROWS = 10_000_000
"""Most trials of one study (the rows of a study this size take about a gigabyte as CSV)."""
MAX_CUBES = 1_000_000
MAX_ERROR_SCALE = 100.0
SOLVER_TIMEOUT_S = 120.0
"""The solver timeout of a study's planners unless `planner_options` sets one."""
RESULTS_VERSION = 1
"""Changes when the meaning of a results row changes (old files are then refused)."""


class StudyError(ValueError):
    """A study file that cannot run; the message names the file and the key or cell."""


@dataclass(frozen=True)
class Robot:
    """A robot profile of the grid."""

    label: str
    """As written in the study (`pr2`, or the file name)."""
    path: str | None
    """The profile file (None: the built-in PR2)."""
    name: str
    """The profile's own name."""
    digest: str
    """A hash of the profile's definition: a changed file makes its old rows incomparable."""


@dataclass(frozen=True)
class StartCube:
    """One cube of a set: where the robot starts, and the task the planner gets."""

    facelets: str
    scramble: str | None = None
    turns: tuple[str, ...] | None = None
    """The face turns to execute (a protocol); None: the planner solves the cube."""


@dataclass(frozen=True)
class CubeSet:
    """A set of cubes: random states, a file of scrambles, or a Rubiks-M-N protocol."""

    label: str
    """Short and stable, used in rows: `random-100@7`, `file:scrambles.txt`, `Rubiks-200-50@7`."""
    cubes: tuple[StartCube, ...]
    trials: int | None
    """Trials per cube fixed by the set (a protocol's M); None: the study's `trials`."""
    digest: str


@dataclass(frozen=True)
class Cell:
    """One combination of the grid's values."""

    planner: str
    robot: Robot
    error_scale: float
    pretouch: bool
    cubes: CubeSet
    backend: str
    planner_options: tuple[tuple[str, Any], ...]
    errors: bool
    trials: int
    """Trials per cube."""
    key: str
    """A digest of everything that determines the cell's rows (with the study seed)."""

    def describe(self) -> str:
        return (f"planner={self.planner} robot={self.robot.label} error_scale={self.error_scale:g} "
                f"pretouch={'on' if self.pretouch else 'off'} cubes={self.cubes.label} backend={self.backend}")

    @property
    def size(self) -> int:
        return len(self.cubes.cubes) * self.trials


@dataclass(frozen=True)
class Study:
    name: str
    source: str
    seed: int
    cells: tuple[Cell, ...]

    @property
    def size(self) -> int:
        """Trials in the whole study."""
        return sum(c.size for c in self.cells)


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def derived_seed(seed: int, *key: int) -> int:
    """A 63-bit seed spawned from `seed` and the integer path `key` (numpy SeedSequence)."""
    state = np.random.SeedSequence(seed, spawn_key=tuple(int(k) for k in key)).generate_state(1, np.uint64)
    return int(state[0]) & (2 ** 63 - 1)


class _Reader:
    def __init__(self, data: Mapping[str, Any], source: str) -> None:
        self.data = data
        self.source = source

    def fail(self, key: str, message: str) -> StudyError:
        return StudyError(f"{self.source}: {key}: {message}")

    def axis(self, key: str, default: Any, check) -> list[Any]:
        value = self.data.get(key, default)
        values = value if isinstance(value, list) else [value]
        if not values:
            raise self.fail(key, "empty list (the grid would have no cell)")
        out = [check(v) for v in values]
        dupes = sorted({json.dumps(v, default=str) for v in out if out.count(v) > 1})
        if dupes:
            raise self.fail(key, f"{dupes[0]} appears twice")
        return out

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise self.fail(key, f"expected an integer in [{lo:,}, {hi:,}], got {_short(value)}")
        return value


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def load_study(path: str | Path) -> Study:
    """Parse and check a study file (see the module docstring); StudyError otherwise."""
    from rubikbot.files import DocumentError, UnreadableFile, parse_yaml, read_text

    source = str(path)
    try:
        data = parse_yaml(read_text(path))
    except (UnreadableFile, DocumentError) as exc:
        raise StudyError(f"{source}: {exc}") from None
    if not isinstance(data, dict):
        raise StudyError(f"{source}: expected a mapping of study keys ({', '.join(KEYS)})")
    unknown = sorted(str(k) for k in data if k not in KEYS)
    if unknown:
        raise StudyError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(KEYS)})")
    return _build(_Reader(data, source), Path(path).resolve().parent)


def _build(r: _Reader, base: Path) -> Study:
    from rubikbot import backends
    from rubikbot.motion import planners
    from rubikbot.stats import MAX_TRIALS

    name = r.data.get("name", Path(r.source).stem)
    if not isinstance(name, str) or not name.strip():
        raise r.fail("name", f"expected a non-empty string, got {_short(name)}")
    seed = r.integer("seed", 0, 0, 2 ** 63 - 1)
    trials = r.integer("trials", 1, 1, MAX_TRIALS)
    errors = r.data.get("errors", True)
    if not isinstance(errors, bool):
        raise r.fail("errors", f"expected true or false, got {_short(errors)}")

    def registered(key: str, what: str, lookup):
        def check(value: Any) -> str:
            if not isinstance(value, str):
                raise r.fail(key, f"expected {what} names, got {_short(value)}")
            try:
                lookup(value)
            except ValueError as exc:  # UnknownPlannerError / UnknownBackendError
                raise r.fail(key, str(exc)) from None
            except ImportError as exc:  # a backend whose module cannot load
                raise r.fail(key, f"{what} {value}: {exc}") from None
            return value
        return check

    planner = registered("planners", "planner", planners.get)
    backend = registered("backends", "backend", backends.get)

    def scale(value: Any) -> float:
        if not is_finite(value) or not 0 <= value <= MAX_ERROR_SCALE:
            raise r.fail("error_scales", f"expected numbers in [0, {MAX_ERROR_SCALE:g}], got {_short(value)}")
        return float(value)

    def flag(value: Any) -> bool:
        if not isinstance(value, bool):
            raise r.fail("pretouch", f"expected true or false (or [true, false]), got {_short(value)}")
        return value

    plan_names = r.axis("planners", "fsm", planner)
    robots = r.axis("robots", DEFAULT_ROBOT, lambda v: _robot(r, v, base))
    scales = r.axis("error_scales", 1.0, scale)
    if not errors and scales != [1.0]:
        raise r.fail("error_scales", "errors: false executes without the error model; a scale has no effect")
    touches = r.axis("pretouch", True, flag)
    backend_names = r.axis("backends", "dryrun", backend)
    if "cubes" not in r.data:
        raise r.fail("cubes", "missing: name at least one set ({random: N}, {file: F} or {protocol: M-N})")
    cube_sets = r.axis("cubes", None, lambda v: _cube_set(r, v, base, seed))
    labels = [c.label for c in cube_sets]
    if len(set(labels)) != len(labels):
        raise r.fail("cubes", f"the set {max(labels, key=labels.count)} appears twice")
    options = _planner_options(r, plan_names)

    cells = []
    for p in plan_names:
        opts = tuple(sorted(options.get(p, {}).items()))
        for robot in robots:
            for s in scales:
                for touch in touches:
                    for cs in cube_sets:
                        for b in backend_names:
                            per_cube = cs.trials or trials
                            key = _digest({"v": RESULTS_VERSION, "seed": seed, "planner": p, "options": opts,
                                           "robot": robot.digest, "scale": s, "pretouch": touch,
                                           "cubes": cs.digest, "backend": b, "errors": errors})
                            cells.append(Cell(p, robot, s, touch, cs, b, opts, errors, per_cube, key))
    if len(cells) > MAX_CELLS:
        raise StudyError(f"{r.source}: {len(cells):,} cells: at most {MAX_CELLS:,}")
    study = Study(name=name, source=r.source, seed=seed, cells=tuple(cells))
    if study.size > MAX_ROWS:
        raise StudyError(f"{r.source}: {study.size:,} trials: at most {MAX_ROWS:,} in one study")
    _check_cells(study)
    return study


def _robot(r: _Reader, value: Any, base: Path) -> Robot:
    from rubikbot.motion.model import load_model
    from rubikbot.motion.profile import ProfileError

    if not isinstance(value, str) or not value.strip():
        raise r.fail("robots", f"expected pr2 or profile files, got {_short(value)}")
    path = None if value == DEFAULT_ROBOT else str((base / value).resolve())
    if path is not None and not Path(path).is_file():
        raise r.fail("robots", f"no profile file {value} (relative to the study file)")
    try:
        model = load_model(path)
        model.table  # compiled now: a profile the compiler refuses is a bad study
    except ProfileError as exc:
        raise r.fail("robots", str(exc)) from None
    profile = model.profile
    digest = hashlib.sha256(Path(profile.source).read_bytes()).hexdigest()[:16]
    return Robot(label=value, path=path, name=profile.name, digest=digest)


def _cube_set(r: _Reader, value: Any, base: Path, study_seed: int) -> CubeSet:
    from rubikbot import montecarlo, stats
    from rubikbot.cube import Cube, format_moves, invert_moves

    kinds = ("random", "file", "protocol")
    if not isinstance(value, dict) or len(set(value) & set(kinds)) != 1:
        raise r.fail("cubes", f"each set is {{random: N}}, {{file: F}} or {{protocol: M-N}} (with an "
                              f"optional seed), got {_short(value)}")
    extra = sorted(str(k) for k in value if k not in (*kinds, "seed"))
    if extra:
        raise r.fail("cubes", f"unknown key {extra[0]!r} in {_short(value)} (known: {', '.join(kinds)}, seed)")
    seed = value.get("seed", study_seed)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise r.fail("cubes", f"seed: expected an integer >= 0, got {_short(seed)}")
    if "random" in value:
        count = value["random"]
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_CUBES:
            raise r.fail("cubes", f"random: expected a count in [1, {MAX_CUBES:,}], got {_short(count)}")
        cubes = tuple(StartCube(Cube.random(derived_seed(seed, i)).facelets) for i in range(count))
        return CubeSet(f"random-{count}@{seed}", cubes, None, _digest(["random", count, seed]))
    if "protocol" in value:
        try:
            m, n = stats.parse_protocol(str(value["protocol"]))
        except ValueError as exc:
            raise r.fail("cubes", str(exc)) from None
        turns = montecarlo.random_turns(n, seed)
        start = Cube.from_scramble(format_moves(invert_moves(turns)))  # the N turns solve it
        return CubeSet(f"Rubiks-{m}-{n}@{seed}", (StartCube(start.facelets, turns=turns),), m,
                       _digest(["protocol", m, n, seed]))
    return _cube_file(r, value["file"], base)


def _cube_file(r: _Reader, name: Any, base: Path) -> CubeSet:
    from rubikbot.cube import Cube, InvalidCubeError, InvalidMoveError
    from rubikbot.files import UnreadableFile, read_text

    if not isinstance(name, str) or not name.strip():
        raise r.fail("cubes", f"file: expected a file name, got {_short(name)}")
    path = (base / name).resolve()
    try:
        text = read_text(path)
    except UnreadableFile as exc:
        raise r.fail("cubes", f"file {name}: {exc}") from None
    cubes = []
    for number, line in enumerate(text.lstrip("\ufeff").splitlines(), 1):
        body = line.split("#", 1)[0].split("\t", 1)[0].strip()  # `rubikbot scramble` lines: scramble TAB facelets
        if not body:
            continue
        try:
            cube = Cube.parse(body)
        except (InvalidCubeError, InvalidMoveError) as exc:
            raise r.fail("cubes", f"{name}:{number}: {exc}") from None
        scramble = body if len(body.replace(" ", "")) != 54 else None
        cubes.append(StartCube(cube.facelets, scramble=scramble))
        if len(cubes) > MAX_CUBES:
            raise r.fail("cubes", f"file {name}: more than {MAX_CUBES:,} cubes")
    if not cubes:
        raise r.fail("cubes", f"file {name}: no cube in it (the grid would have no trial)")
    return CubeSet(f"file:{name}", tuple(cubes), None, _digest(["file", [c.facelets for c in cubes]]))


def _planner_options(r: _Reader, names: list[str]) -> dict[str, dict[str, Any]]:
    from rubikbot.motion import planners

    options = r.data.get("planner_options", {}) or {}
    if not isinstance(options, dict):
        raise r.fail("planner_options", f"expected {{planner: {{option: value}}}}, got {_short(options)}")
    fixed = {"model", "cube", "turns", "pretouch", "scramble"}
    out: dict[str, dict[str, Any]] = {}
    for planner, given in options.items():
        if planner not in names:
            raise r.fail("planner_options", f"{planner!r} is not one of the study's planners ({', '.join(names)})")
        if not isinstance(given, dict):
            raise r.fail(f"planner_options.{planner}", f"expected {{option: value}}, got {_short(given)}")
        params = inspect.signature(planners.get(planner)).parameters
        known = sorted(k for k, p in params.items() if k not in fixed and p.kind is p.KEYWORD_ONLY)
        for key, v in given.items():
            if key not in known:
                raise r.fail(f"planner_options.{planner}", f"unknown option {key!r} (known: {', '.join(known)})")
            default = params[key].default
            if isinstance(default, str):   # a choice, such as fsm's holder_grasps: the cell check plans with it
                if not isinstance(v, str):
                    raise r.fail(f"planner_options.{planner}.{key}",
                                 f"expected a name like its default {default!r}, got {_short(v)}")
                continue
            if not is_finite(v) or v < 0 \
                    or (isinstance(default, int) and not isinstance(default, bool) and not isinstance(v, int)):
                raise r.fail(f"planner_options.{planner}.{key}",
                              f"expected a finite number >= 0 like its default {default!r}, got {_short(v)}")
        out[planner] = dict(given)
    for planner in names:  # the solver's timeout is a safety net, not a budget: a loaded machine must not
        # turn a slow cube into a failed row (the planners' default is 10 s)
        if "timeout" in inspect.signature(planners.get(planner)).parameters:
            out.setdefault(planner, {}).setdefault("timeout", SOLVER_TIMEOUT_S)
    return out


def _check_cells(study: Study) -> None:
    """Refuse a cell that cannot run, before any trial: each planner plans one turn for each robot
    and pre-touch setting; each backend opens on each robot with each error scale."""
    from rubikbot import backends
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model
    from rubikbot.sensing import SensingConfigError, error_model_of, pretouch_of

    checked: set[Any] = set()
    for cell in study.cells:
        model = load_model(cell.robot.path)
        plan_key = (cell.planner, cell.robot.digest, cell.pretouch, cell.planner_options)
        if plan_key not in checked:
            checked.add(plan_key)
            try:
                planners.get(cell.planner)(model, None, ("R",), pretouch=cell.pretouch, **dict(cell.planner_options))
            except (ValueError, AssertionError, TypeError) as exc:
                raise StudyError(f"{study.source}: cell {cell.describe()} cannot run: planner {cell.planner}: "
                                 f"{exc}") from None
        run_key = (cell.backend, cell.robot.digest, cell.error_scale, cell.pretouch, cell.errors)
        if run_key in checked:
            continue
        checked.add(run_key)
        try:
            if cell.errors:
                error_model_of(model.profile, cell.error_scale)
                if cell.pretouch:
                    pretouch_of(model.profile)
            backend = backends.get(cell.backend)
        except (SensingConfigError, ValueError, ImportError) as exc:
            raise StudyError(f"{study.source}: cell {cell.describe()} cannot run: {exc}") from None
        if getattr(backend, "physical", False):
            from rubikbot.backends.pybullet.world import BackendUnavailable

            try:
                with backend(model, **backend_options(cell)):
                    pass
            except (BackendUnavailable, ValueError) as exc:
                raise StudyError(f"{study.source}: cell {cell.describe()} cannot run: {exc}") from None


def backend_options(cell: Cell) -> dict[str, Any]:
    """The options of the cell's backend (the same as `rubikbot simulate` gives it)."""
    from rubikbot import backends

    options: dict[str, Any] = {"errors": cell.errors}
    if cell.errors and cell.error_scale != 1.0:
        options["error_scale"] = cell.error_scale
    if getattr(backends.get(cell.backend), "physical", False):
        options.update(pretouch=cell.pretouch, gui=False)
    return options
