"""Files in and out. Output files are checked before the work starts and written atomically, never
through a device, a FIFO or a link; input documents are read with caps on their size, the length of
their lines and the expansion of YAML aliases, so that no input can hang a command or fill memory."""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, Iterator, TextIO


def _kind(mode: int) -> str | None:
    """What a file of this `st_mode` is when it is not a regular file (None when it is one)."""
    if stat.S_ISREG(mode):
        return None
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISLNK, "a symbolic link"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device")):
        if test(mode):
            return name
    return "not a regular file"


def _target_problem(path: str) -> str | None:
    """Why the node at `path` must not be replaced by an output file: the atomic rename would put a
    regular file in place of a device, a FIFO, a socket or a symbolic link (and, run as root, turn
    /dev/full into a JSON file). A new path or an existing regular file is fine."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as exc:
        return f"{path}: {exc.strerror or exc}"
    kind = _kind(mode)
    if kind is None:
        return None
    if kind == "a directory":
        return f"{path} is a directory"
    if kind == "a symbolic link":
        return (f"{path} is a symbolic link (outputs replace files and never write through a link: "
                f"give the file it points to)")
    return f"{path} is {kind}, not a regular file"


class OutputPathError(OSError):
    """An output path that must not be written (a device, a FIFO, a symbolic link, a directory)."""

    def __init__(self, message: str) -> None:
        super().__init__(errno.EINVAL, message)


def output_problem(path: str | os.PathLike) -> str | None:
    """Why `path` cannot be written as an output file (None if it looks writable): an empty name, a
    missing or unwritable directory, or an existing node that is not a regular file.

    Checked before long work starts, so that a typo in a file name does not cost the result;
    `atomic_path` checks the node again when it writes.
    """
    text = os.fspath(path)
    if not text.strip():
        return "empty file name"
    problem = _target_problem(text)
    if problem:
        return problem
    p = Path(text)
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
    rename. On any error (or Ctrl-C) the temporary is removed and `path` is left as it was.

    Every file rubikbot writes goes through here. `path` must be a new path or a regular file:
    anything else (a device, a FIFO, a socket, a symbolic link, a directory) raises OutputPathError
    (an OSError) before anything is written, and again if such a node appeared meanwhile."""
    target = Path(path)
    problem = _target_problem(os.fspath(target))
    if problem:
        raise OutputPathError(problem)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        problem = _target_problem(os.fspath(target))
        if problem:
            raise OutputPathError(problem)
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


def write_atomic(path: str | os.PathLike, content: str | bytes) -> Path:
    """Write UTF-8 text (or bytes) to `path` atomically (see `atomic_path`)."""
    with atomic_path(path) as tmp:
        if isinstance(content, bytes):
            tmp.write_bytes(content)
        else:
            tmp.write_text(content, encoding="utf-8")
    return Path(path)


def mesh_path(folder: Path, filename: str) -> Path:
    """A URDF's mesh file, from the URDF's `folder` and the `filename` it gives: relative to the
    URDF, or a `package://` (or `file://`) path found, as pybullet finds it, in the URDF's folder or
    one of its parents."""
    name = filename
    for prefix in ("package://", "file://"):
        if name.startswith(prefix):
            name = name[len(prefix):]
    candidate = Path(name)
    if candidate.is_absolute():
        return candidate
    for base in (folder, *folder.parents[:3]):
        if (base / candidate).exists():
            return (base / candidate).resolve()
    return (folder / candidate).resolve()


MAX_DOCUMENT_BYTES = 16 * 1024 * 1024
"""Largest profile or plan file read (a plan of 30 turns is about 30 kB)."""

MAX_YAML_VALUES = 1_000_000
"""Most values (scalars, lists, mappings) a YAML document may hold once its aliases are expanded."""

MAX_NESTING = 64
"""Deepest nesting of lists and mappings in a document (profiles and plans need 6)."""

MAX_LINE_CHARS = 4096
"""Longest line of a stream of cubes (`solve -`, `solve -f`); a cube takes under 200 characters."""


class UnreadableFile(ValueError):
    """A file that cannot be read as text; the message is the reason (e.g. 'not UTF-8 text')."""


class DocumentError(ValueError):
    """Text that is no usable YAML or JSON document; the message is the reason, with its line."""


def read_bytes(path: str | os.PathLike, limit: int) -> bytes:
    """The bytes of a file of at most `limit` bytes; UnreadableFile with the reason instead of
    OSError, for a larger file, and for a device (`/dev/zero` would never end). A FIFO with no
    writer reads as empty rather than waiting for one."""
    try:
        fd = os.open(os.fspath(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise UnreadableFile(exc.strerror or str(exc)) from None
    try:
        kind = _kind(os.fstat(fd).st_mode)
        if kind == "a directory":
            raise UnreadableFile("it is a directory")
        if kind not in (None, "a FIFO", "a socket"):
            raise UnreadableFile(f"it is {kind}, not a file")
        os.set_blocking(fd, True)  # a pipe with a writer: wait for its data
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise UnreadableFile(exc.strerror or str(exc)) from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise UnreadableFile(f"larger than {limit // (1024 * 1024)} MB")
    return data


def read_text(path: str | os.PathLike, limit: int = MAX_DOCUMENT_BYTES) -> str:
    """The UTF-8 text of a file (a leading byte-order mark dropped), read as by `read_bytes`;
    UnreadableFile with the reason instead of OSError/UnicodeDecodeError."""
    data = read_bytes(path, limit)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise UnreadableFile("not UTF-8 text") from None


def text_lines(stream: BinaryIO | TextIO, limit: int = MAX_LINE_CHARS) -> Iterator[tuple[int, str]]:
    """(1-based number, text) of each line of a binary stream, decoded as UTF-8 (a byte-order mark
    at the start dropped), without its line end; a text stream is read the same way, undecoded.
    UnreadableFile names the line for bytes that are not UTF-8 and for a line longer than `limit`
    (/dev/zero is one endless line)."""
    number = 0
    while True:
        try:
            raw = stream.readline(limit + 1)
        except OSError as exc:
            raise UnreadableFile(exc.strerror or str(exc)) from None
        if not raw:
            return
        number += 1
        if len(raw) > limit and not raw.endswith(b"\n" if isinstance(raw, bytes) else "\n"):
            raise UnreadableFile(f"line {number} is longer than {limit} characters")
        if isinstance(raw, bytes):
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise UnreadableFile(f"line {number} is not UTF-8 text (invalid byte "
                                     f"0x{raw[exc.start]:02x})") from None
        else:
            text = raw
        if number == 1:
            text = text.removeprefix("\ufeff")
        yield number, text.rstrip("\r\n")


def parse_yaml(text: str) -> Any:
    """The value of a YAML document (safe tags only), or DocumentError: for a syntax error (with its
    line), a value PyYAML cannot build (a 5000-digit integer, 2001-13-45), nesting deeper than
    `MAX_NESTING`, a recursive alias, or aliases that expand to more than `MAX_YAML_VALUES` values
    (a "billion laughs" document is refused here, before anything walks the expanded value)."""
    import yaml

    from rubikbot.fields import clip

    try:
        loader = yaml.SafeLoader(text)  # the pure-Python parser: libyaml's crashes on deep nesting
    except yaml.reader.ReaderError as exc:
        raise DocumentError(f"not valid YAML: unacceptable character #x{exc.character:04x} at "
                            f"position {exc.position} (control characters are not allowed)") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        line, problem = yaml_problem(exc)
        where = f" at line {line}" if line is not None else ""
        raise DocumentError(f"not valid YAML{where}" + (f": {problem}" if problem else "")) from None
    except RecursionError:
        raise DocumentError(f"not usable YAML: nested deeper than {MAX_NESTING} levels") from None
    except (ValueError, TypeError, OverflowError) as exc:
        raise DocumentError(f"not usable YAML: {clip(str(exc))}") from None
    finally:
        loader.dispose()


def parse_json(text: str) -> Any:
    """The value of a JSON document, or DocumentError (syntax with its line, nesting, huge numbers)."""
    import json

    from rubikbot.fields import clip

    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DocumentError(f"not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except RecursionError:
        raise DocumentError(f"not usable JSON: nested deeper than {MAX_NESTING} levels") from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise DocumentError(f"not usable JSON: {clip(str(exc))}") from None
    _check_depth(value)
    return value


def _check_expansion(root: Any) -> None:
    """DocumentError if the node graph (aliases are shared nodes) is recursive, too deep, or holds
    more than MAX_YAML_VALUES values once expanded. Linear in the number of distinct nodes."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        children = _children(node)
        if done:
            on_path.discard(key)
            sizes[key] = 1 + sum(sizes[id(c)] for c in children)
            if sizes[key] > MAX_YAML_VALUES:
                raise DocumentError(f"not usable YAML: its aliases expand to more than "
                                    f"{MAX_YAML_VALUES:,} values")
            continue
        if key in sizes:
            continue
        if key in on_path:
            raise DocumentError("not usable YAML: an alias refers to a value that contains it")
        on_path.add(key)
        if len(on_path) > MAX_NESTING:
            raise DocumentError(f"not usable YAML: nested deeper than {MAX_NESTING} levels")
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in sizes)


def _children(node: Any) -> list[Any]:
    import yaml

    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    return []


def _check_depth(value: Any) -> None:
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if depth > MAX_NESTING:
            raise DocumentError(f"not usable JSON: nested deeper than {MAX_NESTING} levels")
        if isinstance(item, dict):
            stack.extend((v, depth + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, depth + 1) for v in item)


def yaml_problem(exc: Exception) -> tuple[int | None, str | None]:
    """(1-based line, what the parser expected) of a yaml.YAMLError, each None if it does not say."""
    mark = getattr(exc, "problem_mark", None)
    return (mark.line + 1 if mark is not None else None), getattr(exc, "problem", None)
