"""`colearn simulate --world pybullet`: the same study loop, the same store, in physics."""

from __future__ import annotations

import sqlite3

import pytest
from typer.testing import CliRunner

pytest.importorskip("pybullet")
from colearn_cli.cli.main import app  # noqa: E402

pytestmark = pytest.mark.physics
runner = CliRunner()


def simulate(db, seed: int = 2):
    res = runner.invoke(
        app,
        [
            "simulate",
            "--db",
            str(db),
            "--quiet",
            "--world",
            "pybullet",
            "--protocol",
            "quick",
            "--participants",
            "1",
            "--profile",
            "taker",
            "--set",
            "sets=1",
            "--set",
            "set_seconds=30",
            "--set",
            "reset_seconds=2",  # several episodes in a 30 s set (the default reset is 18 s)
            "--seed",
            str(seed),
        ],
    )
    assert res.exit_code == 0, res.output


def rows(db, sql):
    return sqlite3.connect(db).execute(sql).fetchall()


def test_a_simulated_participant_in_physics_lands_in_the_store(tmp_path):
    db = tmp_path / "pb.db"
    simulate(db)
    episodes = rows(db, "SELECT outcome FROM episodes")
    assert len(episodes) >= 2
    assert {o for (o,) in episodes} <= {"success", "failure"}
    assert rows(db, "SELECT COUNT(*) FROM steps")[0][0] >= 3 * len(episodes)


def test_the_same_seed_stores_the_same_physics_episodes(tmp_path):
    a, b = tmp_path / "a.db", tmp_path / "b.db"
    simulate(a)
    simulate(b)
    q = "SELECT * FROM steps ORDER BY 1, 2"
    assert rows(a, q) == rows(b, q)
