"""Studies: a grid of simulation cells run as one resumable job (`rubikbot study`).

- `spec`: the study file (YAML) parsed and checked into `Study` / `Cell` values (docs/study.md);
- `runner`: the trials in batches over `rubikbot.montecarlo` executors (in-process, processes, or
  dask via `rubikbot.cluster`), rows appended as they finish, reruns resumed;
- `results`: the results file, one row per trial, CSV or Parquet;
- `summary`: per-cell statistics (success rate with its Wilson interval, turns before failure, time
  percentiles) and the figure against the swept parameter.
"""

from rubikbot.study.results import COLUMNS, ResultsError, ResultsFile
from rubikbot.study.runner import existing_rows, run_study
from rubikbot.study.spec import Cell, Study, StudyError, load_study
from rubikbot.study.summary import CellSummary, summarize

__all__ = ["COLUMNS", "Cell", "CellSummary", "ResultsError", "ResultsFile", "Study", "StudyError",
           "existing_rows", "load_study", "run_study", "summarize"]
