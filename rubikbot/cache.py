"""On-disk cache for generated tables (solver pruning tables, compiled transition tables).

Location: `$RUBIKBOT_CACHE_DIR`, else `$XDG_CACHE_HOME/rubikbot`, else `~/.cache/rubikbot`.
Each entry is one `.tables` file (a JSON header and raw arrays) whose name carries a hash of the
definition that produced it (and of this file format). Writes go to a temporary file that is renamed
into place, so a reader never sees half an entry; a build holds a lock (`NAME.lock` beside the
entries), so two first runs at once build once: the second waits, says so on stderr, and loads.
A SHA-256 of the data stored inside the file (hashed in parallel pieces, so a warm load stays fast)
detects truncation, changed bytes and moved ones, in which case the entry is rebuilt with a warning.
If the directory cannot be written, tables stay in memory with a warning.
"""

from __future__ import annotations

import hashlib
import os
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Mapping, TypeVar

import numpy as np

Arrays = dict[str, np.ndarray]
T = TypeVar("T")


class CacheWarning(UserWarning):
    """A cache entry was unusable (corrupt, unwritable directory) and the tables were rebuilt."""


def cache_dir() -> Path:
    """The cache directory (not created)."""
    explicit = os.environ.get("RUBIKBOT_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "rubikbot"


FILE_FORMAT = 2
"""Bumped when the file layout or its checksum changes; part of every entry's name, so an entry
written by another format is never read (it is removed as stale when its table is saved again)."""


def definition_hash(*parts: object) -> str:
    """A short stable hash of the values that define a table (sizes, move definitions, profile)
    and of the cache's file format."""
    digest = hashlib.sha256(repr((FILE_FORMAT,) + parts).encode()).hexdigest()
    return digest[:12]


MAGIC = b"RUBIKBOT-TABLES\x02"
HASH_CHUNK = 1 << 24
"""Bytes per piece of the data hash: the pieces are hashed in parallel threads (hashlib releases
the GIL), and the digest of the entry is the SHA-256 of the pieces' digests in order."""
PROFILE_VERSIONS = 4
"""Versions kept of a table keyed by a robot profile (edited copies share the profile's name)."""


def entry_path(name: str, version: str) -> Path:
    return cache_dir() / f"{name}-{version}.tables"


def checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 (hex) over the names, dtypes and shapes and every byte of the arrays in order: any
    truncation, changed byte, or bytes moved within or between arrays alters it."""
    layout = repr([(k, str(arrays[k].dtype), arrays[k].shape) for k in sorted(arrays)]).encode()
    pieces = []
    for key in sorted(arrays):
        raw = np.ascontiguousarray(arrays[key]).reshape(-1).view(np.uint8)
        pieces += [raw[i:i + HASH_CHUNK] for i in range(0, len(raw), HASH_CHUNK)] or [raw]

    def digest(piece: np.ndarray) -> bytes:
        return hashlib.sha256(memoryview(piece)).digest()

    if len(pieces) > 1 and (os.cpu_count() or 1) > 1:
        with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
            digests = list(pool.map(digest, pieces))
    else:
        digests = [digest(p) for p in pieces]
    total = hashlib.sha256(layout)
    for d, piece in zip(digests, pieces):
        total.update(len(piece).to_bytes(8, "little") + d)
    return total.hexdigest()


def _encode(arrays: Mapping[str, np.ndarray]) -> tuple[bytes, list[np.ndarray]]:
    """File layout: MAGIC, 8-byte header length, JSON header, then each array's bytes at an
    8-byte-aligned offset."""
    import json

    entries = []
    offset = 0
    blobs = []
    for key in sorted(arrays):
        arr = np.ascontiguousarray(arrays[key])
        entries.append({"name": key, "dtype": arr.dtype.str, "shape": list(arr.shape),
                        "offset": offset, "nbytes": arr.nbytes})
        blobs.append(arr)
        offset += (arr.nbytes + 7) // 8 * 8
    header = json.dumps({"arrays": entries, "checksum": checksum(arrays), "size": offset}).encode()
    header += b" " * (-(len(MAGIC) + 8 + len(header)) % 8)
    return MAGIC + len(header).to_bytes(8, "little") + header, blobs


def _map(fd: int, start: int, size: int) -> np.ndarray:
    """The file's data as a private, pre-faulted memory map: loading is then a matter of
    milliseconds instead of copying hundreds of megabytes, and writes stay in this process."""
    import mmap

    if size == 0:
        return np.empty(0, dtype=np.uint8)
    flags = mmap.MAP_PRIVATE | getattr(mmap, "MAP_POPULATE", 0)
    mapped = mmap.mmap(fd, start + size, flags=flags, prot=mmap.PROT_READ | mmap.PROT_WRITE)
    return np.frombuffer(mapped, dtype=np.uint8, count=size, offset=start)


def _discard(path: Path, problem: object) -> None:
    warnings.warn(f"cache entry {path} is corrupt ({problem}); rebuilding it", CacheWarning, stacklevel=3)
    try:
        path.unlink()
    except OSError:
        pass


class DamagedEntry(ValueError):
    """A table file that is not one, is truncated, or fails its checksum."""


def load(name: str, version: str, prepare: Callable[[Arrays], T] | None = None) -> T | Arrays | None:
    """The cached arrays, or None if absent; a corrupt entry warns, is removed, and gives None.
    With `prepare`, the result is `prepare(arrays)`, computed while the data is hashed (hashlib
    releases the GIL), so that checking the entry adds little to a load; it is thrown away if the
    hash does not match."""
    path = entry_path(name, version)
    if not path.exists():
        return None
    try:
        return read_file(path, prepare)
    except DamagedEntry as exc:
        _discard(path, exc.args[0])
        return None


def read_file(path: Path, prepare: Callable[[Arrays], T] | None = None) -> T | Arrays:
    """The arrays of one table file (`load` without the cache folder: e.g. a table shipped in the
    package); DamagedEntry if it is not a whole, intact table file."""
    import json

    try:
        with open(path, "rb") as fh:
            if fh.read(len(MAGIC)) != MAGIC:
                raise ValueError("not a rubikbot table file")
            header = json.loads(fh.read(int.from_bytes(fh.read(8), "little")))
            start = fh.tell()
            if os.fstat(fh.fileno()).st_size != start + header["size"]:
                raise ValueError("wrong length (truncated?)")
            data = _map(fh.fileno(), start, header["size"])
        arrays = {}
        for e in header["arrays"]:
            chunk = data[e["offset"]:e["offset"] + e["nbytes"]]
            arrays[e["name"]] = chunk.view(np.dtype(e["dtype"])).reshape(e["shape"])
        expected = header["checksum"]
    except Exception as exc:  # truncated file, bad header, ...
        raise DamagedEntry(exc) from None
    with ThreadPoolExecutor(max_workers=1) as pool:
        digest = pool.submit(checksum, arrays)
        try:
            result = arrays if prepare is None else prepare(arrays)
        finally:
            matches = digest.result() == expected
    if not matches:
        raise DamagedEntry("checksum mismatch")
    return result


def _remove_stale(name: str, keep: Path, versions: int = 1) -> None:
    """Delete the entries of the same table with other versions, but the `versions` - 1 most
    recently used: with versions=1 (code-keyed tables) an old version can never be read again; tables
    keyed by an editable input (a robot profile) keep a few, so switching inputs does not rebuild."""
    others = [p for p in keep.parent.glob(f"{name}-*.tables")
              if p != keep and p.name[len(name) + 1:-len(".tables")].isalnum()]

    def used(p: Path) -> float:
        try:
            return p.stat().st_mtime
        except OSError:
            return 0.0
    others.sort(key=used, reverse=True)
    for other in others[versions - 1:]:
        try:
            other.unlink()
        except OSError:
            pass


def save(name: str, version: str, arrays: Mapping[str, np.ndarray], versions: int = 1) -> Path | None:
    """Write arrays atomically; returns the path, or None (with a warning) if the cache is unwritable.
    Other versions of the table beyond the `versions` - 1 most recently used are deleted."""
    from rubikbot.files import atomic_path

    path = entry_path(name, version)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        head, blobs = _encode(arrays)
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            fh.write(head)
            for arr in blobs:
                fh.write(memoryview(arr.reshape(-1).view(np.uint8)))
                fh.write(b"\0" * (-arr.nbytes % 8))
        _remove_stale(name, keep=path, versions=versions)
        return path
    except OSError as exc:
        warnings.warn(f"cannot write the cache at {path.parent} ({exc}); keeping tables in memory",
                      CacheWarning, stacklevel=2)
        return None


def notice_on_stderr(message: str) -> None:
    """A line for the user on stderr: the default voice of `build_lock` (and of the solver tables'
    build, which must not be silent)."""
    print(f"rubikbot: {message}", file=sys.stderr, flush=True)


@contextmanager
def build_lock(name: str, what: str, notify: Callable[[str], None] | None = None) -> Iterator[None]:
    """Hold the lock that lets one process at a time build table `name`; a process that finds it
    taken says so once (through `notify`, else on stderr) and waits. Without a writable cache
    directory, or without fcntl, there is nothing to share and no lock."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    path = cache_dir() / f"{name}.lock"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
    except OSError:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            (notify or notice_on_stderr)(f"waiting for another process that is building {what} "
                                f"in {path.parent}")
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def load_or_build(name: str, version: str, build: Callable[[], Mapping[str, np.ndarray]],
                  versions: int = 1, notify: Callable[[str], None] | None = None,
                  what: str | None = None, prepare: Callable[[Arrays], T] | None = None) -> T | Arrays:
    """Cached arrays if valid, else build them, try to cache them, and return them (or
    `prepare(arrays)`, see `load`). `versions`: how many versions of this table may stay on disk
    (see `save`); a load marks its entry as used. One process builds at a time (`build_lock`);
    `notify(message)`, if given, hears once that a build starts and where, and that this process
    waits for another one's build; `what` names the tables in those messages."""
    result = load(name, version, prepare)
    if result is None:
        what = what or f"the {name} tables"
        with build_lock(name, what, notify):
            result = load(name, version, prepare)  # built by the process this one waited for?
            if result is None:
                if notify is not None:
                    notify(f"building {what} into {entry_path(name, version)}; later runs load it")
                built = {key: np.asarray(value) for key, value in build().items()}
                save(name, version, built, versions=versions)
                return built if prepare is None else prepare(built)
    if versions > 1:
        try:
            os.utime(entry_path(name, version))
        except OSError:
            pass
    return result


def entries() -> list[Path]:
    """All cache entries currently on disk."""
    directory = cache_dir()
    if not directory.is_dir():
        return []
    return sorted(directory.glob("*.tables"))


def clear() -> int:
    """Remove every cache entry; returns how many were removed."""
    removed = 0
    for path in entries():
        try:
            path.unlink()
            removed += 1
        except OSError:
            pass
    return removed
