"""Sweep throughput: simulated participants per second with 1 and 2 workers, the cost per
participant from 10 to 10,000 runs, and the peak memory of the writer and of a worker.

1. Speed-up: one grid (2 variants x 6 profiles x S seeds, the thesis protocol, 4 x 600 s) run
   serially in this process (--workers 1) and by a spawn pool of 2 processes (--workers 2),
   both through colearn_cli.sweeps.sweep.run_sweep into a SQLite file (whole runs, a batch of
   them to a transaction, written by this process only). The wall time includes the pool
   start-up; the "steady" rate counts from the first written run to the last. Target: >= 1.7x
   on 2 cores.
2. Growth: sweeps of 10, 100, 1,000 and 10,000 runs with short sets (4 x 60 s, about 12
   episodes a run, the overheads at their largest share), each with 1 and 2 workers, each in a
   fresh process into a fresh file, so that its peak memory (ru_maxrss) is its own. Printed:
   participants/s and ms/participant of the wall time (pool start-up included), the workers'
   ms/participant (compute_run's own time), the file's size, the writer's and a worker's peak
   memory. Targets: the cost per participant flat as the sweep and its database grow; the
   writer's peak memory bounded (--memory-bound, MB) whatever the size: results stream, none
   are kept.

    python bench/sweep_scaling.py [--seeds 20] [--sizes 10,100,1000,10000] [--workers 2]

The machine is shared: the load average is printed before and after; a loaded machine
depresses the speed-up (the parallel run competes for the same 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.sweeps.sweep import SweepPlan, plan_sweep, run_sweep


def timed(path: Path, plan: SweepPlan, workers: int) -> tuple[float, float, int, float]:
    """(wall seconds, steady runs/s, runs, seconds spent computing runs in the workers)."""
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
    return wall, steady, out.ran, out.compute_seconds


def growth_plan(size: int, set_seconds: float) -> SweepPlan:
    short = load_protocol("thesis").with_overrides({"set_seconds": set_seconds}, origin="bench")
    seeds = -(-size // (2 * len(PROFILES)))
    plan = plan_sweep("grow", short, ["lambda=0,0.8"], list(PROFILES), seeds)
    return SweepPlan(**{**plan.__dict__, "runs": plan.runs[:size]})


def one(size: int, workers: int, set_seconds: float) -> None:
    """Part 2's single case, in its own process: prints one JSON line."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "g.db"
        wall, _, ran, compute = timed(path, growth_plan(size, set_seconds), workers)
        db_mb = path.stat().st_size / 1e6
    self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    child_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(
        json.dumps(
            {
                "ran": ran,
                "wall": wall,
                "compute": compute,
                "db_mb": db_mb,
                "writer_mb": self_kb / 1024,
                "worker_mb": child_kb / 1024 if workers > 1 else None,
            }
        )
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", type=int, default=20, help="seeds per variant and profile in part 1")
    ap.add_argument("--sizes", default="10,100,1000,10000", help="sweep sizes (runs) in part 2")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--rounds", type=int, default=2, help="part 1 alternates serial and pool this often"
    )
    ap.add_argument("--set-seconds", type=float, default=60.0, help="set length in part 2")
    ap.add_argument("--memory-bound", type=float, default=200.0, help="MB, the writer's bound")
    ap.add_argument("--skip-speedup", action="store_true", help="part 2 only")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)  # part 2's case, in a child
    args = ap.parse_args()
    if args.one:
        one(args.one, args.workers, args.set_seconds)
        return
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"machine: {os.cpu_count()} cores; load average before: {load}")

    if not args.skip_speedup:
        thesis = load_protocol("thesis")
        grid = plan_sweep("bench", thesis, ["lambda=0,0.8"], list(PROFILES), args.seeds)
        n = len(grid.runs)
        print(
            f"\n1. speed-up: {n} runs = 2 variants x {len(PROFILES)} profiles x {args.seeds} seeds,"
            " thesis protocol (4 x 600 s)"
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
            f"   {args.workers} workers (spawn pool)      : {n / wn:7.1f} participants/s"
            f"   wall {wn:6.2f} s   (steady {sn:.1f}/s)"
        )
        print(
            f"   speed-up: {w1 / wn:.2f}x wall, {sn / s1 if s1 else float('nan'):.2f}x steady"
            "  (target >= 1.7x)"
        )

    print(f"\n2. growth: sets of 4 x {args.set_seconds:g} s, each case in a fresh process and file")
    print(
        "   runs  workers  participants/s  ms/participant  worker ms/participant    db MB"
        "  writer peak MB  worker peak MB"
    )
    worst = 0.0
    for size in [int(s) for s in args.sizes.split(",")]:
        for workers in sorted({1, args.workers}):
            cmd = [sys.executable, __file__, "--one", str(size), "--workers", str(workers)]
            cmd += ["--set-seconds", str(args.set_seconds)]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            worst = max(worst, r["writer_mb"])
            worker = f"{r['worker_mb']:14.0f}" if r["worker_mb"] else f"{'-':>14}"
            print(
                f"   {r['ran']:5d}  {workers:7d}  {r['ran'] / r['wall']:14.1f}"
                f"  {1000 * r['wall'] / r['ran']:14.2f}  {1000 * r['compute'] / r['ran']:21.2f}"
                f"  {r['db_mb']:7.1f}  {r['writer_mb']:14.0f}  {worker}"
            )
    verdict = "within" if worst <= args.memory_bound else "OVER"
    print(f"   writer peak {worst:.0f} MB: {verdict} the bound of {args.memory_bound:.0f} MB")
    print(f"\nload average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
