"""Golden hashes of seeded simulated studies: the same seed must write the same bytes.

A speed change to the learner, the episode loop, the event world, the humans or the store is
only a speed change if these hashes stay the same. The script runs fixed seeded studies
(the thesis protocol with the six profiles, committed per set as `colearn simulate` does and
per episode as a live run does; the flat learner; a small serial sweep) and prints one
sha256 per table, over the rows as CSV in rowid order, wall-clock stamps left out.

    python bench/golden.py                 # print the hashes
    python bench/golden.py --save FILE     # keep them as the reference
    python bench/golden.py --check [FILE]  # compare with a reference; exit 1 if any differs

FILE defaults to bench/golden.json, the hashes of the code on main (numpy 2.4, CPython 3.11,
x86-64). A change that alters a random stream on purpose saves new ones in the same commit and
says why in its message.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import sqlite3
import sys
import tempfile
from pathlib import Path

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.study import PER_EPISODE
from colearn_cli.sweeps.simulate import simulate
from colearn_cli.sweeps.sweep import plan_sweep, run_sweep
from colearn_cli.wiring import simulated_participant

REFERENCE = Path(__file__).with_name("golden.json")

# stamped with the machine's clock (time.time()) or the script's command line, so they differ
# between two runs of the same study
WALL = {"created_wall", "updated_wall", "at_wall", "command"}
TABLES = (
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


def table_hashes(path: Path) -> dict[str, str]:
    """sha256 of every table's rows as CSV (rowid order, wall-clock columns left out)."""
    conn = sqlite3.connect(path)
    out = {}
    for t in TABLES:
        cols = [r[1] for r in conn.execute(f"PRAGMA table_info([{t}])") if r[1] not in WALL]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for row in conn.execute(f"SELECT {', '.join(cols)} FROM [{t}] ORDER BY rowid"):
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])
        text = buf.getvalue()
        if text.count("\n") > 1:
            out[t] = f"{hashlib.sha256(text.encode()).hexdigest()} ({text.count(chr(10)) - 1} rows)"
    conn.close()
    return out


def studies(tmp: Path) -> dict[str, dict[str, str]]:
    thesis = load_protocol("thesis")
    short = thesis.with_overrides({"set_seconds": 240}, origin="golden")
    flat = short.with_overrides({"decomposition": False}, origin="golden")
    out = {}

    path = tmp / "simulate.db"  # colearn simulate: six profiles, twice each, one commit per set
    with Store(path) as store:
        simulate(store, thesis, list(PROFILES), participants=12, seed=7)
    out["simulate thesis x12"] = table_hashes(path)

    path = tmp / "flat.db"
    with Store(path) as store:
        simulate(store, flat, list(PROFILES), participants=6, seed=3)
    out["simulate flat x6"] = table_hashes(path)

    path = tmp / "live.db"  # a live run's commit rule: one transaction per episode
    with Store(path) as store:
        for i, profile in enumerate(PROFILES):
            study = simulated_participant(
                store, short, f"L{i}", profile, seed=11, index=i, commit=PER_EPISODE
            )
            study.run()
    out["per-episode commits x6"] = table_hashes(path)

    path = tmp / "sweep.db"
    plan = plan_sweep("golden", short, ["lambda=0,0.8"], list(PROFILES), 2)
    with Store(path, durable=False) as store:
        run_sweep(store, plan)
    out["sweep 2 x 6 x 2"] = table_hashes(path)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--save", type=Path, help="write the hashes to this JSON file")
    ap.add_argument(
        "--check",
        type=Path,
        nargs="?",
        const=REFERENCE,
        help=f"compare with the hashes in this JSON file (default {REFERENCE.name})",
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        got = studies(Path(tmp))
    for study, tables in got.items():
        print(study)
        for t, h in tables.items():
            print(f"  {t:13s} {h}")
    if args.save:
        args.save.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    if args.check:
        want = json.loads(args.check.read_text())
        bad = [
            f"{s} / {t}"
            for s in sorted(set(want) | set(got))
            for t in sorted(set(want.get(s, {})) | set(got.get(s, {})))
            if want.get(s, {}).get(t) != got.get(s, {}).get(t)
        ]
        if bad:
            print("DIFFERENT: " + "; ".join(bad))
            return 1
        print("identical to " + str(args.check))
    return 0


if __name__ == "__main__":
    sys.exit(main())
