"""summary.md's honest measures: coverage over the episodes not aborted (with the counts), a
variable or a preference that never varied is "not informative", a set 1 performance at a
bound says it cannot show learning, and the learning pace keeps participants who never reach
the criterion (censored, Kaplan-Meier)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from colearn_cli.analysis.indicators import bound, never_moved, summary_section
from colearn_cli.analysis.report import load_participant, make_report
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.spaces import VARIABLES
from colearn_cli.store import Store
from colearn_cli.sweeps.simulate import simulate


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    path = tmp_path_factory.mktemp("coverage") / "study.db"
    with Store(path) as store:
        runs = simulate(
            store, load_protocol("quick"), ["trainer", "overloaded"], participants=2, seed=5
        )
        pids = [r.participant_id for r in runs]
        # episode 2 of the first participant aborted after its steps were written
        store.conn.execute(
            "UPDATE episodes SET outcome = 'aborted' WHERE participant_id = ? AND episode = 2",
            (pids[0],),
        )
        store.conn.commit()
    return path, pids


def test_coverage_counts_the_episodes_not_aborted_above_and_below_the_line(db):
    path, pids = db
    with Store(path) as store:
        d = load_participant(store, pids[0])
        total = store.conn.execute(
            "SELECT COUNT(*) FROM episodes WHERE participant_id = ?", (pids[0],)
        ).fetchone()[0]
        for v in VARIABLES:
            (want,) = store.conn.execute(
                f"SELECT COUNT(DISTINCT episode) FROM steps WHERE participant_id = ? AND {v}"
                " AND episode != 2",
                (pids[0],),
            ).fetchone()
            assert d.variables_count[v] == want, v
    assert (d.counted, d.aborted) == (total - 1, 1)
    assert all(0.0 <= s <= 1.0 for s in d.variables_seen.values())
    text = summary_section(d)
    assert "(1 aborted episode(s) left out)" in text
    assert f"palm_up {d.variables_count['palm_up']}/{total - 1}" in text


def test_what_never_varied_is_not_informative():
    assert never_moved([None, 0.0, 0.0, None, 0.0]) and never_moved([])
    assert not never_moved([0.0, 0.0, 1.5])
    assert (bound(95.0), bound(100.0), bound(5.0), bound(0.0)) == ("ceiling",) * 2 + ("floor",) * 2
    assert bound(94.9) is None and bound(5.1) is None and bound(None) is None


def test_summary_md_says_so(db, tmp_path):
    path, pids = db
    with Store(path) as store:
        result = make_report(store, tmp_path / "r")
        datas = [load_participant(store, p) for p in pids]
    text = result.summary.read_text(encoding="utf-8")
    for d in datas:
        done = [e for e in d.episodes if e["outcome"] != "aborted"]
        for key in ("p_palm_up", "p_palm_down"):
            name = "P_" + key[2:]
            quiet = f"{name} not informative (never moved from its start)"
            assert (quiet in summary_section(d)) == never_moved([e.get(key) for e in done])
        for v, k in d.variables_count.items():
            flat = f"{v} {k}/{d.counted} ({100 * k / d.counted:.0f}%) (no variation"
            assert (flat in summary_section(d)) == (k in (0, d.counted)), v
    # every participant counts in the learning pace, reached or not
    assert "Learning pace (R2, episodes until 80% success over 10) over the participants: " in text
    assert f"of {len(pids)} censored (never reached)" in text


def test_a_set_1_performance_at_the_ceiling_cannot_show_learning(db):
    path, pids = db
    with Store(path) as store:
        d = load_participant(store, pids[1])
    first = d.measures[1]
    d.measures[1] = replace(first, performance_rate=100.0)  # a team that never fails in set 1
    text = summary_section(d)
    assert "Set 1 performance 100% is at the ceiling: performance and the episodes" in text
    d.measures[1] = replace(first, performance_rate=4.0)
    assert "Set 1 performance 4% is at the floor" in summary_section(d)
    d.measures[1] = replace(first, performance_rate=50.0)
    assert "is at the" not in summary_section(d)
