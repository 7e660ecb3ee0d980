"""`participant add --study`, `study status`, `study reassign`: assignment stored, shown, audited."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.store import Store

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args))


def test_enrolment_assigns_the_next_order_shows_and_audits_it(tmp_path: Path):
    db = str(tmp_path / "s.db")
    ids = []
    for i in range(5):
        res = invoke("participant", "add", f"P-ST{i + 1}A", "--study", "personalities", "--db", db)
        assert res.exit_code == 0, res.output
        ids.append(f"P-ST{i + 1}A")
    with Store(Path(db)) as store:
        rows = store.conn.execute(
            "SELECT participant_id, detail_json FROM audit_log WHERE action = 'assigned' ORDER BY id"
        ).fetchall()
        orders = [json.loads(d)["order"] for _, d in rows]
        assert orders == [1, 2, 3, 4, 1]
        assert json.loads(rows[1][1])["conditions"] == [
            "follower",
            "patient",
            "leader",
            "impatient",
        ]
    shown = invoke("participant", "show", "P-ST2A", "--db", db).output
    assert (
        "study personalities (within), participant 2, order 2: follower > patient > leader > impatient"
        in shown
    )
    assert "block 4: impatient (position 4), sets 4-4" in shown
    status = invoke("study", "status", "personalities", "--db", db).output
    assert "5 of 24 participants enrolled, 0 finished" in status
    assert "   1  leader > follower > impatient > patient" in status and "  2 (0)" in status
    assert "3 more complete the cycle" in status


def test_a_change_of_order_needs_the_flag_and_a_reason_and_is_audited(tmp_path: Path):
    db = str(tmp_path / "s.db")
    invoke("participant", "add", "P-RA1A", "--study", "personalities", "--db", db)
    no_reason = invoke(
        "study", "reassign", "P-RA1A", "--study", "personalities", "--order", "3", "--db", db
    )
    assert no_reason.exit_code == 2  # --reason is required
    bad = invoke(
        "study",
        "reassign",
        "P-RA1A",
        "--study",
        "personalities",
        "--order",
        "9",
        "--reason",
        "x",
        "--db",
        db,
    )
    assert (
        bad.exit_code == 2
        and "--order 9 is not one of the study's orders; allowed: 1..4" in bad.output
    )
    ok = invoke(
        "study",
        "reassign",
        "P-RA1A",
        "--study",
        "personalities",
        "--order",
        "3",
        "--reason",
        "pilot with the patient robot first",
        "--db",
        db,
    )
    assert ok.exit_code == 0, ok.output
    with Store(Path(db)) as store:
        (detail,) = store.conn.execute(
            "SELECT detail_json FROM audit_log WHERE action = 'assignment_changed'"
        ).fetchone()
        d = json.loads(detail)
        assert d["reason"] == "pilot with the patient robot first" and d["order"] == 3
        assert d["from"][0] == "leader" and d["to"][0] == "patient"
        assert store.participant("P-RA1A")["protocol_name"] == "personalities:patient"
        first = store.conn.execute(
            "SELECT condition FROM blocks WHERE participant_id = 'P-RA1A' AND block = 1"
        ).fetchone()
        assert first == ("patient",)
        store.upsert_set(
            "P-RA1A", 1, session_id=None, status="running", set_seconds=300, elapsed_s=1, episodes=0
        )
    late = invoke(
        "study",
        "reassign",
        "P-RA1A",
        "--study",
        "personalities",
        "--order",
        "1",
        "--reason",
        "x",
        "--db",
        db,
    )
    assert late.exit_code == 2 and "has already begun the study" in late.output


def test_study_options_that_conflict_are_refused_and_write_nothing(tmp_path: Path):
    db = tmp_path / "s.db"
    res = invoke(
        "participant", "add", "--study", "personalities", "--condition", "x", "--db", str(db)
    )
    assert res.exit_code == 2 and "leave out --condition and --protocol" in res.output
    with Store(db) as store:
        assert store.participants() == []


def test_two_enrolments_at_once_get_one_order_after_the_other(tmp_path: Path):
    import threading
    import time

    from colearn_cli.core.design import load_study
    from colearn_cli.store.assignments import enrol_in_study

    db = tmp_path / "s.db"
    design = load_study("personalities")
    got: dict[str, object] = {}
    with Store(db) as first:
        Store(db).close()  # the schema exists before the second connection opens

        def second() -> None:
            with Store(db) as store:
                try:
                    got["b"] = enrol_in_study(store, design, "P-LK2A", layout="phase27")[0]
                except Exception as exc:  # noqa: BLE001 - reported below
                    got["error"] = exc

        with first.atomic():
            a, _ = enrol_in_study(first, design, "P-LK1A", layout="phase27")
            t = threading.Thread(target=second)
            t.start()
            time.sleep(0.3)  # the other enrolment begins while this one is not committed yet
        t.join(10)
    assert "error" not in got, got.get("error")
    b = got["b"]
    assert (a.sequence, a.order_index) == (1, 0)
    assert (b.sequence, b.order_index) == (2, 1)  # type: ignore[attr-defined]
