"""Power by simulation: a null design is detected about alpha of the time, a large effect
almost always; runs are reused; the cohort walks its blocks in order."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

from colearn_cli.analysis.stats import Observation, within_tests
from colearn_cli.core.design import load_study
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.sweeps.cohort import EVEN_MIX, Mix, load_mix, simulate_cohort
from colearn_cli.sweeps.power import plan_power, power_curve, run_power

TWO = """
name = "{name}"
design = "within"
participants = 8
[blocks]
sets = 1
[conditions.a]
extends = "quick"
set_seconds = {seconds}
reset_seconds = 2.0
[conditions.b]
extends = "quick"
set_seconds = {seconds}
reset_seconds = 2.0
{b}
"""
# (a short reset: a block of these short sets holds several episodes, as with the thesis'
# 22 a set; the default reset of 18 s would leave two or three)


def study(tmp_path: Path, name: str, b: str = "", seconds: float = 90.0):
    f = tmp_path / f"{name}.toml"
    f.write_text(TWO.format(name=name, b=b, seconds=seconds))
    return load_study(f)


def analyse(obs, conds):
    return within_tests(obs, conds, with_mixed=False)


def curve(design, results, ns, alpha=0.05):
    return power_curve(
        design,
        results,
        ns,
        measure="performance",
        alpha=alpha,
        analyse=analyse,
        observation=Observation,
    )


@pytest.mark.slow
def test_a_null_design_is_detected_about_alpha_of_the_time(tmp_path):
    design = study(tmp_path, "null", seconds=50.0)  # two identical conditions
    reps = 100
    plan = plan_power(design, EVEN_MIX, [6], reps)
    with Store(None, memory=True) as store:
        out = run_power(store, design, plan)
        (row,) = curve(design, out.results, [6])
    assert row.comparison == "b - a" and row.replications == reps
    assert row.mc_error == pytest.approx(math.sqrt(row.power * (1 - row.power) / reps))
    # within three Monte-Carlo errors of alpha (0.022 at p = 0.05, 100 replications); three
    # episodes a block make performance coarse, so the t-test errs on the cautious side
    assert abs(row.power - 0.05) < 3 * math.sqrt(0.05 * 0.95 / reps)
    assert abs(row.mean_difference) < 5.0  # percentage points: no effect on average


def test_a_robot_that_never_opens_is_detected_every_time(tmp_path):
    # b holds its hand closed longer than an episode lasts: no handover can succeed
    design = study(tmp_path, "large", b="hold_open_s = 60", seconds=60.0)
    plan = plan_power(design, EVEN_MIX, [3, 6], 20)
    with Store(None, memory=True) as store:
        out = run_power(store, design, plan)
        rows = {r.n: r for r in curve(design, out.results, [3, 6])}
    assert rows[6].power == 1.0 and rows[6].mc_error == 0.0
    assert rows[6].mean_difference < -30  # b - a in percentage points
    assert rows[3].power <= rows[6].power


def test_runs_are_kept_and_reused_and_more_replications_add_only_the_new_ones(tmp_path):
    design = study(tmp_path, "reuse", seconds=40.0)
    db = tmp_path / "p.db"
    with Store(db) as store:
        first = run_power(store, design, plan_power(design, EVEN_MIX, [2], 3))
        again = run_power(store, design, plan_power(design, EVEN_MIX, [2], 3))
        more = run_power(store, design, plan_power(design, EVEN_MIX, [2, 3], 4))
        assert (first.ran, first.reused) == (6, 0)
        assert (again.ran, again.reused) == (0, 6)
        assert (more.ran, more.reused) == (6, 6)  # replication 4 (3 slots) and slot 3 of 1..3
        assert sorted(first.results) == [(r, s) for r in (1, 2, 3) for s in (1, 2)]
        assert sorted(more.results) == [(r, s) for r in (1, 2, 3, 4) for s in (1, 2, 3)]
        assert all(again.results[k].blocks == first.results[k].blocks for k in first.results)
    # a changed condition is another design: nothing to reuse
    other = study(tmp_path, "reuse", b="motion_speed = 0.5", seconds=40.0)
    with Store(db) as store:
        changed = run_power(store, other, plan_power(other, EVEN_MIX, [2], 3))
    assert changed.reused == 0


def test_two_worker_processes_compute_the_same_runs(tmp_path):
    design = study(tmp_path, "workers", seconds=40.0)
    plan = plan_power(design, EVEN_MIX, [2], 2)
    with Store(None, memory=True) as a, Store(None, memory=True) as b:
        one = run_power(a, design, plan)
        two = run_power(b, design, plan, workers=2)
        assert {k: r.blocks for k, r in one.results.items()} == {
            k: r.blocks for k, r in two.results.items()
        }


def test_replications_follow_the_latin_square_and_draw_profiles_from_the_mix(tmp_path):
    design = load_study("personalities")
    mix = Mix(("trainer", "puller"), (3.0, 1.0))
    plan = plan_power(design, mix, [8], 50)
    first = [r for r in plan if r.replication == 1]
    assert [r.order for r in first[:4]] == design.orders()
    drawn = [r.profile for r in plan]
    assert set(drawn) == {"trainer", "puller"}
    assert 0.65 < drawn.count("trainer") / len(drawn) < 0.85
    with pytest.raises(UsageError, match="--n 1 is not allowed"):
        plan_power(design, mix, [1], 10)


def test_a_profile_mix_file_is_checked_in_one_line(tmp_path):
    f = tmp_path / "mix.toml"
    f.write_text("[weights]\ntrainer = 2\npuller = 1\nexplorer = 0\n")
    assert load_mix(f) == Mix(("trainer", "puller"), (2.0, 1.0))
    f.write_text("[weights]\ntrainer = -1\n")
    with pytest.raises(
        UsageError, match=r"weights.trainer = -1 is not allowed; allowed: a number >= 0"
    ):
        load_mix(f)
    f.write_text("[weights]\nnobody = 1\n")
    with pytest.raises(Exception, match="unknown human 'nobody'"):
        load_mix(f)


def test_a_simulated_cohort_walks_each_participants_blocks_in_its_order(tmp_path):
    design = study(tmp_path, "cohort", b="hold_open_s = 60", seconds=40.0)
    with Store(None, memory=True) as store:
        runs = simulate_cohort(store, design, participants=4)
        assert [r.order for r in runs] == [("a", "b"), ("b", "a")] * 2
        for r in runs:
            p = store.participant(r.participant_id)
            assert p["status"] == "finished" and p["kind"] == "simulated"
            episodes = store.episodes(r.participant_id)
            # the robot that never opens is the block of condition b, wherever it came
            b_set = 1 + r.order.index("b")
            assert all(e["outcome"] == "failure" for e in episodes if e["set_index"] == b_set)
            assert [e["episode"] for e in episodes] == list(range(1, len(episodes) + 1))
            # the world's clock runs on from one block to the next
            starts = [e["t_start"] for e in episodes]
            assert starts == sorted(starts)
        again = simulate_cohort(store, design, participants=4)  # replaced, same rows
        assert [r.order for r in again] == [r.order for r in runs]


@pytest.mark.slow
def test_the_readme_power_command_prints_a_curve_and_writes_a_figure(tmp_path):
    design_file = tmp_path / "s.toml"
    design_file.write_text(TWO.format(name="cli", b="hold_open_s = 60", seconds=40.0))
    out = tmp_path / "power.png"
    res = subprocess.run(
        [
            "colearn",
            "study",
            "power",
            str(design_file),
            "--n",
            "2,4",
            "--replications",
            "5",
            "--db",
            str(tmp_path / "p.db"),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert "N = 4" in res.stdout and "b - a" in res.stdout and "+-" in res.stdout
    assert out.stat().st_size > 10_000
    bad = subprocess.run(
        ["colearn", "study", "power", str(design_file), "--n", "x"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and bad.stderr.startswith("colearn: error: --n 'x'")


def test_runs_stream_to_the_database_several_to_a_transaction(tmp_path):
    # results are written as they arrive, batched (not one commit per run), and the outcome
    # holds none of them: it reads them back from the database
    design = study(tmp_path, "stream", seconds=30.0)
    plan = plan_power(design, EVEN_MIX, [3], 2)
    with Store(tmp_path / "s.db") as store:
        commits: list[str] = []
        store.conn.set_trace_callback(
            lambda sql: commits.append(sql) if sql.strip().upper() == "COMMIT" else None
        )
        out = run_power(store, design, plan)
        store.conn.set_trace_callback(None)
        assert out.ran == 6 and len(commits) < out.ran
        assert not isinstance(out.results, dict)
        assert len(out.results) == 6 and sorted(out.results) == sorted(
            (r.replication, r.slot) for r in plan
        )
        n = store.conn.execute("SELECT COUNT(*) FROM power_runs").fetchone()[0]
        assert n == 6


def test_dask_on_a_local_cluster_computes_the_process_pools_runs(tmp_path, dask_scheduler):
    design = study(tmp_path, "dask", seconds=30.0)
    plan = plan_power(design, EVEN_MIX, [2], 2)
    with Store(None, memory=True) as a, Store(None, memory=True) as b:
        pooled = run_power(a, design, plan, workers=2)
        dask = run_power(b, design, plan, executor="dask", scheduler=dask_scheduler)
        rows = "SELECT replication, slot, profile, order_json, blocks_json FROM power_runs"
        want = a.conn.execute(rows + " ORDER BY replication, slot").fetchall()
        assert dask.ran == pooled.ran == 4
        assert b.conn.execute(rows + " ORDER BY replication, slot").fetchall() == want
