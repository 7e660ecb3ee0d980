"""The console at 100x30, 120x40 and 200x60 after a seeded first set: nothing cut (the set
clock's three rows of digits, every Q column, every log column, the P plot or the way to it),
and a snapshot at each size. Regenerate after a deliberate change with
`pytest --snapshot-update tests/tui/test_console_sizes.py`."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from colearn_cli.core.spaces import ACTIONS
from colearn_cli.live.runner import WAITING
from colearn_cli.tui.console import make_console
from colearn_cli.tui.panels.log import COLUMNS
from colearn_cli.tui.questionnaire import QuestionnaireScreen
from tests.tui.console_setup import live_run, until

SIZES = [(100, 30), (120, 40), (200, 60)]
CELL_WIDTH = 12.2  # Rich's SVG export: x of a terminal cell


def screen_text(app) -> list[str]:  # noqa: ANN001
    """The screen as lines of text, from the same SVG the snapshot stores."""
    svg = app.export_screenshot()
    rows: dict[float, list[tuple[float, str]]] = {}
    for attrs, text in re.findall(r"<text([^>]*)>(.*?)</text>", svg, re.S):
        x, y = re.search(r'\bx="([\d.]+)"', attrs), re.search(r'\by="([\d.]+)"', attrs)
        if x and y:
            rows.setdefault(float(y.group(1)), []).append((float(x.group(1)), text))
    unescape = {"&#160;": " ", "&amp;": "&", "&lt;": "<", "&gt;": ">"}
    out = []
    for _, cells in sorted(rows.items()):
        line = ""
        for x, t in sorted(cells):
            for k, v in unescape.items():
                t = t.replace(k, v)
            line = line.ljust(round(x / CELL_WIDTH)) + t  # blank cells are not in the SVG
        out.append(line)
    return out


async def first_set(pilot) -> None:  # noqa: ANN001
    app = pilot.app
    run = app.live
    await until(pilot, lambda: run.state == WAITING)
    await pilot.press("space")
    await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
    await pilot.press(*"556565655454645", "enter")
    await until(
        pilot, lambda: run.state == WAITING and app.set_index == 2 and len(app.screen_stack) == 1
    )
    await pilot.pause(0.2)


def cut_at_this_size(lines: list[str]) -> None:
    """Nothing cut: the set clock's three rows of digits, every Q column, every log column,
    the P plot or the way to it, the set clock and the prompt line."""
    text = "\n".join(lines)
    label = next(i for i, line in enumerate(lines) if "of 2 · left" in line)
    digits = [line[1:22] for line in lines[label + 1 : label + 4]]  # the three rows of Digits
    assert all(re.search(r"[╭╮╰╯│╶╴┤├┘└┐┌─]", d.replace("│ ", "", 1)) for d in digits), digits
    assert lines[label + 4].startswith("╰"), "the set clock's box closes under its 3rd row"
    for action in ACTIONS:  # every Q column, open_full the widest of the transfer table
        assert re.search(rf"\b{action}\b", text), action
    header = next(line for line in lines if "outcome" in line and "liability" in line)
    for column in COLUMNS:
        assert column in header, column
    assert "P = Q(drop) - Q(serve)" in text or "f: figures, P plot" in text
    assert "Set 2 of 2" in text and "▶" in text  # the set clock and the prompt line


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_console_snapshot_at_this_size(snap_compare, tmp_path: Path, size) -> None:  # noqa: ANN001
    # one run of the seeded first set serves both checks (it is the same run either way): the
    # screen as it stands when the snapshot is taken is checked for anything cut, then compared
    run = live_run(tmp_path, human="taker", seed=11)
    lines: list[str] = []

    async def first_set_then_read(pilot) -> None:  # noqa: ANN001
        await first_set(pilot)
        lines.extend(screen_text(pilot.app))

    try:
        same = snap_compare(make_console(run), terminal_size=size, run_before=first_set_then_read)
    finally:
        run.close()
    cut_at_this_size(lines)
    assert same


async def test_the_log_pane_grows_with_the_screen_as_the_q_tables_do(tmp_path: Path) -> None:
    from colearn_cli.tui.panels.log import EpisodeLog

    widths = {}
    for size in [(100, 30), (160, 50), (200, 60)]:
        (tmp_path / str(size[0])).mkdir()
        run = live_run(tmp_path / str(size[0]), human="taker", seed=11)
        app = make_console(run)
        try:
            async with app.run_test(size=size) as pilot:
                await until(pilot, lambda: run.state == WAITING)  # noqa: B023
                await pilot.pause()
                widths[size[0]] = app.query_one(EpisodeLog).size.width
                side = app.query_one("#side").size.width
                assert side >= 27, (size, side)  # the per-set table and the P plot keep room
        finally:
            run.close()
    # at 100 columns the log keeps its natural width; from 160 it takes a growing share
    assert widths[100] < widths[160] < widths[200], widths
    assert widths[200] >= 200 * 0.45, widths
