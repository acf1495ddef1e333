"""Hostile and careless input: every number of a profile or plan finite and bounded, YAML alias bombs
refused at once, outputs that never replace a device, a FIFO or a link, finite float options,
one-line usage errors, strict plan files, and cube input from files, pipes and other commands."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.motion.profile import DEFAULT_PROFILE, ProfileError, load_profile

PR2_TEXT = DEFAULT_PROFILE.read_text(encoding="utf-8")
BOMB = ("a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
        "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
        "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n"
        "g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]\nh: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g, *g]\n"
        "i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h, *h]\n")


def one_line_error(result, code: int = 2) -> str:
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    return lines[0]


def profile_with(tmp_path, old: str, new: str) -> Path:
    assert old in PR2_TEXT, old
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace(old, new, 1), encoding="utf-8")
    return path


# -- profile numbers ---------------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, message", ids=lambda v: v[:24] if isinstance(v, str) else None, argvalues=[
    ("transit_s: 2.3", "transit_s: .nan", "durations.transit_s: expected a finite number of seconds > 0 and <= 600, got nan"),
    ("transit_s: 2.3", "transit_s: .inf", "durations.transit_s: expected a finite number"),
    ("transit_s: 2.3", "transit_s: 1e308", "got the string '1e308' (YAML reads exponent notation as a number only "
                                            "with a dot and a signed exponent"),
    ("transit_s: 2.3", "transit_s: 1.0e+308", "durations.transit_s: expected a number of seconds > 0 and <= 600, got 1e+308"),
    ("samples: 8", "samples: 1000000000", "pretouch.samples: expected an integer >= 1 and <= 1000, got 1000000000"),
    ("cubie_mm: 19.0", "cubie_mm: .nan", "error_model.cubie_mm: expected a finite number"),
    ("noise_mm: 1.0", "noise_mm: 1.0e+300", "error_model.sensor.noise_mm: expected a number >= 0 and <= 1000"),
    ("capture_mm: 15.0", "capture_mm: .inf", "pretouch.capture_mm: expected a finite number"),
    ("min_returns: 6", "min_returns: " + "9" * 30, "pretouch.min_returns: expected an integer >= 1 and <= "
                                                    "64000, got an integer of about 30 digits"),
    ("min_returns: 6", "min_returns: " + "9" * 5000, "not usable YAML: Exceeds the limit (4300 digits)"),
    ("range_mm: [2.0, 60.0]", "range_mm: [2.0, .inf]", "error_model.sensor.range_mm: expected a non-negative number"),
])
def test_profile_numbers_are_finite_and_bounded(tmp_path, old, new, message):
    path = profile_with(tmp_path, old, new)
    started = time.perf_counter()
    line = one_line_error(CliRunner().invoke(main, ["simulate", "R", "--trials", "1", "--robot", str(path)]))
    assert message in line
    assert time.perf_counter() - started < 10


@pytest.mark.parametrize("where", ["durations", "plan"])
def test_yaml_alias_bomb_is_refused_at_once(tmp_path, where):
    started = time.perf_counter()
    if where == "durations":
        path = profile_with(tmp_path, "transit_s: 2.3", "transit_s: *i")
        path.write_text(BOMB.replace("a:", "x-a:") + path.read_text())  # anchors first, keys refused later
        result = CliRunner().invoke(main, ["plan", "R", "--turns", "R'", "--robot", str(path)])
    else:
        path = tmp_path / "p.yaml"
        path.write_text(BOMB + "planner: *i\nrobot: pr2\nturns: []\nactions: *i\n")
        result = CliRunner().invoke(main, ["simulate", "--plan", str(path)])
    line = one_line_error(result)
    assert "aliases expand to more than 1,000,000 values" in line and len(line) < 300
    assert time.perf_counter() - started < 5


def test_recursive_alias_and_deep_nesting_are_refused(tmp_path):
    path = tmp_path / "p.yaml"
    for text, message in (("planner: &x [*x]\n", "an alias refers to a value that contains it"),
                          ("planner: " + "[" * 3000 + "]" * 3000 + "\n", "nested deeper than 64 levels"),
                          ("planner: 2001-13-45\n", "not usable YAML: month must be in 1..12")):
        path.write_text(text)
        assert message in one_line_error(CliRunner().invoke(main, ["simulate", "--plan", str(path)]))
    path = tmp_path / "p.json"
    path.write_text('{"planner": ' + "[" * 100000 + "]" * 100000 + "}")
    assert "nested deeper than" in one_line_error(CliRunner().invoke(main, ["simulate", "--plan", str(path)]))


def test_profile_read_is_capped(tmp_path):
    with pytest.raises(ProfileError, match="it is a device, not a file"):
        load_profile("/dev/zero")
    big = tmp_path / "big.yaml"
    big.write_bytes(b"#" * (17 * 1024 * 1024))
    with pytest.raises(ProfileError, match="larger than 16 MB"):
        load_profile(big)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ProfileError, match="expected a mapping"):  # no writer: empty, no wait
        load_profile(fifo)
