"""Shared fixtures: the solver tables (built or loaded from the cache once per test session), a
recorder of progress bars, Ctrl-C sent to a command running in a subprocess, and a small robot."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def solver_tables():
    from rubikbot.solver import tables

    return tables.load()


@pytest.fixture
def progress_calls(monkeypatch):
    """Replaces `rubikbot.console.progress`; returns the list of [description, total, advanced]."""
    import rubikbot.console as console

    calls: list[list] = []

    @contextmanager
    def recording(description, total, enabled=None):
        calls.append([description, total, 0])
        yield lambda n=1: calls[-1].__setitem__(2, calls[-1][2] + n)

    monkeypatch.setattr(console, "progress", recording)
    return calls


def processes(pid: int, field: int = 1, marker: bytes = b"") -> int:
    """How many processes have `pid` as parent (field 1) or as process group (field 2), and `marker`
    in their command line; Linux only (reads /proc)."""
    n = 0
    for entry in Path("/proc").iterdir():
        try:
            if (entry / "stat").read_text().rsplit(")", 1)[1].split()[field] != str(pid):
                continue
            if marker and marker not in (entry / "cmdline").read_bytes():
                continue
        except (OSError, ValueError, IndexError):
            continue
        n += 1
    return n


@pytest.fixture
def interrupt():
    """interrupt(args, ready, settle=0.5, env=None) -> (returncode, stdout, stderr, left): run `args`
    in a new process group, wait until ready(proc) (at most 60 s) and `settle` seconds more, then
    send SIGINT to the group, as Ctrl-C in a terminal does; fails if it still runs 30 s later.
    `left` counts the group's processes still alive 5 s after the command ended."""
    def run(args, ready, settle: float = 0.5, env=None):
        proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True)
        try:
            waited = 0.0
            while not ready(proc) and waited < 60 and proc.poll() is None:
                time.sleep(0.1)
                waited += 0.1
            time.sleep(settle)
            assert proc.poll() is None, proc.communicate()
            os.killpg(proc.pid, signal.SIGINT)
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            pytest.fail("still running 30 s after Ctrl-C")
        for _ in range(50):
            if not processes(proc.pid, field=2):
                break
            time.sleep(0.1)
        return proc.returncode, out, err.decode(), processes(proc.pid, field=2)
    return run


@pytest.fixture(scope="session")
def small_model(tmp_path_factory):
    """A cheap robot for many examples: the PR2 with each arm reaching two headings (3,116
    configurations instead of 13,158), so every face is turned after reorientations and handoffs."""
    import yaml

    from rubikbot.motion.model import load_model
    from rubikbot.motion.profile import DEFAULT_PROFILE

    doc = yaml.safe_load(DEFAULT_PROFILE.read_text())
    doc["name"] = "pr2-two-headings"
    doc["arms"]["left"]["headings"] = ["-y", "+z"]
    doc["arms"]["right"]["headings"] = ["+y", "-z"]
    path = tmp_path_factory.mktemp("profile") / "two_headings.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_model(str(path))
