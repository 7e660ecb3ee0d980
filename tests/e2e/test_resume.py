"""--resume after a crash: the interrupted episode is aborted, the rest is exactly as committed.

The crash is made in-process (an exception in the listener when episode 4 begins, after its
mark is written), so the test can compare the resumed run with one that never stopped.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from colearn_cli.live.runner import INTERRUPTED, RunOptions, open_run
from colearn_cli.store import Store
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
