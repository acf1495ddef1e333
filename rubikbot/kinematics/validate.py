"""Validation = the table: grow the transition table from the rule compiler's candidates, keeping
only what IK, collision checks and the arm motion planner validate (docs/kinematics.md).

Many table edges share the same arm poses and arm moves, so the work is done once per *pose* and
once per *move*, and edges are derived from those results:

1. IK, per arm and grasp: the contact pose (one IK; the span-C grasps of a heading share one arm
   configuration up to the wrist roll, so a face turn is a pure wrist roll), then the pre-touch
   samples and the pre-grasp seeded outward from it (one continuous approach).
2. Poses, per arm and status (home, pre-grasp, contact open, closed): collisions with the robot's
   body and the cube, and with every pose of the other arm it can meet (closed on any grasp, home).
3. Moves, per arm: transit (home <-> pre-grasp), reposition (pre-grasp <-> pre-grasp of the same
   heading), approach / retreat (the Cartesian approach line), turn and reorient (wrist roll
   sweeps). A free-space move whose straight joint path collides with the body or the cube is
   planned by RRT-Connect; every path is then swept against the other arm's poses. Repositions are
   planned between grasp points of one heading, roll and depth (`same_family`); the rule
   compiler's other repositions are reported as not planned (the arm goes through home instead).
4. Edges: a candidate edge is kept when both its configurations are valid and its move is free with
   the other arm where it stands; otherwise it is removed for no IK, collision or no path. Arm-move
   durations come from the time-parameterised trajectories; open, close and pre-touch keep the
   profile's constants.

Items of steps 1-3 run in a process pool (`workers`); results are cached under the profile and
URDF hash (`rubikbot.cache`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from rubikbot.motion.grasps import GRASPS, N_GRASPS, Grasp
from rubikbot.motion.profile import ARMS, Arm, Profile, load_profile

VALIDATOR_VERSION = 5
IK_SEEDS = 24
"""Random IK seeds per grasp beside the home configuration and the heading's first solution."""
REASONS = ("kept", "no_ik", "collision", "no_path")
AWAY = 0
PRE, AT, CLOSED = 1, 2, 3


def status(mode: int, grasp: int) -> int:
    return 3 * grasp + mode


# -- items ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ArmSolution:
    """IK of one arm for every grasp: the approach line's configurations (pre-grasp first, contact
    last), or None where IK failed."""

    arm: str
    approach: tuple[np.ndarray | None, ...]

    def contact(self, g: int) -> np.ndarray | None:
        path = self.approach[g]
        return None if path is None else path[-1]

    def pre(self, g: int) -> np.ndarray | None:
        path = self.approach[g]
        return None if path is None else path[0]


@dataclass(frozen=True)
class Item:
    """One pose or move of one arm to validate."""

    arm: str
    kind: str          # pose, transit, reposition, approach, turn, reorient
    key: tuple         # pose: (status,); transit/approach: (g,); reposition: (g, h); turn/reorient: (g, angle)


@dataclass(frozen=True)
class ItemResult:
    item: Item
    reason: str                       # one of REASONS
    blocked: frozenset[int] = frozenset()
    """Statuses of the other arm (closed on a grasp, or 0 for home) this pose or move collides with."""
    path: np.ndarray | None = None    # the joint path (moves)
    times: np.ndarray | None = None
    positions: np.ndarray | None = None
    progress: np.ndarray | None = None
    planned: bool = False             # found by RRT-Connect (the straight path collided)


# -- the worker -------------------------------------------------------------------------------------

class Worker:
    """Everything one process needs: the robot loaded, IK per arm, one collision scene per arm."""

    def __init__(self, profile_source: str, solutions: Mapping[str, ArmSolution] | None = None) -> None:
        from rubikbot.kinematics.ik import ArmIK
        from rubikbot.kinematics.robot import load_robot

        self.profile = load_profile(profile_source)
        self.kin = self.profile.kinematics
        self.robot = load_robot(self.kin)
        self.ik = {a: ArmIK(self.robot, a) for a in ARMS}
        self.solutions = dict(solutions or {})
        self._scenes: dict[str, Any] = {}
        self._copies: dict[str, list[int]] = {}

    # IK ------------------------------------------------------------------------------------------

    def solve_arm(self, arm: str, headings: Sequence[int] = range(6)) -> ArmSolution:
        from rubikbot.kinematics.poses import approach_offsets, tool_pose

        ik = self.ik[arm]
        handle = self.robot.arm(arm)
        spec = self.kin.arm(arm)
        rng = np.random.default_rng(ARMS.index(arm) + 1)
        seeds = [np.array(handle.home)] + [rng.uniform(handle.lower, handle.upper) for _ in range(IK_SEEDS)]
        offsets = approach_offsets(self.kin, self.profile.pretouch)
        body = self.body_scene(arm)

        def clear(q: np.ndarray) -> bool:
            """Closed on the cube at q, the arm touches neither the robot's body nor (but with its
            pads) the cube: of several IK branches, one that does not is kept."""
            return not body.check(q, handle.gripper_closed, contact=True).static
        contact: dict[int, np.ndarray | None] = {}
        # per heading: the two-layer centre grasp first, the others seeded from it, so that grasps of
        # one heading share an IK branch (short repositions between them)
        order = [(2, "C"), (1, "C")] + [(d, sp) for d in (2, 1) for sp in ("LC", "CR", "L", "R")]
        for heading in range(6):
            if heading not in headings:
                contact.update({Grasp.make(heading, r, d, sp).index: None for r in (0, 1) for d in (1, 2)
                                for sp in ("L", "C", "R", "LC", "CR")})
                continue
            base: np.ndarray | None = None
            for roll in (0, 1):
                for depth, span in order:
                    g = Grasp.make(heading, roll, depth, span)
                    if g.index not in contact:
                        first = [base] if base is not None else []
                        contact[g.index] = ik.solve(tool_pose(self.kin, spec, g), first + seeds, accept=clear)
                    q = contact[g.index]
                    if q is not None and base is None:
                        base = q
                    if q is not None and span == "C":
                        # the other roll of this heading and depth: the same arm, the wrist rolled a
                        # quarter turn (so a turn or reorientation is a pure wrist roll)
                        other = Grasp.make(heading, 1 - roll, depth, "C")
                        if other.index not in contact:
                            contact[other.index] = self._rolled(arm, q, g, other)
        approach: list[np.ndarray | None] = []
        for g in GRASPS:
            q = contact[g.index]
            path = None
            if q is not None:
                path = [q]
                for along in reversed(offsets[:-1]):
                    nxt = ik.solve(tool_pose(self.kin, spec, g, along=along), [path[-1]])
                    if nxt is None or float(np.max(np.abs(nxt - path[-1]))) > 0.35:
                        path = None
                        break
                    path.append(nxt)
                if path is not None:
                    path = np.array(path[::-1])
            approach.append(path)
        return ArmSolution(arm, tuple(approach))

    def _rolled(self, arm: str, q: np.ndarray, g: Grasp, other: Grasp) -> np.ndarray | None:
        """`q` with the last joint turned so that the tool holds `other` (a quarter roll of `g`), if
        the last joint rolls the tool about its approach axis; else a fresh IK."""
        from rubikbot.kinematics.poses import tool_pose

        ik = self.ik[arm]
        spec = self.kin.arm(arm)
        target = tool_pose(self.kin, spec, other)
        for delta in (math.pi / 2, -math.pi / 2):
            cand = q.copy()
            cand[-1] += delta
            if ik.within_limits(cand) and ik.error(cand, target).within():
                return cand
        return ik.solve(target, [q])

    # scenes --------------------------------------------------------------------------------------

    def body_scene(self, arm: str):
        """The collision scene of `arm` against the robot's body and the cube only."""
        from rubikbot.kinematics.robot import load_robot
        from rubikbot.kinematics.scene import CollisionScene

        key = "body-" + arm
        sc = self._scenes.get(key)
        if sc is None:
            sc = self._scenes[key] = CollisionScene(load_robot(self.kin), arm, [])
        return sc

    def scene(self, arm: str):
        """The collision scene of `arm` with the other arm at home and closed on each grasp it
        reaches (copies in that order: `self.copies(arm)`)."""
        from rubikbot.kinematics.scene import CollisionScene

        sc = self._scenes.get(arm)
        if sc is None:
            other = ARMS[1 - ARMS.index(arm)]
            handle = self.robot.arm(other)
            sol = self.solutions[other]
            poses = [(handle.home, handle.gripper_open)]
            statuses = [AWAY]
            for g in range(N_GRASPS):
                q = sol.contact(g)
                if q is not None:
                    poses.append((q, handle.gripper_closed))
                    statuses.append(status(CLOSED, g))
            from rubikbot.kinematics.robot import load_robot

            sc = CollisionScene(load_robot(self.kin), arm, poses)
            self._scenes[arm] = sc
            self._copies[arm] = statuses
        return sc

    def copies(self, arm: str) -> list[int]:
        self.scene(arm)
        return self._copies[arm]

    def _sweep(self, sc, points: Iterable[np.ndarray], gripper: float, contact: bool,
               cube_orientations: Sequence | None = None, wanted: set[int] | None = None) -> tuple[bool, set[int]]:
        """(collides with the body or the cube, statuses of the other arm hit) along `points`;
        `wanted`: the other arm's statuses worth testing (None: all). A pose once hit is not tested
        again."""
        statuses = self._copies[sc.arm.name]
        todo = {k for k, st in enumerate(statuses) if wanted is None or st in wanted}
        hit: set[int] = set()
        for i, q in enumerate(points):
            orient = cube_orientations[i] if cube_orientations is not None else (0.0, 0.0, 0.0, 1.0)
            c = sc.check(q, gripper, contact, orient, copies=todo)
            if c.static:
                return True, {statuses[k] for k in hit}
            hit |= c.copies
            todo -= c.copies
        return False, {statuses[k] for k in hit}

    # items ---------------------------------------------------------------------------------------

    def pose_config(self, arm: str, st: int) -> tuple[np.ndarray | None, float, bool]:
        handle = self.robot.arm(arm)
        if st == AWAY:
            return np.array(handle.home), handle.gripper_open, False
        g, mode = (st - 1) // 3, (st - 1) % 3 + 1
        sol = self.solutions[arm]
        q = sol.pre(g) if mode == PRE else sol.contact(g)
        grip = handle.gripper_closed if mode == CLOSED else handle.gripper_open
        return q, grip, mode == CLOSED

    def run(self, item: Item, blocked_at: Mapping[int, frozenset[int]] | None = None) -> ItemResult:
        from rubikbot.kinematics.planning import densify

        sc = self.scene(item.arm)
        handle = self.robot.arm(item.arm)
        sol = self.solutions[item.arm]
        if item.kind == "pose":
            q, grip, contact = self.pose_config(item.arm, item.key[0])
            if q is None:
                return ItemResult(item, "no_ik")
            static, hit = self._sweep(sc, [q], grip, contact)
            return ItemResult(item, "collision" if static else "kept", frozenset(hit))
        # moves: copies hit at an end pose are irrelevant (that configuration is invalid anyway)
        ends: set[int] = set()
        if blocked_at:
            for st in self._end_statuses(item):
                ends |= blocked_at.get(st, frozenset())
        wanted = set(self._copies[item.arm]) - ends
        gripper, contact, orientations, planned = handle.gripper_open, False, None, False
        if item.kind in ("transit", "reposition"):
            a, b = self._move_ends(item, sol, handle)
            if a is None or b is None:
                return ItemResult(item, "no_ik")
            path = [a, b]
            free = lambda q: not sc.check(q, gripper).static  # noqa: E731
            if not all(free(q) for q in densify(path)):
                from rubikbot.kinematics.planning import rrt_connect

                found = rrt_connect(a, b, handle.lower, handle.upper, free, seed=hash(item.key) & 0x7FFFFFFF)
                if found is None:
                    return ItemResult(item, "no_path")
                path, planned = found, True
        elif item.kind == "approach":
            path = sol.approach[item.key[0]]
            if path is None:
                return ItemResult(item, "no_ik")
            path = list(path)
        else:  # turn / reorient: a pure wrist roll of the closed gripper
            g, angle = item.key
            q = sol.contact(g)
            if q is None:
                return ItemResult(item, "no_ik")
            end = q.copy()
            end[-1] += self._roll(item.arm, q[-1], angle)
            if not self._roll_ends_at(item.arm, end, GRASPS[g].rolled(angle)):
                return ItemResult(item, "no_ik")
            if not (handle.lower[-1] <= end[-1] <= handle.upper[-1]):
                return ItemResult(item, "no_ik")
            path = [q, end]
            gripper, contact = handle.gripper_closed, True
            if item.kind == "reorient":
                from rubikbot.kinematics.poses import quaternion_of, rotation_about

                dense = densify(path)
                h = GRASPS[g].h
                orientations = [quaternion_of(rotation_about(h, (p[-1] - q[-1]))) for p in dense]
                wanted &= {AWAY}
        dense = densify(path)
        static, hit = self._sweep(sc, dense, gripper, contact, orientations, wanted)
        if static:
            return ItemResult(item, "collision")
        if self._limited_roll(item.arm) and not self._variant_within_limits(item, path):
            return ItemResult(item, "no_ik")
        reserve = 0.0
        unwinding = self._unwinding_ends(item) if self._limited_roll(item.arm) else ()
        if unwinding:
            reserve = math.pi  # a wrist half a turn off after a turn unwinds during this move
        timing = self.timing(item.arm, path, reserve)
        for at_start in unwinding:
            reason = self._sweep_unwinding(sc, item.arm, timing, at_start, gripper, wanted, hit)
            if reason is not None:
                return ItemResult(item, reason)
        blocked = frozenset(hit | ends)
        return ItemResult(item, "kept", blocked, np.array(path), timing.times, timing.positions, timing.progress,
                          planned)

    def timing(self, arm: str, path, reserve: float = 0.0):
        from rubikbot.kinematics.planning import time_parameterise

        handle = self.robot.arm(arm)
        return time_parameterise(path, handle.velocity, self.kin.speed_scale, self.kin.acceleration_rad_s2,
                                 last_joint_reserve=reserve)

    def _limited_roll(self, arm: str) -> bool:
        return not self.robot.arm(arm).continuous[-1]

    def _unwinding_ends(self, item: Item) -> tuple[bool, ...]:
        """For a free-space move of a wrist that is not continuous: which ends (True: the path's
        start, False: its end) may carry a half-turn offset that a turn left there (span-C grasps),
        to unwind along the move when the move leaves from that end."""
        if item.kind not in ("transit", "reposition"):
            return ()
        return tuple(at_start for at_start, st in zip((True, False), self._end_statuses(item))
                     if st != AWAY and GRASPS[(st - 1) // 3].span == "C")

    def _sweep_unwinding(self, sc, arm: str, timing, at_start: bool, gripper: float, wanted: set[int],
                         hit: set[int]) -> str | None:
        """Check the move as `attach_trajectories` runs it with the wrist half a turn off at one end
        (`at_start`: the path's start, else its end) unwinding along the way: within the joint limits
        (else "no_ik") and free of the body and the cube (else "collision"); the other arm's poses it
        hits are added to `hit`. None: every such variant is fine."""
        from rubikbot.kinematics.planning import densify

        handle = self.robot.arm(arm)
        lo, hi = np.array(handle.lower), np.array(handle.upper)
        fade = (1.0 - timing.progress) if at_start else timing.progress
        end = timing.positions[0 if at_start else -1, -1]
        for offset in (math.pi, -math.pi):
            if not lo[-1] - 1e-9 <= end + offset <= hi[-1] + 1e-9:
                continue   # the wrist cannot stand half a turn off this way at that end
            points = timing.positions.copy()
            points[:, -1] += offset * fade
            if (points < lo - 1e-6).any() or (points > hi + 1e-6).any():
                return "no_ik"
            static, more = self._sweep(sc, densify(points), gripper, False, None, wanted - hit)
            if static:
                return "collision"
            hit |= more
        return None

    def _roll(self, arm: str, start: float, angle: int) -> float:
        """The wrist roll (radians) of a turn or reorientation by `angle` degrees from a wrist at
        `start`. A half turn is the same turn either way round: a wrist with limits rolls it the way
        its limits leave room for (the positive way if both do); `attach_trajectories` picks the way
        again from where the wrist actually is."""
        delta = math.radians(angle)
        if abs(angle) == 180 and self._limited_roll(arm):
            handle = self.robot.arm(arm)
            if not handle.lower[-1] <= start + delta <= handle.upper[-1]:
                delta = -delta
        return delta

    def _variant_within_limits(self, item: Item, path) -> bool:
        """For a wrist that is not continuous: a contact-phase move of a span-C grasp (approach,
        turn, reorient) must also fit its limits from the half-turn variant a turn can leave it in.
        A half-turn roll always does: from the variant it rolls back the other way, over wrist angles
        within the limits (`_roll`)."""
        if item.kind not in ("approach", "turn", "reorient") or GRASPS[item.key[0]].span != "C":
            return True
        if item.kind != "approach" and abs(item.key[1]) == 180:
            return True
        handle = self.robot.arm(item.arm)
        lo, hi = handle.lower[-1], handle.upper[-1]
        roll = np.array([p[-1] for p in path])
        contact = roll[-1] if item.kind == "approach" else roll[0]
        for shift in (math.pi, -math.pi):
            if lo <= contact + shift <= hi and not ((roll + shift >= lo).all() and (roll + shift <= hi).all()):
                return False
        return True

    def _roll_ends_at(self, arm: str, q: np.ndarray, grasp: Grasp) -> bool:
        from rubikbot.kinematics.poses import tool_pose

        ik = self.ik[arm]
        spec = self.kin.arm(arm)
        return any(ik.error(q, tool_pose(self.kin, spec, grasp, flip=flip)).within() for flip in (False, True))

    @staticmethod
    def _end_statuses(item: Item) -> tuple[int, ...]:
        if item.kind == "transit":
            return (AWAY, status(PRE, item.key[0]))
        if item.kind == "reposition":
            return (status(PRE, item.key[0]), status(PRE, item.key[1]))
        if item.kind == "approach":
            return (status(PRE, item.key[0]), status(AT, item.key[0]))
        g, angle = item.key
        return (status(CLOSED, g), status(CLOSED, GRASPS[g].rolled(angle).index))

    @staticmethod
    def _move_ends(item: Item, sol: ArmSolution, handle):
        if item.kind == "transit":
            return np.array(handle.home), sol.pre(item.key[0])
        return sol.pre(item.key[0]), sol.pre(item.key[1])


_WORKER: Worker | None = None


def _init_worker(profile_source: str, solutions: Mapping[str, ArmSolution] | None) -> None:
    """Process-pool initialiser: each process loads the robot once (its private scratch state)."""
    import signal

    global _WORKER
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is handled by the parent, which cancels the pool
    _WORKER = Worker(profile_source, solutions)


def _solve_arm(task: tuple[str, tuple[int, ...]]) -> ArmSolution:
    assert _WORKER is not None
    return _WORKER.solve_arm(*task)


def _run_items(batch: tuple[list[Item], Mapping[int, frozenset[int]] | None]) -> list[ItemResult]:
    assert _WORKER is not None
    items, blocked = batch
    return [_WORKER.run(item, blocked) for item in items]


# -- the orchestration ------------------------------------------------------------------------------

class ValidationError(ValueError):
    """The kinematic model cannot give a usable table (e.g. the start grasp has no valid pose)."""


class FaceUnreachable(RuntimeError):
    """The validated table leaves a face that can never be turned (exit 1, naming the face)."""

    def __init__(self, faces: str, robot: str) -> None:
        super().__init__(f"robot {robot}: with its kinematics no plan can turn face "
                         f"{', '.join(faces)} (see `rubikbot tables validate --json` for what was removed)")
        self.faces = faces


def urdf_digest(profile: Profile) -> str:
    """A hash of every URDF file the kinematics section loads, and of its SRDF (meshes change with
    their URDF's name)."""
    kin = profile.kinematics
    assert kin is not None
    h = hashlib.sha256()
    for path in [kin.urdf, kin.srdf, *(a.urdf for a in kin.arms)]:
        if path is not None:
            h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def validated_version(profile: Profile) -> str:
    from rubikbot.cache import definition_hash

    kin = profile.kinematics
    assert kin is not None
    pretouch = json.dumps({k: profile.pretouch.get(k) for k in ("scan_mm", "samples")}, default=list)
    return definition_hash(VALIDATOR_VERSION, profile.definition(), profile.start, kin.definition(),
                           urdf_digest(profile), pretouch)


def cache_name(profile: Profile) -> str:
    safe = "".join(ch if ch.isalnum() else "_" for ch in profile.name)
    return f"validated-{safe}"


def candidate_profile(profile: Profile) -> Profile:
    """The rule compiler's candidates: the profile's rules with every heading reachable by both arms
    (reach is what IK decides now)."""
    return replace(profile, arms=tuple(Arm(a.name, tuple(range(6))) for a in profile.arms))  # type: ignore[arg-type]


def _map(profile: Profile, workers: int, solutions, fn: Callable, tasks: list, advance: Callable[[int], None],
         weight: Callable[[Any], int]) -> list:
    """Run fn over tasks in `workers` fresh processes (spawned: no state inherited from the caller);
    results in task order. A worker that dies raises at once (no hang); Ctrl-C cancels what has not
    started (nothing is cached until the whole table is built)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(tasks) or 1)), mp_context=ctx,
                               initializer=_init_worker, initargs=(profile.source, solutions))
    try:
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        out: list = [None] * len(tasks)
        for future in as_completed(futures):
            i = futures[future]
            out[i] = future.result()
            advance(weight(tasks[i]))
        pool.shutdown()
        return out
    except BrokenProcessPool:
        pool.shutdown(wait=False, cancel_futures=True)
        raise ValidationError("a validation worker process died (out of memory?)") from None
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise


def _batches(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


@dataclass
class ValidationRun:
    """What one validation produced: the table's arrays (with trajectories) and the report."""

    arrays: dict[str, np.ndarray]
    report: dict[str, Any]


def same_family(a: Grasp, b: Grasp) -> bool:
    """Repositions planned: between grasp points of one heading, roll and depth (sliding along the
    face, as the paper's regrasps do). Any other change of grasp goes through home (two transits)."""
    return a.heading == b.heading and a.roll == b.roll and a.depth == b.depth


def move_items(profile: Profile, arm: str, sol: ArmSolution, pose: Mapping[int, ItemResult]) -> list[Item]:
    """The moves of `arm` worth validating: both end poses valid."""
    from rubikbot.motion import rules

    ok = {st for st, r in pose.items() if r.reason == "kept"}
    out: list[Item] = []
    pre = [g for g in range(N_GRASPS) if status(PRE, g) in ok]
    for g in pre:
        if AWAY in ok:
            out.append(Item(arm, "transit", (g,)))
        if status(AT, g) in ok:
            out.append(Item(arm, "approach", (g,)))
    for i, g in enumerate(pre):
        for h in pre[i + 1:]:
            if same_family(GRASPS[g], GRASPS[h]):
                out.append(Item(arm, "reposition", (g, h)))
    rl = profile.rules
    for g in GRASPS:
        if status(CLOSED, g.index) not in ok:
            continue
        if g.depth == rl.turner_depth and g.span == rl.turner_span:
            out.extend(Item(arm, "turn", (g.index, a)) for a in rl.turn_angles
                       if status(CLOSED, g.rolled(a).index) in ok)
        if rules.holds_alone(g, rl) and g.span in rl.reorient_spans:
            out.extend(Item(arm, "reorient", (g.index, a)) for a in rl.reorient_angles
                       if status(CLOSED, g.rolled(a).index) in ok)
    return out


def run_validation(profile: Profile, workers: int = 1, progress: Callable[[str, int | None], Callable] | None = None,
                   headings: Sequence[int] | None = None) -> ValidationRun:
    """Validate every candidate transition of `profile` (which must have a kinematics section).
    `headings`: validate only grasps with these headings (a smaller table, for tests); the others
    count as no IK."""
    import time

    if profile.kinematics is None:
        raise ValidationError(f"{profile.source}: the profile has no kinematics section")
    started = time.perf_counter()

    def bar(description: str, total: int | None):
        return progress(description, total) if progress else _NoBar()

    # 1. IK per arm
    with bar("IK for every grasp", 2) as advance:
        sols = _map(profile, workers, None, _solve_arm, [(a, tuple(headings or range(6))) for a in ARMS], advance,
                    lambda _: 1)
    solutions = {s.arm: s for s in sols}
    t_ik = time.perf_counter() - started

    # 2. poses
    pose_items = [Item(a, "pose", (AWAY,)) for a in ARMS]
    for a in ARMS:
        for g in range(N_GRASPS):
            for mode in (PRE, AT, CLOSED):
                pose_items.append(Item(a, "pose", (status(mode, g),)))
    batches = [(b, None) for b in _batches(pose_items, 30)]
    with bar("collision checks of every pose", len(pose_items)) as advance:
        results = _map(profile, workers, solutions, _run_items, batches, advance, lambda t: len(t[0]))
    pose: dict[str, dict[int, ItemResult]] = {a: {} for a in ARMS}
    for batch in results:
        for r in batch:
            pose[r.item.arm][r.item.key[0]] = r
    t_pose = time.perf_counter() - started - t_ik

    # 3. moves
    moves = []
    for a in ARMS:
        blocked = {st: r.blocked for st, r in pose[a].items()}
        items = move_items(profile, a, solutions[a], pose[a])
        moves.extend((b, blocked) for b in _batches(items, 12))
    n_moves = sum(len(b) for b, _ in moves)
    with bar("arm motion planning of every move", n_moves) as advance:
        results = _map(profile, workers, solutions, _run_items, moves, advance, lambda t: len(t[0]))
    move_results = {(r.item.arm, r.item.kind, r.item.key): r for batch in results for r in batch}
    t_moves = time.perf_counter() - started - t_ik - t_pose

    from rubikbot.kinematics.robot import load_robot

    arrays, report = assemble(profile, solutions, pose, move_results, load_robot(profile.kinematics).arms)
    report["seconds"] = {"ik": round(t_ik, 1), "poses": round(t_pose, 1), "moves": round(t_moves, 1),
                         "total": round(time.perf_counter() - started, 1)}
    report["workers"] = workers
    report["moves_planned_by_rrt"] = sum(r.planned for r in move_results.values())
    report["moves_validated"] = len(move_results)
    report["poses_validated"] = len(pose_items)
    arrays["report_json"] = np.frombuffer(json.dumps(report).encode(), dtype=np.uint8).copy()
    return ValidationRun(arrays, report)


class _NoBar:
    def __enter__(self):
        return lambda n=1: None

    def __exit__(self, *exc):
        return False


def _move_of(kind: str, src: int, dst: int, grasp: int, angle: int) -> tuple[str, tuple, bool] | None:
    """(item kind, key, reversed) of the arm move behind a candidate edge; None for open, close and
    pre-touch (the arm does not move)."""
    gs, gd = (src - 1) // 3, (dst - 1) // 3
    if kind == "transit":
        return ("transit", (gd,), False) if src == AWAY else ("transit", (gs,), True)
    if kind == "reposition":
        return ("reposition", (min(gs, gd), max(gs, gd)), gs > gd)
    if kind == "approach":
        return ("approach", (gs,), False)
    if kind == "retreat":
        return ("approach", (gs,), True)
    if kind in ("turn", "reorient"):
        return (kind, (gs, angle), False)
    return None


def assemble(profile: Profile, solutions: Mapping[str, ArmSolution], pose: Mapping[str, Mapping[int, ItemResult]],
             moves: Mapping[tuple, ItemResult], limits) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The validated table (the compiler's array layout plus trajectories) and the report."""
    from rubikbot.motion.compiler import compile_table
    from rubikbot.motion.plan import KINDS

    cand = compile_table(candidate_profile(profile), use_cache=False)
    ca = cand.arrays
    configs = [tuple(map(int, row)) for row in ca["configs"]]
    offsets = ca["offsets"].tolist()
    kind_col, grip_col, target_col = ca["kind"].tolist(), ca["gripper"].tolist(), ca["target"].tolist()
    dur_col, grasp_col, dir_col, angle_col = (ca["duration"].tolist(), ca["grasp"].tolist(),
                                              ca["direction"].tolist(), ca["angle"].tolist())

    def pose_reason(arm: str, st: int) -> str:
        r = pose[arm].get(st)
        return "no_ik" if r is None else r.reason

    def config_reason(c: tuple[int, int]) -> str:
        sl, sr = c
        for arm, st in zip(ARMS, c):
            reason = pose_reason(arm, st)
            if reason != "kept":
                return reason
        closed_or_home = lambda st: st == AWAY or (st - 1) % 3 + 1 == CLOSED  # noqa: E731
        if closed_or_home(sr):
            hit = sr in pose["left"][sl].blocked
        else:
            hit = sl in pose["right"][sr].blocked
        return "collision" if hit else "kept"

    config_ok = [config_reason(c) for c in configs]
    keep = [i for i, r in enumerate(config_ok) if r == "kept"]
    new_index = {old: new for new, old in enumerate(keep)}

    counts = {k: {r: 0 for r in (*REASONS, "not_planned")} for k in KINDS}
    trajectories: list[ItemResult] = []
    traj_id: dict[tuple, int] = {}
    cols: dict[str, list] = {k: [] for k in ("kind", "gripper", "target", "duration", "grasp", "direction", "angle",
                                             "trajectory")}
    new_offsets = [0]
    for old in range(len(configs)):
        src = configs[old]
        for e in range(offsets[old], offsets[old + 1]):
            kind = KINDS[kind_col[e]]
            arm = grip_col[e]
            dst = configs[target_col[e]]
            reason = config_ok[old] if config_ok[old] != "kept" else config_ok[target_col[e]]
            move = _move_of(kind, src[arm], dst[arm], grasp_col[e], angle_col[e])
            result = None
            if reason == "kept" and move is not None:
                result = moves.get((ARMS[arm], move[0], move[1]))
                other = src[1 - arm]
                if result is None:
                    reason = "not_planned" if move[0] == "reposition" else "no_ik"
                elif result.reason != "kept":
                    reason = result.reason
                elif other in result.blocked:
                    reason = "collision"
            counts[kind][reason] += 1
            if reason != "kept" or old not in new_index:
                continue
            duration = dur_col[e]
            code = -1
            if result is not None:
                key = (ARMS[arm], move[0], move[1])  # type: ignore[index]
                tid = traj_id.get(key)
                if tid is None:
                    tid = traj_id[key] = len(trajectories)
                    trajectories.append(result)
                code = 2 * tid + int(move[2])  # type: ignore[index]
                duration = float(result.times[-1])  # type: ignore[index]
            cols["kind"].append(kind_col[e])
            cols["gripper"].append(arm)
            cols["target"].append(new_index[target_col[e]])
            cols["duration"].append(duration)
            cols["grasp"].append(grasp_col[e])
            cols["direction"].append(dir_col[e])
            cols["angle"].append(angle_col[e])
            cols["trajectory"].append(code)
        if old in new_index:
            new_offsets.append(len(cols["kind"]))

    o, start_cfg = (int(x) for x in ca["start"])
    if start_cfg not in new_index:
        raise ValidationError(f"{profile.source}: start: the start grasps ({configs[start_cfg]}) have no valid "
                              f"pose for the kinematic model ({config_ok[start_cfg]})")
    joints = max(len(a.joints) for a in profile.kinematics.arms)  # type: ignore[union-attr]
    t_off = [0]
    times, positions, tarm, progress = [], [], [], []
    for r in trajectories:
        times.extend(r.times.tolist())  # type: ignore[union-attr]
        progress.extend(r.progress.tolist())  # type: ignore[union-attr]
        pos = np.zeros((len(r.times), joints))  # type: ignore[arg-type]
        pos[:, :r.positions.shape[1]] = r.positions  # type: ignore[union-attr]
        positions.append(pos)
        t_off.append(len(times))
        tarm.append(ARMS.index(r.item.arm))
    from rubikbot.motion.compiler import EDGE_DTYPES

    arrays = {
        "configs": np.array([configs[i] for i in keep], dtype=np.int16).reshape(-1, 2),
        "offsets": np.array(new_offsets, dtype=np.int32),
        **{key: np.array(cols[key], dtype=dtype) for key, dtype in EDGE_DTYPES.items()},
        "trajectory": np.array(cols["trajectory"], dtype=np.int32),
        "start": np.array([o, new_index[start_cfg]], dtype=np.int32),
        "traj_offsets": np.array(t_off, dtype=np.int64),
        "traj_times": np.array(times, dtype=np.float64),
        "traj_positions": (np.vstack(positions) if positions else np.zeros((0, joints))).astype(np.float64),
        "traj_arm": np.array(tarm, dtype=np.int8),
        "traj_progress": np.array(progress, dtype=np.float64),
        "joint_limits": np.array([[list(a.lower) + [np.nan] * (joints - len(a.lower)),
                                   list(a.upper) + [np.nan] * (joints - len(a.upper))]
                                  for a in limits], dtype=np.float64),
        "continuous_roll": np.array([a.continuous[-1] for a in limits], dtype=np.int8),
    }
    status_q = np.full((2, 1 + 3 * N_GRASPS, joints), np.nan)
    for k, arm in enumerate(ARMS):
        for st, r in pose[arm].items():
            if r.reason == "kept":
                q = _pose_q(profile, solutions[arm], k, st)
                status_q[k, st, :len(q)] = q
    arrays["status_q"] = status_q
    report = _report(profile, solutions, counts, configs, config_ok, arrays)
    return arrays, report


def _report(profile: Profile, solutions, counts, configs, config_ok, arrays) -> dict[str, Any]:
    from collections import Counter

    from rubikbot.motion.compiler import compile_table

    reach = {}
    for arm in profile.arms:
        sol = solutions[arm.name]
        rules_only = [g.id for g in GRASPS if arm.reaches(g) and sol.approach[g.index] is None]
        ik_only = [g.id for g in GRASPS if not arm.reaches(g) and sol.approach[g.index] is not None]
        reach[arm.name] = {"ik_reaches": sum(p is not None for p in sol.approach),
                           "rules_reach": sum(arm.reaches(g) for g in GRASPS),
                           "rules_only": rules_only, "ik_only": ik_only}
    rules_table = compile_table(profile)
    validated_keys = _edge_keys(arrays)
    rules_keys = _edge_keys(rules_table.arrays)
    removed = Counter(k[2] for k in rules_keys - validated_keys)
    added = Counter(k[2] for k in validated_keys - rules_keys)
    from rubikbot.motion.plan import KINDS

    return {
        "robot": profile.name,
        "candidates": {"configs": len(configs), "edges": sum(sum(v.values()) for v in counts.values())},
        "configs": dict(Counter(config_ok)),
        "kept": {"configs": int(len(arrays["configs"])), "edges": int(len(arrays["kind"])),
                 "trajectories": int(len(arrays["traj_arm"]))},
        "by_kind": counts,
        "reach": reach,
        "against_rules": {"rules_edges": len(rules_keys), "validated_edges": len(validated_keys),
                          "removed": {KINDS[k]: removed[k] for k in sorted(removed)},
                          "added": {KINDS[k]: added[k] for k in sorted(added)},
                          "removed_total": sum(removed.values()), "added_total": sum(added.values())},
    }


def _edge_keys(arrays: Mapping[str, np.ndarray]) -> set[tuple]:
    """Edges as (source config, target config, kind, gripper, angle) in status terms (comparable
    between tables with different config numberings)."""
    configs = [tuple(map(int, row)) for row in arrays["configs"]]
    offsets = arrays["offsets"].tolist()
    kind, grip, target, angle = (arrays[k].tolist() for k in ("kind", "gripper", "target", "angle"))
    out = set()
    for c in range(len(configs)):
        for e in range(offsets[c], offsets[c + 1]):
            out.add((configs[c], configs[target[e]], kind[e], grip[e], angle[e]))
    return out


def _pose_q(profile: Profile, sol: ArmSolution, arm: int, st: int) -> np.ndarray:
    if st == AWAY:
        return np.array(profile.kinematics.arms[arm].home)  # type: ignore[union-attr]
    g, mode = (st - 1) // 3, (st - 1) % 3 + 1
    return sol.pre(g) if mode == PRE else sol.contact(g)  # type: ignore[return-value]


def unturnable_faces(table) -> str:
    """The cube faces no state reachable from the start can turn (empty: every face can be turned).

    Reachability over configurations with the set of cube orientations each can be reached in: only
    reorientations change the orientation, so each configuration carries a 24-bit mask."""
    from collections import deque

    from rubikbot.cube import FACES
    from rubikbot.motion.compiler import K_REORIENT, K_TURN
    from rubikbot.motion.orientation import FACE_AT, N_ORIENTATIONS, rotate

    n = table.n_configs
    mask = [0] * n
    o0, c0 = divmod(table.start_state, n)
    mask[c0] = 1 << o0
    queue = deque([c0])
    turned = set()
    rot_cache: dict[tuple[int, int, int], int] = {}

    def rotated(m: int, axis: int, angle: int) -> int:
        key = (m, axis, angle)
        out = rot_cache.get(key)
        if out is None:
            out = 0
            for o in range(N_ORIENTATIONS):
                if m >> o & 1:
                    out |= 1 << rotate(o, axis, angle)
            rot_cache[key] = out
        return out

    while queue:
        c = queue.popleft()
        m = mask[c]
        for e in range(table.offsets[c], table.offsets[c + 1]):
            kind, _, target, _, _, direction, angle = table.edge(e)
            if kind == K_TURN:
                for o in range(N_ORIENTATIONS):
                    if m >> o & 1:
                        turned.add(FACE_AT[o][direction])
            new = rotated(m, direction, angle) if kind == K_REORIENT else m
            if new | mask[target] != mask[target]:
                mask[target] |= new
                queue.append(target)
    return "".join(f for f in FACES if f not in turned)
