"""Output files that are never left half-written: checked before the work starts, written atomically."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


def output_problem(path: str | os.PathLike) -> str | None:
    """Why `path` cannot be written as an output file (None if it looks writable).

    Checked before long work starts, so that a typo in a file name does not cost the result.
    """
    text = os.fspath(path)
    if not text.strip():
        return "empty file name"
    p = Path(text)
    if p.is_dir():
        return f"{text} is a directory"
    parent = p.parent
    if not parent.is_dir():
        return f"no directory {parent}" if not parent.exists() else f"{parent} is not a directory"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot write in directory {parent}"
    if p.exists() and not os.access(p, os.W_OK):
        return f"{text} is not writable"
    return None


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path next to `path`; when the block ends normally it replaces `path` in one
    rename. On any error (or Ctrl-C) the temporary is removed and `path` is left as it was."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        if target.exists():
            os.chmod(tmp, target.stat().st_mode & 0o777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 text to `path` atomically (see `atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


class UnreadableFile(ValueError):
    """A file that cannot be read as text; the message is the reason (e.g. 'not UTF-8 text')."""


def read_text(path: str | os.PathLike) -> str:
    """The UTF-8 text of a file; UnreadableFile with the reason instead of OSError/UnicodeDecodeError."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise UnreadableFile(exc.strerror or str(exc)) from None
    except UnicodeDecodeError:
        raise UnreadableFile("not UTF-8 text") from None


def read_yaml(path: str | os.PathLike) -> object:
    """The YAML document of a file (safe loader); UnreadableFile with the reason, which for bad YAML
    is 'not valid YAML at line N: what the parser expected'."""
    import yaml

    text = read_text(path)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line, problem = yaml_problem(exc)
        where = f" at line {line}" if line is not None else ""
        raise UnreadableFile(f"not valid YAML{where}" + (f": {problem}" if problem else "")) from None


def yaml_problem(exc: Exception) -> tuple[int | None, str | None]:
    """(1-based line, what the parser expected) of a yaml.YAMLError, each None if it does not say."""
    mark = getattr(exc, "problem_mark", None)
    return (mark.line + 1 if mark is not None else None), getattr(exc, "problem", None)
