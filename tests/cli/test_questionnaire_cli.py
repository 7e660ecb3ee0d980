"""`colearn questionnaire --answers` and `colearn interview --from-file`: one line and exit 2 on bad input, nothing stored."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.store import questionnaire as qs
from colearn_cli.sweeps.simulate import simulate

runner = CliRunner()


@pytest.fixture
def study(tmp_path: Path) -> tuple[Path, str]:
    db = tmp_path / "study.db"
    with Store(db) as store:
        runs = simulate(store, load_protocol("quick"), ["trainer"], participants=1, seed=5)
    return db, runs[0].participant_id


def _run(db: Path, *args: str):
    return runner.invoke(app, [*args, "--db", str(db)])


def _stored(db: Path) -> list[dict]:
    with Store(db) as store:
        return qs.questionnaire_answers(store)


GOOD = "7,6,5,4,3,2,1,7,6,5,4,3,2,1,7"


def test_a_paper_form_is_stored_and_scored(study: tuple[Path, str]) -> None:
    db, pid = study
    result = _run(db, "questionnaire", "--participant", pid, "--set", "2", "--answers", GOOD)
    assert result.exit_code == 0, result.output
    assert "Perception of shared goal" in result.output and "4.94" in result.output  # 89/18
    rows = _stored(db)
    assert [r["raw"] for r in rows] == [int(x) for x in GOOD.split(",")]
    assert {r["set_index"] for r in rows} == {2} and {r["source"] for r in rows} == {"paper"}


@pytest.mark.parametrize(
    ("answers", "fragment"),
    [
        (",".join(["4"] * 14), "got 14 answers"),
        (",".join(["4"] * 16), "got 16 answers"),
        (",".join(["0"] + ["4"] * 14), "answer 1 is 0"),
        (",".join(["4"] * 14 + ["8"]), "answer 15 is 8"),
        (",".join(["3.5"] + ["4"] * 14), "answer 1 is '3.5', not an integer"),
        (",".join(["yes"] + ["4"] * 14), "answer 1 is 'yes', not an integer"),
        ("", "no answers given"),
    ],
    ids=["14-values", "16-values", "zero", "eight", "3.5", "text", "empty"],
)
def test_every_bad_answers_form_is_refused_with_exit_2_and_nothing_stored(
    study: tuple[Path, str], answers: str, fragment: str
) -> None:
    db, pid = study
    result = _run(db, "questionnaire", "--participant", pid, "--set", "1", "--answers", answers)
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert (
        len(lines) == 1
        and lines[0].startswith("colearn: error: --answers: ")
        and fragment in lines[0]
    )
    assert "1..7" in lines[0]
    assert _stored(db) == []


def test_answering_a_set_again_needs_replace(study: tuple[Path, str]) -> None:
    db, pid = study
    assert (
        _run(
            db, "questionnaire", "-p", pid, "--set", "1", "--answers", ",".join(["4"] * 15)
        ).exit_code
        == 0
    )
    again = _run(db, "questionnaire", "-p", pid, "--set", "1", "--answers", ",".join(["5"] * 15))
    assert again.exit_code == 2 and "--replace" in again.stderr
    assert {r["raw"] for r in _stored(db)} == {4}
    replaced = _run(
        db, "questionnaire", "-p", pid, "--set", "1", "--replace", "--answers", ",".join(["5"] * 15)
    )
    assert replaced.exit_code == 0 and {r["raw"] for r in _stored(db)} == {5}


@pytest.mark.parametrize(
    ("pid", "set_no", "fragment"),
    [("P-NOBODY", "1", "unknown participant"), (None, "9", "out of range")],
)
def test_an_unknown_participant_or_set_is_refused(
    study: tuple[Path, str], pid: str | None, set_no: str, fragment: str
) -> None:
    db, known = study
    result = _run(
        db, "questionnaire", "-p", pid or known, "--set", set_no, "--answers", ",".join(["4"] * 15)
    )
    assert result.exit_code == 2 and fragment in result.stderr and _stored(db) == []


def test_interview_notes_from_a_markdown_file(study: tuple[Path, str], tmp_path: Path) -> None:
    db, pid = study
    notes = tmp_path / "notes.md"
    notes.write_text(
        f"# Interview {pid}\n\n## Q1\nTo hand over quickly.\n\n### Follow-up\nWhy? The score.\n\n## Q3\nNo.\n",
        encoding="utf-8",
    )
    result = _run(db, "interview", "-p", pid, "--from-file", str(notes))
    assert result.exit_code == 0, result.output
    shown = _run(db, "interview", "-p", pid, "--show")
    assert "To hand over quickly." in shown.output and "Why? The score." in shown.output
    with Store(db) as store:
        stored = qs.interview_notes(store, pid)
    assert (
        stored["Q1"].followup == "Why? The score."
        and stored["Q3"].text == "No."
        and "Q2" not in stored
    )


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("## Q4\nx\n", "names question Q4"),
        ("just text\n", "no question headings"),
        ("## Q1\na\n## Q1\nb\n", "appears twice"),
    ],
)
def test_a_wrong_notes_file_is_refused_in_one_line(
    study: tuple[Path, str], tmp_path: Path, content: str, fragment: str
) -> None:
    db, pid = study
    notes = tmp_path / "notes.md"
    notes.write_text(content, encoding="utf-8")
    result = _run(db, "interview", "-p", pid, "--from-file", str(notes))
    assert (
        result.exit_code == 2
        and fragment in result.stderr
        and len(result.stderr.strip().splitlines()) == 1
    )
    with Store(db) as store:
        assert qs.interview_notes(store, pid) == {}


def test_a_missing_notes_file_is_refused(study: tuple[Path, str], tmp_path: Path) -> None:
    db, pid = study
    result = _run(db, "interview", "-p", pid, "--from-file", str(tmp_path / "absent.md"))
    assert result.exit_code == 2 and "cannot read" in result.stderr


def test_the_interview_is_refused_before_the_last_set_unless_early(tmp_path: Path) -> None:
    db = tmp_path / "live.db"
    assert runner.invoke(app, ["participant", "add", "P-EAR7", "--db", str(db)]).exit_code == 0
    notes = tmp_path / "notes.md"
    notes.write_text("# Interview P-EAR7\n\n## Q1\nStopped after set 2.\n", encoding="utf-8")
    result = _run(db, "interview", "-p", "P-EAR7", "--from-file", str(notes))
    assert result.exit_code == 2
    assert result.stderr.strip().splitlines() == [
        "colearn: error: P-EAR7 has finished 0 of 4 sets; the interview comes after set 4 "
        "(add --early to take notes now)"
    ]
    with Store(db) as store:
        assert qs.interview_notes(store, "P-EAR7") == {}
    result = _run(db, "interview", "-p", "P-EAR7", "--from-file", str(notes), "--early")
    assert result.exit_code == 0, result.output
    with Store(db) as store:
        assert qs.interview_notes(store, "P-EAR7")
