"""Participants: enrolment, their rows, status, and withdrawal that leaves nothing of the ID."""

from __future__ import annotations

import json
import time
from typing import Any

from colearn_cli.store.base import StoreBase
from colearn_cli.store.schema import StoreError


class ParticipantRecords(StoreBase):
    """The participants table and every table that holds a participant's rows."""

    def add_participant(
        self,
        pid: str,
        *,
        protocol_name: str,
        protocol_values: dict[str, Any],
        layout: str,
        kind: str = "live",
        condition: str | None = None,
        note: str | None = None,
        human: str | None = None,
        world: str | None = None,
        seed: int | None = None,
        variant: dict[str, Any] | None = None,
    ) -> None:
        if self.participant(pid) is not None:
            raise StoreError(f"participant {pid} already exists in {self.where}")
        row = {
            "id": pid,
            "kind": kind,
            "condition": condition,
            "note": note,
            "human": human,
            "world": world,
            "protocol_name": protocol_name,
            "protocol_json": json.dumps(protocol_values, sort_keys=True),
            "variant_json": json.dumps(variant, sort_keys=True) if variant else None,
            "seed": seed,
            "layout": layout,
            "status": "enrolled",
            "created_wall": time.time(),
        }
        with self.atomic():
            # a plain INSERT (sqlite-utils' insert reads the table's schema first: a sweep or a
            # power run enrols thousands)
            self.conn.execute(
                f"INSERT INTO participants ({', '.join(row)}) VALUES ({', '.join('?' * len(row))})",
                tuple(row.values()),
            )
            self.audit(pid, "participant_added", {"kind": kind, "condition": condition})

    def participant(self, pid: str) -> dict[str, Any] | None:
        rows = self._rows("SELECT * FROM participants WHERE id = ?", (pid,))
        return rows[0] if rows else None

    def participants(self) -> list[dict[str, Any]]:
        return self._rows("SELECT * FROM participants ORDER BY created_wall, id")

    def withdraw(self, pid: str, reason: str | None = None) -> dict[str, int]:
        """Delete every row of a participant and leave nothing of the ID in the file: the rows
        are counted before anything is deleted (the cascade would hide them), the audit keeps
        a withdrawal number instead of the ID, deleted content is overwritten with zeros
        (secure_delete) and the write-ahead log is emptied into the file."""
        if self.participant(pid) is None:
            raise StoreError(f"unknown participant {pid} in {self.where}")
        counts: dict[str, int] = {}
        self.conn.execute("PRAGMA secure_delete = ON")
        try:
            with self.atomic():
                tables = self.participant_tables()
                for table in tables:
                    col = "id" if table == "participants" else "participant_id"
                    row = self.conn.execute(
                        f"SELECT COUNT(*) FROM [{table}] WHERE [{col}] = ?", (pid,)
                    ).fetchone()
                    counts[table] = int(row[0])
                for table in tables:
                    col = "id" if table == "participants" else "participant_id"
                    self.conn.execute(f"DELETE FROM [{table}] WHERE [{col}] = ?", (pid,))
                self.conn.execute("DELETE FROM audit_log WHERE participant_id = ?", (pid,))
                number = 1 + int(
                    self.conn.execute(
                        "SELECT COUNT(*) FROM audit_log WHERE action = 'participant_withdrawn'"
                    ).fetchone()[0]
                )
                self.audit(
                    None,
                    "participant_withdrawn",
                    {"withdrawal": number, "deleted_rows": counts, "reason": reason},
                )
        finally:
            self.conn.execute("PRAGMA secure_delete = OFF")
        if self.path is not None and not self.conn.in_transaction:
            # the log's frames still hold the deleted pages: copy them into the file, empty it
            # (inside a caller's transaction, e.g. a simulation replacing its own, that waits)
            self.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        return counts

    def participant_tables(self) -> list[str]:
        """Every table holding rows of a participant (children first), audit log excluded."""
        # asked for every run of a sweep: remembered while the schema stays as it is
        version = self.conn.execute("PRAGMA schema_version").fetchone()[0]
        cached = getattr(self, "_participant_tables", None)
        if cached is not None and cached[0] == version:
            return list(cached[1])
        names = []
        for t in self.db.table_names():
            if t in ("audit_log", "participants") or t.startswith("_"):
                continue
            if "participant_id" in self.db[t].columns_dict:
                names.append(t)
        order = {"steps": 0, "qtables": 0, "liability_overrides": 1, "episodes": 2}
        names.sort(key=lambda n: order.get(n, 1))
        self._participant_tables = (version, [*names, "participants"])
        return names + ["participants"]
