"""Pseudonymous participants: generated and validated IDs, enrolment, listing, withdrawal.

The study file holds pseudonymous IDs only (P-7K3Q), never names or contact data; the key
between a person and an ID stays on the experimenter's paper list.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

from colearn_cli.errors import UsageError
from colearn_cli.live.ids import (  # noqa: F401 - the ID rules, re-exported
    ID_PATTERN,
    SIM_ID_PATTERN,
    check_known_id,
    check_participant_id,
)
from colearn_cli.store import Store, StoreError

if TYPE_CHECKING:  # types only: `participant list` loads no design (nor its numpy)
    from colearn_cli.core.design import Assignment, StudyDesign
    from colearn_cli.core.protocol import Protocol

#: digits and capitals without the look-alikes 0/O, 1/I/L, 2/Z, 5/S, 8/B, U/V
ALPHABET: Final = "34679ACDEFGHJKMNPQRTWXY"
ID_LENGTH: Final = 4
MAX_TEXT: Final = 500


def new_participant_id(taken: set[str] | frozenset[str] = frozenset()) -> str:
    """A fresh random ID like P-7K3Q from the unambiguous ALPHABET, not in `taken`."""
    for _ in range(10_000):
        pid = "P-" + "".join(secrets.choice(ALPHABET) for _ in range(ID_LENGTH))
        if pid not in taken:
            return pid
    raise StoreError("no free participant ID left; give one explicitly")


def _check_text(what: str, text: str | None) -> str | None:
    if text is None:
        return None
    text = text.strip()
    if not text:
        return None
    if len(text) > MAX_TEXT or "\n" in text:
        raise UsageError(f"{what} must be one line of at most {MAX_TEXT} characters")
    return text


@dataclass(frozen=True)
class ParticipantSummary:
    """One participant as `colearn participant list` shows it."""

    id: str
    kind: str
    condition: str | None
    status: str
    protocol: str
    sets_done: int
    episodes: int
    created_wall: float
    note: str | None


def enrol(
    store: Store,
    protocol: Protocol,
    pid: str | None = None,
    *,
    condition: str | None = None,
    note: str | None = None,
) -> str:
    """Add a live participant (generated ID if none is given); returns the ID."""
    import numpy as np

    from colearn_cli.core.agent import make_agent
    from colearn_cli.wiring import layout_name

    condition = _check_text("--condition", condition)
    note = _check_text("--note", note)
    if pid is None:
        pid = new_participant_id({p["id"] for p in store.participants()})
    else:
        check_participant_id(pid)
    layout = layout_name(make_agent(protocol, np.random.default_rng(0)))
    store.add_participant(
        pid,
        protocol_name=protocol.name,
        protocol_values=protocol.as_dict(),
        layout=layout,
        kind="live",
        condition=condition,
        note=note,
    )
    return pid


def enrol_in_study(
    store: Store, design: StudyDesign, pid: str | None = None, *, note: str | None = None
) -> tuple[str, Assignment]:
    """Add a live participant to a study with the next order (or group) of its design."""
    import numpy as np

    from colearn_cli.core.agent import make_agent
    from colearn_cli.store.assignments import enrol_in_study as store_enrol
    from colearn_cli.wiring import layout_name

    note = _check_text("--note", note)
    if pid is None:
        pid = new_participant_id({p["id"] for p in store.participants()})
    else:
        check_participant_id(pid)
    layout = layout_name(make_agent(design.conditions[0].protocol, np.random.default_rng(0)))
    assignment, _ = store_enrol(store, design, pid, layout=layout, kind="live", note=note)
    return pid, assignment


def summaries(store: Store, *, kind: str | None = None) -> list[ParticipantSummary]:
    sets_done = dict(
        store.conn.execute(
            "SELECT participant_id, COUNT(*) FROM sets WHERE status = 'finished' GROUP BY participant_id"
        ).fetchall()
    )
    episodes = dict(
        store.conn.execute(
            "SELECT participant_id, COUNT(*) FROM episodes GROUP BY participant_id"
        ).fetchall()
    )
    out = []
    for p in store.participants():
        if kind is not None and p["kind"] != kind:
            continue
        out.append(
            ParticipantSummary(
                p["id"],
                p["kind"],
                p["condition"],
                _status(store, p),
                p["protocol_name"],
                int(sets_done.get(p["id"], 0)),
                int(episodes.get(p["id"], 0)),
                float(p["created_wall"]),
                p["note"],
            )
        )
    return out


#: a participant whose run stopped (a crash, a kill, a closed terminal): `colearn run --resume`
INTERRUPTED_STATUS: Final = "interrupted"


def _status(store: Store, p: dict[str, Any]) -> str:
    """The stored status, except that `running` with no live `colearn run` holding the
    participant's lock is `interrupted` (the process that said running is gone)."""
    from colearn_cli.live.lock import ParticipantLock

    if p["status"] != "running" or p["kind"] != "live" or store.path is None:
        return str(p["status"])
    return "running" if ParticipantLock(store.path, p["id"]).held() else INTERRUPTED_STATUS


def require(store: Store, pid: str) -> dict[str, Any]:
    row = store.participant(pid)
    if row is None:
        raise StoreError(
            f"unknown participant {pid} in {store.where}; see `colearn participant list`"
        )
    return row


def details(store: Store, pid: str) -> dict[str, Any]:
    """Everything `participant show` prints: the row, its sets, sessions, pauses, notes, counts."""
    from colearn_cli.core.metrics import measures

    row = require(store, pid)
    rows = store.episodes_with_overrides(pid)
    per_set = []
    for s in store.sets(pid):
        m = measures([r for r in rows if r["set_index"] == s["set_index"]], pid, s["set_index"])
        per_set.append({**s, "measures": m})
    from colearn_cli.store.assignments import assignment_of, blocks_of

    return {
        "participant": row,
        "assignment": assignment_of(store, pid),
        "blocks": [b.block for b in blocks_of(store, pid)],
        "sets": per_set,
        "overall": measures(rows, pid, None),
        "sessions": list(
            store.db.query("SELECT * FROM sessions WHERE participant_id = ? ORDER BY id", [pid])
        ),
        "pauses": list(
            store.db.query("SELECT * FROM pauses WHERE participant_id = ? ORDER BY id", [pid])
        ),
        "notes": list(
            store.db.query("SELECT * FROM notes WHERE participant_id = ? ORDER BY id", [pid])
        ),
        "in_progress": list(
            store.db.query("SELECT * FROM live_episodes WHERE participant_id = ?", [pid])
        ),
    }


def withdraw(store: Store, pid: str, reason: str | None = None) -> dict[str, int]:
    """Delete every row of the participant; only an audit entry of the deletion remains."""
    from colearn_cli.live.runner import ParticipantLock

    require(store, pid)
    reason = _check_text("--reason", reason)
    if store.path is None:
        return store.withdraw(pid, reason=reason)
    lock = ParticipantLock(store.path, pid)  # not under a `colearn run` of the same participant
    lock.acquire()
    try:
        return store.withdraw(pid, reason=reason)
    finally:
        lock.release()
