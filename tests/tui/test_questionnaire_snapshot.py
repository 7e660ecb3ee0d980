"""What the participant sees on the questionnaire, as snapshots: a statement with its seven points,
and the review page. Regenerate after a deliberate change with `pytest --snapshot-update`."""

from __future__ import annotations

from colearn_cli.core.questionnaire import load_questionnaire
from colearn_cli.tui.questionnaire import QuestionnaireApp


def form() -> QuestionnaireApp:
    return QuestionnaireApp(load_questionnaire(), participant="P-SNAP", set_no=2)


async def one_answered(pilot) -> None:
    await pilot.press("5", "left")  # item 1 answered 5, and back to it: its point 5 is highlighted
    await pilot.pause()


async def all_answered(pilot) -> None:
    await pilot.press(*"765432176543217")
    await pilot.pause()


def test_a_statement_with_its_answer_highlighted(snap_compare):
    assert snap_compare(form(), terminal_size=(100, 30), run_before=one_answered)


def test_the_review_page_lists_every_answer(snap_compare):
    assert snap_compare(form(), terminal_size=(100, 40), run_before=all_answered)
