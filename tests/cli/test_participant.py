"""`colearn participant`: pseudonymous IDs only, validated; withdraw leaves only the audit entry."""

from __future__ import annotations

import json
import re
from pathlib import Path

from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.live.participants import (
    ALPHABET,
    ID_PATTERN,
    check_participant_id,
    new_participant_id,
)
from colearn_cli.store import Store

runner = CliRunner()


def _run(db: Path, *args: str):
    return runner.invoke(app, ["participant", *args, "--db", str(db)])


def test_a_generated_id_uses_only_the_unambiguous_alphabet() -> None:
    for _ in range(200):
        pid = new_participant_id()
        assert re.fullmatch(ID_PATTERN, pid)
        assert all(c in ALPHABET for c in pid[2:])
    assert not set(ALPHABET) & set("0O1IL2Z5S8BUV")


def test_add_without_an_id_prints_a_generated_one(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    res = _run(db, "add", "--condition", "shared")
    assert res.exit_code == 0, res.output
    pid = res.output.strip()
    assert re.fullmatch(ID_PATTERN, pid)
    with Store(db) as store:
        row = store.participant(pid)
    assert row["kind"] == "live" and row["condition"] == "shared" and row["status"] == "enrolled"


def test_a_given_id_that_looks_like_a_name_is_refused_with_the_pattern(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    res = _run(db, "add", "Alice")
    assert res.exit_code == 2
    assert ID_PATTERN in res.output and res.output.count("\n") == 1
    with Store(db) as store:
        assert store.participants() == []


def test_the_same_id_twice_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    assert _run(db, "add", "P-7K3Q").exit_code == 0
    res = _run(db, "add", "P-7K3Q")
    assert res.exit_code == 2 and "already exists" in res.output


def test_help_says_the_database_holds_no_names(tmp_path: Path) -> None:
    res = runner.invoke(app, ["participant", "--help"])
    assert res.exit_code == 0
    assert "holds no names or contact data" in " ".join(res.output.replace("│", " ").split())
    res = runner.invoke(app, ["participant", "add", "--help"])
    assert "P-[A-Z0-9]{3,8}" in res.output


def test_list_and_show(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    _run(db, "add", "P-AAAA", "--note", "left-handed")
    _run(db, "add", "P-CCCC", "--condition", "binary")
    res = _run(db, "list")
    assert res.exit_code == 0
    assert "P-AAAA" in res.output and "P-CCCC" in res.output and "binary" in res.output
    res = _run(db, "show", "P-AAAA")
    assert res.exit_code == 0 and "left-handed" in res.output and "enrolled" in res.output
    res = _run(db, "show", "P-NOPE")
    assert res.exit_code == 2 and "unknown participant P-NOPE" in res.output


def test_withdraw_deletes_every_row_and_keeps_only_the_deletion(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    _run(db, "add", "P-AAAA")
    with Store(db) as store:
        store.add_note("P-AAAA", "something", set_index=1, episode=None, wall=1.0, mono=1.0)
    res = _run(db, "withdraw", "P-AAAA", "--reason", "asked", "--yes")
    assert res.exit_code == 0, res.output
    with Store(db) as store:
        assert store.participant("P-AAAA") is None
        for table in store.participant_tables():
            col = "id" if table == "participants" else "participant_id"
            assert (
                store.conn.execute(
                    f"SELECT COUNT(*) FROM [{table}] WHERE [{col}] = 'P-AAAA'"
                ).fetchone()[0]
                == 0
            )
        audit = store.conn.execute(
            "SELECT action FROM audit_log WHERE participant_id = 'P-AAAA'"
        ).fetchall()
        kept = store.conn.execute(
            "SELECT participant_id, detail_json FROM audit_log WHERE action = 'participant_withdrawn'"
        ).fetchall()
    # the audit keeps the withdrawal by its number, not by the ID (issue 13)
    assert audit == []
    assert [(pid, json.loads(d)["withdrawal"]) for pid, d in kept] == [(None, 1)]


def test_withdraw_of_an_unknown_participant_is_one_line(tmp_path: Path) -> None:
    res = _run(tmp_path / "s.db", "withdraw", "P-NOPE", "--yes")
    assert res.exit_code == 2 and "unknown participant" in res.output


def test_check_participant_id_accepts_an_experimenters_own_list() -> None:
    assert check_participant_id("P-001") == "P-001"


def test_withdraw_is_refused_while_the_participant_runs(tmp_path: Path) -> None:
    from colearn_cli.live.runner import ParticipantLock

    db = tmp_path / "s.db"
    _run(db, "add", "P-AAAA")
    lock = ParticipantLock(db, "P-AAAA")
    lock.acquire()
    try:
        res = _run(db, "withdraw", "P-AAAA", "--yes")
    finally:
        lock.release()
    assert res.exit_code == 2 and "busy" in res.output
    with Store(db) as store:
        assert store.participant("P-AAAA") is not None


def test_list_says_interrupted_when_no_run_holds_a_running_participant(tmp_path: Path) -> None:
    from colearn_cli.live.runner import ParticipantLock

    db = tmp_path / "s.db"
    _run(db, "add", "P-AAAA")
    _run(db, "add", "P-CCCCCCCC", "--condition", "a-rather-long-condition-name")
    with Store(db) as store:  # what a killed run leaves: status running, nobody at it
        store.set_status("P-AAAA", "running")
        store.set_status("P-CCCCCCCC", "running")
    lock = ParticipantLock(db, "P-CCCCCCCC")
    lock.acquire()  # this one's run is alive
    try:
        res = _run(db, "list")
    finally:
        lock.release()
    assert res.exit_code == 0, res.output
    rows = {line.split()[0]: line for line in res.stdout.splitlines()}
    assert rows["P-AAAA"].split()[2] == "interrupted"
    assert rows["P-CCCCCCCC"].split()[2] == "running"
    assert "--resume" in res.stderr
    # the columns line up whatever the lengths of the IDs and conditions
    head, *body = res.stdout.splitlines()
    status, enrolled = head.index("status"), head.index("enrolled")
    sets_end, episodes_end = head.index("sets") + 4, head.index("episodes") + 8
    for line in body:
        assert line[status - 2 : status] == "  " and line[status] != " ", body
        assert line[enrolled:].startswith("2") and line[enrolled - 2 : enrolled] == "  ", body
        assert line[sets_end - 1].isdigit() and line[sets_end] == " ", body
        assert line[episodes_end - 1].isdigit() and line[episodes_end] == " ", body
    with Store(db) as store:  # listing changes nothing
        assert store.participant("P-AAAA")["status"] == "running"
