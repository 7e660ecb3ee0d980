"""A whole simulated study through the CLI: deterministic, exported, resumable."""

from __future__ import annotations

import csv
import sqlite3

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.spaces import ACTIONS, PHASE_ACTIONS, PHASE_STATES, PHASES
from colearn_cli.store import Store
from colearn_cli.study import PER_SET
from colearn_cli.wiring import simulated_participant

runner = CliRunner()
STUDY_TABLES = ("participants", "sets", "episodes", "steps", "qtables", "checkpoints")
VOLATILE = {"created_wall", "session_id"}  # real time and row ids of sessions


def dump(db) -> dict:
    conn = sqlite3.connect(db)
    out = {}
    for t in STUDY_TABLES:
        cols = [
            r[1]
            for r in conn.execute(f"PRAGMA table_info({t})")
            if r[1] not in VOLATILE | {"updated_wall"}
        ]
        out[t] = conn.execute(f"SELECT {', '.join(cols)} FROM {t} ORDER BY 1, 2").fetchall()
    return out


def simulate(db, *args):
    res = runner.invoke(app, ["simulate", "--db", str(db), "--quiet", *args])
    assert res.exit_code == 0, res.output
    return res


def test_same_seed_gives_the_same_database_content(tmp_path):
    a, b = tmp_path / "a.db", tmp_path / "b.db"
    simulate(a, "--protocol", "quick", "--seed", "4")
    simulate(b, "--protocol", "quick", "--seed", "4")
    da, db_ = dump(a), dump(b)
    assert da == db_
    assert len(da["participants"]) == 6 and len(da["episodes"]) > 6 * 4
    simulate(b, "--protocol", "quick", "--seed", "4")  # re-running replaces with identical data
    assert dump(b) == da
    c = tmp_path / "c.db"
    simulate(c, "--protocol", "quick", "--seed", "5")
    assert dump(c)["steps"] != da["steps"]


def test_default_simulation_is_six_participants_one_per_profile_with_a_table(tmp_path):
    res = runner.invoke(app, ["simulate", "--db", str(tmp_path / "d.db"), "--protocol", "quick"])
    assert res.exit_code == 0, res.output
    for profile in ("trainer", "puller", "taker", "overloaded", "switcher", "explorer"):
        assert "sim-1-" in res.output and profile in res.output
    assert "P_palm_up" in res.output


def test_list_profiles_describes_each_in_a_line():
    res = runner.invoke(app, ["simulate", "--list-profiles"])
    lines = [l for l in res.output.splitlines() if l.strip()]
    assert len(lines) == 6 and lines[0].startswith("trainer")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--profile", "pusher"], "unknown human 'pusher'"),
        (["--participants", "0"], "--participants 0 is not allowed"),
        (["--protocol", "nope"], "no such protocol file"),
        (["--world", "mars"], "unknown world 'mars'"),
        (["--set", "alpha=3"], "alpha = 3.0 is out of range"),
        (["--set", "alpha"], "is not KEY=VALUE"),
    ],
)
def test_bad_options_give_one_line_and_exit_2_with_nothing_written(tmp_path, args, needle):
    db = tmp_path / "bad.db"
    res = runner.invoke(app, ["simulate", "--db", str(db), "--quiet", *args])
    assert res.exit_code == 2, res.output
    assert needle in res.output
    if db.exists():
        assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM participants").fetchone()[0] == 0


def test_export_names_and_numbers_follow_the_method(tmp_path):
    db, out = tmp_path / "e.db", tmp_path / "out"
    simulate(db, "--protocol", "quick", "--profile", "puller,taker", "--participants", "2")
    res = runner.invoke(app, ["export", "--db", str(db), "--out", str(out)])
    assert res.exit_code == 0, res.output
    episodes = list(csv.DictReader((out / "episodes.csv").open()))
    steps = list(csv.DictReader((out / "steps.csv").open()))
    q = list(csv.DictReader((out / "qvalues.csv").open()))
    for pid in {e["participant"] for e in episodes}:
        numbers = [int(e["episode"]) for e in episodes if e["participant"] == pid]
        assert numbers == list(range(1, len(numbers) + 1))  # from 1, across sets
    assert {s["phase"] for s in steps} <= set(PHASES)
    assert {s["action"] for s in steps} <= set(ACTIONS)
    for s in steps:
        assert s["state"] in PHASE_STATES[s["phase"]] and s["action"] in PHASE_ACTIONS[s["phase"]]
    assert len(q) == 27 * len(episodes)
    for e in episodes:
        if e["outcome"] == "success":
            assert float(e["score"]) == pytest.approx(10 + float(e["seconds_left"]))
            assert e["strategy"] in ("S1", "S2", "S3")
        else:
            assert float(e["score"]) == -10 and e["liability"] in ("robot", "human")
    # the last step of every episode is terminal and carries the terminal reward
    last = {}
    for s in steps:
        last[(s["participant"], s["episode"])] = s
    assert all(s["done"] == "1" and s["next_state"] == "final" for s in last.values())


def test_export_of_a_missing_database_is_refused(tmp_path):
    res = runner.invoke(
        app, ["export", "--db", str(tmp_path / "none.db"), "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 2 and "no such database file" in res.output


def test_resume_after_a_lost_set_continues_bit_for_bit(tmp_path):
    """A simulated study commits once per set; resuming from the checkpoint of set 2 gives the
    same sets 3-4 as the uninterrupted run."""
    proto = load_protocol("quick")
    with Store(tmp_path / "full.db") as full:
        simulated_participant(
            full, proto, "sim-r", "switcher", seed=9, index=0, commit=PER_SET
        ).run()
        want = [
            (e["episode"], e["outcome"], e["score"], e["strategy"]) for e in full.episodes("sim-r")
        ]
    with Store(tmp_path / "part.db") as part:
        study = simulated_participant(
            part, proto, "sim-r", "switcher", seed=9, index=0, commit=PER_SET
        )
        study.run(last_set=2)
    with Store(tmp_path / "part.db") as part:
        from colearn_cli.core.agent import make_agent
        from colearn_cli.study import Study, WorldClock
        from colearn_cli.wiring import load_human, make_world, streams

        rngs = streams(12345, 7)  # deliberately other streams: the checkpoint must overwrite them
        world = make_world("events", proto, load_human("switcher"), rngs)
        study = Study(
            protocol=proto,
            participant_id="sim-r",
            world=world,
            agent=make_agent(proto, rngs.agent),
            store=part,
            clock=WorldClock(world),
            commit=PER_SET,
        )
        start, elapsed = study.restore()
        assert (start, elapsed) == (3, 0.0)
        study.run(start_set=start)
        got = [
            (e["episode"], e["outcome"], e["score"], e["strategy"]) for e in part.episodes("sim-r")
        ]
    assert got == want
