"""The sweep report's figures: the CI whiskers of bounded measures (percentages, shares, counts)
stop at the measure's range and the footnote says so; summary.csv keeps the t interval as computed."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.figure
import pytest
from matplotlib.collections import LineCollection

from colearn_cli.sweeps.measures import MEASURES
from colearn_cli.sweeps.report import SweepRuns, summarize, write_report

# three runs a cell: few runs, so the t interval of a high mean passes 100 % (and of a low share 0)
VALUES = {
    ("a", "puller"): {
        "final_performance": [75.0, 100.0, 100.0],
        "robot_liability_share": [0.1, 0.0, 0.6],
    },
    ("a", "switcher"): {
        "final_performance": [50.0, 60.0, 70.0],
        "robot_liability_share": [0.4, 0.5, 0.6],
    },
    ("b", "puller"): {
        "final_performance": [100.0],
        "robot_liability_share": [1.0],
    },  # one run: no CI
    ("b", "switcher"): {
        "final_performance": [80.0, 90.0, 100.0],
        "robot_liability_share": [0.9, 1.0, 1.0],
    },
}


def _sweep() -> SweepRuns:
    runs = []
    for (variant, profile), measures in VALUES.items():
        for k in range(len(measures["final_performance"])):
            values: dict[str, float | None] = dict.fromkeys(MEASURES)
            values.update({m: v[k] for m, v in measures.items()})
            runs.append(
                {
                    "participant_id": f"{variant}-{profile}-{k}",
                    "variant": variant,
                    "profile": profile,
                    "seed": k,
                    "measures": values,
                }
            )
    return SweepRuns("test", ["a", "b"], ["puller", "switcher"], "b", len(runs), runs)


def _keeping_figures(monkeypatch: pytest.MonkeyPatch) -> dict[str, matplotlib.figure.Figure]:
    """The figures write_report saves from now on, by file name, to look at their artists."""
    figures: dict[str, matplotlib.figure.Figure] = {}
    save = matplotlib.figure.Figure.savefig

    def keep(self: matplotlib.figure.Figure, path: Any, *args: Any, **kwargs: Any) -> None:
        figures[Path(path).stem] = self
        save(self, path, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    return figures


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> dict[str, matplotlib.figure.Figure]:
    return _keeping_figures(monkeypatch)


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Any]:
    """(figures by name, files) of one write_report of _sweep(): the tests that read the same
    report share it (a figure a measure takes seconds to draw)."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        figures = _keeping_figures(monkeypatch)
        _, _, files = write_report(_sweep(), tmp_path_factory.mktemp("sweep-report"))
    return figures, files


def _whisker_ys(fig: matplotlib.figure.Figure) -> list[float]:
    """The y of every drawn whisker (line collections) and whisker end (markers without a line)."""
    ax = fig.axes[0]
    ys = [
        y
        for c in ax.collections
        if isinstance(c, LineCollection)
        for seg in c.get_segments()
        for _, y in seg
    ]
    ys += [
        float(y)
        for line in ax.get_lines()
        if line.get_linestyle() in ("None", "none", "")
        for y in line.get_ydata()
    ]
    return ys


def _footnote(fig: matplotlib.figure.Figure) -> str:
    return " ".join(" ".join(t.get_text() for t in fig.texts).split())  # unwrapped


def test_percentage_and_share_whiskers_stop_at_their_range(reported) -> None:
    summary = {(s.variant, s.profile, s.measure): s for s in summarize(_sweep())}
    assert summary[("a", "puller", "final_performance")].ci_hi > 100  # what is to be clipped
    assert summary[("a", "puller", "robot_liability_share")].ci_lo < 0
    drawn, _ = reported
    perf = _whisker_ys(drawn["final_performance"])
    assert perf and max(perf) == pytest.approx(100.0) and min(perf) >= 0.0
    share = _whisker_ys(drawn["robot_liability_share"])
    assert share and min(share) == pytest.approx(0.0) and max(share) <= 1.0
    for name in ("final_performance", "robot_liability_share"):
        note = _footnote(drawn[name])
        assert (
            "clipped to the measure's range" in note
            and "summary.csv keeps the interval unclipped" in note
        )
        assert "one run, no interval" in note  # variant b, puller: a bar without a whisker
    assert "[0, 100] %" in _footnote(drawn["final_performance"])
    assert "[0, 1]" in _footnote(drawn["robot_liability_share"])


def test_the_stored_interval_is_not_clipped(reported) -> None:
    _, files = reported
    rows = {
        (r["variant"], r["profile"], r["measure"]): r
        for r in csv.DictReader(files.summary_csv.open())
    }
    assert float(rows[("a", "puller", "final_performance")]["ci_hi"]) > 100
    assert float(rows[("a", "puller", "robot_liability_share")]["ci_lo"]) < 0
    assert rows[("b", "puller", "final_performance")]["ci_lo"] == ""  # one run: no interval


def test_a_figure_without_clipping_has_no_footnote(tmp_path: Path, drawn) -> None:
    sweep = _sweep()
    inside = SweepRuns(
        sweep.name,
        ["a"],
        ["switcher"],
        None,
        3,
        [r for r in sweep.runs if (r["variant"], r["profile"]) == ("a", "switcher")],
    )
    write_report(inside, tmp_path)
    assert _footnote(drawn["final_performance"]) == ""
    ys = _whisker_ys(drawn["final_performance"])
    assert min(ys) < 50 and max(ys) > 70  # the whole interval, 60 +- 24.8
