"""The sweep writer commits whole runs in batches: what another reader sees, what a failure
keeps, and that slow runs commit one by one."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from colearn_cli.store import Store
from colearn_cli.sweeps.executor import write_batched


def note(store: Store, n: int) -> None:
    """A stand-in run: two rows, so a half-written one would show."""
    store.audit(None, "run", {"n": n})
    store.audit(None, "run-end", {"n": n})


def visible(path: Path) -> int:
    conn = sqlite3.connect(path)
    try:
        return conn.execute("SELECT COUNT(*) FROM audit_log WHERE action = 'run'").fetchone()[0]
    finally:
        conn.close()


def test_runs_are_committed_a_batch_at_a_time_and_handed_on_once_committed(tmp_path):
    path = tmp_path / "w.db"
    progress: list[int] = []
    with Store(path, durable=False) as store:
        seen = []
        for res in write_batched(
            store, range(7), note, progress.append, max_runs=3, max_seconds=1e9
        ):
            seen.append((res, visible(path)))
    assert seen == [(0, 3), (1, 3), (2, 3), (3, 6), (4, 6), (5, 6), (6, 7)]
    assert progress == [1] * 7


def test_a_failure_mid_batch_keeps_the_committed_batches_whole_and_nothing_else(tmp_path):
    path = tmp_path / "f.db"

    def fail_at_five(store: Store, n: int) -> None:
        store.audit(None, "run", {"n": n})
        if n == 5:
            raise RuntimeError("worker lost")
        store.audit(None, "run-end", {"n": n})

    with Store(path, durable=False) as store:
        with pytest.raises(RuntimeError, match="worker lost"):
            list(write_batched(store, range(9), fail_at_five, max_runs=3, max_seconds=1e9))
        assert not store.conn.in_transaction  # the file takes the next writer
        kinds = [r[0] for r in store.conn.execute("SELECT action FROM audit_log ORDER BY id")]
    assert kinds == ["run", "run-end"] * 3  # runs 0-2; 3 and 4 went with the failed batch


def test_runs_slower_than_the_batch_age_commit_one_by_one(tmp_path):
    path = tmp_path / "s.db"
    with Store(path, durable=False) as store:
        counts = [visible(path) for _ in write_batched(store, range(4), note, max_seconds=0.0)]
    assert counts == [1, 2, 3, 4]
