"""The terminal plots of a participant's figures, for the console."""

from __future__ import annotations

from pathlib import Path

import pytest

from colearn_cli.analysis.report import ParticipantData, load_participant
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.sweeps.simulate import simulate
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


def _plain(plot: FigurePlot) -> str:
    return plot.render().plain  # type: ignore[union-attr]  # plotext's figure as text


async def test_a_participant_with_no_episodes_yet_shows_a_message_in_every_plot() -> None:
    # plotext raised an IndexError building a legend whose series had no finite point
    store = Store(memory=True)
    store.add_participant(
        "P-EMPTY", protocol_name="quick", protocol_values={"sets": 3}, layout="phase27"
    )
    empty = load_participant(store, "P-EMPTY")
    assert empty.episodes == []
    app = PlotsApp(lambda: empty)
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        plots = app.screen.query_one(ParticipantPlots)
        assert "no episodes yet" in str(plots.query_one("#plots-title").render())
        for plot in plots.query(FigurePlot):
            assert "no episodes yet" in _plain(plot), plot.id
        await pilot.press("r")
        await pilot.pause()
        await pilot.press("escape")
        await pilot.pause()
    assert not app.is_running


async def test_a_flat_q_table_has_no_p_s_and_says_so(tmp_path: Path) -> None:
    protocol = load_protocol("quick").with_overrides({"decomposition": False})
    with Store(tmp_path / "flat.db") as store:
        runs = simulate(store, protocol, ["switcher"], participants=1, seed=9)
        flat = load_participant(store, runs[0].participant_id)
    assert flat.episodes and all(e["p_palm_up"] is None for e in flat.episodes)
    app = PlotsApp(lambda: flat)
    async with app.run_test(size=(160, 50)) as pilot:
        await pilot.pause()
        plots = app.screen.query_one(ParticipantPlots)
        assert "flat Q-table" in _plain(plots.query_one("#plot-preference", FigurePlot))
        assert "no episodes yet" not in _plain(plots.query_one("#plot-performance", FigurePlot))
        await pilot.press("escape")
        await pilot.pause()
    assert not app.is_running
