"""Finding 1 of the reliability audit: an export taken while a run writes must agree with
itself across its files (one read transaction over every table)."""

from __future__ import annotations

import csv
import subprocess
import sys
from collections import Counter
from pathlib import Path

from colearn_cli.analysis.export import export
from colearn_cli.store import Store


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _check_agrees(out: Path) -> int:
    episodes = _rows(out / "episodes.csv")
    per_pid = Counter(r["participant"] for r in episodes)
    assert Counter(r["participant"] for r in _rows(out / "epsilon.csv")) == per_pid
    sets = Counter()
    for r in _rows(out / "sets.csv"):
        sets[r["participant"]] += int(r["episodes"])
    assert +sets == +per_pid, "sets.csv counts episodes that episodes.csv does not hold"
    ids = {(r["participant"], r["episode"]) for r in episodes}
    q_ids = {(r["participant"], r["episode"]) for r in _rows(out / "qvalues.csv")}
    assert q_ids <= ids, "qvalues.csv holds episodes missing from episodes.csv"
    s_ids = {(r["participant"], r["episode"]) for r in _rows(out / "steps.csv")}
    assert s_ids <= ids
    people = {r["participant"] for r in _rows(out / "participants.csv")}
    assert set(per_pid) <= people
    return len(episodes)


def test_exports_taken_while_a_simulation_writes_agree_across_their_files(tmp_path: Path) -> None:
    db = tmp_path / "study.db"
    Store(db).close()
    writer = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "colearn_cli.cli.main",
            "simulate",
            "--db",
            str(db),
            "--participants",
            "12",
            "--profile",
            "puller,trainer",
            "--set",
            "set_seconds=15",
            "--seed",
            "3",
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    sizes = []
    try:
        with Store(db) as store:
            while writer.poll() is None or len(sizes) < 3:
                out = tmp_path / f"export{len(sizes)}"
                export(store, out)
                sizes.append(_check_agrees(out))
    finally:
        writer.wait(120)
    assert writer.returncode == 0, writer.stderr.read() if writer.stderr else ""
    # the exports saw the file grow: they were taken while it was being written
    assert len(set(sizes)) >= 2, sizes
