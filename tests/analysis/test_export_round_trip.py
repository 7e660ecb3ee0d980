"""The full export: every table read back by pandas without options equals the database."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from colearn_cli.analysis.codebook import FILES
from colearn_cli.analysis.export import export
from colearn_cli.analysis.export_tables import escape_formula, unescape_formula
from colearn_cli.cli.main import app
from colearn_cli.core.interview import Note, load_interview
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.questionnaire import load_questionnaire
from colearn_cli.store import Store
from colearn_cli.store import questionnaire as qs
from colearn_cli.sweeps.simulate import simulate

Q = load_questionnaire()
I = load_interview()
ANSWERS = {1: [4] * 15, 2: [7] * 15, 3: [7, 6, 5, 4, 3, 2, 1, 7, 6, 5, 4, 3, 2, 1, 7], 4: [1] * 15}
NASTY = '=HYPERLINK("http://x")'


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    db = tmp_path_factory.mktemp("study") / "study.db"
    with Store(db) as store:
        runs = simulate(
            store, load_protocol("quick"), ["puller", "overloaded"], participants=2, seed=11
        )
        pids = [r.participant_id for r in runs]
        for set_index, raw in ANSWERS.items():
            qs.record_questionnaire(store, pids[0], set_index, Q, raw)
        qs.record_questionnaire(store, pids[1], 1, Q, [5] * 15, source=qs.PAPER)
        qs.save_interview_note(
            store, pids[0], I, Note("Q1", NASTY, '-pulled, then waited\nsecond line, "quoted"')
        )
        qs.save_interview_note(store, pids[0], I, Note("Q2", "took from the half-open hand", ""))
        store.add_note(
            pids[0], "@robot slow in set 2", set_index=2, episode=3, wall=1.7e9, mono=12.5
        )
        failure = next(e for pid in pids for e in store.episodes(pid) if e["outcome"] == "failure")
        store.override_liability(
            failure["participant_id"], failure["episode"], "robot", "+ it let go early"
        )
        # the game's table (migration 0004 of the game issue), as the game link writes it
        store.conn.execute(
            "INSERT INTO game_events (participant_id, episode, seq, type, t_monotonic, t_wall, payload)"
            " VALUES (?, 1, 1, 'hello', 3.5, 1.7e9, ?)",
            (pids[0], json.dumps({"mode": "play"})),
        )
    return db, pids


@pytest.fixture(scope="module")
def exported(
    study: tuple[Path, list[str]], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    db, _ = study
    plain, full = tmp_path_factory.mktemp("plain"), tmp_path_factory.mktemp("full")
    with Store(db) as store:
        export(store, plain)
        export(store, full, include_free_text=True)
    return {"plain": plain, "full": full}


EXPECTED_FILES = {
    "participants.csv",
    "protocol_values.csv",
    "sessions.csv",
    "sets.csv",
    "set_measures.csv",
    "episodes.csv",
    "steps.csv",
    "qvalues.csv",
    "epsilon.csv",
    "pauses.csv",
    "game_events.csv",
    "questionnaire_items.csv",
    "questionnaire_scores.csv",
    "interviews.csv",
    "notes.csv",
    "liability_overrides.csv",
    "codebook.csv",
}


def test_every_table_of_issue_5_is_written_and_readable_by_pandas(
    exported: dict[str, Path],
) -> None:
    for folder in exported.values():
        assert {p.name for p in folder.glob("*.csv")} == EXPECTED_FILES
        for path in folder.glob("*.csv"):
            pd.read_csv(path)  # no options


def test_the_codebook_describes_every_column_written(exported: dict[str, Path]) -> None:
    for folder in exported.values():
        book = pd.read_csv(folder / "codebook.csv")
        written = {
            (p.name, c)
            for p in folder.glob("*.csv")
            if p.name != "codebook.csv"
            for c in pd.read_csv(p).columns
        }
        assert set(zip(book["file"], book["column"])) == written
        assert book["description"].notna().all() and book["unit"].notna().all()


def test_episodes_steps_and_epsilon_equal_the_database(
    study: tuple[Path, list[str]], exported: dict[str, Path]
) -> None:
    db, pids = study
    with Store(db) as store:
        rows = store.episodes_with_overrides()
        n_steps = store.conn.execute("SELECT COUNT(*) FROM steps").fetchone()[0]
    episodes = pd.read_csv(exported["plain"] / "episodes.csv")
    assert len(episodes) == len(rows)
    assert episodes["score"].tolist() == pytest.approx([r["score"] for r in rows])
    assert episodes["strategy"].fillna("").tolist() == [r["strategy"] or "" for r in rows]
    assert episodes["liability_override"].notna().sum() == 1
    assert len(pd.read_csv(exported["plain"] / "steps.csv")) == n_steps
    eps = pd.read_csv(exported["plain"] / "epsilon.csv")
    assert eps["epsilon_after"].tolist() == pytest.approx([r["epsilon_after"] for r in rows])
    assert set(pd.read_csv(exported["plain"] / "participants.csv")["participant"]) == set(pids)


def test_questionnaire_items_and_scores_equal_the_database(
    study: tuple[Path, list[str]], exported: dict[str, Path]
) -> None:
    db, pids = study
    items = pd.read_csv(exported["plain"] / "questionnaire_items.csv")
    with Store(db) as store:
        answers = qs.questionnaire_answers(store)
        scores = qs.questionnaire_scores(store)
    assert len(items) == len(answers) == 5 * 15
    assert items["raw"].tolist() == [a["raw"] for a in answers]
    assert items["scored"].tolist() == [a["scored"] for a in answers]
    assert items.loc[items["item"] == 10, "reversed"].eq(1).all()
    assert (
        items.loc[items["item"] == 8, "subscales"]
        .eq("trust_in_robot;positive_teammate_traits")
        .all()
    )
    table = pd.read_csv(exported["plain"] / "questionnaire_scores.csv")
    assert len(table) == len(scores) == 5
    for _, row in table.iterrows():
        stored = scores[(row["participant"], int(row["set"]))]
        for key, value in stored.items():
            assert row[key] == pytest.approx(value)
    first = table[(table["participant"] == pids[0]) & (table["set"] == 3)].iloc[0]
    assert first["overall"] == pytest.approx(89 / 18)  # the hand-worked pattern of the core tests
    measures = pd.read_csv(exported["plain"] / "set_measures.csv")
    assert (
        measures.loc[
            (measures["participant"] == pids[0]) & (measures["set"] == 1), "overall_perception"
        ].item()
        == 4.0
    )


def test_free_text_is_left_out_by_default(exported: dict[str, Path]) -> None:
    plain = exported["plain"]
    for name, columns in FILES.items():
        free = {c for c, col in columns.items() if col.free_text}
        if free and (plain / name).exists():
            assert not free & set(pd.read_csv(plain / name).columns), name
    interviews = pd.read_csv(plain / "interviews.csv")
    assert interviews["text_chars"].tolist() == [len(NASTY), len("took from the half-open hand")]
    assert NASTY not in (plain / "interviews.csv").read_text(encoding="utf-8")


def test_free_text_is_exported_on_request_and_escaped_against_formulas(
    study: tuple[Path, list[str]], exported: dict[str, Path]
) -> None:
    db, pids = study
    full = exported["full"]
    interviews = pd.read_csv(full / "interviews.csv")
    q1 = interviews[interviews["question"] == "Q1"].iloc[0]
    assert q1["text"] == "'" + NASTY and q1["followup"].startswith("'-pulled")
    assert unescape_formula(q1["text"]) == NASTY
    assert unescape_formula(q1["followup"]) == '-pulled, then waited\nsecond line, "quoted"'
    notes = pd.read_csv(full / "notes.csv")
    assert notes["text"].tolist() == ["'@robot slow in set 2"]
    reasons = pd.read_csv(full / "liability_overrides.csv")
    assert reasons["reason"].tolist() == ["'+ it let go early"]
    # negative numbers are numbers, not formulas
    episodes = pd.read_csv(full / "episodes.csv")
    assert (episodes["score"] == -10).any() and episodes["score"].dtype.kind == "f"


def test_game_events_are_exported_when_the_table_exists(exported: dict[str, Path]) -> None:
    events = pd.read_csv(exported["plain"] / "game_events.csv")
    assert list(events.columns) == [
        "participant",
        "episode",
        "seq",
        "type",
        "t_monotonic",
        "t_wall",
        "payload",
    ]
    assert json.loads(events["payload"][0]) == {"mode": "play"}


def test_one_participant_only(study: tuple[Path, list[str]], tmp_path: Path) -> None:
    db, pids = study
    result = CliRunner().invoke(
        app, ["export", "--db", str(db), "--out", str(tmp_path), "--participant", pids[1]]
    )
    assert result.exit_code == 0, result.output
    for name in ("episodes.csv", "questionnaire_items.csv", "sets.csv"):
        assert set(pd.read_csv(tmp_path / name)["participant"]) == {pids[1]}
    assert "text" not in pd.read_csv(tmp_path / "notes.csv").columns


@pytest.mark.parametrize("text", ["=1+1", "+1", "-1", "@SUM(A1)", "\tx", "\rx"])
def test_formula_starts_are_escaped_and_unescaped(text: str) -> None:
    assert escape_formula(text) == "'" + text and unescape_formula(escape_formula(text)) == text


def test_numbers_and_plain_text_are_left_alone() -> None:
    assert escape_formula(-10.0) == -10.0 and escape_formula("took it") == "took it"
    assert unescape_formula("'quoted") == "'quoted" and escape_formula("'quoted") == "'quoted"
    assert escape_formula("'=x") == "''=x"


@given(st.text())
def test_escaping_any_text_is_undone_exactly_and_leaves_no_formula_start(text: str) -> None:
    escaped = escape_formula(text)
    assert unescape_formula(escaped) == text
    assert not str(escaped).startswith(("=", "+", "-", "@", "\t", "\r"))


def test_a_sweep_sized_study_exports(tmp_path: Path) -> None:
    # more participants than SQLite allows bound variables in one IN (...) on old builds
    store = Store(memory=True)
    with store.atomic():
        for i in range(1200):
            store.add_participant(
                f"P-{i:04d}", protocol_name="thesis", protocol_values={"sets": 4}, layout="phase27"
            )
    counts = export(store, tmp_path)
    assert counts["participants.csv"] == 1200 and counts["protocol_values.csv"] == 1200
