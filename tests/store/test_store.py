"""The store: an episode is written whole or not at all; resume state survives a reopen."""

from __future__ import annotations

import sqlite3

import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store, StoreError
from colearn_cli.study import PER_EPISODE
from colearn_cli.wiring import simulated_participant

QUICK = load_protocol("quick")


def count(store: Store, table: str) -> int:
    return store.conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]


class Boom(RuntimeError):
    pass


def test_an_exception_mid_episode_leaves_no_partial_rows(tmp_path):
    db = tmp_path / "s.db"
    with Store(db) as store:
        study = simulated_participant(
            store, QUICK, "sim-a", "puller", seed=1, index=0, commit=PER_EPISODE
        )
        original = store.write_episodes
        calls = {"n": 0}

        def failing(rows):
            calls["n"] += 1
            original(rows)  # episode and steps are inserted ...
            if calls["n"] == 3:
                raise Boom("disk unplugged")  # ... then the transaction fails before the checkpoint

        store.write_episodes = failing
        with pytest.raises(Boom):
            study.run()
    with Store(db) as store:
        assert store.last_episode("sim-a") == 2
        assert count(store, "episodes") == 2
        assert {r[0] for r in store.conn.execute("SELECT DISTINCT episode FROM steps")} == {1, 2}
        assert count(store, "qtables") == 2
        assert store.checkpoint("sim-a")["episode"] == 2
        assert store.conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_database_file_is_in_wal_mode_with_full_sync(tmp_path):
    with Store(tmp_path / "w.db") as store:
        assert store.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert store.conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL


def test_withdraw_deletes_every_row_but_keeps_an_audit_entry(tmp_path):
    with Store(tmp_path / "x.db") as store:
        simulated_participant(store, QUICK, "sim-w", "taker", seed=2, index=0).run()
        assert count(store, "steps") > 0
        store.withdraw("sim-w")
        for table in (
            "participants",
            "sessions",
            "sets",
            "episodes",
            "steps",
            "qtables",
            "checkpoints",
        ):
            assert count(store, table) == 0, table
        actions = [r[0] for r in store.conn.execute("SELECT action FROM audit_log")]
        assert actions == ["participant_withdrawn"]


def test_not_a_database_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.db"
    bad.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match="not a colearn database"):
        Store(bad)


def test_missing_folder_is_one_clear_error(tmp_path):
    with pytest.raises(StoreError, match="does not exist"):
        Store(tmp_path / "nope" / "x.db")


def test_migrations_are_recorded_and_idempotent(tmp_path):
    db = tmp_path / "m.db"
    Store(db).close()
    Store(db).close()
    conn = sqlite3.connect(db)
    names = [r[0] for r in conn.execute("SELECT name FROM _sqlite_migrations ORDER BY id")]
    assert names[0] == "0001_core" and len(names) == len(set(names))


def test_liability_override_keeps_both_labels(tmp_path):
    with Store(tmp_path / "o.db") as store:
        simulated_participant(store, QUICK, "sim-o", "overloaded", seed=3, index=0).run()
        failure = next(e for e in store.episodes("sim-o") if e["outcome"] == "failure")
        flipped = "human" if failure["liability"] == "robot" else "robot"
        store.override_liability(
            "sim-o", failure["episode"], flipped, "video shows the hand slipped"
        )
        row = next(
            e for e in store.episodes_with_overrides("sim-o") if e["episode"] == failure["episode"]
        )
        assert row["liability"] == failure["liability"] and row["liability_override"] == flipped
        success = next(e for e in store.episodes("sim-o") if e["outcome"] == "success")
        with pytest.raises(StoreError, match="only failures have a liability"):
            store.override_liability("sim-o", success["episode"], "robot")


def test_a_crash_inside_an_episode_stores_nothing_of_it(tmp_path):
    """The world fails in the middle of episode 4 (not a WorldError: a bug, a lost process);
    episodes 1-3 are stored whole, nothing of episode 4 is."""
    db = tmp_path / "c.db"
    with Store(db) as store:
        study = simulated_participant(
            store, QUICK, "sim-c", "taker", seed=5, index=0, commit=PER_EPISODE
        )
        world = study.world
        real_start = world.start

        def start(action):
            if study.episode_no == 4 and action != "go_to_human":
                raise Boom("the simulator died")
            return real_start(action)

        world.start = start
        with pytest.raises(Boom):
            study.run()
    with Store(db) as store:
        assert [e["episode"] for e in store.episodes("sim-c")] == [1, 2, 3]
        assert store.conn.execute("SELECT MAX(episode) FROM steps").fetchone()[0] == 3
        assert store.checkpoint("sim-c")["episode"] == 3
