"""On-disk cache for generated tables (solver pruning tables, compiled transition tables).

Location: `$RUBIKBOT_CACHE_DIR`, else `$XDG_CACHE_HOME/rubikbot`, else `~/.cache/rubikbot`.
Each entry is one `.npz` file whose name carries a hash of the definition that produced it; writes go
to a temporary file that is renamed into place, so concurrent first runs cannot corrupt an entry. A
checksum stored inside the file detects truncation or corruption, in which case the entry is rebuilt
with a warning. If the directory cannot be written, tables stay in memory with a warning.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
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


def entry_path(name: str, version: str) -> Path:
    return cache_dir() / f"{name}-{version}.npz"


def _checksum(arrays: Mapping[str, np.ndarray]) -> int:
    crc = 0
    for key in sorted(arrays):
        arr = np.ascontiguousarray(arrays[key])
        crc = zlib.crc32(key.encode(), crc)
        crc = zlib.crc32(str(arr.dtype).encode() + str(arr.shape).encode(), crc)
        crc = zlib.crc32(arr.view(np.uint8).reshape(-1), crc)
    return crc


def load(name: str, version: str) -> Arrays | None:
    """The cached arrays, or None if absent; a corrupt entry warns, is removed, and gives None."""
    path = entry_path(name, version)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
        stored = int(arrays.pop("__checksum__"))
        if stored != _checksum(arrays):
            raise ValueError("checksum mismatch")
        return arrays
    except Exception as exc:  # truncated zip, bad header, missing checksum, ...
        warnings.warn(f"cache entry {path} is corrupt ({exc}); rebuilding it", CacheWarning, stacklevel=2)
        try:
            path.unlink()
        except OSError:
            pass
        return None


def save(name: str, version: str, arrays: Mapping[str, np.ndarray]) -> Path | None:
    """Write arrays atomically; returns the path, or None (with a warning) if the cache is unwritable."""
    path = entry_path(name, version)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, __checksum__=np.int64(_checksum(arrays)), **arrays)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        return path
    except OSError as exc:
        warnings.warn(f"cannot write the cache at {path.parent} ({exc}); keeping tables in memory",
                      CacheWarning, stacklevel=2)
        return None


def load_or_build(name: str, version: str, build: Callable[[], Mapping[str, np.ndarray]]) -> Arrays:
    """Cached arrays if valid, else build them, try to cache them, and return them."""
    arrays = load(name, version)
    if arrays is not None:
        return arrays
    built = {key: np.asarray(value) for key, value in build().items()}
    save(name, version, built)
    return built


def entries() -> list[Path]:
    """All cache entries currently on disk."""
    directory = cache_dir()
    if not directory.is_dir():
        return []
    return sorted(directory.glob("*.npz"))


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
