"""The screens between two sets: the set's questionnaire, and after the last set the interview.

The study thread waits on `LiveRun.between_done` while they are open; `show_between_sets` pushes
them in order on the console and sets the event when the last one closes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from textual.app import App

from colearn_cli.live.runner import LiveRun
from colearn_cli.tui.dialogs import PlaceholderScreen


def show_between_sets(app: App[Any], run: LiveRun, set_index: int, last: bool) -> None:
    def done(_: Any = None) -> None:
        run.between_done.set()

    def interview(_: Any = None) -> None:
        if last and run.interview_due():
            push_interview(app, run, done)
        else:
            done()

    if run.questionnaire_due(set_index):
        push_questionnaire(app, run, set_index, interview)
    else:
        interview()


def push_questionnaire(
    app: App[Any], run: LiveRun, set_index: int, then: Callable[..., None]
) -> None:
    try:
        from colearn_cli.core.questionnaire import load_questionnaire
        from colearn_cli.tui.questionnaire import QuestionnaireScreen
    except ImportError:
        app.push_screen(
            PlaceholderScreen(
                f"Questionnaire for set {set_index} (placeholder: nothing is recorded). Enter continues."
            ),
            then,
        )
        return
    q = load_questionnaire(run.protocol.questionnaire)

    def after(answers: Any) -> None:
        if answers is None:
            app.notify(
                f"questionnaire for set {set_index} not stored; later: colearn questionnaire "
                f"--participant {run.pid} --set {set_index}",
                severity="warning",
                timeout=10,
            )
        then()

    app.push_screen(
        QuestionnaireScreen(
            q,
            participant=run.pid,
            set_no=set_index,
            save=lambda a: run.save_questionnaire(set_index, a),
        ),
        after,
    )


def push_interview(app: App[Any], run: LiveRun, then: Callable[..., None]) -> None:
    try:
        from colearn_cli.core.interview import load_interview
        from colearn_cli.store import questionnaire as qs
        from colearn_cli.tui.interview import InterviewScreen
    except ImportError:
        app.push_screen(
            PlaceholderScreen("Interview (placeholder: nothing is recorded). Enter continues."),
            then,
        )
        return
    interview = load_interview()
    app.push_screen(
        InterviewScreen(
            interview,
            participant=run.pid,
            notes=qs.interview_notes(run.ops, run.pid),
            save=lambda note: qs.save_interview_note(run.ops, run.pid, interview, note),
        ),
        then,
    )
