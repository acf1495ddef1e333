"""`rubikbot solve`, `rubikbot scramble` and `rubikbot tables` through click's CliRunner."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

from rubikbot import cache
from rubikbot.cli import main
from rubikbot.cube import FACES, Cube

SOLVED = "".join(f * 9 for f in FACES)
TWISTED = SOLVED[:8] + "FU" + SOLVED[10:20] + "R" + SOLVED[21:]  # corner URF turned in place
SOLVE_KEYS = {"input", "facelets", "solution", "length", "seconds"}


@pytest.fixture
def runner():
    return CliRunner()


def run(runner, *args, input=None, env=None):
    return runner.invoke(main, list(args), input=input, env=env)


def json_lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def solves(text: str, solution: str) -> bool:
    return Cube.parse(text).apply(solution).is_solved()


@pytest.fixture
def no_tables(tmp_path, monkeypatch):
    """An empty cache directory, and solver tables that fail the test if anything loads them."""
    from rubikbot.solver import tables

    empty = tmp_path / "empty-cache"
    empty.mkdir()
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(empty))

    def refuse(*args, **kwargs):
        raise AssertionError("the solver tables were loaded for bad input")

    monkeypatch.setattr(tables, "load", refuse)
    monkeypatch.setattr(tables, "load_arrays", refuse)
    monkeypatch.setattr(tables, "build", refuse)
    yield empty
    assert list(empty.iterdir()) == []


# ---------------------------------------------------------------------------------------------------
# solve


def test_solve_a_scramble(solver_tables, runner):
    result = run(runner, "solve", "R U R' U' F2")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 1
    assert solves("R U R' U' F2", lines[0])
    assert len(lines[0].split()) <= 20
    assert result.stderr == ""


def test_solve_facelets_and_colours(solver_tables, runner):
    cube = Cube.from_scramble("F R U' B2 L D")
    coloured = cube.facelets.translate(str.maketrans("URFDLB", "WRGYOB"))
    grouped = " ".join(cube.facelets[i:i + 9] for i in range(0, 54, 9))
    result = run(runner, "solve", cube.facelets, coloured, grouped.lower())
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 3
    for line in lines:
        assert cube.apply(line).is_solved()


def test_short_scramble_gets_a_short_solution(solver_tables, runner):
    result = run(runner, "solve", "R U")
    assert result.exit_code == 0
    assert result.stdout.strip() == "U' R'"


def test_solved_input_gives_an_empty_line(solver_tables, runner):
    result = run(runner, "solve", "--json", SOLVED)
    assert result.exit_code == 0
    (doc,) = json_lines(result.stdout)
    assert doc["solution"] == "" and doc["length"] == 0


def test_solve_json(solver_tables, runner):
    cube = Cube.random(42)
    inputs = ["R U R' U'", cube.facelets]
    result = run(runner, "solve", "--json", *inputs)
    assert result.exit_code == 0, result.output
    docs = json_lines(result.stdout)
    assert len(docs) == 2
    for text, doc in zip(inputs, docs):
        assert set(doc) == SOLVE_KEYS
        assert doc["input"] == text
        assert doc["facelets"] == Cube.parse(text).facelets
        assert solves(text, doc["solution"])
        assert doc["length"] == len(doc["solution"].split()) <= 20
        assert isinstance(doc["seconds"], float) and doc["seconds"] >= 0


def test_solve_options(solver_tables, runner):
    result = run(runner, "solve", "--max-length", "21", "--timeout", "5", "--improve", "0",
                 "--json", "L2 B U' R")
    assert result.exit_code == 0, result.output
    (doc,) = json_lines(result.stdout)
    assert solves("L2 B U' R", doc["solution"]) and doc["length"] <= 21


def test_batch_from_stdin(solver_tables, runner):
    text = "R U\n\n# a comment\n  F2 D'  \n" + Cube.random(7).facelets + "\n"
    result = run(runner, "solve", "-", input=text)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 3
    for cube_text, line in zip(["R U", "F2 D'", Cube.random(7).facelets], lines):
        assert solves(cube_text, line)


def test_batch_from_file(solver_tables, runner, tmp_path):
    path = tmp_path / "cubes.txt"
    path.write_text("# scrambles\nR U F\n\nB2 L'\n", encoding="utf-8")
    result = run(runner, "solve", "--json", "--file", str(path), "D2")
    assert result.exit_code == 0, result.output
    docs = json_lines(result.stdout)
    assert [d["input"] for d in docs] == ["R U F", "B2 L'", "D2"]
    assert all(solves(d["input"], d["solution"]) for d in docs)


def test_missing_file(runner, no_tables, tmp_path):
    result = run(runner, "solve", "--file", str(tmp_path / "nope.txt"))
    assert result.exit_code == 2
    assert "cannot read" in result.stderr and "nope.txt" in result.stderr
    assert "Traceback" not in result.output


def test_binary_file_is_one_line_error(runner, no_tables, tmp_path):
    path = tmp_path / "cubes.bin"
    path.write_bytes(b"\xfa\xfb\x00\x01garbage\n")
    result = run(runner, "solve", "--file", str(path))
    assert result.exit_code == 2, result.output
    assert "cubes.bin" in result.stderr and "UTF-8" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.output
    result = run(runner, "solve", "-", input=b"\xfa\xfb\n")
    assert result.exit_code == 2, result.output
    assert "stdin" in result.stderr and "UTF-8" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.output


def test_no_cube_given(runner, no_tables):
    result = run(runner, "solve")
    assert result.exit_code == 2
    assert "give at least one CUBE" in result.stderr


@pytest.mark.parametrize("text, defect", [
    ("R U X F", "'X' at position 3"),
    ("R U2 F4", "'F4' at position 3"),
    (SOLVED[:53], "54 symbols, got 53"),
    (SOLVED[:-1] + "X", "exactly 6 symbols"),
    (SOLVED[:4] + "R" + SOLVED[5:10] + "U" + SOLVED[11:], "same symbol"),
    (SOLVED[:9] + "D" + SOLVED[10:29] + "R" + SOLVED[30:], "corner URF"),
    (TWISTED, "twist"),
    (SOLVED[:5] + "R" + SOLVED[6:10] + "U" + SOLVED[11:], "flip"),
    (SOLVED[:10] + "F" + SOLVED[11:19] + "R" + SOLVED[20:], "parity"),
])
def test_invalid_input(runner, no_tables, text, defect):
    result = run(runner, "solve", text)
    assert result.exit_code == 2
    assert result.stdout == ""
    assert defect in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_invalid_input_json(runner, no_tables):
    result = run(runner, "solve", "--json", TWISTED)
    assert result.exit_code == 2
    (doc,) = json_lines(result.stdout)
    assert set(doc) == {"input", "error"}
    assert doc["input"] == TWISTED and "twist" in doc["error"]


def test_mixed_batch(solver_tables, runner):
    result = run(runner, "solve", "-", input="R U\nR Q U\nF2\n")
    assert result.exit_code == 2
    lines = result.stdout.splitlines()
    assert len(lines) == 2
    assert solves("R U", lines[0]) and solves("F2", lines[1])
    assert "'Q' at position 2" in result.stderr and "R Q U" in result.stderr
    assert "Traceback" not in result.output


def test_mixed_batch_json(solver_tables, runner):
    result = run(runner, "solve", "--json", "-", input=f"R U\n{TWISTED}\nF2\n")
    assert result.exit_code == 2
    docs = json_lines(result.stdout)
    assert [d["input"] for d in docs] == ["R U", TWISTED, "F2"]
    assert set(docs[0]) == set(docs[2]) == SOLVE_KEYS
    assert set(docs[1]) == {"input", "error"} and "twist" in docs[1]["error"]
    assert solves("R U", docs[0]["solution"]) and solves("F2", docs[2]["solution"])


def test_no_solution_within_limits_exits_1(solver_tables, runner):
    result = run(runner, "solve", "--max-length", "2", "--timeout", "1", "R U F")
    assert result.exit_code == 1
    assert "no solution of at most 2 moves" in result.stderr
    result = run(runner, "solve", "--json", "--max-length", "2", "--timeout", "1", "R U F", "R")
    assert result.exit_code == 1
    docs = json_lines(result.stdout)
    assert "error" in docs[0] and docs[1]["solution"] == "R'"


def test_bad_option_values(runner, no_tables):
    for args in (["--max-length", "31"], ["--max-length", "-1"], ["--timeout", "0"]):
        result = run(runner, "solve", *args, "R")
        assert result.exit_code == 2, args
        assert "Traceback" not in result.output


def test_invalid_input_in_a_real_process(tmp_path):
    """The installed entry point: exit code 2, one line on stderr, no tables built."""
    env = dict(os.environ, RUBIKBOT_CACHE_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-m", "rubikbot.cli", "solve", "R U X"],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert "'X' at position 3" in proc.stderr and "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------------
# scramble


def test_scramble_json_reproducible(solver_tables, runner):
    first = run(runner, "scramble", "--seed", "1", "--count", "3", "--json")
    assert first.exit_code == 0, first.output
    docs = json_lines(first.stdout)
    assert [d["index"] for d in docs] == [0, 1, 2]
    for doc in docs:
        assert set(doc) == {"index", "scramble", "facelets", "length"}
        assert Cube.from_scramble(doc["scramble"]).facelets == doc["facelets"]
        assert doc["length"] == len(doc["scramble"].split()) <= 22
    assert len({d["facelets"] for d in docs}) == 3
    again = run(runner, "scramble", "--seed", "1", "--count", "3", "--json")
    assert again.stdout == first.stdout
    other = run(runner, "scramble", "--seed", "2", "--count", "3", "--json")
    assert other.exit_code == 0
    assert {d["facelets"] for d in json_lines(other.stdout)}.isdisjoint(d["facelets"] for d in docs)


def test_scramble_text(solver_tables, runner):
    result = run(runner, "scramble", "--seed", "5")
    assert result.exit_code == 0
    (line,) = result.stdout.splitlines()
    moves, facelets = line.split("\t")
    assert Cube.from_scramble(moves).facelets == facelets
    assert not Cube.from_facelets(facelets).is_solved()
    unseeded = run(runner, "scramble", "--count", "2", "--json")
    assert unseeded.exit_code == 0
    for doc in json_lines(unseeded.stdout):
        assert Cube.from_scramble(doc["scramble"]).facelets == doc["facelets"]


def test_scramble_shows_progress_on_many(solver_tables, runner, progress_calls):
    """Many scrambles take minutes: a progress bar (on a terminal; here recorded) counts them."""
    result = run(runner, "scramble", "--seed", "1", "--count", "3")
    assert result.exit_code == 0 and len(result.stdout.splitlines()) == 3
    assert progress_calls == [["scrambles", 3, 3]]


def test_scramble_bad_count(runner):
    result = run(runner, "scramble", "--count", "0")
    assert result.exit_code == 2
    assert "Traceback" not in result.output


# ---------------------------------------------------------------------------------------------------
# tables


def test_tables_info_json_empty_cache(runner, tmp_path, monkeypatch):
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    from rubikbot.solver import tables

    result = run(runner, "tables", "info", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["cache_dir"] == str(tmp_path)
    assert doc["entries"] == []
    solver = doc["solver"]
    assert solver["name"] == "twophase" and solver["version"] == tables.version()
    assert solver["cached"] is False and solver["bytes"] == 0
    assert solver["path"] == str(tmp_path / f"twophase-{tables.version()}.tables")


def test_tables_info_lists_entries(runner, tmp_path, monkeypatch):
    import numpy as np

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    path = cache.save("demo", "v1", {"a": np.arange(10)})
    result = run(runner, "tables", "info", "--json")
    doc = json.loads(result.stdout)
    assert doc["entries"] == [{"file": "demo-v1.tables", "bytes": path.stat().st_size}]
    text = run(runner, "tables", "info")
    assert text.exit_code == 0
    assert f"cache directory: {tmp_path}" in text.stdout
    assert "not built" in text.stdout and "demo-v1.tables" in text.stdout


def _real_cache_in_use() -> bool:
    from rubikbot.solver import tables

    return tables.is_cached()


@pytest.mark.skipif(not _real_cache_in_use(), reason="the solver tables are not cached on disk")
def test_tables_info_real_cache(solver_tables, runner):
    doc = json.loads(run(runner, "tables", "info", "--json").stdout)
    assert doc["solver"]["cached"] is True
    assert doc["solver"]["bytes"] > 100_000_000
    assert any(e["file"] == os.path.basename(doc["solver"]["path"]) for e in doc["entries"])


@pytest.mark.skipif(not _real_cache_in_use(), reason="the solver tables are not cached on disk")
def test_tables_build_loads_cached_tables(solver_tables, runner):
    result = run(runner, "tables", "build")
    assert result.exit_code == 0, result.output
    assert "solver tables loaded" in result.stdout


def test_tables_build_force_keeps_the_old_tables_until_the_new_are_built(runner, tmp_path, monkeypatch):
    """An interrupted or failed forced rebuild must not leave the user with no tables at all."""
    import numpy as np

    from rubikbot.solver import tables

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    cache.save(tables.TABLE_NAME, tables.version(), {"x": np.arange(3)})
    before = cache.entry_path(tables.TABLE_NAME, tables.version()).read_bytes()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(tables, "build", interrupted)
    result = run(runner, "tables", "build", "--force")
    assert result.exit_code == 1 and "Aborted" in result.output
    assert cache.entry_path(tables.TABLE_NAME, tables.version()).read_bytes() == before

    monkeypatch.setattr(tables, "build", lambda progress=None, processes=None: {"x": np.arange(4)})
    result = run(runner, "tables", "build", "--force")
    assert result.exit_code == 0, result.output
    assert "solver tables built" in result.stdout
    assert list(cache.load(tables.TABLE_NAME, tables.version())["x"]) == [0, 1, 2, 3]


def test_tables_clear(runner, tmp_path, monkeypatch):
    import numpy as np

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    cache.save("a", "v1", {"x": np.arange(3)})
    cache.save("b", "v1", {"x": np.arange(3)})
    result = run(runner, "tables", "clear")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"removed 2 cache entries from {tmp_path}"
    assert cache.entries() == []
    assert "removed 0 cache entries" in run(runner, "tables", "clear").stdout
    cache.save("c", "v1", {"x": np.arange(3)})
    assert "removed 1 cache entry " in run(runner, "tables", "clear").stdout


# ---------------------------------------------------------------------------------------------------
# help


def test_main_help_lists_commands(runner):
    result = run(runner, "--help")
    assert result.exit_code == 0
    for name in ("solve", "scramble", "tables"):
        assert name in result.stdout
    assert "Solve cubes with the two-phase algorithm." in result.stdout
    assert "Print random-state scrambles." in result.stdout


def test_solve_help(runner):
    result = run(runner, "solve", "--help")
    assert result.exit_code == 0
    for option in ("--max-length", "--timeout", "--json", "--file", "--improve", "Exit codes"):
        assert option in result.stdout


def test_other_help_pages(runner):
    assert "--seed" in run(runner, "scramble", "--help").stdout
    tables_help = run(runner, "tables", "--help").stdout
    for sub in ("build", "info", "clear"):
        assert sub in tables_help


def test_help_imports_nothing_heavy():
    code = ("import sys; from click.testing import CliRunner; from rubikbot.cli import main; "
            "r = CliRunner().invoke(main, ['--help']); assert r.exit_code == 0; "
            "print(sorted(m for m in ('numpy', 'rich', 'pybullet', 'rubikbot.solver') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         check=True).stdout.strip()
    assert out == "[]"


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc to find the build processes")
def test_ctrl_c_during_a_table_build_is_one_short_message(tmp_path, interrupt):
    """SIGINT to the process group (Ctrl-C in a terminal) while the two pruning-table processes run:
    'Aborted!' and nothing else (no traceback from each build process), no cache entry, no process
    left behind."""
    from conftest import processes

    env = dict(os.environ, RUBIKBOT_CACHE_DIR=str(tmp_path))
    code, out, text, left = interrupt([sys.executable, "-m", "rubikbot.cli", "tables", "build"],
                                      ready=lambda proc: processes(proc.pid) >= 2, env=env)
    assert code != 0 and "Traceback" not in text, text
    notice, aborted = [line for line in text.splitlines() if line]  # the build's notice, Ctrl-C's
    assert notice.startswith("rubikbot: building the solver tables") and aborted == "Aborted!", text
    assert list(tmp_path.glob("*.tables")) == [] and left == 0


def test_tables_info_warns_when_the_cache_cannot_be_a_directory(runner, tmp_path, monkeypatch):
    a_file = tmp_path / "cache"
    a_file.write_text("")
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(a_file))
    result = run(runner, "tables", "info", "--json")
    assert result.exit_code == 0
    assert json.loads(result.stdout)["cache_dir"] == str(a_file)
    assert f"warning: the cache directory {a_file} is a file" in result.stderr
