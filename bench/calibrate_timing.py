"""Calibrate the reset time so that the thesis protocol gives about 22 episodes a 10-minute set
in the event world and in the PyBullet world (the thesis' teams ran about 22; issue 11).

A seeded grid search over `reset_seconds` (the robot back home with the object, and the object
back in its hand, between episodes: the one protocol timing the thesis does not give). For each
value: every built-in profile in the event world (seeds 1..S, the whole protocol) and in the
PyBullet world (seed 1, the first set of every profile). It prints the mean episodes per set
in each world and chooses the value whose worse world is nearest 22.

    python bench/calibrate_timing.py                 # the full search (several minutes)
    python bench/calibrate_timing.py --quick         # events only, for a first look
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from colearn_cli.core.humans import PROFILES  # noqa: E402
from colearn_cli.core.protocol import load_protocol  # noqa: E402
from colearn_cli.sweeps.profiles import run_profiles  # noqa: E402

TARGET = 22.0
GRID = (12.0, 14.0, 16.0, 18.0, 20.0, 22.0)


def per_set(runs: dict[str, list[list[dict]]]) -> float:
    counts = []
    for rows_of_seeds in runs.values():
        for rows in rows_of_seeds:
            sets: dict[int, int] = {}
            for r in rows:
                if r["outcome"] != "aborted":
                    sets[r["set_index"]] = sets.get(r["set_index"], 0) + 1
            counts.extend(sets.values())
    return statistics.fmean(counts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=4, help="event-world seeds per profile")
    ap.add_argument("--quick", action="store_true", help="the event world only")
    args = ap.parse_args()
    base = load_protocol("thesis")
    profiles = list(PROFILES)
    rows = []
    for reset in GRID:
        p = base.with_overrides({"reset_seconds": reset})
        ev = per_set(run_profiles(p, profiles, args.seeds, "events"))
        pb = None
        if not args.quick:
            one_set = p.with_overrides({"sets": 1})
            pb = per_set(run_profiles(one_set, profiles, 1, "pybullet"))
        worst = max(abs(ev - TARGET), abs((pb if pb is not None else ev) - TARGET))
        rows.append((reset, ev, pb, worst))
        pb_text = "-" if pb is None else f"{pb:5.1f}"
        print(f"reset_seconds {reset:5.1f}: events {ev:5.1f}  pybullet {pb_text}  episodes/set")
    best = min(rows, key=lambda r: r[3])
    print(
        f"chosen: reset_seconds = {best[0]:g} (worse world {best[3]:.1f} episodes from {TARGET:g})"
    )


if __name__ == "__main__":
    main()
