"""Fuzzing the command line: thousands of random strings and bytes, and mutations of valid inputs
(facelets, scrambles, stdin lines, plan files, robot profiles, face images), through the CLI entry
points. Every run must end with exit 0, 1 or 2 within a bounded time; a failure is exactly one line
on stderr (`Error: ...`), never a traceback.

Most cases run in-process with click's CliRunner (milliseconds each); a few go through a real
subprocess. The generator is seeded: RUBIKBOT_FUZZ_SEED=N reproduces a run (default 15), and every
failure names its seed and case.
"""

from __future__ import annotations

import copy
import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import ALL_MOVES, FACES, Cube
from rubikbot.motion.profile import DEFAULT_PROFILE

SEED = int(os.environ.get("RUBIKBOT_FUZZ_SEED", "15"))
CASE_SECONDS = 20.0
"""Longest one in-process case may take (a valid cube is solved with --timeout 1)."""

PR2_TEXT = DEFAULT_PROFILE.read_text(encoding="utf-8")
NASTY_VALUES = [float("nan"), float("inf"), -float("inf"), -1, 0, 1e308, 10 ** 30, 10 ** 400, "", "x" * 5000,
                None, True, [], {}, [[[[1]]]], "R", "1e308", "\u0000", "\ud7ff\ufeff", {"a": [1, {"b": None}]}]
NASTY_YAML = [".nan", ".inf", "-.inf", "1e308", "1.0e+400", "-1", "0", "1000000000000", "~", "[]", "{}", "'x'",
              "*undefined", "&a [*a]", "!!python/object:os.system x", "2001-13-45", "0x" + "f" * 40, "[" * 80,
              "9" * 5000, "\"\\uD800\"", "!!binary AAAA", "? [a]\n: b"]


class Hang(BaseException):
    """Raised by the alarm in a case that runs too long (a BaseException: CliRunner lets it through)."""


def _on_alarm(signum, frame):
    raise Hang()


@pytest.fixture(scope="module")
def runner():
    return CliRunner()


@pytest.fixture(scope="module")
def rng():
    return random.Random(SEED)


def check(runner, args, case: str, stdin=None) -> int:
    """Run one case in-process under an alarm and assert the contract; returns its exit code."""
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
    started = time.perf_counter()
    try:
        result = runner.invoke(main, args, input=stdin)
    except Hang:
        pytest.fail(f"seed {SEED}, {case}: still running after {CASE_SECONDS:g} s: {_show(args)}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    where = f"seed {SEED}, {case}, {time.perf_counter() - started:.1f} s: {_show(args)}"
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        import traceback

        trace = "".join(traceback.format_exception(result.exception))
        pytest.fail(f"{where}: uncaught {type(result.exception).__name__}\n{trace[-3000:]}")
    assert_contract(result.exit_code, result.stdout, result.stderr, args, where)
    return result.exit_code


def assert_contract(code: int, stdout: str, stderr: str, args, where: str) -> None:
    """Exit 0, 1 or 2, no traceback, and a failure shown as one line on stderr (or, for solve
    --json, as JSON lines with an "error" on stdout)."""
    assert code in (0, 1, 2), f"{where}: exit {code}\n{stderr[-2000:]}"
    assert "Traceback" not in stderr and "Traceback" not in stdout, f"{where}\n{stderr[-2000:]}"
    lines = [line for line in stderr.split("\n") if line and not line.startswith("warning: ")]
    if code and not lines and "--json" in args:  # per-cube errors are JSON lines on stdout
        docs = [json.loads(line) for line in stdout.splitlines()]
        assert any("error" in doc for doc in docs), f"{where}: exit {code}, no error shown"
    elif code:
        assert len(lines) == 1 and lines[0].startswith("Error: "), f"{where}: stderr {stderr[-2000:]!r}"
        assert len(lines[0]) <= len("Error: ") + 1000, f"{where}: a message of {len(lines[0])} characters"


def _show(args) -> str:
    text = repr(list(args))
    return text if len(text) < 300 else text[:300] + "..."


# -- generators --------------------------------------------------------------------------------------

def random_text(rng: random.Random, n: int | None = None) -> str:
    n = rng.randrange(0, 80) if n is None else n
    pools = ["URFDLB", "URFDLB'2 ", "urfdlbxyzMES", " \t\n,;'’`\"", "0123456789-+.e", "\u00e9\u2028\ufeff\u0301\U0001f600",
             "{}[]:#&*!|>%@"]
    out = []
    for _ in range(n):
        pool = rng.choice(pools)
        out.append(rng.choice(pool) if rng.random() < 0.95 else chr(rng.randrange(1, 0x3000)))
    return "".join(out)


def mutated_facelets(rng: random.Random) -> str:
    chars = list(Cube.random(rng=rng).facelets)
    if rng.random() < 0.3:  # relabel the six colours consistently: still a valid cube
        mapping = dict(zip(FACES, rng.sample("WRGYOBwrgyob123456", 6)))
        chars = [mapping[c] for c in chars]
    for _ in range(rng.randrange(0, 4)):
        op = rng.randrange(6)
        i, j = rng.randrange(len(chars) or 1), rng.randrange(len(chars) or 1)
        if not chars:
            break
        if op == 0:
            chars[i], chars[j] = chars[j], chars[i]
        elif op == 1:
            chars[i] = rng.choice("URFDLBX ?\u00e9")
        elif op == 2:
            del chars[i]
        elif op == 3:
            chars.insert(i, rng.choice("UR \t"))
        elif op == 4:
            chars = chars[:i]
        else:
            chars.insert(i, " ")
    text = "".join(chars)
    if rng.random() < 0.3:  # typed in groups
        size = rng.choice([3, 9])
        text = " ".join(text[k:k + size] for k in range(0, len(text), size))
    return text


def mutated_scramble(rng: random.Random) -> str:
    tokens = [str(rng.choice(ALL_MOVES)) for _ in range(rng.randrange(0, 25))]
    junk = ["R4", "X", "R''", "2", "’", "r", "U2'", "R3", "F1'", "M", "", "\u00e9", "B-", "0"]
    for _ in range(rng.randrange(0, 3)):
        if tokens and rng.random() < 0.5:
            tokens[rng.randrange(len(tokens))] = rng.choice(junk)
        else:
            tokens.insert(rng.randrange(len(tokens) + 1), rng.choice(junk))
    return rng.choice([" ", ",", "  ", " , ", "\t"]).join(tokens)


def flip_bytes(rng: random.Random, data: bytes, count: int | None = None) -> bytes:
    b = bytearray(data)
    for _ in range(count if count is not None else rng.randrange(1, 6)):
        if not b:
            break
        op = rng.randrange(4)
        i = rng.randrange(len(b))
        if op == 0:
            b[i] = rng.randrange(256)
        elif op == 1:
            del b[i:i + rng.randrange(1, 50)]
        elif op == 2:
            b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 20)))
        else:
            b = b[:i]
    return bytes(b)


# -- solve: arguments and stdin ----------------------------------------------------------------------

def test_fuzz_solve_arguments(runner, rng, solver_tables):
    codes = {0: 0, 1: 0, 2: 0}
    for k in range(900):
        kind = k % 3
        text = (random_text(rng), mutated_facelets(rng), mutated_scramble(rng))[kind]
        codes[check(runner, ["solve", text, "--timeout", "1", "--improve", "0"], f"solve case {k}")] += 1
    assert codes[0] > 50 and codes[2] > 50, codes  # the mutations reach both valid and bad cubes


def test_fuzz_solve_stdin(runner, rng, solver_tables):
    scrambles = runner.invoke(main, ["scramble", "--seed", str(SEED), "-k", "4"]).output
    scrambles_json = runner.invoke(main, ["scramble", "--seed", str(SEED), "-k", "4", "--json"]).output
    for k in range(240):
        kind = k % 4
        if kind == 0:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))
        elif kind == 1:
            data = flip_bytes(rng, scrambles.encode())
        elif kind == 2:
            data = flip_bytes(rng, scrambles_json.encode())
        else:
            data = "\n".join(random_text(rng) for _ in range(rng.randrange(1, 5))).encode("utf-8", "replace")
        if rng.random() < 0.2:
            data = b"\xef\xbb\xbf" + data
        check(runner, ["solve", "-", "--timeout", "1", "--improve", "0", "--json"], f"stdin case {k}", stdin=data)


# -- options of plan and simulate -------------------------------------------------------------------

OPTION_VALUES = ["nan", "inf", "-inf", "-1", "0", "1e-9", "1e999", "x", "", "10" * 30, "0.5", "1", "2", "R U"]
PLAN_OPTIONS = ["--timeout", "--time-budget", "--max-length", "--turns", "--planner", "--robot", "-o"]
SIMULATE_OPTIONS = ["--trials", "--seed", "--workers", "--protocol", "--planner", "--backend", "--plan",
                    "--record", "--plot"]


def test_fuzz_plan_and_simulate_options(runner, rng, solver_tables, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an -o or --plot that happens to be valid writes here
    for k in range(80):
        command, options = (("plan", PLAN_OPTIONS), ("simulate", SIMULATE_OPTIONS))[k % 2]
        args = [command]
        if rng.random() < 0.8:
            args.append(rng.choice([mutated_scramble(rng), mutated_facelets(rng), "R U", random_text(rng, 8)]))
        for _ in range(rng.randrange(0, 3)):
            option = rng.choice(options)
            value = rng.choice(OPTION_VALUES + ["fsm", "joint", "dryrun", "1-2", "2-1", "0-5", "/dev/null"])
            if command == "simulate" and option == "--trials" and value not in ("0", "-1", "x", "nan"):
                value = "1"  # keep the valid runs short
            args += [option, value]
        if rng.random() < 0.3:
            args.append(rng.choice(["--json", "--no-pretouch", "--no-errors", "--joint", "--compare", "--gui"]))
        if command == "simulate" and "--trials" not in args and "--protocol" not in args:
            args += ["--trials", "1"]
        if command == "plan" and "--time-budget" not in args:
            args += ["--time-budget", "0.2"]
        check(runner, args, f"options case {k}")


# -- plan files --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def plan_document(runner, tmp_path_factory):
    result = runner.invoke(main, ["plan", "R U F", "--turns", "F' U' R'", "--json"])  # no solver: fixed
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


def mutated_plan(rng: random.Random, doc: dict) -> dict:
    doc = copy.deepcopy(doc)
    for _ in range(rng.randrange(1, 4)):
        paths = [p for p in _paths(doc) if p]
        path = rng.choice(paths)
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        op = rng.randrange(4)
        if op == 0:
            parent[path[-1]] = copy.deepcopy(rng.choice(NASTY_VALUES))
        elif op == 1 and isinstance(parent, dict):
            del parent[path[-1]]
        elif op == 2 and isinstance(parent, dict):
            parent[random_text(rng, 6)] = rng.choice(NASTY_VALUES)
        elif isinstance(parent, list) and parent:
            parent.insert(rng.randrange(len(parent)), copy.deepcopy(rng.choice(parent)))
    return doc


def test_fuzz_plan_files(runner, rng, plan_document, tmp_path):
    for k in range(160):
        kind = k % 4
        path = tmp_path / ("p.json" if kind < 2 else "p.yaml")
        if kind == 0:
            path.write_text(json.dumps(mutated_plan(rng, plan_document), default=str))
        elif kind == 1:
            path.write_bytes(flip_bytes(rng, json.dumps(plan_document).encode()))
        elif kind == 2:
            import yaml

            text = yaml.safe_dump(mutated_plan(rng, plan_document), allow_unicode=True)
            path.write_text(text, encoding="utf-8")
        else:
            import yaml

            lines = yaml.safe_dump(plan_document).splitlines()
            i = rng.randrange(len(lines))
            key = lines[i].split(":")[0]
            lines[i] = f"{key}: {rng.choice(NASTY_YAML)}"
            path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        check(runner, ["simulate", "--plan", str(path), "--trials", "1", "--no-errors", "--json"], f"plan case {k}")


# -- robot profiles ----------------------------------------------------------------------------------

def test_fuzz_profiles(runner, rng, tmp_path):
    lines = PR2_TEXT.splitlines()
    codes = []
    for k in range(40):
        mutated = list(lines)
        for _ in range(rng.randrange(1, 3)):
            i = rng.choice([i for i, line in enumerate(mutated) if ":" in line and not line.lstrip().startswith("#")])
            op = rng.randrange(4)
            if op == 0:
                key = mutated[i].split(":")[0]
                mutated[i] = f"{key}: {rng.choice(NASTY_YAML)}"
            elif op == 1:
                del mutated[i]
            elif op == 2:
                mutated.insert(i, mutated[i])
            else:
                mutated[i] = " " * rng.randrange(0, 5) + mutated[i].lstrip()
        text = "\n".join(mutated) + "\n"
        path = tmp_path / "robot.yaml"
        if k % 5 == 4:
            path.write_bytes(flip_bytes(rng, text.encode()))
        else:
            path.write_text(text, encoding="utf-8")
        codes.append(check(runner, ["grasps", "--json", "--robot", str(path)], f"profile case {k}"))
    assert 2 in codes


# -- face images -------------------------------------------------------------------------------------

COLOURS = {"U": (245, 245, 245), "R": (200, 20, 30), "F": (20, 160, 60), "D": (250, 220, 20),
           "L": (250, 120, 10), "B": (20, 60, 200)}


def face_image(stickers: str, size: int = 14) -> np.ndarray:
    img = np.full((3 * size + 8, 3 * size + 8, 3), 25, np.uint8)
    for i, face in enumerate(stickers):
        r, c = divmod(i, 3)
        y, x = 4 + r * size, 4 + c * size
        img[y + 1:y + size - 1, x + 1:x + size - 1] = COLOURS[face]
    return img


def test_fuzz_face_images(runner, rng, tmp_path):
    from rubikbot.sensing.vision import save_png

    cube = Cube.random(SEED)
    files = []
    for k, face in enumerate(FACES):
        path = tmp_path / f"{face}.png"
        save_png(path, face_image(cube.facelets[9 * k:9 * k + 9]))
        files.append(path)
    good = {p: p.read_bytes() for p in files}
    assert check(runner, ["inspect", *map(str, files), "--json"], "valid images") == 0
    assert json.loads(runner.invoke(main, ["inspect", *map(str, files), "--json"]).stdout)["facelets"] == cube.facelets
    for k in range(120):
        for p, data in good.items():
            p.write_bytes(data)
        victim = rng.choice(files)
        op = k % 4
        data = good[victim]
        if op == 0:
            data = flip_bytes(rng, data)
        elif op == 1:  # a header that claims a huge image (a decompression bomb)
            b = bytearray(data)
            b[16:24] = rng.choice([b"\x00\x00\xff\xff\x00\x00\xff\xff", b"\x7f\xff\xff\xff\x00\x00\x00\x01",
                                   b"\x00\x00\x00\x00\x00\x00\x00\x00"])
            data = bytes(b)
        elif op == 2:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 200)))
        else:
            data = rng.choice([b"P6\n3 3\n255\n" + bytes(27), b"P6\n99999 99999\n255\n", b"\x93NUMPY garbage",
                               b"P6\n-1 5\n255\n", flip_bytes(rng, data, 1)])
        victim.write_bytes(data)
        args = [str(p) for p in files]
        if rng.random() < 0.2:
            args = [f"{f}={p}" for f, p in zip(rng.sample(FACES, 6), args)]
        check(runner, ["inspect", *args], f"image case {k}")


# -- a few real processes ----------------------------------------------------------------------------

def test_fuzz_in_real_processes(rng, tmp_path, plan_document):
    cases = [(["solve", "-"], bytes(rng.randrange(256) for _ in range(2000))),
             (["solve", mutated_facelets(rng).replace("\x00", "")], None),
             (["solve", "-", "--json"], flip_bytes(rng, b"R U\tUUUUUUUUURRRRRRRRRFFFFFFFFFDDDDDDDDDLLLLLLLLLBBBBBBBBB\n"))]
    path = tmp_path / "p.yaml"
    path.write_text("planner: &a [*a]\n")
    cases.append((["simulate", "--plan", str(path)], None))
    for args, stdin in cases:
        started = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "rubikbot.cli", *args], input=stdin, capture_output=True,
                              timeout=120)
        assert_contract(proc.returncode, proc.stdout.decode("utf-8", "replace"),
                        proc.stderr.decode("utf-8", "replace"), args, f"seed {SEED}, process: {_show(args)}")
        assert time.perf_counter() - started < 60
