"""Pilot tests of the experimenter's console: live updates, keys, and the set boundary."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from textual.widgets import DataTable

from colearn_cli.live.runner import PAUSED, PAUSING, RUNNING, STOPPED, WAITING
from colearn_cli.tui.console import ConfirmQuit, NoteScreen, OverrideScreen, make_console
from colearn_cli.tui.questionnaire import QuestionnaireScreen
from tests.tui.console_setup import PID, QUICK_HOLD, live_run, until

SIZE = (160, 50)


@pytest.fixture
def closing():
    runs = []
    yield runs.append
    for r in runs:
        r.close()


async def test_space_starts_the_set_and_the_console_fills_live(tmp_path: Path, closing) -> None:
    run = live_run(tmp_path)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING and run.study.set_clock is not None)
        assert app.query_one("#log", DataTable).row_count == 0
        await pilot.press("space")
        await until(pilot, lambda: len(app.rows) >= 2)
        log = app.query_one("#log", DataTable)
        assert log.row_count == len(app.rows)
        assert app.q.any()  # the Q-tables moved
        assert app.current is not None and app.last_action is not None
        assert re.search(r"^\s+1\s+\d+", str(app.query_one("#perf").render()), re.M)
        await pilot.pause(0.2)


async def test_the_set_boundary_moves_to_the_questionnaire_and_its_answers_are_stored(
    tmp_path: Path, closing
) -> None:
    run = live_run(tmp_path)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
        assert app.screen.set_no == 1
        for _ in range(15):
            await pilot.press("5")
        await pilot.press("enter")
        await until(pilot, lambda: not isinstance(app.screen, QuestionnaireScreen))
        await until(pilot, lambda: run.state == WAITING and app.set_index == 2)
        assert not run.questionnaire_due(1)
        rows = list(
            run.ops.db.query(
                "SELECT COUNT(*) AS n FROM questionnaire_answers WHERE participant_id = ?", [PID]
            )
        )
        assert rows[0]["n"] > 0


async def test_abort_keeps_the_episode_as_aborted_and_learns_nothing(
    tmp_path: Path, closing
) -> None:
    # a 30 s set in real time: the keys land inside it; the button's hold is no part of it
    run = live_run(tmp_path, speed=1, protocol=QUICK_HOLD)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(
            pilot, lambda: run.in_episode and run.stage == "running" and app.last_action is not None
        )
        episode = run.episode
        await pilot.press("a")
        await until(pilot, lambda: any(r["episode"] == episode for r in app.rows))
        row = next(r for r in app.rows if r["episode"] == episode)
        assert row["outcome"] == "aborted"
        stored = list(
            run.ops.db.query(
                "SELECT outcome, end_cause FROM episodes WHERE participant_id = ? AND episode = ?",
                [PID, episode],
            )
        )
        assert stored[0]["outcome"] == "aborted" and stored[0]["end_cause"] == "aborted: operator"
        assert episode not in [ep for ep, _ in run.ops.qtables(PID)]  # nothing learned from it


async def test_pause_waits_for_the_episode_then_stops_the_set_clock_and_is_logged(
    tmp_path: Path, closing
) -> None:
    # at 4x real time the 30 s set lasts 7.5 s and an episode at most 5 s: the pause lands
    # inside the first episode and waits for its end, well before the set's
    run = live_run(tmp_path, speed=4)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: run.in_episode and run.state == RUNNING)
        await pilot.press("space")
        assert run.state in (PAUSING, PAUSED)
        await until(pilot, lambda: run.state == PAUSED)
        left = run.set_left()
        await pilot.pause(0.3)
        assert run.set_left() == left  # the set clock stands still while paused
        pauses = list(run.ops.db.query("SELECT * FROM pauses WHERE participant_id = ?", [PID]))
        assert (
            len(pauses) == 1
            and pauses[0]["reason"] == "operator"
            and pauses[0]["ended_mono"] is None
        )
        await pilot.press("space")
        assert run.state == RUNNING
        pauses = list(run.ops.db.query("SELECT * FROM pauses WHERE participant_id = ?", [PID]))
        assert (
            pauses[0]["ended_mono"] > pauses[0]["started_mono"]
            and pauses[0]["ended_wall"] > pauses[0]["started_wall"]
        )


async def test_emergency_stop_aborts_the_episode_and_pauses_the_set(
    tmp_path: Path, closing
) -> None:
    run = live_run(tmp_path, speed=1)  # a 30 s set in real time: the keys land inside it
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: run.in_episode)
        episode = run.episode
        await pilot.press("e")
        await until(pilot, lambda: run.state == STOPPED)
        stored = list(
            run.ops.db.query(
                "SELECT outcome, end_cause FROM episodes WHERE participant_id = ? AND episode = ?",
                [PID, episode],
            )
        )
        assert stored[0]["outcome"] == "aborted" and "emergency stop" in stored[0]["end_cause"]
        pauses = list(run.ops.db.query("SELECT reason FROM pauses WHERE participant_id = ?", [PID]))
        assert pauses[-1]["reason"] == "emergency_stop"
        assert "EMERGENCY STOP" in str(app.query_one("#status").render())


async def test_quit_is_refused_during_an_episode_and_asks_after_a_stop(
    tmp_path: Path, closing
) -> None:
    run = live_run(tmp_path, speed=1)  # a 30 s set in real time: the keys land inside it
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: run.in_episode)
        await pilot.press("q")
        assert not isinstance(app.screen, ConfirmQuit)  # refused: an episode is in progress
        await pilot.press("e")
        await until(pilot, lambda: run.state == STOPPED)
        await pilot.press("q")
        await until(pilot, lambda: isinstance(app.screen, ConfirmQuit))
        await pilot.press("y")
        await until(pilot, lambda: app.ended)
    sessions = list(run.ops.db.query("SELECT * FROM checkpoints WHERE participant_id = ?", [PID]))
    assert sessions and sessions[0]["set_index"] == 1 and sessions[0]["set_elapsed_s"] < 30.0


async def test_a_note_and_an_override_are_stored_with_their_time(tmp_path: Path, closing) -> None:
    run = live_run(tmp_path, human="overloaded", seed=3)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
        await pilot.press("escape")  # not answered now; the console goes on to set 2
        await until(pilot, lambda: run.state == WAITING and app.set_index == 2)
        await pilot.press("n")
        await until(pilot, lambda: isinstance(app.screen, NoteScreen))
        await pilot.press(*"hand slipped")
        await pilot.press("enter")
        notes = list(run.ops.db.query("SELECT * FROM notes WHERE participant_id = ?", [PID]))
        assert (
            notes[0]["text"] == "hand slipped"
            and notes[0]["at_mono"] is not None
            and notes[0]["set_index"] == 2
        )
        failure = run.last_failure()
        assert failure is not None, "the overloaded profile failed no episode in set 1"
        await pilot.press("o")
        await until(pilot, lambda: isinstance(app.screen, OverrideScreen))
        await pilot.press("enter")
        await until(pilot, lambda: not isinstance(app.screen, OverrideScreen))
        over = list(
            run.ops.db.query("SELECT * FROM liability_overrides WHERE participant_id = ?", [PID])
        )
        assert (
            over[0]["episode"] == failure["episode"]
            and over[0]["automatic"] == failure["liability"]
        )
        assert over[0]["override"] != failure["liability"]
        row = next(r for r in app.rows if r["episode"] == failure["episode"])
        assert row["liability_override"] == over[0]["override"]


async def test_the_keyboard_moves_the_simulated_hand_into_the_workspace(
    tmp_path: Path, closing
) -> None:
    run = live_run(tmp_path, human="keyboard", speed=4)  # a 5 s episode: h lands in it under load
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: run.stage == "running")
        await pilot.press("h")
        assert run.human.keys.hand
        await until(pilot, lambda: app.observation.get("hand_in_ws") is True)
        assert "IN" in str(app.query_one("#keyboard").render())


async def test_f_shows_the_participants_figures_and_escape_returns(tmp_path: Path, closing) -> None:
    from colearn_cli.tui.plots import PlotsScreen

    run = live_run(tmp_path)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: isinstance(app.screen_stack[-1], QuestionnaireScreen))
        await pilot.press("escape")
        await until(
            pilot,
            lambda: run.state == WAITING and app.set_index == 2 and len(app.screen_stack) == 1,
        )
        await pilot.press("f")
        await until(pilot, lambda: isinstance(app.screen, PlotsScreen))
        await pilot.press("escape")
        await until(pilot, lambda: len(app.screen_stack) == 1)


async def test_after_the_last_set_the_interview_follows_q_is_a_letter_there_and_it_finishes(
    tmp_path: Path, closing
) -> None:
    # one run through both sets serves the interview's quitting rule and its finishing
    from colearn_cli.store import questionnaire as qs
    from colearn_cli.tui.interview import InterviewScreen

    run = live_run(tmp_path)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        for set_no in (1, 2):
            await until(pilot, lambda: run.state == WAITING and len(app.screen_stack) == 1)
            await pilot.press("space")
            await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
            assert app.screen.set_no == set_no
            await pilot.press(*"444444444444444", "enter")
        await until(pilot, lambda: isinstance(app.screen, InterviewScreen))
        await pilot.pause(0.2)
        assert app.check_action("quit_run", ()) is False  # not offered: q types a q
        await pilot.press("q")
        assert not isinstance(app.screen, ConfirmQuit)
        await pilot.press("ctrl+q")
        await until(pilot, lambda: isinstance(app.screen, ConfirmQuit))
        await pilot.press("n")
        await until(pilot, lambda: isinstance(app.screen, InterviewScreen))
        await pilot.press(*"ok")
        await pilot.press("ctrl+d")
        await until(pilot, lambda: app.ended)
        assert app.finished
        await pilot.press("q")  # finished: asks like every other quit
        await until(pilot, lambda: isinstance(app.screen, ConfirmQuit))
        await pilot.press("y")
    assert run.store.participant(PID)["status"] == "finished"
    assert qs.answered_sets(run.ops, PID) == [1, 2]
    notes = qs.interview_notes(run.ops, PID)
    assert any("ok" in n.text for n in notes.values())


async def test_a_resumed_run_shows_the_episodes_stored_before(tmp_path: Path, closing) -> None:
    from colearn_cli.live.runner import RunOptions, open_run

    run = live_run(tmp_path)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
        await pilot.pause(0.2)  # let the form mount before the app closes under it
        before = len(app.rows)
    run.close()
    again = open_run(
        RunOptions(PID, db=tmp_path / "console.db", human="puller", speed=None, resume=True)
    )
    closing(again)
    app = make_console(again)
    async with app.run_test(size=SIZE) as pilot:
        await until(
            pilot, lambda: len(app.rows) >= before and isinstance(app.screen, QuestionnaireScreen)
        )
        assert [r["episode"] for r in app.rows[:before]] == list(range(1, before + 1))
        assert re.search(r"^\s+1\s+\d+", str(app.query_one("#perf").render()), re.M)
        await pilot.pause(0.2)


async def test_the_emergency_stop_works_while_a_note_is_being_typed(
    tmp_path: Path, closing
) -> None:
    run = live_run(tmp_path, speed=1)  # a 30 s set in real time: the keys land inside it
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: run.in_episode)
        await pilot.press("n")
        await until(pilot, lambda: isinstance(app.screen, NoteScreen))
        await pilot.press("ctrl+e")
        await until(pilot, lambda: run.state == STOPPED)


async def test_q_asks_on_the_questionnaire_and_quitting_there_leaves_it_due(
    tmp_path: Path, closing
) -> None:
    run = live_run(tmp_path)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
        assert app.check_action("quit_run", ()) is True  # offered: between episodes
        await pilot.press("space")
        await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
        assert app.check_action("quit_run", ()) is True  # in its footer, and it works
        assert not app.check_action("toggle", ())  # the console's keys are not offered here
        await pilot.press("q")
        await until(pilot, lambda: isinstance(app.screen, ConfirmQuit))
        await pilot.press("y")
        await until(pilot, lambda: app.ended)
    assert run.questionnaire_due(1)  # --resume opens it first


async def test_a_last_clock_tick_after_the_screens_are_gone_does_nothing(
    tmp_path: Path, closing
) -> None:
    """The console's 20 Hz timer can fire once more while the app closes, after its screens
    are gone: that tick raised ScreenStackError (seen as a failed test at exit, under load)."""
    run = live_run(tmp_path)
    closing(run)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING)
    assert not app.screen_stack
    app._keys_for = None  # the footer's keys look changed: the tick would refresh them
    app._tick()


async def test_resumed_after_the_last_questionnaire_the_clock_shows_the_last_set_done(
    tmp_path: Path, closing
) -> None:
    # a kill on the questionnaire of the last set, then --resume: the questionnaire comes first,
    # and the set clock says set 2 of 2 with nothing left (it said "Set 3 of 2", a whole set)
    from textual.widgets import Digits, Static

    from colearn_cli.live.runner import RunOptions, open_run

    class Killed(Exception):
        pass

    def killed_on_the_questionnaire(set_index: int, last: bool) -> None:
        if last:
            raise Killed()
        run.between_done.set()

    enrolled = live_run(tmp_path)  # enrols; this run itself is not the one that plays
    db = enrolled.opts.db
    enrolled.close()
    run = open_run(RunOptions(PID, db=db, human="puller", speed=None, autostart=True))
    run.after_set = killed_on_the_questionnaire
    with pytest.raises(Killed):
        run.run()
    run.close()
    resumed = open_run(RunOptions(PID, db=db, resume=True, given=frozenset()))
    closing(resumed)
    app = make_console(resumed)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
        await pilot.pause(0.3)
        label = str(app.query_one("#setclock-label", Static).render())
        digits = app.query_one("#setclock", Digits).value
    assert (label, digits) == ("Set 2 of 2 · left", "00:00")


async def test_a_resumed_console_says_which_episode_was_cut_off_and_covers_nothing(
    tmp_path: Path, closing
) -> None:
    from colearn_cli.live.runner import RunOptions, open_run
    from tests.conftest import enrol_on

    class Crash(Exception):
        pass

    db = enrol_on(tmp_path, PID, name="console", seed=7)
    run = open_run(RunOptions(PID, db=db, human="puller", speed=None, autostart=True))

    def crash_at_episode_3(kind: str, payload: dict) -> None:
        if kind == "episode_begin" and payload["episode"] == 3:
            raise Crash()  # what kill -9 leaves: episode 3 marked as begun, never stored

    run.listener = crash_at_episode_3
    with pytest.raises(Crash):
        run.run()
    run.close()
    again = open_run(RunOptions(PID, db=db, resume=True, given=frozenset()))
    closing(again)
    assert again.recovered == 3
    app = make_console(again)
    async with app.run_test(size=(100, 30)) as pilot:
        await until(
            pilot, lambda: again.state == WAITING and any(r["episode"] == 3 for r in app.rows)
        )
        await pilot.pause(0.1)
        prompt = str(app.query_one("#prompt").render())
        assert "Set 1 of 2 is ready" in prompt and "episode 3, cut off" in prompt, prompt
        # nothing laid over the console: its log, the way to the P plot and the footer show
        assert not app._notifications, [n.message for n in app._notifications]
        await pilot.press("space")
        await until(pilot, lambda: again.state != WAITING)
        await pilot.pause(0.1)
        assert "cut off" not in str(app.query_one("#prompt").render())  # said until the start
