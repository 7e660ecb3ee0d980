"""The terminal plots of a participant's figures, for the console."""

from __future__ import annotations

from pathlib import Path

import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.report import ParticipantData, load_participant
from colearn_cli.simulate import simulate
from colearn_cli.store import Store
from colearn_cli.tui.plots import FigurePlot, ParticipantPlots, PlotsApp, strip_text


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> ParticipantData:
    db = tmp_path_factory.mktemp("plots") / "study.db"
    with Store(db) as store:
        runs = simulate(store, load_protocol("quick"), ["switcher"], participants=1, seed=9)
        return load_participant(store, runs[0].participant_id)


def test_the_strip_has_a_row_per_set_and_a_dot_per_episode(data: ParticipantData) -> None:
    lines = strip_text(data).plain.splitlines()
    rows = [line for line in lines if line.startswith("set ")]
    assert len(rows) == len(data.sets)
    assert sum(row.count("●") + row.count("x") for row in rows) == len(data.episodes)


async def test_the_screen_draws_four_plots_and_reloads(data: ParticipantData) -> None:
    loads: list[int] = []

    def load() -> ParticipantData:
        loads.append(1)
        return data

    app = PlotsApp(load)
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        plots = app.screen.query_one(ParticipantPlots)
        assert len(plots.query(FigurePlot)) == 4
        assert data.pid in str(plots.query_one("#plots-title").render())
        await pilot.press("r")
        assert len(loads) == 2
        await pilot.press("escape")
        await pilot.pause()
    assert app.return_value is None and not app.is_running
