"""Questionnaire answers and interview notes in the store: whole or nothing, replace only when asked."""

from __future__ import annotations

import json

import pytest

from colearn_cli.core.interview import Note, load_interview
from colearn_cli.core.questionnaire import AnswerError, load_questionnaire
from colearn_cli.store import Store, StoreError
from colearn_cli.store import questionnaire as qs

Q = load_questionnaire()
I = load_interview()
PID = "P-TEST"


@pytest.fixture
def store() -> Store:
    s = Store(memory=True)
    s.add_participant(PID, protocol_name="thesis", protocol_values={"sets": 4}, layout="phase27")
    for n in (1, 2):
        s.upsert_set(
            PID, n, session_id=None, status="finished", set_seconds=600, elapsed_s=600, episodes=0
        )
    return s


def _audit(store: Store, action: str) -> list[dict]:
    return [
        json.loads(r["detail_json"])
        for r in store.db.query(
            "SELECT detail_json FROM audit_log WHERE action = ? ORDER BY id", [action]
        )
    ]


def test_answers_are_stored_raw_and_scored_with_the_version(store: Store) -> None:
    raw = [7, 6, 5, 4, 3, 2, 1, 7, 6, 5, 4, 3, 2, 1, 7]
    scores = qs.record_questionnaire(store, PID, 1, Q, raw, source=qs.PAPER)
    rows = qs.questionnaire_answers(store, PID, 1)
    assert [r["raw"] for r in rows] == raw
    assert [r["scored"] for r in rows] == list(scores.scored)
    assert rows[9]["scored"] == 3 and rows[13]["scored"] == 7  # items 10 and 14 reversed
    assert {r["questionnaire_version"] for r in rows} == {Q.version}
    assert all(r["source"] == "paper" and r["answered_wall"] > 0 for r in rows)
    by_set = qs.questionnaire_scores(store, PID)
    assert by_set[(PID, 1)]["overall"] == pytest.approx(89 / 18)
    assert list(by_set[(PID, 1)]) == [s.key for s in Q.subscales] + ["overall"]
    assert qs.questionnaire_definition(store, Q.version)["items"][9]["reversed"] is True
    assert qs.answered_sets(store, PID) == [1]


def test_answering_a_set_twice_needs_replace_and_keeps_the_old_answers_in_the_audit_log(
    store: Store,
) -> None:
    qs.record_questionnaire(store, PID, 1, Q, [4] * 15)
    with pytest.raises(StoreError, match="already answered.*--replace"):
        qs.record_questionnaire(store, PID, 1, Q, [5] * 15)
    assert [r["raw"] for r in qs.questionnaire_answers(store, PID, 1)] == [4] * 15
    qs.record_questionnaire(store, PID, 1, Q, [5] * 15, replace=True)
    assert [r["raw"] for r in qs.questionnaire_answers(store, PID, 1)] == [5] * 15
    assert _audit(store, "questionnaire_replaced")[-1]["raw"] == [4] * 15
    assert len(qs.questionnaire_scores(store, PID)[(PID, 1)]) == 7


def test_bad_answers_store_nothing(store: Store) -> None:
    with pytest.raises(AnswerError):
        qs.record_questionnaire(store, PID, 1, Q, [4] * 14)
    with pytest.raises(AnswerError):
        qs.record_questionnaire(store, PID, 1, Q, [4] * 14 + [8])
    assert qs.questionnaire_answers(store) == [] and qs.questionnaire_scores(store) == {}


@pytest.mark.parametrize(
    ("pid", "set_index", "fragment"),
    [
        ("P-NONE", 1, "unknown participant P-NONE"),
        (PID, 5, "set 5 is out of range"),
        (PID, 3, "has not started set 3"),
    ],
)
def test_an_unknown_participant_or_set_is_refused(
    store: Store, pid: str, set_index: int, fragment: str
) -> None:
    with pytest.raises(StoreError, match=fragment):
        qs.record_questionnaire(store, pid, set_index, Q, [4] * 15)
    assert qs.questionnaire_answers(store) == []


def test_a_failure_midway_leaves_no_partial_answers(
    store: Store, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken_audit(*args: object, **kw: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(store, "audit", broken_audit)
    with pytest.raises(RuntimeError):
        qs.record_questionnaire(store, PID, 2, Q, [4] * 15)
    assert qs.questionnaire_answers(store) == [] and qs.questionnaire_scores(store) == {}


def test_withdrawing_a_participant_deletes_their_answers_and_notes(store: Store) -> None:
    qs.record_questionnaire(store, PID, 1, Q, [4] * 15)
    qs.save_interview_note(store, PID, I, Note("Q1", "x"))
    store.withdraw(PID)
    assert qs.questionnaire_answers(store) == []
    assert store.conn.execute("SELECT COUNT(*) FROM interview_notes").fetchone()[0] == 0


def test_interview_notes_are_upserted_per_question(store: Store) -> None:
    qs.save_interview_note(store, PID, I, Note("Q1", "to hand over fast"))
    qs.save_interview_note(store, PID, I, Note("Q1", "to hand over fast", "asked why: the score"))
    notes = qs.interview_notes(store, PID)
    assert notes == {"Q1": Note("Q1", "to hand over fast", "asked why: the score")}
    row = next(iter(store.db.query("SELECT * FROM interview_notes")))
    assert row["question_text"] == I.questions[0].text and row["interview_version"] == I.version


def test_an_unknown_interview_question_is_refused(store: Store) -> None:
    from colearn_cli.core.interview import InterviewError

    with pytest.raises(InterviewError, match="Q4"):
        qs.save_interview_note(store, PID, I, Note("Q4", "x"))


def test_importing_notes_audits_what_it_overwrites(store: Store) -> None:
    qs.save_interview_note(store, PID, I, Note("Q2", "pulled"))
    qs.import_interview_notes(
        store, PID, I, {"Q1": Note("Q1", "a"), "Q2": Note("Q2", "took", "later pulled")}
    )
    assert qs.interview_notes(store, PID)["Q2"] == Note("Q2", "took", "later pulled")
    assert _audit(store, "interview_note_replaced") == [
        {"question": "Q2", "text": "pulled", "followup": ""}
    ]
