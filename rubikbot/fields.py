"""Checks for the values of parsed documents (robot profiles, plan files): every number finite and in
a stated range, and a message that shows the offending value without ever printing all of it.

The checkers raise `FieldError` with the part of the message that follows the key, e.g.
``expected a number > 0 and <= 600, got nan``; the caller prefixes the file and the key.
"""

from __future__ import annotations

import math
import re
import reprlib
from typing import Any

SHOWN_CHARS = 80
"""At most this many characters of a value appear in a message (a YAML alias bomb expands to
gigabytes, and a message must not try to print it)."""

_SHOWN = reprlib.Repr()
_SHOWN.maxlevel = 3
_SHOWN.maxstring = SHOWN_CHARS
_SHOWN.maxother = SHOWN_CHARS
for _attr in ("maxlist", "maxtuple", "maxdict", "maxset", "maxfrozenset"):
    setattr(_SHOWN, _attr, 6)

# YAML 1.1 (PyYAML) reads a number in exponent notation only with a dot and a signed exponent:
# `1.0e+308` is a float, `1e308` and `1.5e3` are strings.
_EXPONENT_STRING = re.compile(r"[-+]?(\d[\d_]*)?\.?\d*[eE][-+]?\d+")


class FieldError(ValueError):
    """A value of the wrong type or out of its range; the message says what was expected and shows
    (at most `SHOWN_CHARS` of) what was found."""


def clip(text: str) -> str:
    """`text` cut to its first line and at most `SHOWN_CHARS` characters."""
    text = text.splitlines()[0] if text else text
    return text if len(text) <= SHOWN_CHARS else text[:SHOWN_CHARS - 3] + "..."


def shown(value: Any) -> str:
    """A repr of `value` of at most `SHOWN_CHARS` characters, built without walking all of it."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"an integer of about {int((value.bit_length() - 1) * 0.30103) + 1} digits"
    return clip(_SHOWN.repr(value))


def _got(value: Any) -> str:
    if isinstance(value, str) and _EXPONENT_STRING.fullmatch(value.strip()):
        return (f"got the string {shown(value)} (YAML reads exponent notation as a number only with a "
                f"dot and a signed exponent, e.g. 1.0e+3)")
    return f"got {shown(value)}"


def _range(minimum: float | None, maximum: float | None, strict: bool) -> str:
    parts = []
    if minimum is not None:
        parts.append(f"{'>' if strict else '>='} {minimum:g}")
    if maximum is not None:
        parts.append(f"<= {maximum:g}")
    return " and ".join(parts)


def is_finite(value: Any) -> bool:
    """Whether `value` is an int or float (not a bool) that is a finite float: an integer beyond the
    float range is not."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def number(value: Any, *, minimum: float | None = None, maximum: float | None = None,
           strict: bool = False, what: str = "a number") -> float:
    """`value` as a float if it is a finite int or float (not a bool) within [minimum, maximum]
    (`strict`: above `minimum`, not equal to it); FieldError otherwise."""
    bounds = _range(minimum, maximum, strict)
    expected = f"{what} {bounds}".strip()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FieldError(f"expected {expected}, {_got(value)}")
    try:
        as_float = float(value)
    except OverflowError:  # an integer beyond the float range
        raise FieldError(f"expected {expected}, got {shown(value)}") from None
    if not math.isfinite(as_float):
        raise FieldError(f"expected a finite {expected[2:] if expected.startswith('a ') else expected}, "
                         f"got {shown(value)}")
    too_low = minimum is not None and (as_float <= minimum if strict else as_float < minimum)
    if too_low or (maximum is not None and as_float > maximum):
        raise FieldError(f"expected {expected}, got {shown(value)}")
    return as_float


def integer(value: Any, *, minimum: int | None = None, maximum: int | None = None,
            what: str = "an integer") -> int:
    """`value` if it is an int (not a bool) within [minimum, maximum]; FieldError otherwise."""
    expected = f"{what} {_range(minimum, maximum, False)}".strip()
    if isinstance(value, bool) or not isinstance(value, int):
        raise FieldError(f"expected {expected}, {_got(value)}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise FieldError(f"expected {expected}, got {shown(value)}")
    return value
