"""Sweeps end to end: the same grid writes the same rows, resume skips finished runs, the
local process pool and a Dask cluster agree with the serial sweep, and bad --vary is one line."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.core.protocol import ProtocolError, load_protocol
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.sweeps.sweep import parse_vary, plan_sweep, run_sweep

# sets of 240 s instead of 600 s (about 50 episodes a run): the switcher still switches (after 30)
# short sets with a short reset: about 100 episodes, so that the switcher (who turns at the
# start of set 4 of the thesis protocol, episode 69) switches
SHORT = load_protocol("thesis").with_overrides(
    {"set_seconds": 240, "reset_seconds": 2.0}, origin="test"
)
VARY = ["lambda=0,0.8"]
PROFILES = ["switcher", "trainer"]

# columns stamped with the machine's wall clock (time.time()) differ between two runs
_WALL = {"created_wall", "updated_wall", "at_wall"}
_TABLES = (
    "participants",
    "sessions",
    "sets",
    "episodes",
    "steps",
    "qtables",
    "checkpoints",
    "sweep_runs",
    "run_measures",
)


def content(path: Path) -> dict[str, list[tuple]]:
    conn = sqlite3.connect(path)
    out = {}
    for t in _TABLES:
        cols = [r[1] for r in conn.execute(f"PRAGMA table_info([{t}])") if r[1] not in _WALL]
        out[t] = conn.execute(f"SELECT {', '.join(cols)} FROM [{t}] ORDER BY rowid").fetchall()
    conn.close()
    return out


def sweep(path: Path, seeds: int = 3, **kw):
    plan = plan_sweep("test", SHORT, VARY, PROFILES, seeds)
    with Store(path, durable=False) as store:
        return run_sweep(store, plan, **kw)


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("serial") / "a.db"
    out = sweep(path)
    assert (out.planned, out.ran, out.skipped) == (12, 12, 0)
    return path


def test_a_sweep_records_every_run_with_its_variant(serial):
    conn = sqlite3.connect(serial)
    rows = conn.execute(
        "SELECT p.variant_json, p.human, p.seed, p.status, r.variant_label FROM participants p"
        " JOIN sweep_runs r ON r.participant_id = p.id ORDER BY r.position"
    ).fetchall()
    assert len(rows) == 12
    assert {r[4] for r in rows} == {"lambda=0", "lambda=0.8"}
    assert {r[0] for r in rows} == {'{"lambda": 0.0}', '{"lambda": 0.8}'}
    assert {r[3] for r in rows} == {"finished"}
    assert sorted({(r[1], r[2]) for r in rows}) == [
        (p, s) for p in ("switcher", "trainer") for s in (1, 2, 3)
    ]
    measures = conn.execute(
        "SELECT COUNT(DISTINCT participant_id), COUNT(*) FROM run_measures"
    ).fetchone()
    assert measures[0] == 12
    # the switcher switches at episode 69: its re-adaptation is defined, the trainer's is not
    readapt = dict(
        conn.execute(
            "SELECT p.human, COUNT(m.value) FROM run_measures m JOIN participants p ON p.id = m.participant_id"
            " WHERE m.measure = 'readaptation' GROUP BY p.human"
        ).fetchall()
    )
    assert readapt["trainer"] == 0 and readapt["switcher"] > 0


def test_the_same_sweep_twice_writes_identical_rows(serial, tmp_path):
    again = tmp_path / "b.db"
    sweep(again)
    assert content(again) == content(serial)


def test_resume_skips_finished_runs(serial, tmp_path):
    path = tmp_path / "c.db"
    first = sweep(path, seeds=2)
    assert (first.ran, first.skipped) == (8, 0)
    with Store(path) as store:
        stamped = {r["id"]: r["created_wall"] for r in store.participants()}
        store.withdraw(next(iter(stamped)), reason="test: a lost run")
    second = sweep(path, seeds=3)
    assert (second.planned, second.ran, second.skipped) == (12, 5, 7)
    with Store(path) as store:
        kept = {r["id"]: r["created_wall"] for r in store.participants() if r["id"] in stamped}
    assert len(kept) == 8 and sum(kept[k] == v for k, v in stamped.items()) == 7  # not rewritten
    third = sweep(path, seeds=3)
    assert (third.ran, third.skipped) == (0, 12)
    # a run left unfinished (not by a sweep: each run is one transaction) is replaced whole
    with Store(path) as store:
        pid = store.participants()[0]["id"]
        store.set_status(pid, "running")
    fourth = sweep(path, seeds=3)
    assert (fourth.ran, fourth.skipped) == (1, 11)
    with Store(path) as store:
        assert store.participant(pid)["status"] == "finished"
        assert store.conn.execute("SELECT COUNT(*) FROM sweep_runs").fetchone()[0] == 12
    # a resumed sweep holds the same data as one run straight through (row order aside)
    a, b = content(path), content(serial)
    assert {
        t: sorted(map(repr, v)) for t, v in a.items() if t not in ("sessions", "sets", "episodes")
    } == {
        t: sorted(map(repr, v)) for t, v in b.items() if t not in ("sessions", "sets", "episodes")
    }


@pytest.fixture(scope="module")
def pooled(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("pooled") / "d.db"
    assert sweep(path, workers=2).ran == 12
    return path


def test_two_worker_processes_write_what_one_process_writes(serial, pooled):
    assert content(pooled) == content(serial)


def test_dask_on_a_local_cluster_writes_what_the_process_pool_writes(
    serial, pooled, tmp_path, dask_scheduler
):
    path = tmp_path / "e.db"
    out = sweep(path, executor="dask", scheduler=dask_scheduler)
    assert out.ran == 12
    assert content(path) == content(pooled) == content(serial)


def test_vary_values_are_validated_through_the_protocol():
    factors, variants = parse_vary(
        ["decomposition=true,false", "epsilon_rule=text,as_printed"], SHORT
    )
    assert factors == {"decomposition": [True, False], "epsilon_rule": ["text", "as_printed"]}
    assert [v.label for v in variants][:2] == [
        "decomposition=true, epsilon_rule=text",
        "decomposition=true, epsilon_rule=as_printed",
    ]
    with pytest.raises(ProtocolError, match=r"--vary lambda: learning.lambda = .* out of range"):
        parse_vary(["lambda=0,1.5"], SHORT)
    with pytest.raises(ProtocolError, match="unknown key 'lamda'"):
        parse_vary(["lamda=0"], SHORT)
    with pytest.raises(UsageError, match="given twice"):
        parse_vary(["lambda=0,0.0"], SHORT)
    with pytest.raises(ProtocolError, match="epsilon_floor"):  # relations between keys, per variant
        parse_vary(["epsilon_floor=0.2,0.6"], SHORT)


def test_the_thesis_configuration_is_the_reference():
    plan = plan_sweep("x", SHORT, ["decomposition=false,true", "reward=shared,binary"], PROFILES, 1)
    assert (
        plan.reference is not None and plan.reference.label == "decomposition=true, reward=shared"
    )
    assert len(plan.runs) == 4 * 2 and len({r.participant_id for r in plan.runs}) == 8


def test_bad_sweep_options_are_one_line_and_exit_2(tmp_path):
    runner = CliRunner()
    for args, words in (
        (["--vary", "lambda=0,2"], "--vary lambda"),
        (["--vary", "lambda"], "KEY=V1,V2"),
        (["--profiles", "nobody"], "unknown human"),
        (["--seeds", "0"], "--seeds 0"),
        (["--executor", "dask"], "--scheduler"),
        (["--workers", "0"], "--workers 0"),
    ):
        res = runner.invoke(app, ["sweep", "--db", str(tmp_path / "x.db"), "-q", *args])
        assert res.exit_code == 2, (args, res.output)
        lines = [l for l in res.output.splitlines() if l.strip()]
        assert len(lines) == 1 and lines[0].startswith("colearn: error:") and words in lines[0], (
            res.output
        )


def test_cli_sweep_then_report_writes_tables_and_a_figure_per_measure(tmp_path):
    proto = tmp_path / "short.toml"
    proto.write_text('name = "short"\nextends = "thesis"\n[study]\nset_seconds = 120\n')
    db, out = tmp_path / "s.db", tmp_path / "report"
    runner = CliRunner()
    res = runner.invoke(
        app,
        [
            "sweep",
            "--db",
            str(db),
            "--protocol",
            str(proto),
            "--vary",
            "lambda=0,0.8",
            "--profiles",
            "switcher,trainer",
            "--seeds",
            "2",
            "-q",
        ],
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["sweep", "report", "--db", str(db), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "effect sizes against lambda=0.8" in res.output
    names = sorted(p.name for p in out.iterdir())
    assert {
        "runs.csv",
        "summary.csv",
        "effects.csv",
        "learning_pace.png",
        "readaptation.png",
        "final_performance.png",
        "ps_sign_changes.png",
    } <= set(names)
    assert all((out / n).read_bytes()[:4] == b"\x89PNG" for n in names if n.endswith(".png"))
    assert len((out / "runs.csv").read_text().splitlines()) == 1 + 8
