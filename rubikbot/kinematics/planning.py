"""Arm motion planning: straight joint paths where they are free, OMPL's RRT-Connect where they are
not, shortcut smoothing, and time parameterisation within the URDF's velocity limits.

Planners take callables (a collision test of one configuration) and never see the simulator, so they
can be tested on any configuration space. Time parameterisation: the path is piecewise linear in joint
space; along it a trapezoidal profile of the path parameter keeps every joint within
`speed_scale` x its URDF velocity limit and within the profile's joint acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from rubikbot.extras import require

CHECK_STEP_RAD = 0.01
"""Largest joint change between two collision checks along a path."""
RRT_MAX_CHECKS = 100_000
"""Collision checks one RRT-Connect search (and its OMPL simplification) may make: the budget is
counted, not timed, so that a validation gives the same table however loaded the machine is (a 2 s
timeout lost 180 transits to a machine at load 6-8)."""
RRT_WALL_CAP_S = 60.0
"""A safety cap on one search's wall time, far above what RRT_MAX_CHECKS takes."""
SAMPLE_PERIOD_S = 0.1
"""Trajectory samples are at most this far apart in time (plus every path corner)."""


def ompl_modules():
    """(ompl.base, ompl.geometric, ompl.util), or MissingExtra naming the extra to install."""
    modules = [require(f"ompl.{name}", "robot", "the arm motion planner", "OMPL")
               for name in ("base", "geometric", "util")]
    return tuple(modules)


def densify(path: Sequence[Sequence[float]], step: float = CHECK_STEP_RAD) -> np.ndarray:
    """The path with points inserted so that no joint moves more than `step` between two points."""
    points = [np.asarray(path[0], dtype=float)]
    for a, b in zip(path, path[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / step)))
        for i in range(1, n + 1):
            points.append(a + (b - a) * (i / n))
    return np.array(points)


def path_free(path: Sequence[Sequence[float]], free: Callable[[np.ndarray], bool],
              step: float = CHECK_STEP_RAD) -> bool:
    return all(free(q) for q in densify(path, step))


def shortcut(path: list[np.ndarray], free: Callable[[np.ndarray], bool], rng: np.random.Generator,
             attempts: int = 40) -> list[np.ndarray]:
    """Random shortcutting: join two points of the path directly when the straight segment is free."""
    path = list(path)
    for _ in range(attempts):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), size=2, replace=False))
        if j - i < 2:
            continue
        if path_free([path[i], path[j]], free):
            path = path[:i + 1] + path[j:]
    return path


def rrt_connect(start: Sequence[float], goal: Sequence[float], lower: Sequence[float], upper: Sequence[float],
                free: Callable[[np.ndarray], bool], seed: int,
                max_checks: int = RRT_MAX_CHECKS) -> list[np.ndarray] | None:
    """A collision-free joint path from start to goal by OMPL's RRT-Connect (None if none within
    `max_checks` collision checks), simplified by OMPL and then shortcut. The result depends on the
    inputs and `seed` alone."""
    ob, og, ou = ompl_modules()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(max(1, seed))
    n = len(start)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)

    checks = 0

    def valid(state) -> bool:
        nonlocal checks
        checks += 1
        return free(np.array([state[i] for i in range(n)]))

    def budget(limit: int):
        return ob.plannerOrTerminationCondition(ob.PlannerTerminationCondition(lambda: checks >= limit),
                                                ob.timedPlannerTerminationCondition(RRT_WALL_CAP_S))

    setup.setStateValidityChecker(valid)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(CHECK_STEP_RAD / max(1e-9, space.getMaximumExtent()))
    a, b = space.allocState(), space.allocState()
    for i in range(n):
        a[i] = float(start[i])
        b[i] = float(goal[i])
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(og.RRTConnect(info))
    solved = setup.solve(budget(max_checks))
    path = None
    if solved and setup.haveExactSolutionPath():
        setup.simplifySolution(budget(checks + max_checks // 4))
        result = setup.getSolutionPath()
        path = [np.array([result.getState(k)[i] for i in range(n)]) for k in range(result.getStateCount())]
    del setup, info, space, bounds, a, b
    if path is None:
        return None
    path = shortcut(path, free, np.random.default_rng(seed))
    if not path_free(path, free):  # OMPL checks at its own resolution; ours is the one that counts
        return None
    return path


@dataclass(frozen=True)
class Timing:
    """A time law for a piecewise linear joint path."""

    times: np.ndarray
    positions: np.ndarray
    progress: np.ndarray
    """Per sample, how far along the path it is (0 at the start, 1 at the end, by segment count):
    what an unwinding of the last joint is spread over (see `time_parameterise`)."""

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def time_parameterise(path: Sequence[Sequence[float]], velocity: Sequence[float], speed_scale: float,
                      acceleration: float, period: float = SAMPLE_PERIOD_S, last_joint_reserve: float = 0.0) -> Timing:
    """Samples (times, positions) of the path traversed with a trapezoidal profile.

    The path parameter tau is the time each segment needs at full (scaled) speed; it moves at most at
    rate 1 and accelerates at most so that no joint exceeds `acceleration`. Samples: every corner and
    enough points between that no two are more than `period` apart.

    `last_joint_reserve` (radians): time is reserved for the last joint to turn that much more,
    spread evenly over the segments, in either direction (a wrist that carries a half-turn offset
    unwinds it during a free-space move without changing the move's duration).
    """
    pts = np.asarray(path, dtype=float)
    vmax = np.asarray(velocity, dtype=float) * speed_scale
    extra = np.zeros(pts.shape[1])
    extra[-1] = abs(last_joint_reserve) / max(1, len(pts) - 1)
    seg = np.array([float(np.max((np.abs(b - a) + extra) / vmax)) for a, b in zip(pts, pts[1:])])
    seg = np.maximum(seg, 1e-6)
    tau_at = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(tau_at[-1])
    amax = acceleration / float(np.max(vmax))          # tau'' bound keeping joint accelerations <= acceleration
    t_acc = 1.0 / amax                                  # time to reach tau' = 1
    if total <= amax * t_acc * t_acc:                   # triangle profile: never reaches full speed
        t_acc = math.sqrt(total / amax)
        duration = 2 * t_acc
        peak = amax * t_acc
    else:
        peak = 1.0
        duration = total / peak + t_acc

    def tau(t: float) -> float:
        if t <= t_acc:
            return 0.5 * amax * t * t
        if t >= duration - t_acc:
            r = duration - t
            return total - 0.5 * amax * r * r
        return 0.5 * amax * t_acc * t_acc + peak * (t - t_acc)

    def time_of(x: float) -> float:
        lo, hi = 0.0, duration
        for _ in range(60):
            mid = (lo + hi) / 2
            if tau(mid) < x:
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2

    corner_times = [0.0] + [time_of(float(x)) for x in tau_at[1:-1]] + [duration]
    times: list[float] = []
    for a, b in zip(corner_times, corner_times[1:]):
        n = max(1, int(math.ceil((b - a) / period)))
        times.extend(a + (b - a) * i / n for i in range(n))
    times.append(duration)
    positions, progress = [], []
    for t in times:
        x = min(total, max(0.0, tau(t)))
        k = min(len(seg) - 1, int(np.searchsorted(tau_at, x, side="right") - 1))
        f = min(1.0, max(0.0, (x - tau_at[k]) / seg[k]))
        positions.append(pts[k] + (pts[k + 1] - pts[k]) * f)
        progress.append((k + f) / len(seg))
    progress[-1] = 1.0
    return Timing(np.array(times), np.array(positions), np.array(progress))
