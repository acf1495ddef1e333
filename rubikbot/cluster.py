"""Trials on a dask.distributed cluster (`--cluster ADDRESS|local`): the `DaskExecutor`.

dask is an optional extra (`pip install 'rubikbot[cluster]'`); without it `MissingExtra` says
so in one line. `local` starts a cluster of worker processes on 127.0.0.1 (one per CPU, one thread
each, no dashboard) and stops it when the work ends; any other address (`tcp://host:8786`) connects
to a running scheduler (`dask scheduler`, then `dask worker tcp://host:8786` on each machine; every
worker needs the same rubikbot installed, and the profile and scramble files at the same paths).

Each batch of trials is one task. A worker that dies mid-run loses nothing: the scheduler runs its
tasks again elsewhere, and the caller keys results by trial, so none is counted twice. Ctrl-C (or
SIGTERM) cancels the outstanding tasks; a local cluster is shut down with all its processes.
Workers keep their robot models, solver tables and open backends between tasks (per process; see
`rubikbot.montecarlo.backend_for`), and `preload` loads them once when each worker starts.
"""

from __future__ import annotations

import itertools
import logging
import os
import uuid
from typing import Any, Callable, Iterator, Sequence

from rubikbot.extras import require
from rubikbot.montecarlo import Executor

class ClusterError(RuntimeError):
    """The cluster cannot be reached or has no workers; the message says which."""


def _distributed():
    return require("distributed", "cluster", "--cluster", "dask.distributed")


def check_address(address: str) -> str:
    """`local` or a scheduler address (`tcp://host:port`, `host:port`); ValueError otherwise."""
    text = address.strip()
    if text == "local":
        return text
    body = text.split("://", 1)[1] if "://" in text else text
    if "://" in text and not text.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise ValueError(f"--cluster: unknown protocol in {address!r} (tcp://host:port, or local)")
    host, _, port = body.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--cluster must be local or a scheduler address such as tcp://127.0.0.1:8786, "
                         f"got {address!r}")
    return text if "://" in text else f"tcp://{text}"


def cluster_option(address: str, workers: int) -> str:
    """The checked value of `--cluster ADDRESS|local` given `--workers K` (K processes of a local
    cluster; a remote cluster has its own workers). ValueError for a bad combination,
    MissingExtra without dask."""
    address = check_address(address)
    if address != "local" and workers > 1:
        raise ValueError(f"--workers sizes a local cluster only; the scheduler at {address} has its own "
                         "workers (drop --workers)")
    _distributed()
    return address


def _preload_plugin(load: Callable[[], Any]) -> Any:
    """A worker plugin that runs `load()` once in each worker, when it starts or joins later."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class Preload(WorkerPlugin):
        name = f"rubikbot-preload-{uuid.uuid4().hex[:8]}"

        def setup(self, worker: Any) -> None:
            load()

    return Preload()


class DaskExecutor(Executor):
    """Batches as dask tasks, results as they complete (see the module docstring)."""

    def __init__(self, address: str, workers: int | None = None, *, preload: Callable[[], Any] | None = None,
                 connect_timeout: float = 10.0) -> None:
        distributed = _distributed()
        address = check_address(address)
        self._cluster = None
        self._client = None
        self._futures: list[Any] = []
        logging.getLogger("distributed").setLevel(logging.ERROR)
        try:
            if address == "local":
                n = workers or os.cpu_count() or 1
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=None, silence_logs=logging.ERROR, memory_limit=0)
                self._client = distributed.Client(self._cluster, set_as_default=False)
            else:
                try:
                    self._client = distributed.Client(address, timeout=connect_timeout, set_as_default=False)
                except (OSError, TimeoutError) as exc:
                    raise ClusterError(f"cannot reach the dask scheduler at {address}: {exc}") from None
                try:
                    self._client.wait_for_workers(1, timeout=connect_timeout)
                except TimeoutError:
                    raise ClusterError(f"the dask scheduler at {address} has no workers "
                                       f"(start some: dask worker {address})") from None
            if preload is not None:
                self._client.register_plugin(_preload_plugin(preload))
        except BaseException:
            self.close()
            raise
        self.address = address
        self.workers = max(1, sum(self._client.nthreads().values()))

    def imap_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Any]:
        distributed = _distributed()
        prefix = f"rubikbot-batch-{uuid.uuid4().hex[:8]}"
        futures = [self._client.submit(fn, item, key=f"{prefix}-{i}", pure=False)
                   for i, item in zip(itertools.count(), items)]
        self._futures = futures
        try:
            for future in distributed.as_completed(futures, loop=self._client.loop):
                try:
                    yield future.result()
                except distributed.client.FutureCancelledError:  # pragma: no cover - we cancel only on exit
                    raise ClusterError("the cluster cancelled a task") from None
                except distributed.KilledWorker as exc:
                    raise ClusterError(f"a batch of trials killed every worker that ran it: {exc}") from None
                future.release()
        finally:
            self._cancel()

    def _cancel(self) -> None:
        pending = [f for f in self._futures if not f.done()]
        if pending and self._client is not None:
            try:
                self._client.cancel(pending, force=True)
            except Exception:  # pragma: no cover - the scheduler is gone already
                pass
        self._futures = []

    def close(self) -> None:
        self._cancel()
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
