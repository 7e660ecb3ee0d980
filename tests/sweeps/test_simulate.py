"""`simulate()` writes each participant in one transaction: a crash leaves the participants
before it whole and nothing of the one in progress; running again re-creates it exactly."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.sweeps.simulate import simulate

QUICK = load_protocol("quick")
TABLES = ("participants", "sets", "episodes", "steps", "qtables", "checkpoints")
VOLATILE = {"created_wall", "updated_wall", "session_id"}


def dump(path: Path) -> dict[str, list[tuple]]:
    conn = sqlite3.connect(path)
    out = {}
    for t in TABLES:
        cols = [r[1] for r in conn.execute(f"PRAGMA table_info({t})") if r[1] not in VOLATILE]
        out[t] = conn.execute(f"SELECT {', '.join(cols)} FROM {t} ORDER BY 1, 2").fetchall()
    conn.close()
    return out


class Crash(Exception):
    pass


def test_a_crash_keeps_finished_participants_whole_and_nothing_of_the_one_in_progress(tmp_path):
    straight = tmp_path / "straight.db"
    with Store(straight) as store:
        simulate(store, QUICK, ["taker", "puller"], seed=3)
    want = dump(straight)
    first = sum(1 for e in want["episodes"] if e[0] == "sim-3-001-taker")

    crashed = tmp_path / "crashed.db"
    seen = []

    def crash_in_the_second(n: int) -> None:
        seen.append(n)
        if len(seen) == first + 5:  # the second participant's fifth episode, mid-set
            raise Crash

    with Store(crashed) as store, pytest.raises(Crash):
        simulate(store, QUICK, ["taker", "puller"], seed=3, on_episode=crash_in_the_second)
    got = dump(crashed)
    assert {r[0] for r in got["participants"]} == {"sim-3-001-taker"}
    for t in TABLES:  # the first participant whole, not a row of the second
        assert got[t] == [r for r in want[t] if r[0] == "sim-3-001-taker"], t
    with Store(crashed) as store:  # nothing is left open: the file takes the next writer
        simulate(store, QUICK, ["taker", "puller"], seed=3)
    assert dump(crashed) == want
