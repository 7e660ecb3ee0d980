"""--resume after a crash: the interrupted episode is aborted, the rest is exactly as committed.

The crash is made in-process (an exception in the listener when episode 4 begins, after its
mark is written), so the test can compare the resumed run with one that never stopped.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from colearn_cli.errors import UsageError
from colearn_cli.live.runner import INTERRUPTED, RunOptions, open_run, run_headless
from colearn_cli.store import Store, StoreError
from tests.conftest import TINY

TINY40 = TINY.replace("set_seconds = 30.0", "set_seconds = 40.0")


class Crash(Exception):
    pass


@pytest.fixture
def enrol(enrolled):  # noqa: ANN001, ANN201
    """enrol(name) -> the database of P-RES7 on two 40 s sets, seed 5."""
    return lambda name: enrolled("P-RES7", name=name, protocol=TINY40, seed=5)


def _opts(db: Path, **kw) -> RunOptions:
    return RunOptions("P-RES7", db=db, human="taker", speed=None, autostart=True, **kw)


def _outcomes(db: Path) -> list[tuple]:
    with Store(db) as store:
        return [
            (e["set_index"], e["outcome"], e["score"], e["strategy"], e["n_steps"])
            for e in store.episodes("P-RES7")
        ]


def test_resume_after_a_crash_continues_exactly_as_committed(enrol) -> None:  # noqa: ANN001
    whole = enrol("whole")
    run = open_run(_opts(whole))
    run.run()
    run.close()
    reference = _outcomes(whole)

    crashed = enrol("crashed")
    run = open_run(_opts(crashed))

    def crash_at_episode_4(kind: str, payload: dict) -> None:
        if kind == "episode_begin" and payload["episode"] == 4:
            raise Crash()

    run.listener = crash_at_episode_4
    with pytest.raises(Crash):
        run.run()
    run.close()
    with Store(crashed) as store:
        cp = store.checkpoint("P-RES7")
        assert store.last_episode("P-RES7") == 3
        assert store.conn.execute("SELECT episode, stage FROM live_episodes").fetchall() == [
            (4, "button")
        ]

    run = open_run(_opts(crashed, resume=True))
    try:
        assert run.recovered == 4
        assert (run.start_set, run.start_elapsed) == (
            cp["set_index"],
            pytest.approx(cp["set_elapsed_s"]),
        )
        state = run.agent.state_dict()
        assert state["q"] == cp["agent"]["q"] and state["epsilon"] == cp["agent"]["epsilon"]
        assert state["rng"] == cp["agent"]["rng"]
        run.run()
    finally:
        run.close()
    resumed = _outcomes(crashed)
    assert resumed[3][1] == "aborted"
    with Store(crashed) as store:
        ep4 = store.episodes("P-RES7")[3]
        assert ep4["end_cause"] == INTERRUPTED and ep4["n_steps"] == 0
        assert store.participant("P-RES7")["status"] == "finished"
        assert store.conn.execute("SELECT COUNT(*) FROM live_episodes").fetchone()[0] == 0
    # the same episodes as the run that never stopped, one number later
    assert resumed[:3] + resumed[4:] == reference


def test_a_mark_of_an_episode_that_was_stored_is_dropped(enrol) -> None:  # noqa: ANN001
    db = enrol("late")
    run = open_run(_opts(db))

    def crash_after_3(kind: str, payload: dict) -> None:
        if kind == "committed" and payload["episode"] == 3:
            raise Crash()  # after the commit, before the mark is cleared

    run.listener = crash_after_3
    with pytest.raises(Crash):
        run.run()
    run.close()
    run = open_run(_opts(db, resume=True))
    try:
        assert run.recovered is None
        assert run.study.episode_no == 3
    finally:
        run.close()


def _crash_at_episode(db: Path, episode: int, **kw) -> None:
    run = open_run(RunOptions("P-RES7", db=db, autostart=True, **kw))

    def crash(kind: str, payload: dict) -> None:
        if kind == "episode_begin" and payload["episode"] == episode:
            raise Crash()

    run.listener = crash
    with pytest.raises(Crash):
        run.run()
    run.close()


def test_resume_with_no_flag_goes_on_with_the_same_human_speed_and_learned_state(enrol) -> None:  # noqa: ANN001
    whole = enrol("whole")
    run = open_run(_opts(whole))
    run.run()
    run.close()
    reference = _outcomes(whole)

    db = enrol("nothing-given")
    # the CLI says which settings were given: here --human taker --speed 0
    _crash_at_episode(db, 4, human="taker", speed=None, given=frozenset({"human", "speed"}))
    with Store(db) as store:
        saved_human = store.checkpoint("P-RES7")["world"]["human"]
    assert saved_human["profile"] == "taker" and saved_human["episodes"] == 3
    # `colearn run --resume` with nothing else: RunOptions' defaults (keyboard, speed 1) unused
    run = open_run(RunOptions("P-RES7", db=db, resume=True, autostart=True, given=frozenset()))
    try:
        assert (run.opts.human, run.opts.speed, run.opts.world) == ("taker", None, "events")
        assert run.human.state_dict() == saved_human  # what the human had learned, intact
        lines: list[str] = []
        run_headless(run, out=lines.append)
    finally:
        run.close()
    resumed = _outcomes(db)
    assert resumed[:3] + resumed[4:] == reference
    # the resumed set's line counts the whole set, not only this session's share of it
    with Store(db) as store:
        in_set_1 = sum(1 for e in store.episodes("P-RES7") if e["set_index"] == 1)
        settings = [
            json.loads(s["settings_json"])
            for s in store.db.query("SELECT settings_json FROM sessions ORDER BY id")
        ]
    assert f"set_end 1 episodes {in_set_1} " in "\n".join(lines) + " "
    assert in_set_1 > 4
    assert [(s["human"], s["speed"], s["seed"]) for s in settings] == [("taker", None, 5)] * 2


def test_a_different_human_is_refused_unless_a_fresh_human_is_asked_for(enrol) -> None:  # noqa: ANN001
    db = enrol("fresh")
    _crash_at_episode(db, 4, human="taker", speed=None, given=frozenset({"human", "speed"}))
    with Store(db) as store:
        agent = store.checkpoint("P-RES7")["agent"]
        sessions = store.conn.execute("SELECT COUNT(*) FROM sessions").fetchone()[0]
    other = RunOptions(
        "P-RES7", db=db, human="puller", resume=True, autostart=True, given=frozenset({"human"})
    )
    with pytest.raises(
        UsageError, match="--human puller: .* ran with --human taker.*--fresh-human"
    ):
        open_run(other)
    with Store(db) as store:  # refused: nothing written
        assert store.conn.execute("SELECT COUNT(*) FROM sessions").fetchone()[0] == sessions
    run = open_run(dataclasses.replace(other, fresh_human=True))
    try:
        assert run.opts.speed is None  # the rest as the run ran
        assert run.agent.state_dict()["q"] == agent["q"]  # the robot keeps what it learned
        assert run.human.state_dict()["profile"] == "puller"
        assert run.human.state_dict()["episodes"] == 0  # the new human starts anew
        run.run()
    finally:
        run.close()
    with Store(db) as store:
        assert store.participant("P-RES7")["status"] == "finished"


def test_a_saved_human_that_does_not_fit_its_model_is_one_clear_error(enrol) -> None:  # noqa: ANN001
    db = enrol("misfit")
    _crash_at_episode(db, 4, human="taker", speed=None, given=frozenset({"human", "speed"}))
    with Store(db) as store:
        # what a keyboard session saved over the simulated human's state before this was fixed
        cp = store.checkpoint("P-RES7")
        world = {**cp["world"], "human": {"episodes": 3}}
        store.conn.execute("UPDATE checkpoints SET world_json = ?", (json.dumps(world),))
    with pytest.raises(StoreError) as err:
        open_run(RunOptions("P-RES7", db=db, resume=True, autostart=True, given=frozenset()))
    message = str(err.value)
    assert "\n" not in message
    assert "does not fit --world events --human taker" in message and "--fresh-human" in message
