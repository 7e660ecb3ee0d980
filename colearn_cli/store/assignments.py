"""A study's participants in the store: their assignment (order or group) and their blocks."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from colearn_cli.core.design import (
    Assignment,
    Block,
    StudyDesign,
)
from colearn_cli.core.protocol import Protocol
from colearn_cli.store.store import Store, StoreError


@dataclass(frozen=True)
class StoredBlock:
    """One block as stored, with its protocol."""

    block: Block
    protocol: Protocol


def assignments(store: Store, study: str, kind: str | None = None) -> list[Assignment]:
    """The assignments already given in a study (of one kind of participant, or all)."""
    sql = (
        "SELECT a.sequence, a.order_index, a.order_json FROM assignments a"
        " JOIN participants p ON p.id = a.participant_id WHERE a.study = ?"
    )
    args: list[Any] = [study]
    if kind is not None:
        sql += " AND p.kind = ?"
        args.append(kind)
    rows = store.conn.execute(sql + " ORDER BY a.sequence", args).fetchall()
    return [Assignment(int(s), int(i), tuple(json.loads(o))) for s, i, o in rows]


def assignment_of(store: Store, pid: str) -> dict[str, Any] | None:
    rows = list(store.db.query("SELECT * FROM assignments WHERE participant_id = ?", [pid]))
    if not rows:
        return None
    row = dict(rows[0])
    row["order"] = tuple(json.loads(row.pop("order_json")))
    return row


def blocks_of(store: Store, pid: str) -> list[StoredBlock]:
    """The participant's blocks in their order (empty: not in a study)."""
    from colearn_cli.core.protocol import protocol_from_dict

    out = []
    for r in store.db.query("SELECT * FROM blocks WHERE participant_id = ? ORDER BY block", [pid]):
        b = Block(
            int(r["block"]),
            r["condition"],
            int(r["position"]),
            int(r["repetition"]),
            int(r["first_set"]),
            int(r["last_set"]),
        )
        out.append(
            StoredBlock(b, protocol_from_dict(json.loads(r["protocol_json"]), r["protocol_name"]))
        )
    return out


def block_protocols(design: StudyDesign, order: tuple[str, ...]) -> list[tuple[Block, Protocol]]:
    total = design.total_sets()
    return [(b, design.block_protocol(b, total)) for b in design.plan(order)]


def write_assignment(
    store: Store, pid: str, design: StudyDesign, assignment: Assignment
) -> list[tuple[Block, Protocol]]:
    """The assignment and the blocks of a participant, in the caller's transaction."""
    planned = block_protocols(design, assignment.order)
    store.conn.execute(
        "INSERT INTO assignments (participant_id, study, design, sequence, order_index, order_json,"
        " learner, questionnaire_after, assigned_wall) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (
            pid,
            design.name,
            design.design,
            assignment.sequence,
            assignment.order_index,
            json.dumps(list(assignment.order)),
            design.blocks.learner,
            "block" if design.blocks.questionnaire else "set",
            time.time(),
        ),
    )
    _write_blocks(store, pid, planned)
    return planned


def _write_blocks(store: Store, pid: str, planned: list[tuple[Block, Protocol]]) -> None:
    store.conn.executemany(
        "INSERT INTO blocks (participant_id, block, condition, position, repetition, first_set,"
        " last_set, protocol_name, protocol_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        [
            (
                pid,
                b.index,
                b.condition,
                b.position,
                b.repetition,
                b.first_set,
                b.last_set,
                p.name,
                json.dumps(p.as_dict(), sort_keys=True),
            )
            for b, p in planned
        ],
    )


def reassign(
    store: Store, pid: str, design: StudyDesign, order_index: int, reason: str
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Give a participant who has not started another of the study's orders (or groups);
    the change and its reason go into the audit log. Returns (old order, new order)."""
    current = assignment_of(store, pid)
    if current is None:
        raise StoreError(f"participant {pid} is not in a study; enrol with --study NAME")
    if current["study"] != design.name:
        raise StoreError(f"participant {pid} is in study {current['study']!r}, not {design.name!r}")
    orders = design.orders()
    if not orders:
        raise StoreError(
            f"study {design.name} draws a random order per participant: there is no order to pick"
        )
    if not 0 <= order_index < len(orders):
        raise StoreError(
            f"--order {order_index + 1} is not one of the study's orders; allowed: 1..{len(orders)}"
        )
    started = store.conn.execute(
        "SELECT COUNT(*) FROM sets WHERE participant_id = ?", (pid,)
    ).fetchone()[0]
    if started:
        raise StoreError(
            f"participant {pid} has already begun the study; an order cannot change once the "
            "first block ran (withdraw and enrol again instead)"
        )
    new = orders[order_index]
    planned = block_protocols(design, new)
    with store.atomic():
        store.conn.execute(
            "UPDATE assignments SET order_index = ?, order_json = ? WHERE participant_id = ?",
            (order_index, json.dumps(list(new)), pid),
        )
        store.conn.execute("DELETE FROM blocks WHERE participant_id = ?", (pid,))
        _write_blocks(store, pid, planned)
        first = planned[0][1]
        store.conn.execute(
            "UPDATE participants SET protocol_name = ?, protocol_json = ?, condition = ?"
            " WHERE id = ?",
            (
                first.name,
                json.dumps(first.as_dict(), sort_keys=True),
                new[0] if design.design == "between" else None,
                pid,
            ),
        )
        store.audit(
            pid,
            "assignment_changed",
            {
                "study": design.name,
                "from": list(current["order"]),
                "to": list(new),
                "order": order_index + 1,
                "reason": reason,
            },
        )
    return tuple(current["order"]), new


def enrol_in_study(
    store: Store,
    design: StudyDesign,
    pid: str,
    *,
    layout: str,
    kind: str = "live",
    note: str | None = None,
    human: str | None = None,
    world: str | None = None,
    seed: int | None = None,
) -> tuple[Assignment, list[tuple[Block, Protocol]]]:
    """Enrol a participant into a study with the next order (or group), all in one transaction:
    the participant (with the first block's protocol), the assignment, the blocks, the audit."""
    with store.atomic():
        nxt = design.assign(assignments(store, design.name, kind))
        first = design.block_protocol(design.plan(nxt.order)[0], design.total_sets())
        store.add_participant(
            pid,
            protocol_name=first.name,
            protocol_values=first.as_dict(),
            layout=layout,
            kind=kind,
            condition=nxt.order[0] if design.design == "between" else None,
            note=note,
            human=human,
            world=world,
            seed=seed,
        )
        planned = write_assignment(store, pid, design, nxt)
        store.audit(
            pid,
            "assigned",
            {
                "study": design.name,
                "sequence": nxt.sequence,
                "order": nxt.order_index + 1 if nxt.order_index >= 0 else "random",
                "conditions": list(nxt.order),
                "scheme": design.order_scheme,
            },
        )
    return nxt, planned


@dataclass(frozen=True)
class EnrolledParticipant:
    """A study's participant as `colearn study status` counts them."""

    participant_id: str
    kind: str
    status: str
    sequence: int
    order_index: int
    order: tuple[str, ...]
    blocks_done: tuple[str, ...]  # conditions of the blocks whose every set is finished


def study_participants(
    store: Store, study: str, kind: str | None = None
) -> list[EnrolledParticipant]:
    sql = (
        "SELECT a.participant_id, p.kind, p.status, a.sequence, a.order_index, a.order_json"
        " FROM assignments a JOIN participants p ON p.id = a.participant_id WHERE a.study = ?"
    )
    args: list[Any] = [study]
    if kind is not None:
        sql += " AND p.kind = ?"
        args.append(kind)
    out = []
    for pid, k, status, seq, idx, order in store.conn.execute(sql + " ORDER BY a.sequence", args):
        done = store.conn.execute(
            "SELECT b.condition FROM blocks b WHERE b.participant_id = ? AND ("
            " SELECT COUNT(*) FROM sets s WHERE s.participant_id = b.participant_id"
            " AND s.set_index BETWEEN b.first_set AND b.last_set AND s.status = 'finished'"
            ") = b.last_set - b.first_set + 1 ORDER BY b.block",
            (pid,),
        ).fetchall()
        out.append(
            EnrolledParticipant(
                pid,
                k,
                status,
                int(seq),
                int(idx),
                tuple(json.loads(order)),
                tuple(r[0] for r in done),
            )
        )
    return out


BLOCK_COLUMNS = (
    "participant",
    "study",
    "design",
    "sequence",
    "order",
    "block",
    "condition",
    "position",
    "repetition",
    "first_set",
    "last_set",
    "protocol",
)


def block_table_rows(store: Store, pids: Sequence[str]) -> list[tuple[Any, ...]]:
    """A study's participants: one row per block, in the participant's order (blocks.csv)."""
    rows = []
    for pid in pids:  # one query a participant: a sweep's IDs would exceed SQLite's variables
        for r in store.conn.execute(
            "SELECT b.participant_id, a.study, a.design, a.sequence, a.order_json, b.block,"
            " b.condition, b.position, b.repetition, b.first_set, b.last_set, b.protocol_name"
            " FROM blocks b JOIN assignments a ON a.participant_id = b.participant_id"
            " WHERE b.participant_id = ? ORDER BY b.block",
            (pid,),
        ):
            values = list(r)
            values[4] = ">".join(json.loads(values[4]))
            rows.append(tuple(values))
    return rows
