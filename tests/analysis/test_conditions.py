"""`colearn report --study`: blocks by condition, their questionnaires, figures and the summary."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from colearn_cli.analysis.conditions import block_rows, condition_report
from colearn_cli.core.design import load_study
from colearn_cli.core.questionnaire import load_questionnaire
from colearn_cli.store import Store
from colearn_cli.store.questionnaire import record_questionnaire
from colearn_cli.sweeps.cohort import Mix, simulate_cohort

STUDY = """
name = "two"
design = "within"
participants = 4
[conditions.open]
extends = "quick"
set_seconds = 60
[conditions.closed]
extends = "quick"
set_seconds = 60
hold_open_s = 60
"""


@pytest.fixture
def cohort(tmp_path: Path):
    f = tmp_path / "two.toml"
    f.write_text(STUDY)
    design = load_study(f)
    db = tmp_path / "c.db"
    with Store(db) as store:
        runs = simulate_cohort(store, design, mix=Mix(("trainer",), (1.0,)))
        q = load_questionnaire("fluency-15")
        # every item answered 6 after the open robot's block, 2 after the closed one's
        for r in runs:
            for block, cond in enumerate(r.order, start=1):
                record_questionnaire(
                    store, r.participant_id, block, q, [6 if cond == "open" else 2] * 15
                )
    return design, db, runs, f


def test_blocks_carry_condition_position_measures_and_the_blocks_questionnaire(cohort):
    design, db, runs, _ = cohort
    with Store(db) as store:
        rows = block_rows(store, design, kind="simulated")
    assert len(rows) == 8
    for r in rows:
        want_position = 1 + next(x.order for x in runs if x.participant_id == r.participant).index(
            r.condition
        )
        assert r.position == want_position
        if r.condition == "closed":  # the hand never opens: nothing is handed over
            assert r.values["performance"] == 0.0
            assert r.values["robot_liability"] is not None
        # by hand (docs/method.md section 6): all items 6, the reversed 10, 12, 14 score 2, so
        # relative contribution (2+6+2+6)/4 = 4 and shared goal (2+6)/2 = 4, the other four
        # subscales 6: overall 32/6. All items 2: those two are 4 again, the others 2: 16/6.
        want = 32 / 6 if r.condition == "open" else 16 / 6
        assert r.values["overall_fluency"] == pytest.approx(want)
        assert r.values["perception_of_shared_goal"] == pytest.approx(4.0)


def test_the_study_report_draws_the_figures_and_tests_the_differences(cohort, tmp_path):
    design, db, _, study_file = cohort
    with Store(db) as store:
        rep = condition_report(store, design, tmp_path / "rep", kind="simulated")
    assert [p.name for p in rep.figures] == [
        "conditions_performance.png",
        "conditions_fluency.png",
        "conditions_strategies_liability.png",
        "conditions_order.png",
    ]
    assert all(p.stat().st_size > 10_000 for p in rep.figures)
    (perf,) = rep.tests["performance"].pairs
    assert (perf.a, perf.b, perf.n) == ("open", "closed", 4) and perf.mean < -20
    (flu,) = rep.tests["overall_fluency"].pairs
    assert flu.mean < -2 and flu.p < 0.05
    lines = rep.table.read_text().splitlines()
    assert lines[0].startswith("participant,block,condition,position,repetition,performance,")
    assert len(lines) == 1 + 8 and "perception_of_shared_goal" in lines[0]
    text = rep.summary.read_text()
    assert "| closed - open | 4 |" in text and "mixed model term" in text and "position" in text
    res = subprocess.run(
        [
            "colearn",
            "report",
            "--study",
            str(study_file),
            "--out",
            str(tmp_path / "cli"),
            "--db",
            str(db),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "no participants with a block run yet" in res.stderr


def test_the_export_has_one_blocks_row_per_block_with_condition_and_order_position(
    cohort, tmp_path
):
    import csv

    from colearn_cli.analysis.export import export

    design, db, runs, _ = cohort
    with Store(db) as store:
        export(store, tmp_path / "ex")
    with (tmp_path / "ex" / "blocks.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8
    first = runs[1]  # the second participant got the second order: closed, then open
    mine = [r for r in rows if r["participant"] == first.participant_id]
    assert [(r["block"], r["condition"], r["position"], r["first_set"]) for r in mine] == [
        ("1", "closed", "1", "1"),
        ("2", "open", "2", "2"),
    ]
    assert mine[0]["order"] == "closed>open" and mine[0]["sequence"] == "2"
