"""Sweep throughput: simulated participants per second with 1 and 2 workers, and the cost per
participant as a sweep grows from 10 to 1,000 runs.

1. Speed-up: one grid (2 variants x 6 profiles x S seeds, the thesis protocol, 4 x 600 s) run
   serially in this process (--workers 1) and by a spawn pool of 2 processes (--workers 2),
   both through colearn_cli.sweeps.sweep.run_sweep into a SQLite file (one transaction per run,
   written by this process only). The wall time includes the pool start-up; the "steady"
   rate counts from the first written run to the last. Target: >= 1.7x on 2 cores.
2. Growth: sweeps of 10, 100 and 1,000 runs with shorter sets (4 x 150 s, about 30 episodes a
   run, so 1,000 runs finish in a minute or two), into one fresh file each; the cost per
   participant should stay flat as the database grows.

    python bench/sweep_scaling.py [--seeds 20] [--sizes 10,100,1000] [--workers 2]

The machine is shared: the load average is printed before and after; a loaded machine
depresses the speed-up (the parallel run competes for the same 2 cores).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.sweeps.sweep import plan_sweep, run_sweep


def timed(path: Path, plan, workers: int) -> tuple[float, float, int]:
    """(wall seconds, steady runs/s, runs)."""
    stamps: list[float] = []
    with Store(path, durable=False) as store:
        t = time.perf_counter()
        out = run_sweep(
            store, plan, workers=workers, on_run=lambda n: stamps.append(time.perf_counter())
        )
        wall = time.perf_counter() - t
    steady = (
        (len(stamps) - 1) / (stamps[-1] - stamps[0])
        if len(stamps) > 1 and stamps[-1] > stamps[0]
        else 0.0
    )
    return wall, steady, out.ran


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", type=int, default=20, help="seeds per variant and profile in part 1")
    ap.add_argument("--sizes", default="10,100,1000", help="sweep sizes (runs) in part 2")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--rounds",
        type=int,
        default=2,
        help="part 1 alternates serial and pool this often; best of",
    )
    args = ap.parse_args()
    print(
        f"machine: {os.cpu_count()} cores; load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )

    thesis = load_protocol("thesis")
    grid = plan_sweep("bench", thesis, ["lambda=0,0.8"], list(PROFILES), args.seeds)
    n = len(grid.runs)
    print(
        f"\n1. speed-up: {n} runs = 2 variants x {len(PROFILES)} profiles x {args.seeds} seeds, thesis protocol (4 x 600 s)"
    )
    serial, pooled = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):  # interleaved, so the machine's load hits both alike
            serial.append(timed(Path(tmp) / f"w1-{r}.db", grid, 1))
            pooled.append(timed(Path(tmp) / f"w{args.workers}-{r}.db", grid, args.workers))
    w1, s1 = min(x[0] for x in serial), max(x[1] for x in serial)
    wn, sn = min(x[0] for x in pooled), max(x[1] for x in pooled)
    print(f"   best of {args.rounds} rounds each")
    print(f"   1 worker (serial, in process): {n / w1:7.1f} participants/s   wall {w1:6.2f} s")
    print(
        f"   {args.workers} workers (spawn pool)      : {n / wn:7.1f} participants/s   wall {wn:6.2f} s"
        f"   (steady {sn:.1f}/s)"
    )
    print(
        f"   speed-up: {w1 / wn:.2f}x wall, {sn / s1 if s1 else float('nan'):.2f}x steady  (target >= 1.7x)"
    )

    short = thesis.with_overrides({"set_seconds": 150}, origin="bench")
    print(
        f"\n2. growth: shorter sets (4 x 150 s, ~30 episodes a run), {args.workers} workers, one fresh file per size"
    )
    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        for size in sizes:
            seeds = -(-size // (2 * len(PROFILES)))
            plan = plan_sweep("grow", short, ["lambda=0,0.8"], list(PROFILES), seeds)
            plan = type(plan)(**{**plan.__dict__, "runs": plan.runs[:size]})
            wall, steady, ran = timed(Path(tmp) / f"g{size}.db", plan, args.workers)
            db_mb = (Path(tmp) / f"g{size}.db").stat().st_size / 1e6
            print(
                f"   {ran:5d} runs: {1000 * wall / ran:7.2f} ms/participant wall"
                f"   ({1000 / steady if steady else float('nan'):6.2f} ms steady)   db {db_mb:7.1f} MB"
            )
    print(f"\nload average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
