"""On-disk cache for generated tables (solver pruning tables, compiled transition tables).

Location: `$RUBIKBOT_CACHE_DIR`, else `$XDG_CACHE_HOME/rubikbot`, else `~/.cache/rubikbot`.
Each entry is one `.tables` file (a JSON header and raw arrays) whose name carries a hash of the definition that produced it; writes go
to a temporary file that is renamed into place, so concurrent first runs cannot corrupt an entry. A
checksum stored inside the file detects truncation or corruption, in which case the entry is rebuilt
with a warning. If the directory cannot be written, tables stay in memory with a warning.
"""

from __future__ import annotations

import hashlib
import os
import warnings
import zlib
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

Arrays = dict[str, np.ndarray]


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


def definition_hash(*parts: object) -> str:
    """A short stable hash of the values that define a table (sizes, move definitions, profile)."""
    digest = hashlib.sha256(repr(parts).encode()).hexdigest()
    return digest[:12]


MAGIC = b"RUBIKBOT-TABLES\x01"
PROFILE_VERSIONS = 4
"""Versions kept of a table keyed by a robot profile (edited copies share the profile's name)."""


def entry_path(name: str, version: str) -> Path:
    return cache_dir() / f"{name}-{version}.tables"


def _checksum(arrays: Mapping[str, np.ndarray]) -> int:
    """A fast content checksum: names, dtypes, shapes, and the 64-bit word sum of each array's
    bytes (position-insensitive, but any truncation or changed byte alters it)."""
    header = repr([(k, str(arrays[k].dtype), arrays[k].shape) for k in sorted(arrays)]).encode()
    total = zlib.crc32(header)
    for key in sorted(arrays):
        raw = np.ascontiguousarray(arrays[key]).reshape(-1).view(np.uint8)
        body = len(raw) // 8 * 8
        words = int(raw[:body].view(np.uint64).sum(dtype=np.uint64))
        tail = int(raw[body:].astype(np.uint64).sum())
        total = (total * 1_000_003 + words + tail + len(raw)) % (1 << 63)
    return total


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
    header = json.dumps({"arrays": entries, "checksum": _checksum(arrays), "size": offset}).encode()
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


def load(name: str, version: str) -> Arrays | None:
    """The cached arrays, or None if absent; a corrupt entry warns, is removed, and gives None."""
    import json

    path = entry_path(name, version)
    if not path.exists():
        return None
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
        if header["checksum"] != _checksum(arrays):
            raise ValueError("checksum mismatch")
        return arrays
    except Exception as exc:  # truncated file, bad header, bad checksum, ...
        warnings.warn(f"cache entry {path} is corrupt ({exc}); rebuilding it", CacheWarning, stacklevel=2)
        try:
            path.unlink()
        except OSError:
            pass
        return None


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


def load_or_build(name: str, version: str, build: Callable[[], Mapping[str, np.ndarray]],
                  versions: int = 1) -> Arrays:
    """Cached arrays if valid, else build them, try to cache them, and return them. `versions`: how
    many versions of this table may stay on disk (see `save`); a load marks its entry as used."""
    arrays = load(name, version)
    if arrays is not None:
        if versions > 1:
            try:
                os.utime(entry_path(name, version))
            except OSError:
                pass
        return arrays
    built = {key: np.asarray(value) for key, value in build().items()}
    save(name, version, built, versions=versions)
    return built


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
