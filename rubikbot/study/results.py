"""The results file of a study: one row per trial, CSV or Parquet by suffix, written as trials finish.

CSV rows are appended (flushed and synced) batch by batch, so a crash or Ctrl-C loses only the
trials in flight; a half-written last line is dropped when the file is read. Parquet cannot be
appended to, so until the study is complete its rows go to a CSV journal beside it
(`RESULTS.parquet.partial.csv`); reading a Parquet result reads both. When every trial of the study
is in, the file is rewritten once, atomically, in the study's order: a run that was interrupted and
resumed ends with the same file as one that never stopped (the wall-clock column `planning_wall_s`
aside). Parquet needs pyarrow (`pip install 'rubikbot[parquet]'`).
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

from rubikbot.extras import require
from rubikbot.motion.plan import KINDS

SUFFIXES = (".csv", ".parquet")


class Column(NamedTuple):
    name: str
    type: type
    """str, int, float or bool; an empty CSV field (None) means 'not measured'."""
    doc: str


COLUMNS: tuple[Column, ...] = (
    Column("cell", str, "digest of the cell's parameters (with the study seed and profile contents)"),
    Column("planner", str, "planner name"),
    Column("robot", str, "robot profile as named in the study (pr2 or a file)"),
    Column("error_scale", float, "multiplier of every motion error sigma"),
    Column("pretouch", bool, "pre-touch scans planned"),
    Column("cubes", str, "cube set label"),
    Column("backend", str, "backend name"),
    Column("cube", int, "index of the cube in its set"),
    Column("trial", int, "index of the trial on that cube"),
    Column("seed", int, "the trial's seed"),
    Column("facelets", str, "the start cube"),
    Column("success", bool, "every action executed and the cube ended solved"),
    Column("failure_cause", str, "empty on success"),
    Column("turns_planned", int, "face turns in the plan"),
    Column("turns_completed", int, "face turns executed before the failure (all of them on success)"),
    Column("time_s", float, "simulated robot time of the trial"),
    *(Column(f"time_{kind}_s", float, f"robot time in {kind} actions") for kind in KINDS),
    Column("sensing_s", float, "pre-touch sensing time"),
    Column("motions", int, "motions executed"),
    Column("primitive_moves", int, "primitive arm moves executed"),
    Column("estimated_time_s", float, "the plan's dry-run time estimate"),
    Column("planning_wall_s", float, "wall-clock seconds the planner took for this cube (not reproducible)"),
)
NAMES = tuple(c.name for c in COLUMNS)
TYPES = {c.name: c.type for c in COLUMNS}
KEY = ("cell", "cube", "trial")


class ResultsError(ValueError):
    """A results file that cannot be read or written as one; the message names the file."""


def check_path(path: str | os.PathLike) -> str:
    """The format of a results path (csv or parquet); ResultsError for another suffix, or a path
    that cannot be written; MissingExtra for Parquet without pyarrow."""
    from rubikbot.files import output_problem

    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise ResultsError(f"{path}: results must end in .csv or .parquet, got {suffix or 'no suffix'!r}")
    problem = output_problem(path)
    if problem:
        raise ResultsError(problem)
    if suffix == ".parquet":
        _pyarrow()
    return suffix[1:]


def _pyarrow():
    """pyarrow with its parquet module loaded."""
    require("pyarrow.parquet", "parquet", "Parquet results (or write .csv)", "pyarrow")
    import pyarrow

    return pyarrow


def row_key(row: Mapping[str, Any]) -> tuple[str, int, int]:
    return (row["cell"], int(row["cube"]), int(row["trial"]))


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _value(name: str, text: str) -> Any:
    kind = TYPES[name]
    if kind is str:
        return text
    if text == "":
        return None
    if kind is bool:
        if text not in ("true", "false"):
            raise ValueError(f"{name}: expected true or false, got {text!r}")
        return text == "true"
    return kind(text)


def csv_lines(rows: Iterable[Mapping[str, Any]], header: bool = False) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    if header:
        writer.writerow(NAMES)
    for row in rows:
        writer.writerow([_text(row.get(n)) for n in NAMES])
    return out.getvalue()


def _read_csv(path: Path, what: str) -> tuple[list[dict[str, Any]], int]:
    """(rows, bytes of complete lines) of a CSV results file; a last line without its newline (a
    write cut short) is not a row."""
    from rubikbot.files import UnreadableFile, read_text

    try:
        text = read_text(path)
    except UnreadableFile as exc:
        raise ResultsError(f"{what}: {exc}") from None
    complete = text[:text.rfind("\n") + 1]
    lines = complete.splitlines()
    if not lines:
        return [], 0
    reader = csv.reader(lines)
    header = next(reader)
    if tuple(header) != NAMES:
        raise ResultsError(f"{what}: not the results of this rubikbot's studies (its columns differ); "
                           "write to a new file")
    rows = []
    for number, fields in enumerate(reader, 2):
        if len(fields) != len(NAMES):
            raise ResultsError(f"{what}:{number}: {len(fields)} fields, expected {len(NAMES)}")
        try:
            rows.append({n: _value(n, f) for n, f in zip(NAMES, fields)})
        except ValueError as exc:
            raise ResultsError(f"{what}:{number}: {exc}") from None
    return rows, len(complete.encode("utf-8"))


class ResultsFile:
    """The rows of one results file (CSV or Parquet with its journal)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.format = self.path.suffix.lower().lstrip(".")
        if self.format not in ("csv", "parquet"):
            raise ResultsError(f"{path}: results must end in .csv or .parquet")
        self.journal = self.path if self.format == "csv" else \
            self.path.with_name(self.path.name + ".partial.csv")
        self._out: Any = None

    def exists(self) -> bool:
        return self.path.exists() or self.journal.exists()

    def read(self) -> list[dict[str, Any]]:
        """Every complete row (the file's and, for Parquet, its journal's)."""
        rows: list[dict[str, Any]] = []
        if self.format == "parquet" and self.path.exists():
            rows.extend(self._read_parquet())
        if self.journal.exists():
            rows.extend(_read_csv(self.journal, str(self.journal))[0])
        return rows

    def _read_parquet(self) -> list[dict[str, Any]]:
        pa = _pyarrow()
        try:
            table = pa.parquet.read_table(self.path)
        except (OSError, pa.ArrowException) as exc:
            raise ResultsError(f"{self.path}: not a readable Parquet file ({exc})") from None
        if tuple(table.column_names) != NAMES:
            raise ResultsError(f"{self.path}: not the results of this rubikbot's studies (its columns "
                               "differ); write to a new file")
        return table.to_pylist()

    def open_append(self) -> None:
        """Get ready to append rows to the journal (the CSV itself), cutting a half-written last line."""
        size = 0
        if self.journal.exists():
            size = _read_csv(self.journal, str(self.journal))[1]
        out = open(self.journal, "r+" if self.journal.exists() else "w", encoding="utf-8", newline="")
        out.truncate(size)
        out.seek(size)
        if size == 0:
            out.write(csv_lines((), header=True))
        self._out = out

    def append(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Append rows and make them durable (flushed and synced) before returning."""
        self._out.write(csv_lines(rows))
        self._out.flush()
        os.fsync(self._out.fileno())

    def close(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None

    def finish(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Replace the file with exactly `rows` (in this order), atomically; drop the journal."""
        from rubikbot.files import atomic_path, write_atomic

        self.close()
        if self.format == "csv":
            write_atomic(self.path, csv_lines(rows, header=True))
            return
        pa = _pyarrow()
        kinds = {str: pa.string(), int: pa.int64(), float: pa.float64(), bool: pa.bool_()}
        schema = pa.schema([(c.name, kinds[c.type]) for c in COLUMNS])
        table = pa.Table.from_pylist([{n: r.get(n) for n in NAMES} for r in rows], schema=schema)
        with atomic_path(self.path) as tmp:
            pa.parquet.write_table(table, tmp)
        if self.journal.exists():
            self.journal.unlink()
