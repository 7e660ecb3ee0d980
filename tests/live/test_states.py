"""The live run's state table: its safety facts, and a real run that walks it.

The walk drives a LiveRun on the event world through start, a pause during an episode, the
resume, an emergency stop during an episode, the resume after it, an abort, the questionnaire
between sets, an idle pause and quit, and compares every transition it took with the table.
"""

from __future__ import annotations

import threading
import time

import pytest

from colearn_cli.core.world import WorldError
from colearn_cli.live import states as st
from colearn_cli.live.runner import RunOptions, open_run
from colearn_cli.store import Store
from tests.conftest import TINY

PID = "P-57A7"
#: long sets in simulated time, so that every command of the walk falls inside set 1
LONG = TINY.replace("set_seconds = 30.0", "set_seconds = 300.0")
run_state = [""]


def _targets(state: str) -> set[tuple[str, str]]:
    return {(ev, to) for ev, (src, to) in st.TRANSITIONS.items() if state in src and to != state}


def test_every_state_is_reachable_from_a_waiting_set() -> None:
    seen, todo = {st.WAITING}, [st.WAITING]
    while todo:
        for _, to in _targets(todo.pop()):
            if to not in seen:
                seen.add(to)
                todo.append(to)
    assert seen == set(st.STATES)


def test_after_a_stop_only_the_experimenter_or_the_end_of_the_run_moves_it_on() -> None:
    """Nothing moves after a stop until the experimenter says so: from a stop, the run goes on
    only by space (`start`); the rest lead to another stop, the questionnaire, or the end."""
    for stop in (st.STOPPED, st.WATCHDOG, st.STOPPING):
        running = {ev for ev, to in _targets(stop) if to == st.RUNNING}
        # set_autostarted: a set that begins while the run is started (headless --autostart)
        assert running <= {"start", "set_autostarted"}, (stop, running)
    assert ("keep_going", st.RUNNING) not in _targets(st.STOPPED)


def test_a_finished_run_can_only_be_quit_and_a_quitting_one_only_finishes_or_stops() -> None:
    assert _targets(st.FINISHED) == {("quit", st.QUITTING)}
    # the emergency stop acts in every state an episode can run in, a closing console's too
    assert _targets(st.QUITTING) == {
        ("finish", st.FINISHED),
        ("emergency_stop_in_episode", st.STOPPING),
    }


def test_an_event_outside_its_states_changes_nothing() -> None:
    for event, (sources, target) in st.TRANSITIONS.items():
        for state in st.STATES:
            machine = st.RunState(state)
            assert machine.can(event) == (state in sources)
            assert machine.fire(event) == (state in sources)
            assert machine.state == (target if state in sources else state)


def test_an_unknown_state_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown run state"):
        st.RunState("dancing")


def _follow(run) -> None:  # noqa: ANN001
    """Keep `run_state` at this run's state, for _wait's message (not a previous test's)."""
    run_state[0] = run.state
    run.machine.on_change = lambda before, event, after: run_state.__setitem__(0, after)


def _wait(cond, what: str, timeout: float = 60.0) -> None:  # noqa: ANN001
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, f"timed out waiting for {what} (state {run_state[0]})"
        time.sleep(0.01)


def test_a_real_run_walks_the_table(enrolled) -> None:  # noqa: ANN001
    db = enrolled(PID, seed=3, protocol=LONG)
    run = open_run(RunOptions(PID, db=db, human="taker", speed=None))
    walked: list[tuple[str, str, str]] = []

    def record(before: str, event: str, after: str) -> None:
        walked.append((before, event, after))
        run_state[0] = after

    run.machine.on_change = record

    def in_the_study_thread(kind: str, payload: dict) -> None:
        # commands given while an episode runs (the study thread is inside it)
        if kind == "episode_begin" and payload["set"] == 1:
            if payload["episode"] == 2:
                assert run.pause() and run.state == st.PAUSING
            elif payload["episode"] == 4:
                run.emergency_stop()
                assert run.state == st.STOPPING
            elif payload["episode"] == 6:
                assert run.abort_episode() and run.state == st.RUNNING
        # between episodes (the first of set 2 is stored, the next not begun): at once
        if kind == "committed" and payload["set"] == 2 and not seen_set_2:
            seen_set_2.append(payload["episode"])
            assert run.pause() and run.state == st.PAUSED

    seen_set_2: list[int] = []

    def between(set_index: int, last: bool) -> None:
        assert run.state == st.BETWEEN and not run.pause()
        run.between_done.set()

    run.listener = in_the_study_thread
    run.after_set = between
    study = threading.Thread(target=run.run)
    try:
        assert run.state == st.WAITING and not run.pause()
        study.start()
        _wait(lambda: [e for _, e, _ in walked].count("set_ready") == 1, "set 1")
        assert run.start()
        _wait(lambda: run.state == st.PAUSED, "the pause after episode 2")
        assert run.toggle()  # space resumes
        _wait(lambda: run.state == st.STOPPED, "the emergency stop in episode 4")
        assert not run.pause()
        assert run.start()  # the experimenter resumes after the stop
        _wait(lambda: [e for _, e, _ in walked].count("set_ready") == 2, "set 2")
        assert run.start()
        _wait(lambda: run.state == st.PAUSED, "the pause in set 2")
        assert run.quit()
        study.join(timeout=20)
        assert not study.is_alive()
    finally:
        run.close()
    taken = [event for _, event, _ in walked]
    for before, event, after in walked:
        sources, target = st.TRANSITIONS[event]
        assert before in sources and after == target
    assert taken[:4] == ["set_ready", "start", "pause_after_episode", "paused_after_episode"]
    assert taken[4:8] == ["start", "emergency_stop_in_episode", "stopped_after_episode", "start"]
    i = taken.index("set_end")
    # the Study's set_end, then the questionnaire's (the same state), then set 2 waits
    assert taken[i : i + 4] == ["set_end", "set_end", "between_sets_done", "set_ready"]
    assert taken[i + 4 :] == ["start", "pause_now", "quit"]
    assert run.state == st.QUITTING
    with Store(db) as store:
        reasons = [p["reason"] for p in store.db.query("SELECT reason FROM pauses ORDER BY id")]
        aborted = [e["end_cause"] for e in store.episodes(PID) if e["outcome"] == "aborted"]
    assert reasons == ["operator", "emergency_stop", "operator"]
    assert len(aborted) == 2 and "emergency stop" in aborted[0] and "operator" in aborted[1]


class _WakeHook(threading.Event):
    """The study's `running` event, with a hook run once just after the study thread wakes
    from waiting on it: the moment between a set's release and its next episode's begin."""

    hook: object = None
    #: set as the study thread begins to wait: before that, a start finds the event set and
    #: the study never waits (nor runs the hook), so the test must not press space earlier
    waiting: threading.Event

    def __init__(self) -> None:
        super().__init__()
        self.waiting = threading.Event()

    def wait(self, timeout: float | None = None) -> bool:
        self.waiting.set()
        woke = super().wait(timeout)
        hook, self.hook = self.hook, None
        if woke and callable(hook):
            hook()
        return woke


def test_a_pause_between_the_release_and_the_next_episode_holds_that_episode(enrolled) -> None:  # noqa: ANN001
    # space starts the set, and the pause comes before the first episode has begun: the run
    # says paused, so no episode may begin until space is pressed again
    db = enrolled(PID, seed=3, protocol=LONG)
    run = open_run(RunOptions(PID, db=db, human="taker", speed=None))
    running = _WakeHook()
    run.control.running = running
    _follow(run)
    begun_in: list[str] = []
    pauses: list[bool] = []

    def listener(kind: str, payload: dict) -> None:
        if kind == "episode_begin":
            begun_in.append(run.state)
        if kind == "committed" and payload["episode"] == 1:
            assert run.pause()

    run.listener = listener
    study = threading.Thread(target=run.run)
    try:
        study.start()
        _wait(lambda: run.state == st.WAITING and run.study.set_clock is not None, "set 1")
        # (the study says waiting before it reaches its wait; on a loaded machine space came
        # first, the study never waited, the hook never ran, and the test timed out on CI)
        _wait(running.waiting.is_set, "the study thread waiting for space")
        running.hook = lambda: pauses.append(run.pause())  # the key lands at that moment
        assert run.start()
        _wait(lambda: pauses == [True], "the pause")
        assert run.state == st.PAUSED
        left = run.set_left()
        assert run.start()  # space again: now the first episode runs
        _wait(lambda: run.state == st.PAUSED and run.study.episode_no == 1, "episode 1 and a pause")
        assert run.quit()
        study.join(timeout=20)
    finally:
        run.close()
    assert begun_in == [st.RUNNING], "an episode began while the run said paused"
    assert left is not None and left > 0
    with Store(db) as store:
        assert [e["episode"] for e in store.episodes(PID)] == [1]
        reasons = [p["reason"] for p in store.db.query("SELECT reason FROM pauses ORDER BY id")]
    assert reasons == ["operator", "operator"]


def test_a_world_that_cannot_go_on_stops_the_run_once_not_at_every_reset(enrolled) -> None:  # noqa: ANN001
    """A WorldError at every reset (rosbridge refused a topic mid-run, a tracker that never comes
    back): the run stops in plain sight after one aborted episode and waits for the
    experimenter; each resume costs one more aborted episode, never a set of them (before, a
    set filled with aborted episodes, 302 in a 3 s set on the real robot)."""
    db = enrolled(PID, seed=3, protocol=LONG)
    run = open_run(RunOptions(PID, db=db, human="taker", speed=None))
    refused = "rosbridge refused the arm command topic /iiwa/command/CartesianPose"
    reset, resets = run.world.reset, [0]

    def failing_reset():  # noqa: ANN202
        resets[0] += 1
        if resets[0] > 2:
            raise WorldError(refused)
        return reset()

    run.world.reset = failing_reset
    run.after_set = lambda set_index, last: run.between_done.set()
    study = threading.Thread(target=run.run)
    try:
        study.start()
        _wait(lambda: run.state == st.WAITING and run.study.set_clock is not None, "set 1")
        assert run.start()
        _wait(lambda: run.state == st.WATCHDOG, "the stop after the first failed reset")
        assert run.watchdog_cause == refused
        assert run.start()  # the experimenter resumes: the world fails again, one episode
        _wait(lambda: run.state == st.WATCHDOG and resets[0] == 4, "the second stop")
        assert run.quit()
        study.join(timeout=20)
    finally:
        run.close()
    with Store(db) as store:
        episodes = store.episodes(PID)
        reasons = [p["reason"] for p in store.db.query("SELECT reason FROM pauses ORDER BY id")]
    aborted = [e for e in episodes if e["outcome"] == "aborted"]
    assert len(episodes) == 4 and len(aborted) == 2
    assert all(e["end_cause"] == f"aborted: {refused}" for e in aborted)
    assert reasons == ["watchdog", "watchdog"]
