"""The solver's views split between searches (`ViewShare`) and a share searched in a forked child
(`rubikbot.solver.forked`), as the joint planner uses them."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from rubikbot.cube import MOVE_INDEX, Cube
from rubikbot.solver import alternatives
from rubikbot.solver.forked import ForkedAlternatives, can_fork
from rubikbot.solver.search import ViewShare

needs_fork = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")


def gone(pid: int, within: float) -> bool:
    """Has process `pid` ended (and been reaped, or is no child of ours) within `within` seconds?"""
    until = time.monotonic() + within
    while time.monotonic() < until:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        try:
            if os.waitpid(pid, os.WNOHANG)[0]:
                return True
        except ChildProcessError:
            pass
        time.sleep(0.02)
    return False


def as_indices(solutions) -> set[tuple[int, ...]]:
    return {tuple(MOVE_INDEX[m] for m in s.moves) for s in solutions}


@pytest.mark.parametrize("scramble, bound", [("R U F", 7), ("L2 D B' R", 8)])
def test_the_shares_of_an_exhausted_search_find_what_the_whole_search_finds(solver_tables, scramble, bound):
    whole = as_indices(alternatives(scramble, max_length=bound, timeout=30.0))
    assert whole
    for count in (2, 3):
        parts = [as_indices(alternatives(scramble, max_length=bound, timeout=30.0, share=ViewShare(i, count)))
                 for i in range(count)]
        assert all(parts)                      # every share has views, and finds some
        assert set().union(*parts) == whole


def test_a_share_searches_fewer_views_and_still_finds_verified_solutions(solver_tables):
    cube = Cube.random(11)
    found = list(alternatives(cube, max_length=21, timeout=1.0, share=ViewShare(1, 2)))
    assert found and all(cube.apply(s.moves).is_solved() for s in found)


@needs_fork
def test_the_forked_share_sends_what_that_share_finds(solver_tables):
    scramble, bound = "L2 D B' R", 8
    expected = as_indices(alternatives(scramble, max_length=bound, timeout=30.0, share=ViewShare(1, 2)))
    cube = Cube.from_scramble(scramble)
    with ForkedAlternatives(cube, bound, 30.0, ViewShare(1, 2)) as helper:
        got = helper.drain(time.perf_counter() + 30.0)
        assert helper.finished()
    assert set(got) == expected and len(got) == len(expected)
    assert all(cube.is_solved_by(moves) for moves in got)


@needs_fork
def test_closing_kills_a_running_child_at_once(solver_tables):
    helper = ForkedAlternatives(Cube.random(3), 24, 60.0, ViewShare(1, 2))
    pid = helper.pid
    time.sleep(0.3)
    assert not helper.finished()
    t0 = time.perf_counter()
    helper.close()
    assert time.perf_counter() - t0 < 1.0
    assert gone(pid, 1.0)
    assert helper.take() == [] and helper.finished()
    helper.close()                              # twice is harmless


@needs_fork
def test_the_child_dies_with_its_parent(solver_tables, tmp_path):
    """A parent killed while its helper searches (SIGKILL: no clean-up runs) leaves no search running."""
    script = tmp_path / "parent.py"
    script.write_text(
        "import os, sys, time\n"
        "from rubikbot.cube import Cube\n"
        "from rubikbot.solver import solve\n"
        "from rubikbot.solver.forked import ForkedAlternatives\n"
        "from rubikbot.solver.search import ViewShare\n"
        "solve(Cube.random(3))\n"
        "h = ForkedAlternatives(Cube.random(3), 24, 60.0, ViewShare(1, 2))\n"
        "print(h.pid, flush=True)\n"
        "time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        child = int(proc.stdout.readline())
        assert not gone(child, 0.3)
        proc.kill()
        proc.wait(10)
        assert gone(child, 5.0)
    finally:
        proc.kill()


def test_can_fork_needs_a_spare_core(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert not can_fork()
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert can_fork() == hasattr(os, "fork")


def test_a_share_out_of_range_is_refused(solver_tables):
    with pytest.raises(ValueError, match="0 <= index < count"):
        next(alternatives("R U", max_length=4, timeout=1.0, share=ViewShare(2, 2)))


def test_the_planner_searches_alone_when_it_cannot_fork(monkeypatch):
    """A fork that fails (out of processes or memory) leaves the joint planner in one process."""
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model
    from rubikbot.motion.validate import validate

    def no_fork():
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(os, "fork", no_fork)
    model, cube = load_model(), Cube.random(21)
    plan = planners.get("joint")(model, cube, time_budget=0.5, processes=2)
    validate(plan, model, cube)
    assert plan.stats["candidates"] > 1
