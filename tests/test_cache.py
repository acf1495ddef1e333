"""The on-disk table cache: round trips, versioned names, corruption detection and rebuild,
unwritable directories, concurrent writers, and where the cache lives. Small arrays only: the
solver's real tables are never rebuilt here."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from rubikbot import cache
from rubikbot.cache import CacheWarning


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(directory))
    return directory


def sample_arrays(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "bytes13": rng.integers(0, 256, 13).astype(np.uint8),      # odd length: padded on disk
        "grid": rng.integers(-2**31, 2**31 - 1, (3, 5)).astype(np.int32),
        "floats": rng.standard_normal(4),
        "empty": np.zeros(0, dtype=np.int64),
        "cube3d": rng.integers(0, 2**16, (2, 3, 4)).astype(np.uint16),
        "flags": rng.integers(0, 2, 7).astype(bool),
        "zlast": rng.integers(0, 256, 64).astype(np.uint8),
    }


def assert_same(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    assert sorted(got) == sorted(want)
    for key in want:
        assert got[key].dtype == want[key].dtype, key
        assert got[key].shape == want[key].shape, key
        assert np.array_equal(got[key], want[key]), key


def entry_files(directory: Path) -> list[str]:
    """The files in a cache directory but the build locks (which stay, empty, once created)."""
    return sorted(p.name for p in directory.iterdir() if p.suffix != ".lock")


class Builder:
    """A build function that counts its calls."""

    def __init__(self, arrays):
        self.arrays = arrays
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return dict(self.arrays)


# ---------------------------------------------------------------------------------------------------
# Round trips and names


def test_save_load_round_trip(cache_dir):
    arrays = sample_arrays()
    path = cache.save("demo", "v1", arrays)
    assert path == cache_dir / "demo-v1.tables"
    assert path.is_file()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = cache.load("demo", "v1")
    assert_same(loaded, arrays)


def test_missing_entry_is_none_without_warning(cache_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.load("demo", "v1") is None


def test_file_names_carry_the_version(cache_dir):
    assert cache.entry_path("demo", "abc123").name == "demo-abc123.tables"
    assert cache.entry_path("demo", "abc123").parent == cache_dir
    cache.save("demo", "v1", sample_arrays(1))
    cache.save("other", "v1", sample_arrays(3))
    cache.save("demo-x", "v1", sample_arrays(4))
    assert_same(cache.load("demo", "v1"), sample_arrays(1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.load("demo", "v2") is None  # a new version never reads an old entry
    # Saving a new version replaces the stale one of the same table, and only that.
    cache.save("demo", "v2", sample_arrays(2))
    assert [p.name for p in cache.entries()] == ["demo-v2.tables", "demo-x-v1.tables", "other-v1.tables"]
    assert_same(cache.load("demo", "v2"), sample_arrays(2))
    assert_same(cache.load("other", "v1"), sample_arrays(3))
    assert_same(cache.load("demo-x", "v1"), sample_arrays(4))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.load("demo", "v1") is None


def test_definition_hash():
    h = cache.definition_hash(1, (0, 1, 2), "names", [3, 4])
    assert h == cache.definition_hash(1, (0, 1, 2), "names", [3, 4])
    assert len(h) == 12 and all(c in "0123456789abcdef" for c in h)
    assert h != cache.definition_hash(2, (0, 1, 2), "names", [3, 4])
    assert h != cache.definition_hash(1, (0, 2, 1), "names", [3, 4])
    assert h != cache.definition_hash(1, (0, 1, 2), "names")


def test_solver_table_version_is_stable_across_processes():
    """The cache entry's name must not depend on the interpreter run (hash seeds, set order)."""
    from rubikbot.solver import tables

    code = "from rubikbot.solver import tables; print(tables.version())"
    env = dict(os.environ, PYTHONHASHSEED="12345")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout.strip()
    assert out == tables.version()


def test_load_or_build_builds_once(cache_dir):
    builder = Builder(sample_arrays())
    first = cache.load_or_build("demo", "v1", builder)
    assert builder.calls == 1
    assert_same(first, sample_arrays())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        second = cache.load_or_build("demo", "v1", builder)
    assert builder.calls == 1
    assert_same(second, sample_arrays())


def test_load_or_build_accepts_lists(cache_dir):
    arrays = cache.load_or_build("lists", "v1", lambda: {"a": [1, 2, 3], "b": [[1.5, 2.5]]})
    assert isinstance(arrays["a"], np.ndarray) and arrays["a"].tolist() == [1, 2, 3]
    assert cache.load("lists", "v1")["b"].tolist() == [[1.5, 2.5]]


# ---------------------------------------------------------------------------------------------------
# Corruption


@pytest.mark.parametrize("keep", ["empty", "magic", "header", "half", "one-short"])
def test_truncated_file_is_detected_and_rebuilt(cache_dir, keep):
    arrays = sample_arrays()
    path = cache.save("demo", "v1", arrays)
    data = path.read_bytes()
    size = {"empty": 0, "magic": 10, "header": 30, "half": len(data) // 2,
            "one-short": len(data) - 1}[keep]
    path.write_bytes(data[:size])
    builder = Builder(arrays)
    with pytest.warns(CacheWarning, match=r"corrupt"):
        rebuilt = cache.load_or_build("demo", "v1", builder)
    assert builder.calls == 1
    assert_same(rebuilt, arrays)
    # The entry was rewritten whole.
    assert path.read_bytes() == data
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert_same(cache.load("demo", "v1"), arrays)


def test_trailing_bytes_are_detected(cache_dir):
    path = cache.save("demo", "v1", sample_arrays())
    with open(path, "ab") as fh:
        fh.write(b"\0" * 8)
    with pytest.warns(CacheWarning):
        assert cache.load("demo", "v1") is None
    assert not path.exists()  # the corrupt entry is removed


def test_flipped_data_byte_is_detected_and_rebuilt(cache_dir):
    arrays = sample_arrays()
    path = cache.save("demo", "v1", arrays)
    data = bytearray(path.read_bytes())
    data[-10] ^= 0x01  # inside "zlast", the last array, which fills its 64 bytes exactly
    path.write_bytes(bytes(data))
    builder = Builder(arrays)
    with pytest.warns(CacheWarning, match=r"checksum"):
        rebuilt = cache.load_or_build("demo", "v1", builder)
    assert builder.calls == 1
    assert_same(rebuilt, arrays)
    assert_same(cache.load("demo", "v1"), arrays)


def test_no_flipped_byte_goes_unnoticed(cache_dir):
    """Flip each byte of an entry in turn: the load either warns and gives None, or gives exactly
    the arrays that were saved (a flip in alignment padding). Never silently different data."""
    arrays = sample_arrays(3)
    path = cache.save("demo", "v1", arrays)
    original = path.read_bytes()
    detected = 0
    for i in range(len(original)):
        corrupt = bytearray(original)
        corrupt[i] ^= 0xFF
        path.write_bytes(bytes(corrupt))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            loaded = cache.load("demo", "v1")
        if loaded is None:
            assert any(issubclass(w.category, CacheWarning) for w in caught), i
            detected += 1
        else:
            assert not caught, i
            assert_same(loaded, arrays)
    assert detected > len(original) // 2


def test_foreign_file_is_detected(cache_dir):
    path = cache.entry_path("demo", "v1")
    path.parent.mkdir(parents=True)
    path.write_bytes(b"this is not a table file at all" * 10)
    with pytest.warns(CacheWarning, match=r"not a rubikbot table file"):
        assert cache.load("demo", "v1") is None


# ---------------------------------------------------------------------------------------------------
# Unwritable directory


def test_unwritable_directory_keeps_tables_in_memory(tmp_path, monkeypatch):
    blocker = tmp_path / "a-regular-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(blocker / "cache"))
    arrays = sample_arrays()
    with pytest.warns(CacheWarning, match=r"cannot write the cache.*in memory"):
        assert cache.save("demo", "v1", arrays) is None
    builder = Builder(arrays)
    with pytest.warns(CacheWarning, match=r"cannot write"):
        got = cache.load_or_build("demo", "v1", builder)
    assert builder.calls == 1
    assert_same(got, arrays)
    assert cache.entries() == []
    assert blocker.read_text() == "not a directory"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root ignores permissions")
def test_read_only_directory_keeps_tables_in_memory(tmp_path, monkeypatch):
    directory = tmp_path / "ro"
    directory.mkdir()
    directory.chmod(0o500)
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(directory))
    try:
        with pytest.warns(CacheWarning):
            got = cache.load_or_build("demo", "v1", Builder(sample_arrays()))
        assert_same(got, sample_arrays())
    finally:
        directory.chmod(0o700)


def test_failed_write_leaves_no_temporary_file(cache_dir, monkeypatch):
    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cache.os, "replace", refuse)
    with pytest.warns(CacheWarning, match=r"No space left"):
        assert cache.save("demo", "v1", sample_arrays()) is None
    assert list(cache_dir.iterdir()) == []


# ---------------------------------------------------------------------------------------------------
# Concurrent writers


def big_arrays() -> dict[str, np.ndarray]:
    """Large enough (8 MB) that two writes overlap in time."""
    return {"big": np.arange(1 << 20, dtype=np.int64) * 7 + 3, "small": np.arange(5, dtype=np.uint8)}


def _process_writer(barrier, rounds: int) -> None:
    barrier.wait(timeout=30)
    want = big_arrays()
    for _ in range(rounds):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            got = cache.load_or_build("shared", "v1", big_arrays)
            cache.save("shared", "v1", want)
        for key in want:
            if not np.array_equal(got[key], want[key]):
                os._exit(3)
    os._exit(0)


def _fork_context():
    if "fork" not in mp.get_all_start_methods():
        pytest.skip("needs the fork start method")
    return mp.get_context("fork")


def test_concurrent_processes_leave_a_valid_entry(cache_dir):
    ctx = _fork_context()
    barrier = ctx.Barrier(3)
    workers = [ctx.Process(target=_process_writer, args=(barrier, 3)) for _ in range(3)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(timeout=120)
    assert [w.exitcode for w in workers] == [0, 0, 0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert_same(cache.load("shared", "v1"), big_arrays())
    assert entry_files(cache_dir) == ["shared-v1.tables"]  # no temporary files left


def test_readers_never_see_a_partial_entry(cache_dir):
    """While other processes keep rewriting an entry, a reader sees either no entry or a whole one."""
    ctx = _fork_context()
    barrier = ctx.Barrier(3)
    workers = [ctx.Process(target=_process_writer, args=(barrier, 4)) for _ in range(2)]
    for w in workers:
        w.start()
    barrier.wait(timeout=30)
    want = big_arrays()
    seen = 0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        while any(w.is_alive() for w in workers):
            got = cache.load("shared", "v1")
            if got is not None:
                seen += 1
                assert_same(got, want)
            time.sleep(0.005)
    for w in workers:
        w.join(timeout=60)
    assert [w.exitcode for w in workers] == [0, 0]
    assert not [w for w in caught if issubclass(w.category, CacheWarning)]
    assert_same(cache.load("shared", "v1"), want)


def test_concurrent_threads(cache_dir):
    results = []
    errors = []
    barrier = threading.Barrier(4)

    def slow_build():
        time.sleep(0.05)
        return big_arrays()

    def run():
        try:
            barrier.wait(timeout=30)
            results.append(cache.load_or_build("threads", "v1", slow_build))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors
    assert len(results) == 4
    for r in results:
        assert_same(r, big_arrays())
    assert_same(cache.load("threads", "v1"), big_arrays())
    assert entry_files(cache_dir) == ["threads-v1.tables"]


# ---------------------------------------------------------------------------------------------------
# Locations, listing, clearing


def test_explicit_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path / "x"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "x"
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", "~/tables")
    assert cache.cache_dir() == tmp_path / "home" / "tables"


def test_xdg_cache_home(tmp_path, monkeypatch):
    monkeypatch.delenv("RUBIKBOT_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "rubikbot"
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", "")  # empty means unset
    assert cache.cache_dir() == tmp_path / "xdg" / "rubikbot"
    path = cache.save("demo", "v1", sample_arrays())
    assert path == tmp_path / "xdg" / "rubikbot" / "demo-v1.tables"


def test_default_location(tmp_path, monkeypatch):
    monkeypatch.delenv("RUBIKBOT_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert cache.cache_dir() == tmp_path / ".cache" / "rubikbot"
    monkeypatch.setenv("XDG_CACHE_HOME", "")
    assert cache.cache_dir() == tmp_path / ".cache" / "rubikbot"


def test_cache_dir_is_not_created_until_a_save(cache_dir):
    assert cache.cache_dir() == cache_dir
    assert not cache_dir.exists()
    assert cache.entries() == []
    assert cache.clear() == 0
    assert not cache_dir.exists()


def test_entries_and_clear(cache_dir):
    cache.save("a", "v1", sample_arrays())
    cache.save("b", "v2", sample_arrays())
    (cache_dir / "notes.txt").write_text("keep me")
    assert [p.name for p in cache.entries()] == ["a-v1.tables", "b-v2.tables"]
    assert cache.clear() == 2
    assert cache.entries() == []
    assert (cache_dir / "notes.txt").read_text() == "keep me"


def test_solver_table_description_follows_the_cache_dir(cache_dir):
    from rubikbot.solver import tables

    info = tables.describe()
    assert info["cached"] is False and info["bytes"] == 0
    assert Path(info["path"]) == cache_dir / f"twophase-{tables.version()}.tables"
    assert not tables.is_cached()
    assert json.loads(json.dumps(info)) == info


def test_profile_keyed_tables_keep_recent_versions(cache_dir):
    """An edited copy of a profile with the same name must not evict the original's table: with
    versions=N the N most recently used versions stay, a load marks its entry as used, and older
    ones go."""
    arrays = sample_arrays()
    calls = []

    def build(tag):
        def run():
            calls.append(tag)
            return arrays
        return run

    for i, v in enumerate(("v1", "v2", "v3")):
        cache.load_or_build("prof", v, build(v), versions=3)
        os.utime(cache.entry_path("prof", v), (1_000_000 + i, 1_000_000 + i))
    assert calls == ["v1", "v2", "v3"]
    cache.load_or_build("prof", "v1", build("v1 again"), versions=3)      # a hit: no rebuild, now recent
    assert calls == ["v1", "v2", "v3"]
    cache.load_or_build("prof", "v4", build("v4"), versions=3)            # evicts the least recent: v2
    assert {p.name.split("-")[1].split(".")[0] for p in cache_dir.glob("prof-*.tables")} == {"v1", "v3", "v4"}
    cache.load_or_build("prof", "v5", build("v5"))                        # default: only the newest stays
    assert [p.name for p in cache_dir.glob("prof-*.tables")] == ["prof-v5.tables"]


# ---------------------------------------------------------------------------------------------------
# The checksum depends on where each byte is


def _data_start(path: Path) -> int:
    raw = path.read_bytes()
    header_len = int.from_bytes(raw[len(cache.MAGIC):len(cache.MAGIC) + 8], "little")
    return len(cache.MAGIC) + 8 + header_len


@pytest.mark.parametrize("width", [8, 64, 4096])
def test_swapped_words_and_blocks_are_detected(cache_dir, width):
    """Exchanging two different words or blocks keeps every byte value and their sum: a real hash
    still tells the file apart."""
    arrays = {"data": np.arange(3 * 4096, dtype=np.uint16), "tail": np.arange(100, dtype=np.uint8)}
    path = cache.save("demo", "v1", arrays)
    start = _data_start(path)
    data = bytearray(path.read_bytes())
    a, b = start, start + 2 * width
    assert data[a:a + width] != data[b:b + width]
    data[a:a + width], data[b:b + width] = data[b:b + width], data[a:a + width]
    path.write_bytes(bytes(data))
    with pytest.warns(CacheWarning, match="checksum"):
        assert cache.load("demo", "v1") is None


def test_arrays_swapped_between_names_are_detected(cache_dir):
    arrays = {"a": np.arange(16, dtype=np.uint8), "b": np.arange(16, 32, dtype=np.uint8)}
    path = cache.save("demo", "v1", arrays)
    start = _data_start(path)
    data = bytearray(path.read_bytes())
    data[start:start + 16], data[start + 16:start + 32] = data[start + 16:start + 32], data[start:start + 16]
    path.write_bytes(bytes(data))
    with pytest.warns(CacheWarning, match="checksum"):
        assert cache.load("demo", "v1") is None


def test_large_entries_are_hashed_whole(cache_dir):
    """An entry larger than a hashing chunk (hashed in parallel pieces): a change at the end of
    any piece, or two pieces exchanged, is detected."""
    chunk = cache.HASH_CHUNK
    arrays = {"big": np.arange(3 * chunk // 8, dtype=np.int64)}
    path = cache.save("demo", "v1", arrays)
    assert_same(cache.load("demo", "v1"), arrays)
    start = _data_start(path)
    original = path.read_bytes()
    data = bytearray(original)
    data[start:start + chunk], data[start + chunk:start + 2 * chunk] = (
        data[start + chunk:start + 2 * chunk], data[start:start + chunk])
    path.write_bytes(bytes(data))
    with pytest.warns(CacheWarning, match="checksum"):
        assert cache.load("demo", "v1") is None
    data = bytearray(original)
    data[start + 2 * chunk - 1] ^= 1
    path.write_bytes(bytes(data))
    with pytest.warns(CacheWarning, match="checksum"):
        assert cache.load("demo", "v1") is None


# ---------------------------------------------------------------------------------------------------
# One build at a time


_LOCKED_BUILD = r"""
import os, sys, time
import numpy as np
from rubikbot import cache

def build():
    with open(os.path.join(sys.argv[1], "builds"), "a") as fh:
        fh.write("x")
    release = os.path.join(sys.argv[1], "release")
    deadline = time.monotonic() + 60
    while not os.path.exists(release) and time.monotonic() < deadline:
        time.sleep(0.02)
    return {"big": np.arange(1 << 16, dtype=np.int64)}

arrays = cache.load_or_build("locked", "v1", build)
assert arrays["big"][-1] == (1 << 16) - 1
print("ok")
"""


def test_two_processes_build_an_entry_once(cache_dir, tmp_path):
    """Two first runs at once: the second waits for the first (saying so once) and then loads."""
    env = dict(os.environ, RUBIKBOT_CACHE_DIR=str(cache_dir))
    command = [sys.executable, "-c", _LOCKED_BUILD, str(tmp_path)]
    first = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    second = None
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "builds").exists():  # the first one is building (until released)
            assert time.monotonic() < deadline and first.poll() is None, first.communicate()
            time.sleep(0.02)
        second = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        said = second.stderr.readline()   # the second one says it waits, then waits
        (tmp_path / "release").touch()
        out, err = first.communicate(timeout=120)
        out2, err2 = second.communicate(timeout=120)
    finally:
        (tmp_path / "release").touch()
        for proc in (first, second):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    assert (first.returncode, out.strip()) == (0, "ok"), err
    assert (second.returncode, out2.strip()) == (0, "ok"), err2
    assert (tmp_path / "builds").read_text() == "x"           # built once
    assert "waiting" in said and "locked" in said and err2 == "", (said, err2)   # said once
    assert err == ""


def test_build_and_wait_are_announced(cache_dir):
    said = []
    cache.load_or_build("told", "v1", lambda: {"a": np.arange(3)}, notify=said.append,
                        what="the demo tables")
    assert len(said) == 1 and "building the demo tables" in said[0]
    assert str(cache.entry_path("told", "v1")) in said[0]
    cache.load_or_build("told", "v1", lambda: {"a": np.arange(3)}, notify=said.append)
    assert len(said) == 1  # a load says nothing


# ---------------------------------------------------------------------------------------------------
# The table builder's processes end with it


def _stat(pid: int) -> list[str]:
    """The fields of /proc/PID/stat after the command name (state, parent, ...), [] if gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return []


def _children(pid: int) -> list[int]:
    return [int(p.name) for p in Path("/proc").iterdir()
            if p.name.isdigit() and _stat(int(p.name))[1:2] == [str(pid)]]


def _running(pid: int) -> bool:
    return _stat(pid)[:1] not in ([], ["Z"])   # a zombie has ended


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="the build forks its two searches only on 2+ cores")
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_table_build_leaves_no_process_behind(tmp_path, signum):
    """`tables build` killed while its two breadth-first searches run: both end with it, within
    seconds (they used to run on for ~45 s under PID 1, a gigabyte each)."""
    env = dict(os.environ, RUBIKBOT_CACHE_DIR=str(tmp_path / "cache"))
    proc = subprocess.Popen([sys.executable, "-m", "rubikbot.cli", "tables", "build"], env=env,
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 240
        while len(workers) < 2:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the build never started its two searches"
            time.sleep(0.05)
            workers = _children(proc.pid)
        time.sleep(1.0)  # both searches under way
        os.kill(proc.pid, signum)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while any(_running(w) for w in workers):
            assert time.monotonic() < deadline, "a builder process outlived the build"
            time.sleep(0.05)
    finally:
        for w in workers:
            if _running(w):
                os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not list((tmp_path / "cache").glob("*.tables"))  # nothing half-written was left as an entry


def test_prepare_runs_while_the_entry_is_checked(cache_dir):
    """`prepare` turns the arrays into what the caller uses while the hash runs; a damaged entry
    throws its result away, and an error in `prepare` itself is the caller's, not a corrupt entry."""
    arrays = sample_arrays()
    path = cache.save("demo", "v1", arrays)
    assert cache.load("demo", "v1", prepare=lambda a: sorted(a)) == sorted(arrays)
    assert cache.load_or_build("demo", "v1", Builder(arrays), prepare=len) == len(arrays)
    with pytest.raises(ZeroDivisionError):
        cache.load("demo", "v1", prepare=lambda a: 1 / 0)
    assert path.exists()
    data = bytearray(path.read_bytes())
    data[-10] ^= 1
    path.write_bytes(bytes(data))
    builder = Builder(arrays)
    with pytest.warns(CacheWarning, match="checksum"):
        assert cache.load_or_build("demo", "v1", builder, prepare=len) == len(arrays)
    assert builder.calls == 1
