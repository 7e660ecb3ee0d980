"""The participant's questionnaire form: 15 items on a 1..7 scale, stored only once all are answered and confirmed.

`QuestionnaireScreen` is a Screen that dismisses with the answers (a tuple in item order) once
the participant confirms, or with None if the experimenter cancels. It never writes anything
itself: the caller passes `save`, which is called once with the confirmed answers (a store
write, in `colearn questionnaire` and between the sets of `colearn run`); if `save` raises, the
form shows the error in one line and stays open with the answers kept.

Two layouts, switchable with `tab` at any time: one item at a time (`item`, the default) and
all on one page (`page`). Keys: 1..7 answer the current item (and move on), left/right or
up/down move back and forward, enter on the review confirms, ctrl+s confirms from anywhere once
everything is answered. A mouse click on a point answers that item.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, ClassVar

from rich.text import Text
from textual import events, on
from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical, VerticalScroll
from textual.css.query import NoMatches
from textual.message import Message
from textual.reactive import reactive
from textual.screen import Screen
from textual.widget import Widget
from textual.widgets import Button, Footer, Static

from colearn_cli.core.questionnaire import Item, Questionnaire, Scale

if TYPE_CHECKING:
    from colearn_cli.store import Store

ITEM = "item"
PAGE = "page"
LAYOUTS = (ITEM, PAGE)

Answers = tuple[int, ...]
SaveAnswers = Callable[[Answers], None]


class Points(Widget, can_focus=False):
    """The scale's points for one item, drawn by one widget: a click on a point answers the item.

    (Seven buttons per item made the form 150 widgets, restyled on every key: about 0.25 s a key
    on a busy machine. One widget per item draws the same cells.)"""

    COMPONENT_CLASSES: ClassVar[set[str]] = {"points--point", "points--chosen"}
    DEFAULT_CSS = """
    Points { height: 4; }
    Points > .points--point { background: $boost; }
    Points > .points--chosen { background: $primary; color: $text; text-style: bold; }
    """
    GAP = 1

    value: reactive[int | None] = reactive(None)

    class Clicked(Message):
        def __init__(self, value: int) -> None:
            super().__init__()
            self.value = value

    def __init__(self, item_id: int, scale: Scale) -> None:
        super().__init__(id=f"q{item_id}-points", classes="points")
        self.scale = scale

    def _cell_width(self) -> int:
        n = len(self.scale.points)
        return max(1, (self.size.width - self.GAP * (n - 1)) // n)

    def offset_of(self, value: int) -> tuple[int, int]:
        """Where (x, y within the widget) the point `value` is drawn: its cell's middle."""
        index = self.scale.points.index(value)
        cell = self._cell_width()
        return index * (cell + self.GAP) + cell // 2, 0

    def render(self) -> Text:
        cell = self._cell_width()
        plain = self.get_component_rich_style("points--point")
        chosen = self.get_component_rich_style("points--chosen")
        rows = [Text() for _ in range(4)]  # the number and up to three lines of its label
        for index, value in enumerate(self.scale.points):
            style = chosen if value == self.value else plain
            words = textwrap.wrap(self.scale.label(value), cell) or [""]
            lines = [str(value), *words[:3]]
            for row, line in zip(rows, lines + [""] * (4 - len(lines))):
                if index:
                    row.append(" " * self.GAP)
                row.append(line[:cell].center(cell), style)
        return Text("\n").join(rows)

    def on_click(self, event: events.Click) -> None:
        event.stop()
        cell = self._cell_width()
        index, within = divmod(event.x, cell + self.GAP)
        if within < cell and 0 <= index < len(self.scale.points):
            self.post_message(self.Clicked(self.scale.points[index]))


class ItemRow(Vertical):
    """One statement with its seven points; highlights the chosen point."""

    class Answered(Message):
        def __init__(self, item_id: int, value: int) -> None:
            super().__init__()
            self.item_id = item_id
            self.value = value

    value: reactive[int | None] = reactive(None)

    def __init__(self, item: Item, scale: Scale, number_of: int) -> None:
        super().__init__(id=f"item-{item.id}", classes="item-row")
        self.item = item
        self.scale = scale
        self.number_of = number_of

    def compose(self) -> ComposeResult:
        yield Static(f"Statement {self.item.id} of {self.number_of}", classes="item-number")
        yield Static(self.item.text, classes="item-text")
        yield Points(self.item.id, self.scale)

    def watch_value(self, value: int | None) -> None:
        if self.is_mounted:
            self.query_one(Points).value = value
        self.set_class(value is not None, "answered")

    def on_mount(self) -> None:
        self.query_one(Points).value = self.value

    @on(Points.Clicked)
    def _clicked(self, event: Points.Clicked) -> None:
        event.stop()
        self.post_message(self.Answered(self.item.id, event.value))


#: the form's style sheet: one item at a time (layout-item) or all on one page (layout-page)
QUESTIONNAIRE_CSS = """
    QuestionnaireScreen { align: center top; }
    #q-header { height: auto; padding: 0 1; background: $boost; }
    #q-instructions { height: auto; padding: 0 1; color: $text-muted; }
    #q-items { height: 1fr; padding: 0 1; align-horizontal: center; }
    /* one statement at a time: in the middle of a tall screen, not under the header */
    QuestionnaireScreen.layout-item #q-items { align-vertical: middle; }
    /* on a wide screen the seven points stay close enough to read as one scale */
    .item-row, #q-review { max-width: 140; }
    .item-row { height: auto; margin: 1 0 0 0; padding: 0 1; border: round $panel; }
    .item-row.current { border: round $accent; }
    .item-row.answered .item-number { color: $success; }
    .item-number { color: $text-muted; }
    .item-text { text-style: bold; padding: 0 0 1 0; }
    QuestionnaireScreen.layout-item .item-row { display: none; }
    QuestionnaireScreen.layout-item .item-row.current { display: block; }
    QuestionnaireScreen.layout-item.reviewing .item-row.current { display: none; }
    #q-review { height: auto; display: none; padding: 1 2; border: round $accent; }
    QuestionnaireScreen.reviewing #q-review { display: block; }
    QuestionnaireScreen.layout-page #q-review { display: block; }
    #q-status { height: auto; padding: 0 1; }
    #q-error { height: auto; padding: 0 1; color: $error; }
    #q-confirm { margin: 1 0 0 0; }
    """


class QuestionnaireScreen(Screen[Answers | None]):
    """The questionnaire for one participant and set; dismisses with the confirmed answers."""

    DEFAULT_CSS = QUESTIONNAIRE_CSS

    BINDINGS: ClassVar[list[BindingType]] = [
        *(Binding(str(n), f"answer({n})", show=False) for n in range(1, 10)),
        Binding("left,up", "back", "Back"),
        Binding("right,down", "forward", "Forward"),
        Binding("enter", "enter", "Next / confirm", show=False),
        Binding("ctrl+s", "confirm", "Save"),
        Binding("tab", "toggle_layout", "One item / all", priority=True),
        Binding("escape", "cancel", "Cancel"),
    ]

    current: reactive[int] = reactive(0)  # index into the items; == n_items means the review
    form_layout: reactive[str] = reactive(ITEM)

    def __init__(
        self,
        questionnaire: Questionnaire,
        *,
        participant: str,
        set_no: int,
        save: SaveAnswers | None = None,
        layout: str = ITEM,
        initial: Sequence[int | None] | None = None,
        allow_cancel: bool = True,
        name: str | None = None,
    ) -> None:
        super().__init__(name=name)
        if layout not in LAYOUTS:
            raise ValueError(f"layout {layout!r}: allowed {', '.join(LAYOUTS)}")
        self.questionnaire = questionnaire
        self.participant = participant
        self.set_no = set_no
        self._save = save
        self._allow_cancel = allow_cancel
        n = questionnaire.n_items
        self.answers: list[int | None] = list(initial) if initial is not None else [None] * n
        if len(self.answers) != n:
            raise ValueError(f"initial answers: expected {n}, got {len(self.answers)}")
        self.saved: Answers | None = None
        self.set_reactive(QuestionnaireScreen.form_layout, layout)

    # --- composition -----------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        q = self.questionnaire
        yield Static(
            f"{q.title} — participant {self.participant}, after set {self.set_no}", id="q-header"
        )
        if q.instructions:
            yield Static(q.instructions, id="q-instructions")
        items = VerticalScroll(id="q-items")
        items.can_focus = False  # the arrows move between statements; the wheel still scrolls
        with items:
            for item in q.items:
                yield ItemRow(item, q.scale, q.n_items)
            with Vertical(id="q-review"):
                yield Static("", id="q-summary")
                yield Button("Confirm and save", id="q-confirm", variant="success", disabled=True)
        yield Static("", id="q-status")
        yield Static("", id="q-error")
        yield Footer()

    def on_mount(self) -> None:
        if not self._live:
            return
        try:
            for row, value in zip(self.query(ItemRow), self.answers):
                row.value = value
            self._apply_layout()
            self._refresh()
        except NoMatches:
            if self._live:
                raise  # a real bug, not the closing window
            # the screen started going away while this ran: nothing left to fill in

    @property
    def _live(self) -> bool:
        """Whether the form's widgets are there to query. When the app exits (e.g. the console
        quits right at a set boundary) or the screen is popped while the form is still mounting,
        Mount still arrives, with the children removed or being removed: the app is exiting
        (is_attached is False) or the screen has left the stack (and is pruning its children),
        and a query_one would raise NoMatches."""
        return (
            self.is_attached
            and self in self.app.screen_stack
            and not getattr(self, "_pruning", False)
        )  # Textual's flag while removing the children

    # --- state -----------------------------------------------------------------------------

    @property
    def n_items(self) -> int:
        return self.questionnaire.n_items

    @property
    def complete(self) -> bool:
        return all(a is not None for a in self.answers)

    @property
    def reviewing(self) -> bool:
        return self.current >= self.n_items

    def watch_current(self) -> None:
        if self.is_mounted:
            self._refresh()

    def watch_form_layout(self) -> None:
        if self.is_mounted:
            self._apply_layout()
            self._refresh()

    def _apply_layout(self) -> None:
        for name in LAYOUTS:
            self.set_class(self.form_layout == name, f"layout-{name}")

    def _refresh(self) -> None:
        if not self._live:
            return
        try:
            self._draw()
        except NoMatches:
            if self._live:
                raise

    def _draw(self) -> None:
        self.set_class(self.reviewing, "reviewing")
        for index, row in enumerate(self.query(ItemRow)):
            row.set_class(index == self.current, "current")
        answered = sum(a is not None for a in self.answers)
        where = "review" if self.reviewing else f"statement {self.current + 1} of {self.n_items}"
        self.query_one("#q-status", Static).update(
            f"{answered} of {self.n_items} answered — {where}. "
            "1..7 answer, ←/→ back and forward, tab switches layout."
        )
        self.query_one("#q-summary", Static).update(self._summary())
        self.query_one("#q-confirm", Button).disabled = not self.complete
        if self.reviewing:
            self.query_one("#q-review").scroll_visible(animate=False)
        else:
            self.query_one(f"#item-{self.questionnaire.items[self.current].id}").scroll_visible(
                animate=False
            )

    def _summary(self) -> str:
        scale = self.questionnaire.scale
        lines = ["Your answers (←/→ or click a statement's point to change one):"]
        for item, value in zip(self.questionnaire.items, self.answers):
            shown = f"{value} {scale.label(value)}" if value is not None else "— not answered —"
            lines.append(f"{item.id:>2}. {item.text}: {shown}")
        missing = [
            str(item.id) for item, a in zip(self.questionnaire.items, self.answers) if a is None
        ]
        lines.append("")
        lines.append(
            "Press enter or Confirm to save."
            if not missing
            else f"Still to answer: {', '.join(missing)}."
        )
        return "\n".join(lines)

    def _set_answer(self, index: int, value: int) -> None:
        self.answers[index] = value
        self.query(ItemRow)[index].value = value
        self.query_one("#q-error", Static).update("")
        # move on to the next unanswered statement, or the review when none is left
        following = [i for i in range(index + 1, self.n_items) if self.answers[i] is None]
        earlier = [i for i in range(self.n_items) if self.answers[i] is None]
        now = following[0] if following else (earlier[0] if earlier else self.n_items)
        if now == self.current:
            self._refresh()  # the same statement, a new answer: watch_current does not draw
        self.current = now

    # --- actions ---------------------------------------------------------------------------

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "cancel":
            return self._allow_cancel
        if action == "confirm":
            return True if self.complete else None  # shown greyed out until everything is answered
        return True

    def action_answer(self, value: int) -> None:
        scale = self.questionnaire.scale
        if self.reviewing or not scale.min <= value <= scale.max:
            return
        self._set_answer(self.current, value)

    @on(ItemRow.Answered)
    def _clicked(self, event: ItemRow.Answered) -> None:
        self._set_answer(event.item_id - 1, event.value)

    def action_back(self) -> None:
        self.current = max(0, self.current - 1)

    def action_forward(self) -> None:
        self.current = min(self.n_items, self.current + 1)

    def action_enter(self) -> None:
        if self.reviewing:
            self.action_confirm()
        else:
            self.action_forward()

    def action_toggle_layout(self) -> None:
        self.form_layout = PAGE if self.form_layout == ITEM else ITEM

    @on(Button.Pressed, "#q-confirm")
    def _confirm_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        self.action_confirm()

    def action_confirm(self) -> None:
        if self.saved is not None:  # a second enter while the screen closes must not save twice
            return
        if not self.complete:
            missing = [str(i + 1) for i, a in enumerate(self.answers) if a is None]
            self.query_one("#q-error", Static).update(
                f"Not saved: statements {', '.join(missing)} are unanswered."
            )
            return
        answers: Answers = tuple(int(a) for a in self.answers if a is not None)
        if self._save is not None:
            try:
                self._save(answers)
            except Exception as exc:  # the store refused: keep the form and the answers
                self.query_one("#q-error", Static).update(f"Not saved: {exc}")
                return
        self.saved = answers
        self.dismiss(answers)

    def action_cancel(self) -> None:
        self.dismiss(None)


def questionnaire_screen(
    store: Store,
    participant: str,
    set_no: int,
    *,
    replace: bool = False,
    layout: str = ITEM,
    allow_cancel: bool = True,
) -> QuestionnaireScreen:
    """The form wired to the store, for `colearn questionnaire` and between the sets of `colearn run`.

    Raises StoreError at once (before the participant answers anything) if the answers could
    not be stored: unknown participant, a set not done, or already answered without `replace`.
    """
    from colearn_cli.store import questionnaire as qs

    questionnaire = qs.questionnaire_for(store, participant)
    qs.check_can_answer(store, participant, set_no, replace=replace)

    def save(answers: Answers) -> None:
        qs.record_questionnaire(store, participant, set_no, questionnaire, answers, replace=replace)

    return QuestionnaireScreen(
        questionnaire,
        participant=participant,
        set_no=set_no,
        save=save,
        layout=layout,
        allow_cancel=allow_cancel,
    )


class QuestionnaireApp(App[Answers | None]):
    """`colearn questionnaire` without --answers: the form alone, exits after saving."""

    TITLE = "colearn questionnaire"

    def __init__(
        self,
        questionnaire: Questionnaire | None = None,
        *,
        participant: str = "",
        set_no: int = 0,
        save: SaveAnswers | None = None,
        layout: str = ITEM,
        screen: QuestionnaireScreen | None = None,
    ) -> None:
        super().__init__()
        if screen is None:
            if questionnaire is None:
                raise ValueError("QuestionnaireApp needs a questionnaire or a screen")
            screen = QuestionnaireScreen(
                questionnaire, participant=participant, set_no=set_no, save=save, layout=layout
            )
        self._form = screen

    def on_mount(self) -> None:
        self.push_screen(self._form, self.exit)
