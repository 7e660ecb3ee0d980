"""Questionnaire answers and interview notes in the study file (tables of db/migrations/0003)."""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Mapping, Sequence
from typing import Any

from colearn_cli.core.interview import Interview, Note
from colearn_cli.core.questionnaire import Questionnaire, Scores
from colearn_cli.store.store import Store, StoreError

FORM = "form"  # answered on the Textual form
PAPER = "paper"  # typed in from a paper form with --answers
SCREEN = "screen"  # interview notes typed on the interview screen
FILE = "file"  # interview notes imported with --from-file
OVERALL = "overall"


def _definition(q: Questionnaire) -> str:
    data = dataclasses.asdict(q)
    data.pop("path", None)
    return json.dumps(data, sort_keys=True)


def _require_participant(store: Store, pid: str) -> dict[str, Any]:
    row = store.participant(pid)
    if row is None:
        raise StoreError(f"unknown participant {pid} in {store.where}")
    return row


def _require_set(store: Store, pid: str, set_index: int) -> None:
    participant = _require_participant(store, pid)
    n_sets = json.loads(participant["protocol_json"]).get("sets")
    if isinstance(n_sets, int) and not 1 <= set_index <= n_sets:
        raise StoreError(f"set {set_index} is out of range for {pid}; allowed 1..{n_sets}")
    if not any(s["set_index"] == set_index for s in store.sets(pid)):
        raise StoreError(
            f"participant {pid} has not started set {set_index} yet; answers are about a set done"
        )


def check_can_answer(store: Store, pid: str, set_index: int, *, replace: bool = False) -> None:
    """Raise StoreError unless answers for this participant and set could be stored now."""
    _require_set(store, pid, set_index)
    if not replace and set_index in answered_sets(store, pid):
        raise StoreError(
            f"participant {pid} already answered the questionnaire for set {set_index}; "
            "use --replace to answer it again (the old answers stay in the audit log)"
        )


def answered_sets(store: Store, pid: str) -> list[int]:
    return [
        int(r[0])
        for r in store.conn.execute(
            "SELECT DISTINCT set_index FROM questionnaire_answers WHERE participant_id = ? ORDER BY set_index",
            (pid,),
        )
    ]


def record_questionnaire(
    store: Store,
    pid: str,
    set_index: int,
    questionnaire: Questionnaire,
    answers: Sequence[int] | Mapping[int, int],
    *,
    replace: bool = False,
    source: str = FORM,
    wall: float | None = None,
    mono: float | None = None,
) -> Scores:
    """Store one set's answers and scores in one transaction; refuse a second time unless `replace`.

    Raises AnswerError (from the core) for bad answers and StoreError for an unknown participant,
    a set not done, or a set already answered; in each case nothing is written. With `replace`,
    the old answers go to the audit log before they are overwritten.
    """
    if source not in (FORM, PAPER):
        raise ValueError(f"source {source!r}: allowed {FORM}, {PAPER}")
    scores = questionnaire.score(answers)  # validates: exactly one integer 1..7 per item
    wall = time.time() if wall is None else wall
    mono = time.monotonic() if mono is None else mono
    with store.atomic():
        check_can_answer(store, pid, set_index, replace=replace)
        old = questionnaire_answers(store, pid, set_index)
        if old:
            store.audit(
                pid,
                "questionnaire_replaced",
                {
                    "set_index": set_index,
                    "questionnaire_version": old[0]["questionnaire_version"],
                    "answered_wall": old[0]["answered_wall"],
                    "source": old[0]["source"],
                    "raw": [r["raw"] for r in old],
                },
            )
            store.conn.execute(
                "DELETE FROM questionnaire_answers WHERE participant_id = ? AND set_index = ?",
                (pid, set_index),
            )
            store.conn.execute(
                "DELETE FROM questionnaire_scores WHERE participant_id = ? AND set_index = ?",
                (pid, set_index),
            )
        store.conn.execute(
            "INSERT OR IGNORE INTO questionnaire_versions (version, name, definition_json, first_used_wall)"
            " VALUES (?, ?, ?, ?)",
            (questionnaire.version, questionnaire.name, _definition(questionnaire), wall),
        )
        store.conn.executemany(
            "INSERT INTO questionnaire_answers (participant_id, set_index, item, raw, scored,"
            " questionnaire_version, source, answered_wall, answered_mono) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (pid, set_index, item.id, raw, scored, questionnaire.version, source, wall, mono)
                for item, raw, scored in zip(questionnaire.items, scores.raw, scores.scored)
            ],
        )
        rows = [
            (pid, set_index, key, value, len(questionnaire.items_of(key)), questionnaire.version)
            for key, value in scores.subscales.items()
        ]
        rows.append(
            (pid, set_index, OVERALL, scores.overall, len(scores.subscales), questionnaire.version)
        )
        store.conn.executemany(
            "INSERT INTO questionnaire_scores (participant_id, set_index, subscale, score, n_items,"
            " questionnaire_version) VALUES (?, ?, ?, ?, ?, ?)",
            rows,
        )
        store.audit(
            pid,
            "questionnaire_answered",
            {
                "set_index": set_index,
                "questionnaire_version": questionnaire.version,
                "source": source,
                "replaced": bool(old),
            },
        )
    return scores


def questionnaire_answers(
    store: Store, pid: str | None = None, set_index: int | None = None
) -> list[dict[str, Any]]:
    where, args = _where(pid, set_index)
    return list(
        store.db.query(
            f"SELECT * FROM questionnaire_answers{where} ORDER BY participant_id, set_index, item",
            args,
        )
    )


def questionnaire_scores(
    store: Store, pid: str | None = None
) -> dict[tuple[str, int], dict[str, float]]:
    """(participant, set) -> {subscale key: score, ..., 'overall': score}."""
    where, args = _where(pid, None)
    out: dict[tuple[str, int], dict[str, float]] = {}
    for row in store.db.query(
        f"SELECT participant_id, set_index, subscale, score FROM questionnaire_scores{where}"
        " ORDER BY participant_id, set_index, rowid",
        args,
    ):
        out.setdefault((row["participant_id"], int(row["set_index"])), {})[row["subscale"]] = float(
            row["score"]
        )
    return out


def questionnaire_definition(store: Store, version: str) -> dict[str, Any] | None:
    rows = list(
        store.db.query(
            "SELECT definition_json FROM questionnaire_versions WHERE version = ?", [version]
        )
    )
    return json.loads(rows[0]["definition_json"]) if rows else None


def _where(pid: str | None, set_index: int | None) -> tuple[str, list[Any]]:
    clauses: list[str] = []
    args: list[Any] = []
    if pid is not None:
        clauses.append("participant_id = ?")
        args.append(pid)
    if set_index is not None:
        clauses.append("set_index = ?")
        args.append(set_index)
    return (" WHERE " + " AND ".join(clauses) if clauses else ""), args


# --- the interview -------------------------------------------------------------------------


def save_interview_note(
    store: Store,
    pid: str,
    interview: Interview,
    note: Note,
    *,
    source: str = SCREEN,
    wall: float | None = None,
    mono: float | None = None,
) -> None:
    """Insert or update one question's notes (the autosave path: no audit entry per keystroke)."""
    _require_participant(store, pid)
    question = interview.question(note.question)
    wall = time.time() if wall is None else wall
    mono = time.monotonic() if mono is None else mono
    with store.atomic():
        store.conn.execute(
            "INSERT INTO interview_notes (participant_id, question, question_text, interview_version, text,"
            " followup, source, created_wall, updated_wall, updated_mono) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
            " ON CONFLICT(participant_id, question) DO UPDATE SET question_text = excluded.question_text,"
            " interview_version = excluded.interview_version, text = excluded.text,"
            " followup = excluded.followup, source = excluded.source, updated_wall = excluded.updated_wall,"
            " updated_mono = excluded.updated_mono",
            (
                pid,
                question.id,
                question.text,
                interview.version,
                note.text,
                note.followup,
                source,
                wall,
                wall,
                mono,
            ),
        )


def import_interview_notes(
    store: Store, pid: str, interview: Interview, notes: Mapping[str, Note]
) -> int:
    """Notes from a file (--from-file), all in one transaction; overwritten notes go to the audit log."""
    _require_participant(store, pid)
    old = interview_notes(store, pid)
    with store.atomic():
        for qid, note in notes.items():
            previous = old.get(qid)
            if previous is not None and (previous.text, previous.followup) != (
                note.text,
                note.followup,
            ):
                store.audit(
                    pid,
                    "interview_note_replaced",
                    {
                        "question": qid,
                        "text": previous.text,
                        "followup": previous.followup,
                    },
                )
            save_interview_note(store, pid, interview, note, source=FILE)
        store.audit(
            pid,
            "interview_imported",
            {"questions": sorted(notes), "interview_version": interview.version},
        )
    return len(notes)


def interview_notes(store: Store, pid: str) -> dict[str, Note]:
    return {
        row["question"]: Note(row["question"], row["text"], row["followup"])
        for row in store.db.query(
            "SELECT question, text, followup FROM interview_notes WHERE participant_id = ? ORDER BY question",
            [pid],
        )
    }


def questionnaire_for(store: Store, pid: str) -> Questionnaire:
    """The questionnaire of the participant's protocol (`questionnaire = "fluency-15"`)."""
    from colearn_cli.core.questionnaire import FLUENCY_15, load_questionnaire

    participant = _require_participant(store, pid)
    return load_questionnaire(
        json.loads(participant["protocol_json"]).get("questionnaire") or FLUENCY_15
    )
