"""Tidy CSV export: one table a file, a row per fact, names as in docs/method.md section 3."""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from colearn_cli.core.spaces import TableShape, decomposed_shape, flat_shape
from colearn_cli.errors import UsageError
from colearn_cli.store import Store

EPISODE_COLUMNS = (
    "participant",
    "set",
    "episode",
    "outcome",
    "score",
    "seconds_left",
    "strategy",
    "liability",
    "liability_override",
    "epsilon_before",
    "epsilon_after",
    "end_cause",
    "duration_s",
    "n_steps",
    "explored_steps",
    "p_palm_up",
    "p_palm_down",
    "human_strategy",
    "wall_start",
    "wall_end",
    "mono_start",
    "mono_end",
)
STEP_COLUMNS = (
    "participant",
    "set",
    "episode",
    "step",
    "phase",
    "state",
    "action",
    "reward",
    "next_phase",
    "next_state",
    "done",
    "explored",
    "epsilon",
    "delta",
    "t_start",
    "t_end",
)
QVALUE_COLUMNS = ("participant", "episode", "phase", "state", "action", "q")


def layout_shape(layout: str) -> TableShape:
    """The table layout a participant's Q-values were stored in."""
    if layout == "phase27":
        return decomposed_shape(True)
    if layout == "phase20":
        return decomposed_shape(False)
    if layout == "flat112":
        return flat_shape()
    raise ValueError(f"unknown Q-table layout {layout!r}")


def _participants(store: Store, participant: str | None) -> list[dict[str, Any]]:
    if participant is None:
        return store.participants()
    row = store.participant(participant)
    if row is None:
        raise UsageError(f"--participant {participant}: no such participant in {store.where}")
    return [row]


def episode_rows(store: Store, pids: list[str]) -> Iterator[tuple]:
    for pid in pids:
        for e in store.episodes_with_overrides(pid):
            yield (
                pid,
                e["set_index"],
                e["episode"],
                e["outcome"],
                e["score"],
                e["seconds_left"],
                e["strategy"],
                e["liability"],
                e["liability_override"],
                e["epsilon_before"],
                e["epsilon_after"],
                e["end_cause"],
                e["duration_s"],
                e["n_steps"],
                e["explored_steps"],
                e["p_palm_up"],
                e["p_palm_down"],
                e["human_strategy"],
                e["wall_start"],
                e["wall_end"],
                e["mono_start"],
                e["mono_end"],
            )


def step_rows(store: Store, pids: list[str]) -> Iterator[tuple]:
    sql = (
        "SELECT s.participant_id, e.set_index, s.episode, s.step, s.phase, s.state, s.action, s.reward,"
        " s.next_phase, s.next_state, s.done, s.explored, s.epsilon, s.delta, s.t_start, s.t_end"
        " FROM steps s JOIN episodes e ON e.participant_id = s.participant_id AND e.episode = s.episode"
        " WHERE s.participant_id = ? ORDER BY s.episode, s.step"
    )
    for pid in pids:
        yield from store.conn.execute(sql, (pid,))


def qvalue_rows(store: Store, participants: list[dict[str, Any]]) -> Iterator[tuple]:
    for p in participants:
        entries = layout_shape(p["layout"]).entries()
        for episode, values in store.qtables(p["id"]):
            for (phase, state, action), q in zip(entries, values):
                yield (p["id"], episode, phase, state, action, q)


def write_csv(path: Path, header: Iterable[str], rows: Iterable[tuple]) -> int:
    n = 0
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if v is None else v for v in r])
            n += 1
    return n


def export(
    store: Store, out: Path, participant: str | None = None, *, include_free_text: bool = False
) -> dict[str, int]:
    """Write the tidy CSV files into `out`, and codebook.csv describing them; returns rows written
    per file. Every file is read from one snapshot of the database (Store.snapshot), so the
    files agree with each other even while a run writes."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    with store.snapshot():
        return _export(store, out, participant, include_free_text=include_free_text)


def _export(
    store: Store, out: Path, participant: str | None, *, include_free_text: bool
) -> dict[str, int]:
    parts = _participants(store, participant)
    pids = [p["id"] for p in parts]
    out.mkdir(parents=True, exist_ok=True)
    counts = {
        "episodes.csv": write_csv(out / "episodes.csv", EPISODE_COLUMNS, episode_rows(store, pids)),
        "steps.csv": write_csv(out / "steps.csv", STEP_COLUMNS, step_rows(store, pids)),
        "qvalues.csv": write_csv(out / "qvalues.csv", QVALUE_COLUMNS, qvalue_rows(store, parts)),
    }
    # issue 5: every other table, then the codebook of everything written
    from colearn_cli.analysis.codebook import write_codebook
    from colearn_cli.analysis.export_tables import headers_of, write_tables

    counts.update(write_tables(store, out, parts, include_free_text=include_free_text))
    counts["codebook.csv"] = write_codebook(
        out, headers_of(out, list(counts)), getattr(store, "schema_version", None)
    )
    return counts


def protocol_of(store: Store, pid: str) -> dict[str, Any]:
    row = store.participant(pid)
    return json.loads(row["protocol_json"]) if row else {}
