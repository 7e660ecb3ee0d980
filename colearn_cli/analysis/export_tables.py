"""The export's tables beyond episodes, steps and Q-values: participants, sets, questionnaire, interviews, notes, ...

Each table is one CSV file with a row per fact, written by `write_tables` (called from
export.export). Free text typed by people (notes, interview notes, override reasons) is left
out unless `include_free_text`; any text cell that a spreadsheet would run as a formula
(starting with = + - @, tab or carriage return) is written with a leading apostrophe.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from colearn_cli.analysis.codebook import free_text_columns
from colearn_cli.core import metrics
from colearn_cli.core.protocol import SCHEMA
from colearn_cli.store import Store
from colearn_cli.store import questionnaire as qs

FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _formula_like(text: str) -> bool:
    # "'=x" is escaped too, so that unescaping is exact for every text
    return text.lstrip("'").startswith(FORMULA_STARTS)


def escape_formula(value: Any) -> Any:
    """Text that a spreadsheet would evaluate gets a leading apostrophe; numbers are left alone."""
    if isinstance(value, str) and _formula_like(value):
        return "'" + value
    return value


def unescape_formula(value: Any) -> Any:
    """The exact inverse of escape_formula, for reading an export back."""
    if isinstance(value, str) and value.startswith("'") and _formula_like(value):
        return value[1:]
    return value


def write_table(
    path: Path, columns: Sequence[str], rows: Iterable[Sequence[Any]], include_free_text: bool
) -> int:
    """One CSV file; the free-text columns of this file are dropped unless include_free_text."""
    drop = set() if include_free_text else free_text_columns(path.name)
    keep = [i for i, c in enumerate(columns) if c not in drop]
    n = 0
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow([columns[i] for i in keep])
        for row in rows:
            writer.writerow(["" if row[i] is None else escape_formula(row[i]) for i in keep])
            n += 1
    return n


def _query(store: Store, sql: str, pids: Sequence[str]) -> list[dict[str, Any]]:
    """`sql` (selecting by `= :pid`) once per participant, in the export's participant order.

    One query per participant rather than `IN (...)`: a sweep's thousands of IDs would exceed
    SQLite's limit on bound variables."""
    return [row for pid in pids for row in store.db.query(sql, {"pid": pid})]


# --- the tables ----------------------------------------------------------------------------

PARTICIPANT_COLUMNS = (
    "participant",
    "kind",
    "condition",
    "human",
    "world",
    "protocol",
    "seed",
    "layout",
    "status",
    "sets_planned",
    "questionnaire",
    "created_wall",
    "note",
)


def last_sessions(store: Store, pids: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Each participant's last session (its world and human), for those that have one."""
    sql = "SELECT participant_id, world, human FROM sessions WHERE participant_id = :pid"
    return {r["participant_id"]: r for r in _query(store, sql + " ORDER BY id DESC LIMIT 1", pids)}


def participant_rows(
    participants: Sequence[dict[str, Any]], sessions: dict[str, dict[str, Any]] | None = None
) -> list[tuple]:
    """One row a participant; a live one's human and world as its last session ran them."""
    rows = []
    for p in participants:
        values = json.loads(p["protocol_json"])
        last = (sessions or {}).get(p["id"], {})
        human = p["human"] if p["human"] is not None else last.get("human")
        world = p["world"] if p["world"] is not None else last.get("world")
        rows.append(
            (
                p["id"],
                p["kind"],
                p["condition"],
                human,
                world,
                p["protocol_name"],
                p["seed"],
                p["layout"],
                p["status"],
                values.get("sets"),
                values.get("questionnaire"),
                p["created_wall"],
                p["note"],
            )
        )
    return rows


PROTOCOL_COLUMNS = ("participant", "key", "section", "value", "unit", "source")


def protocol_rows(participants: Sequence[dict[str, Any]]) -> list[tuple]:
    rows = []
    for p in participants:
        values = json.loads(p["protocol_json"])
        for key, value in values.items():
            spec = SCHEMA.get(key)
            if isinstance(value, bool):
                value = int(value)
            elif isinstance(value, (list, dict)):
                value = json.dumps(value)
            rows.append(
                (
                    p["id"],
                    key,
                    spec.section if spec else "",
                    value,
                    spec.unit if spec else "",
                    spec.source if spec else "",
                )
            )
    return rows


SESSION_COLUMNS = (
    "session",
    "participant",
    "started_wall",
    "started_mono",
    "ended_wall",
    "world",
    "human",
    "command",
    "colearn_version",
    "resumed",
)
SET_COLUMNS = (
    "participant",
    "set",
    "session",
    "status",
    "set_seconds",
    "elapsed_s",
    "episodes",
    "started_wall",
    "ended_wall",
)
SET_MEASURE_COLUMNS = (
    "participant",
    "set",
    "episodes",
    "successes",
    "failures",
    "aborted",
    "performance_rate",
    "s1_share",
    "s2_share",
    "s3_share",
    "robot_liable_share",
    "human_liable_share",
    "final_p_palm_up",
    "final_p_palm_down",
    "mean_score",
    "overall_perception",
)


def set_measure_rows(store: Store, pids: Sequence[str]) -> list[tuple]:
    episodes = [e for pid in pids for e in store.episodes_with_overrides(pid)]
    scores: dict[tuple[str, int | None], dict[str, float]] = {
        key: value for pid in pids for key, value in qs.questionnaire_scores(store, pid).items()
    }
    rows = []
    for m in metrics.per_set(episodes):
        overall = scores.get((m.participant_id, m.set_index), {}).get(qs.OVERALL)
        rows.append(
            (
                m.participant_id,
                m.set_index,
                m.episodes,
                m.successes,
                m.failures,
                m.aborted,
                m.performance_rate,
                m.strategy_shares["S1"],
                m.strategy_shares["S2"],
                m.strategy_shares["S3"],
                m.liability_shares["robot"],
                m.liability_shares["human"],
                m.final_p_palm_up,
                m.final_p_palm_down,
                m.mean_score,
                overall,
            )
        )
    return rows


EPSILON_COLUMNS = ("participant", "set", "episode", "epsilon_before", "epsilon_after", "outcome")
PAUSE_COLUMNS = (
    "participant",
    "set",
    "reason",
    "started_wall",
    "started_mono",
    "ended_wall",
    "ended_mono",
    "pause_s",
)
QUESTIONNAIRE_ITEM_COLUMNS = (
    "participant",
    "set",
    "item",
    "raw",
    "scored",
    "reversed",
    "subscales",
    "questionnaire_version",
    "source",
    "answered_wall",
    "answered_mono",
    "text",
)


def questionnaire_item_rows(store: Store, pids: Sequence[str]) -> list[tuple]:
    definitions: dict[str, dict[int, dict[str, Any]]] = {}
    rows = []
    for pid in pids:
        for a in qs.questionnaire_answers(store, pid):
            version = a["questionnaire_version"]
            if version not in definitions:
                definition = qs.questionnaire_definition(store, version) or {"items": []}
                definitions[version] = {item["id"]: item for item in definition["items"]}
            item = definitions[version].get(a["item"], {})
            rows.append(
                (
                    pid,
                    a["set_index"],
                    a["item"],
                    a["raw"],
                    a["scored"],
                    int(bool(item.get("reversed"))),
                    ";".join(item.get("subscales", ())),
                    version,
                    a["source"],
                    a["answered_wall"],
                    a["answered_mono"],
                    item.get("text"),
                )
            )
    return rows


def questionnaire_score_columns(store: Store, pids: Sequence[str]) -> tuple[str, ...]:
    """participant, set, version, then the subscale keys in the questionnaires' order, then overall."""
    keys: list[str] = []
    for row in _query(
        store,
        "SELECT DISTINCT questionnaire_version FROM questionnaire_scores WHERE participant_id = :pid",
        pids,
    ):
        definition = qs.questionnaire_definition(store, row["questionnaire_version"]) or {
            "subscales": []
        }
        keys += [s["key"] for s in definition["subscales"] if s["key"] not in keys]
    if not keys:  # nothing answered yet: the thesis' subscales, so the file's columns are stable
        from colearn_cli.core.questionnaire import load_questionnaire

        keys = [s.key for s in load_questionnaire().subscales]
    return ("participant", "set", "questionnaire_version", *keys, qs.OVERALL)


def questionnaire_score_rows(
    store: Store, pids: Sequence[str], columns: Sequence[str]
) -> list[tuple]:
    by_set: dict[tuple[str, int], dict[str, Any]] = {}
    for r in _query(
        store,
        "SELECT * FROM questionnaire_scores WHERE participant_id = :pid"
        " ORDER BY participant_id, set_index",
        pids,
    ):
        row = by_set.setdefault(
            (r["participant_id"], r["set_index"]),
            {
                "participant": r["participant_id"],
                "set": r["set_index"],
                "questionnaire_version": r["questionnaire_version"],
            },
        )
        row[r["subscale"]] = r["score"]
    return [tuple(row.get(c) for c in columns) for row in by_set.values()]


INTERVIEW_COLUMNS = (
    "participant",
    "question",
    "question_text",
    "interview_version",
    "source",
    "created_wall",
    "updated_wall",
    "text_chars",
    "followup_chars",
    "text",
    "followup",
)
NOTE_COLUMNS = ("note", "participant", "set", "episode", "at_wall", "at_mono", "text_chars", "text")
OVERRIDE_COLUMNS = ("participant", "set", "episode", "automatic", "override", "at_wall", "reason")


def game_event_table(
    store: Store, pids: Sequence[str]
) -> tuple[tuple[str, ...], list[tuple]] | None:
    """The game's event log (migration 0004), if this database has it; columns as stored."""
    if "game_events" not in store.db.table_names():
        return None
    stored = list(store.db["game_events"].columns_dict)
    rename = {"participant_id": "participant", "set_index": "set"}
    columns = tuple(rename.get(c, c) for c in stored if c != "id")
    pid_col = "participant_id" if "participant_id" in stored else "participant"
    order = "id" if "id" in stored else "rowid"  # the order logged (seq restarts with each session)
    selected = ", ".join(f"[{c}]" for c in stored if c != "id")
    rows = [
        tuple(r.values())
        for r in _query(
            store,
            f"SELECT {selected} FROM game_events WHERE [{pid_col}] = :pid"
            f" ORDER BY [{pid_col}], {order}",
            pids,
        )
    ]
    return columns, rows


def write_tables(
    store: Store, out: Path, participants: Sequence[dict[str, Any]], *, include_free_text: bool
) -> dict[str, int]:
    """Every table of the export except episodes, steps and qvalues; returns rows per file."""
    pids = [p["id"] for p in participants]
    counts: dict[str, int] = {}

    def write(name: str, columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
        counts[name] = write_table(out / name, columns, rows, include_free_text)

    last = last_sessions(store, pids)
    write("participants.csv", PARTICIPANT_COLUMNS, participant_rows(participants, last))
    write("protocol_values.csv", PROTOCOL_COLUMNS, protocol_rows(participants))
    write(
        "sessions.csv",
        SESSION_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT id, participant_id, started_wall, started_mono, ended_wall, world, human, command,"
                " colearn_version, resumed FROM sessions WHERE participant_id = :pid ORDER BY participant_id, id",
                pids,
            )
        ],
    )
    write(
        "sets.csv",
        SET_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT participant_id, set_index, session_id, status, set_seconds, elapsed_s, episodes, started_wall,"
                " ended_wall FROM sets WHERE participant_id = :pid ORDER BY participant_id, set_index",
                pids,
            )
        ],
    )
    write("set_measures.csv", SET_MEASURE_COLUMNS, set_measure_rows(store, pids))
    from colearn_cli.store.assignments import BLOCK_COLUMNS, block_table_rows

    blocks = block_table_rows(store, pids)
    if blocks:  # participants enrolled in a study (participant add --study)
        write("blocks.csv", BLOCK_COLUMNS, blocks)
    write(
        "epsilon.csv",
        EPSILON_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT participant_id, set_index, episode, epsilon_before, epsilon_after, outcome FROM episodes"
                " WHERE participant_id = :pid ORDER BY participant_id, episode",
                pids,
            )
        ],
    )
    write(
        "pauses.csv",
        PAUSE_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT participant_id, set_index, reason, started_wall, started_mono, ended_wall, ended_mono,"
                " ended_mono - started_mono FROM pauses WHERE participant_id = :pid ORDER BY participant_id, id",
                pids,
            )
        ],
    )
    game = game_event_table(store, pids)
    if game is not None:
        write("game_events.csv", *game)
    write(
        "questionnaire_items.csv", QUESTIONNAIRE_ITEM_COLUMNS, questionnaire_item_rows(store, pids)
    )
    score_columns = questionnaire_score_columns(store, pids)
    write(
        "questionnaire_scores.csv",
        score_columns,
        questionnaire_score_rows(store, pids, score_columns),
    )
    write(
        "interviews.csv",
        INTERVIEW_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT participant_id, question, question_text, interview_version, source, created_wall,"
                " updated_wall, length(text), length(followup), text, followup FROM interview_notes"
                " WHERE participant_id = :pid ORDER BY participant_id, question",
                pids,
            )
        ],
    )
    write(
        "notes.csv",
        NOTE_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT id, participant_id, set_index, episode, at_wall, at_mono, length(text), text FROM notes"
                " WHERE participant_id = :pid ORDER BY participant_id, id",
                pids,
            )
        ],
    )
    write(
        "liability_overrides.csv",
        OVERRIDE_COLUMNS,
        [
            tuple(r.values())
            for r in _query(
                store,
                "SELECT o.participant_id, e.set_index, o.episode, o.automatic, o.override, o.at_wall, o.reason"
                " FROM liability_overrides o LEFT JOIN episodes e ON e.participant_id = o.participant_id"
                " AND e.episode = o.episode WHERE o.participant_id = :pid ORDER BY o.participant_id, o.episode",
                pids,
            )
        ],
    )
    return counts


def headers_of(out: Path, names: Iterable[str]) -> dict[str, list[str]]:
    """The header row of each written file (for the codebook)."""
    headers = {}
    for name in names:
        with (out / name).open(newline="", encoding="utf-8") as f:
            headers[name] = next(csv.reader(f))
    return headers
