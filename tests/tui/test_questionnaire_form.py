"""The questionnaire form: keys and clicks answer, back and forward move, nothing is saved before confirmation."""

from __future__ import annotations

import pytest
from textual.app import App

from colearn_cli.core.questionnaire import load_questionnaire
from colearn_cli.store import Store, StoreError
from colearn_cli.store import questionnaire as qs
from colearn_cli.tui.questionnaire import (
    PAGE,
    Points,
    QuestionnaireApp,
    QuestionnaireScreen,
    questionnaire_screen,
)

Q = load_questionnaire()
SIZE = (110, 40)


async def click_point(pilot, item: int, value: int) -> None:  # noqa: ANN001
    """A mouse click on the drawn cell of point `value` of statement `item`."""
    points = pilot.app.screen.query_one(f"#q{item}-points", Points)
    await pilot.click(points, offset=points.offset_of(value))


def _screen(app: QuestionnaireApp) -> QuestionnaireScreen:
    assert isinstance(app.screen, QuestionnaireScreen)
    return app.screen


async def test_fifteen_keys_and_enter_save_the_answers_once() -> None:
    saved: list[tuple[int, ...]] = []
    app = QuestionnaireApp(Q, participant="P-TEST", set_no=2, save=saved.append)
    async with app.run_test(size=SIZE) as pilot:
        for key in "765432176543217":
            await pilot.press(key)
        assert saved == []  # answered, not yet confirmed
        assert _screen(app).reviewing
        await pilot.press("enter")
        await pilot.pause()
    assert saved == [(7, 6, 5, 4, 3, 2, 1, 7, 6, 5, 4, 3, 2, 1, 7)]
    assert app.return_value == saved[0]


async def test_nothing_is_saved_until_every_item_is_answered() -> None:
    saved: list[tuple[int, ...]] = []
    app = QuestionnaireApp(Q, participant="P-TEST", set_no=1, save=saved.append)
    async with app.run_test(size=SIZE) as pilot:
        for key in "4444":
            await pilot.press(key)
        await pilot.press("ctrl+s")  # greyed out: does nothing
        await pilot.press(*["right"] * 11)  # past item 15 to the review
        assert _screen(app).reviewing
        await pilot.press("enter")
        assert saved == []
        assert "unanswered" in str(app.screen.query_one("#q-error").render())
        await pilot.press("escape")
        await pilot.pause()
    assert saved == [] and app.return_value is None


async def test_back_changes_an_earlier_answer() -> None:
    saved: list[tuple[int, ...]] = []
    app = QuestionnaireApp(Q, participant="P-TEST", set_no=1, save=saved.append)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("3", "5")  # items 1 and 2
        await pilot.press("left", "left")  # back to item 1
        assert _screen(app).current == 0
        await pilot.press("6")  # item 1 again; moves on to the first unanswered, item 3
        assert _screen(app).current == 2
        for key in "4" * 13:
            await pilot.press(key)
        await pilot.press("enter")
        await pilot.pause()
    assert saved == [(6, 5) + (4,) * 13]


async def test_a_mouse_click_answers_the_item() -> None:
    saved: list[tuple[int, ...]] = []
    app = QuestionnaireApp(Q, participant="P-TEST", set_no=1, save=saved.append)
    async with app.run_test(size=SIZE) as pilot:
        await click_point(pilot, 1, 2)
        assert _screen(app).answers[0] == 2 and _screen(app).current == 1
        for key in "1" * 14:
            await pilot.press(key)
        await pilot.click("#q-confirm")
        await pilot.pause()
    assert saved == [(2,) + (1,) * 14]


async def test_all_items_on_one_page() -> None:
    saved: list[tuple[int, ...]] = []
    app = QuestionnaireApp(Q, participant="P-TEST", set_no=1, save=saved.append, layout=PAGE)
    async with app.run_test(size=SIZE) as pilot:
        screen = _screen(app)
        assert screen.has_class("layout-page")
        assert all(row.display for row in screen.query(".item-row"))
        await pilot.press(*["down"] * 14)  # forward to item 15, scrolled into view
        await pilot.pause()
        await click_point(pilot, 15, 7)  # the last item answered first, by mouse
        assert screen.current == 0  # on to the first unanswered item
        for key in "5" * 14:
            await pilot.press(key)
        await pilot.press("ctrl+s")
        await pilot.pause()
    assert saved == [(5,) * 14 + (7,)]


async def test_a_refused_save_keeps_the_form_open_with_the_answers() -> None:
    def refuse(answers: tuple[int, ...]) -> None:
        raise ValueError("set 1 already answered; use --replace")

    app = QuestionnaireApp(Q, participant="P-TEST", set_no=1, save=refuse)
    async with app.run_test(size=SIZE) as pilot:
        for key in "4" * 15:
            await pilot.press(key)
        await pilot.press("enter")
        await pilot.pause()
        screen = _screen(app)
        assert "already answered" in str(screen.query_one("#q-error").render())
        assert screen.answers == [4] * 15 and screen.saved is None


# --- wired to the store, as `colearn questionnaire` and `colearn run` use it ------------------


@pytest.fixture
def store() -> Store:
    s = Store(memory=True)
    s.add_participant(
        "P-FORM",
        protocol_name="thesis",
        protocol_values={"sets": 4, "questionnaire": "fluency-15"},
        layout="phase27",
    )
    s.upsert_set(
        "P-FORM", 1, session_id=None, status="finished", set_seconds=600, elapsed_s=600, episodes=0
    )
    return s


async def test_the_form_stores_the_answers_in_the_study_file_only_on_confirmation(
    store: Store,
) -> None:
    app = QuestionnaireApp(screen=questionnaire_screen(store, "P-FORM", 1))
    async with app.run_test(size=SIZE) as pilot:
        for key in "76543217654321":
            await pilot.press(key)
        assert qs.questionnaire_answers(store) == []  # 14 of 15: nothing stored
        await pilot.press("7")
        assert qs.questionnaire_answers(store) == []  # all answered, not yet confirmed
        await pilot.press("enter")
        await pilot.pause()
    rows = qs.questionnaire_answers(store, "P-FORM", 1)
    assert [r["raw"] for r in rows] == [7, 6, 5, 4, 3, 2, 1, 7, 6, 5, 4, 3, 2, 1, 7]
    assert [r["scored"] for r in rows][9:14] == [3, 4, 5, 2, 7]  # items 10, 12, 14 reversed
    assert {r["source"] for r in rows} == {"form"}
    assert qs.questionnaire_scores(store)[("P-FORM", 1)]["overall"] == pytest.approx(89 / 18)


def test_an_answered_set_is_refused_before_the_form_opens(store: Store) -> None:
    qs.record_questionnaire(store, "P-FORM", 1, Q, [4] * 15)
    with pytest.raises(StoreError, match="--replace"):
        questionnaire_screen(store, "P-FORM", 1)
    assert questionnaire_screen(store, "P-FORM", 1, replace=True).set_no == 1


async def test_confirming_twice_saves_once() -> None:
    saved: list[tuple[int, ...]] = []
    app = QuestionnaireApp(Q, participant="P-TEST", set_no=1, save=saved.append)
    async with app.run_test(size=SIZE) as pilot:
        for key in "3" * 15:
            await pilot.press(key)
        await pilot.press("enter", "ctrl+s", "enter")
        await pilot.pause()
    assert saved == [(3,) * 15]


# --- the app closing while the form is still mounting (the console quitting at a set boundary) --


class _Host(App[None]):
    """Pushes the form at mount (as the console does at a set's end) and, with exit_at_once,
    exits in the same breath, before the form's Mount is handled."""

    def __init__(self, form: QuestionnaireScreen, exit_at_once: bool) -> None:
        super().__init__()
        self._form_screen = form
        self._exit_at_once = exit_at_once

    def on_mount(self) -> None:
        self.push_screen(self._form_screen)
        if self._exit_at_once:
            self.exit()


@pytest.mark.parametrize(
    "where", ["in the handler that pushes it", "from outside, right after the push"]
)
async def test_the_app_exiting_while_the_form_mounts_raises_nothing_and_saves_nothing(
    where: str,
) -> None:
    saved: list[tuple[int, ...]] = []
    form = QuestionnaireScreen(
        Q, participant="P-TEST", set_no=1, save=saved.append, initial=[4] * 15
    )
    at_once = where.startswith("in the handler")
    app = _Host(form, exit_at_once=at_once)
    async with app.run_test(
        size=SIZE
    ) as pilot:  # re-raises what a handler raised (NoMatches before)
        if not at_once:
            app.push_screen(
                QuestionnaireScreen(Q, participant="P-TEST", set_no=2, save=saved.append)
            )
            app.exit()
        await pilot.pause()
    assert not app.is_running
    assert saved == [] and form.saved is None


async def test_a_form_popped_while_it_mounts_raises_nothing() -> None:
    app = _Host(QuestionnaireScreen(Q, participant="P-TEST", set_no=1), exit_at_once=False)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        app.push_screen(QuestionnaireScreen(Q, participant="P-TEST", set_no=2))
        app.pop_screen()  # before its Mount: its children are being removed when Mount arrives
        await pilot.pause()
        await pilot.pause()
        assert isinstance(app.screen, QuestionnaireScreen) and app.screen.set_no == 1


async def test_the_form_still_fills_itself_in_when_it_mounts_normally() -> None:
    form = QuestionnaireScreen(Q, participant="P-TEST", set_no=1, initial=[4] * 14 + [None])
    app = _Host(form, exit_at_once=False)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert app.screen is form
        assert "14 of 15 answered" in str(form.query_one("#q-status").render())
        assert form.query_one("#q-confirm").disabled
