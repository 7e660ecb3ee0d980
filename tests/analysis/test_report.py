"""`colearn report` draws every figure of the thesis for a simulated study, and a summary with R1..R5."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.analysis.report import (
    FIGURES,
    ParticipantData,
    indicators,
    load_participant,
    strip_category,
)
from colearn_cli.cli.main import app
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.questionnaire import load_questionnaire
from colearn_cli.store import Store
from colearn_cli.store import questionnaire as qs
from colearn_cli.sweeps.simulate import simulate

runner = CliRunner()
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    db = tmp_path_factory.mktemp("report") / "study.db"
    q = load_questionnaire()
    with Store(db) as store:
        runs = simulate(
            store,
            load_protocol("quick"),
            ["puller", "overloaded", "switcher"],
            participants=3,
            seed=4,
        )
        pids = [r.participant_id for r in runs]
        for s in (1, 2, 3, 4):
            qs.record_questionnaire(store, pids[0], s, q, [min(7, 2 + s)] * 15)
        qs.record_questionnaire(store, pids[1], 1, q, [4] * 15)
    return db, pids


def _check_figure(path: Path, min_width: int = 600) -> None:
    width, height = png_size(path)
    assert width >= min_width and 300 <= height <= 4000, (path, width, height)
    assert 10_000 < path.stat().st_size < 3_000_000, path


def test_every_figure_for_every_participant_and_the_study(
    study: tuple[Path, list[str]], tmp_path: Path
) -> None:
    db, pids = study
    result = runner.invoke(app, ["report", "--db", str(db), "--out", str(tmp_path), "--all"])
    assert result.exit_code == 0, result.output
    for pid in pids:
        for name in FIGURES:
            _check_figure(tmp_path / pid / name)
    for name in FIGURES:
        _check_figure(tmp_path / name, min_width=1200)  # three panels side by side
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    for requirement in ("R1", "R2", "R3", "R4", "R5"):
        assert summary.count(f"**{requirement} ") == len(pids)
    assert summary.count("| set | episodes | performance |") == len(pids)
    assert (
        "shared-goal subscale: set 1: 4.00" in summary
    )  # participant 2 answered 4s: 4.0 everywhere


def test_one_participant(study: tuple[Path, list[str]], tmp_path: Path) -> None:
    db, pids = study
    result = runner.invoke(
        app, ["report", "--db", str(db), "--out", str(tmp_path), "--participant", pids[2]]
    )
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / pids[2]).iterdir()) == sorted(FIGURES)
    assert not (tmp_path / "fig5_strategies.png").exists()  # no study panels for one participant
    assert pids[0] not in (tmp_path / "summary.md").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--participant", "P-NOBODY"], "no such participant"),
        (["--participant", "x", "--all"], "exclude each other"),
    ],
)
def test_bad_options_give_one_line_and_exit_2(
    study: tuple[Path, list[str]], tmp_path: Path, args: list[str], fragment: str
) -> None:
    db, _ = study
    result = runner.invoke(app, ["report", "--db", str(db), "--out", str(tmp_path), *args])
    assert result.exit_code == 2 and fragment in result.stderr


def test_the_indicators_use_the_stored_measures(study: tuple[Path, list[str]]) -> None:
    db, pids = study
    with Store(db) as store:
        d: ParticipantData = load_participant(store, pids[0])
    ind = indicators(d)
    assert set(ind.r1_dominant) == set(d.measures)
    # the same raw x on every item: shared goal = (item 14 reversed 8 - x, item 15 x) / 2 = 4 whatever x
    assert ind.r3_shared_goal == {1: 4.0, 2: 4.0, 3: 4.0, 4: 4.0}
    assert (
        d.perception[1]["collaboration_fluency"] == 3.0
        and d.perception[4]["collaboration_fluency"] == 6.0
    )
    assert 0.2 <= ind.r4_min_epsilon <= 1.0
    assert all(0 <= seen <= total for seen, total in ind.r5_states_seen.values())


def test_strip_categories() -> None:
    assert strip_category({"outcome": "success", "strategy": "S2"}) == "S2"
    assert (
        strip_category({"outcome": "failure", "liability": "robot", "liability_override": "human"})
        == "human"
    )
    assert strip_category({"outcome": "aborted"}) == "aborted"


def test_a_participant_without_episodes_and_a_flat_table_still_get_every_figure(
    tmp_path: Path,
) -> None:
    db = tmp_path / "edge.db"
    with Store(db) as store:
        protocol = load_protocol("quick").with_overrides({"decomposition": "false"}, origin="test")
        flat = simulate(store, protocol, ["puller"], participants=1, seed=2)[0].participant_id
        store.add_participant(
            "P-EMPTY",
            protocol_name="thesis",
            protocol_values={"sets": 4, "set_seconds": 600.0},
            layout="phase27",
        )
    out = tmp_path / "report"
    result = runner.invoke(app, ["report", "--db", str(db), "--out", str(out)])
    assert result.exit_code == 0, result.output
    for pid in (flat, "P-EMPTY"):
        for name in FIGURES:
            _check_figure(out / pid / name)
    assert "P-EMPTY (live)" in (out / "summary.md").read_text(encoding="utf-8")


def test_figure_5_counts_successes_in_good_english(study: tuple[Path, list[str]]) -> None:
    """Above each bar of Figure 5: "1 success", "4 successes" (never "successs")."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from colearn_cli.analysis.figures import draw_liability, draw_strategies

    db, pids = study
    with Store(db) as store:
        d = load_participant(store, pids[0])
    fig, (left, right) = plt.subplots(1, 2)
    try:
        draw_strategies(left, d)
        draw_liability(right, d)
        labels = [t.get_text() for t in left.texts]
        failures = [t.get_text() for t in right.texts]
    finally:
        plt.close(fig)
    expected = [
        f"{n} success" if n == 1 else f"{n} successes"
        for n in (d.measures[s].successes for s in sorted(d.measures))
    ]
    assert labels == expected and not any("successs" in t for t in labels)
    assert all(t.endswith((" failure", " failures")) for t in failures)
