"""Where sweep runs are computed (this process, a spawn pool, a Dask cluster) and how the one
writer takes their results: in plan order, streamed, committed in batches.

Workers compute; the parent only writes. Results come back in the order of the plan (a
reorder buffer holds the few that finish early), at most 4 per worker in flight, so the
parent holds a bounded number of results whatever the size of the sweep. The parent writes
them in batches (`Batches`): one transaction for the runs of about a second, not one per
run, so its commits cost little per run and it stays ahead of the workers.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import AbstractContextManager
from typing import Any

from colearn_cli.errors import UsageError
from colearn_cli.store import Store

LOCAL = "local"
DASK = "dask"
EXECUTORS = (LOCAL, DASK)

Progress = Callable[[int], None]


def check_executor(executor: str, scheduler: str | None, workers: int) -> None:
    """The executor options, each refused in one line."""
    if executor not in EXECUTORS:
        raise UsageError(f"--executor {executor!r} is not allowed; allowed: {', '.join(EXECUTORS)}")
    if executor == DASK and not scheduler:
        raise UsageError("--executor dask needs --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
    if executor == LOCAL and scheduler:
        raise UsageError("--scheduler is only for --executor dask")
    if workers < 1:
        raise UsageError(f"--workers {workers} is not allowed; allowed: 1 or more")


def execute(
    todo: Sequence[Any],
    fn: Callable[[Any], Any],
    *,
    workers: int = 1,
    executor: str = LOCAL,
    scheduler: str | None = None,
) -> Iterator[Any]:
    """`fn` over the specs on the sweep executor (in this process, a process pool or Dask),
    results in the order of `todo` (each spec and result has a `position`). `fn` must be a
    module-level function so that workers can import it."""
    if executor == DASK:
        return _dask_results(todo, scheduler or "", workers, fn)
    if workers == 1 or len(todo) <= 1:
        return (fn(r) for r in todo)
    return _process_results(todo, workers, fn)


def _process_results(todo: Sequence[Any], workers: int, fn: Callable[[Any], Any]) -> Iterator[Any]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    window = _Ordered(todo)
    limit = 4 * workers
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        queue = iter(todo)
        running = set()
        for spec in itertools.islice(queue, limit):
            running.add(pool.submit(fn, spec))
        while running:
            finished, running = wait(running, return_when=FIRST_COMPLETED)
            ready = [r for fut in finished for r in window.push(fut.result())]
            # refill before handing the results on, so the workers compute while we write
            for spec in itertools.islice(queue, max(0, limit - len(running) - window.held())):
                running.add(pool.submit(fn, spec))
            yield from ready
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask_results(
    todo: Sequence[Any], scheduler: str, workers: int, fn: Callable[[Any], Any]
) -> Iterator[Any]:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # an optional dependency
        raise UsageError(
            f"--executor dask needs dask.distributed ({exc}); pip install 'dask[distributed]'"
        ) from None
    try:
        client = Client(scheduler, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UsageError(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc})"
        ) from None
    window = _Ordered(todo)
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        limit = 4 * max(workers, n_workers)
        queue = iter(todo)
        futures = [client.submit(fn, spec, pure=False) for spec in itertools.islice(queue, limit)]
        pending = as_completed(futures, loop=client.loop)
        for fut in pending:
            res = fut.result()
            fut.release()
            ready = list(window.push(res))
            for spec in itertools.islice(queue, max(0, limit - pending.count() - window.held())):
                pending.add(client.submit(fn, spec, pure=False))
            yield from ready
    finally:
        client.close()


class _Ordered:
    """A reorder buffer: results in, results out in the order of `todo`."""

    def __init__(self, todo: Sequence[Any]) -> None:
        self.order = [r.position for r in todo]
        self.next = 0
        self.buffer: dict[int, Any] = {}

    def push(self, res: Any) -> Iterator[Any]:
        self.buffer[res.position] = res
        while self.next < len(self.order) and self.order[self.next] in self.buffer:
            yield self.buffer.pop(self.order[self.next])
            self.next += 1

    def held(self) -> int:
        return len(self.buffer)


#: a batch is committed when it holds this many runs, or is this old (seconds)
BATCH_RUNS = 200
BATCH_SECONDS = 1.0


def write_batched(
    store: Store,
    results: Iterable[Any],
    write: Callable[[Store, Any], None],
    on_run: Progress | None = None,
    *,
    max_runs: int = BATCH_RUNS,
    max_seconds: float = BATCH_SECONDS,
) -> Iterator[Any]:
    """Write each result with `write(store, result)` as it arrives, several to a transaction;
    yields each result once it is committed (and calls `on_run(1)` for it).

    A batch is committed when it holds `max_runs` runs, when it is `max_seconds` old, when
    results arrive slower than that (each run then commits at once), and at the end. Each
    run's own transaction nests inside as a savepoint, so a run is written whole or not at
    all; a crash loses at most the batch in progress, whose runs a resume recomputes.
    """
    batch: list[Any] = []
    txn: AbstractContextManager[Store] | None = None
    started = last = time.monotonic()
    try:
        for res in results:
            now = time.monotonic()
            slow = now - last >= max_seconds
            last = now
            if txn is None:
                txn = store.atomic()
                txn.__enter__()
                started = now
            write(store, res)
            batch.append(res)
            if slow or len(batch) >= max_runs or time.monotonic() - started >= max_seconds:
                done = txn
                txn = None
                done.__exit__(None, None, None)  # COMMIT
                yield from _committed(batch, on_run)
                batch = []
        if txn is not None:
            done = txn
            txn = None
            done.__exit__(None, None, None)
            yield from _committed(batch, on_run)
    except BaseException as exc:
        if txn is not None:
            txn.__exit__(type(exc), exc, exc.__traceback__)
        raise


def _committed(batch: list[Any], on_run: Progress | None) -> Iterator[Any]:
    for res in batch:
        if on_run:
            on_run(1)
        yield res
