# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""
Where the runs execute: Dask distributed, or this process.

- default: a ``LocalCluster`` of ``workers`` single-threaded worker processes on this machine;
- ``scheduler='tcp://HOST:8786'``: an existing cluster started with ``dask scheduler`` and
  ``dask worker`` (the workers run the same installed package);
- ``workers=0``: in this process, one run after another (the reference, and the plain loop
  the benchmark compares Dask against).

A worker that dies mid-run is survived: the scheduler gives its runs to another worker (up
to ``distributed.scheduler.allowed-failures`` deaths of the same run, then the run is recorded
as failed with the error).
"""

from __future__ import annotations

import collections
import contextlib
import os
from typing import Any, Callable, Iterator

#: Retries of a task whose function raised outside the run itself (the run's own errors
#: are caught and recorded as failed rows).
TASK_RETRIES = 2


class Executor:
    """
    Submit functions and collect their results as they finish.

    Parameters
    ----------
    client : distributed.Client or None
        None: run in this process.

    """

    def __init__(self, client: Any = None) -> None:
        self.client = client
        self._queue: collections.deque = collections.deque()
        self._completed = None
        self.pending = 0

    def submit(self, key: str, function: Callable, *args: Any) -> None:
        """Queue ``function(*args)`` under ``key``."""
        self.pending += 1
        if self.client is None:
            self._queue.append((key, function, args))
            return
        from distributed import as_completed
        future = self.client.submit(function, *args, key=key, pure=False,
                                    retries=TASK_RETRIES)
        if self._completed is None:
            self._completed = as_completed([future], with_results=False)
        else:
            self._completed.add(future)

    def results(self) -> Iterator[tuple[str, Any, BaseException | None]]:
        """
        Yield ``(key, result, error)`` as tasks finish, including tasks submitted meanwhile.

        ``error`` is the exception that ended a task (a worker lost too often, a task that
        could not be unpickled); ``result`` is None then.
        """
        while self.pending:
            if self.client is None:
                key, function, args = self._queue.popleft()
                self.pending -= 1
                try:
                    yield key, function(*args), None
                except Exception as error:  # same contract as a Dask task's error
                    yield key, None, error
                continue
            future = next(self._completed)
            self.pending -= 1
            try:
                result = future.result()
            except Exception as error:
                yield future.key, None, error
            else:
                yield future.key, result, None
            future.release()

    def cancel(self) -> None:
        """Drop what is still queued or running."""
        self._queue.clear()
        if self._completed is not None:
            futures = list(self._completed.futures)
            self._completed.clear()
            if futures and self.client is not None:
                self.client.cancel(futures)
        self.pending = 0


def dashboard_link(client: Any) -> str | None:
    """Return the address of the Dask dashboard, or None when the scheduler has none."""
    try:
        services = client.scheduler_info().get('services', {})
    except Exception:
        return None
    if 'dashboard' not in services:
        return None
    return client.dashboard_link


@contextlib.contextmanager
def open_executor(scheduler: str | None = None, workers: int | None = None,
                  dashboard: bool = True,
                  log: Callable[[str], None] = print) -> Iterator[Executor]:
    """
    Yield an :class:`Executor` on the chosen engine; close what was started on exit.

    Parameters
    ----------
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:8786``).
    workers : int, optional
        Worker processes of the LocalCluster (default: the machine's cores); 0 runs in
        this process.
    dashboard : bool
        Start the LocalCluster's dashboard (on a free port) and print its address.
    log : callable
        Receives the engine's description and the dashboard's address.

    """
    if scheduler is None and workers == 0:
        log('engine: this process (no Dask)')
        yield Executor(None)
        return
    from distributed import Client, LocalCluster
    cluster = None
    if scheduler is None:
        n_workers = workers if workers is not None else (os.cpu_count() or 1)
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=':0' if dashboard else None)
        client = Client(cluster)
        log(f'engine: Dask LocalCluster, {n_workers} worker process(es)')
    else:
        client = Client(scheduler)
        count = len(client.scheduler_info().get('workers', {}))
        log(f'engine: Dask scheduler {scheduler} ({count} worker(s) connected)')
    link = dashboard_link(client)
    if link:
        log(f'Dask dashboard: {link}')
    executor = Executor(client)
    try:
        yield executor
    finally:
        executor.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def run_with_progress(body: Callable[[Executor, Any], None], scheduler: str | None,
                      workers: int | None, total: int, done: int, label: str,
                      dashboard: bool = True, log: Callable[[str], None] = print,
                      terminal: bool | None = None, unit: str = 'runs') -> bool:
    """
    Run ``body(executor, progress)`` on the chosen engine; return True if interrupted.

    Ctrl-C (KeyboardInterrupt) ends the body; the engine and the progress display are
    closed either way, so the caller's own clean-up (tables, journals) runs after.
    """
    from ship_los_mpc.studies.progress import Progress
    progress = None
    try:
        with open_executor(scheduler, workers, dashboard=dashboard, log=log) as executor:
            progress = Progress(total, done, label=label, unit=unit, terminal=terminal)
            body(executor, progress)
    except KeyboardInterrupt:
        return True
    finally:
        if progress is not None:
            progress.close()
    return False
