"""Does a simulated thesis-protocol study show learning? Per profile and set, in one world.

Simulates every built-in profile with seeds 1..N under the thesis protocol (the participants
`colearn profiles check` simulates: the same seeds, the same rows) and prints, per set, the mean
performance (% successes) with its 95 % t interval, and the mean count of human-liable handover
failures (not the secondary task's); then set 4 - set 1 of both. Issue 11 asks that performance
rise from set 1 to set 4 for the co-learning profiles (teams A, B and F: trainer, puller, taker;
the thesis finds co-learning in B and F and a rising performance in A) and that human-liable
handover failures exist and fall with practice.

    python bench/learning_study.py                          # events, 20 seeds
    python bench/learning_study.py --world pybullet --seeds 3
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from colearn_cli.core.humans import PROFILES  # noqa: E402
from colearn_cli.core.protocol import load_protocol  # noqa: E402
from colearn_cli.sweeps.profiles import MEASURES, mean_ci, run_profiles  # noqa: E402

#: the profiles whose teams the thesis saw learn (performance up from set 1 to set 4)
CO_LEARNING = ("trainer", "puller", "taker")


def per_set(runs: list[list[dict]], measure: str, sets: int) -> list[list[float]]:
    """measure's value per set (1..sets), one list of participants' values each."""
    fn = MEASURES[measure][2]
    out: list[list[float]] = [[] for _ in range(sets)]
    for rows in runs:
        for s in range(1, sets + 1):
            got = [r for r in rows if int(r["set_index"]) == s]
            v = fn(got) if got else None
            if v is not None:
                out[s - 1].append(float(v))
    return out


def fmt(values: list[float]) -> str:
    if not values:
        return "-"
    m, ci = mean_ci(values)
    return f"{m:5.1f}" if ci is None else f"{m:5.1f} [{ci[0]:5.1f},{ci[1]:5.1f}]"


def change(runs: list[list[dict]], measure: str, sets: int) -> list[float]:
    """Per participant: the measure in the last set minus in the first (both with a value)."""
    fn = MEASURES[measure][2]
    out = []
    for rows in runs:
        a = fn([r for r in rows if int(r["set_index"]) == 1])
        b = fn([r for r in rows if int(r["set_index"]) == sets])
        if a is not None and b is not None:
            out.append(float(b) - float(a))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--world", default="events", choices=("events", "pybullet"))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    protocol = load_protocol("thesis")
    sets = int(protocol.sets)
    runs = run_profiles(protocol, list(PROFILES), args.seeds, args.world, workers=args.workers)
    print(f"thesis protocol, {args.world} world, seeds 1..{args.seeds}: mean [95 % CI]")
    head = "".join(f"{'set ' + str(s):>20}" for s in range(1, sets + 1))
    for measure, label in (
        ("performance", "performance, %"),
        ("human_handover_failures", "human-liable handover failures per set"),
    ):
        print(f"\n{label}\n{'profile':12}{head}{'set ' + str(sets) + ' - set 1':>22}")
        for name, prof_runs in runs.items():
            cells = "".join(f"{fmt(v):>20}" for v in per_set(prof_runs, measure, sets))
            mark = " *" if name in CO_LEARNING else ""
            print(f"{name + mark:12}{cells}{fmt(change(prof_runs, measure, sets)):>22}")
    print("\n* co-learning profiles (teams A, B, F): performance should rise from set 1 to set 4")


if __name__ == "__main__":
    main()
