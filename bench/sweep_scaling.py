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
   fresh process into a fresh file, so that its peak memory is its own (VmHWM, the process's
   own high-water mark of resident memory, read from /proc; ru_maxrss is not: Linux carries
   it over fork and exec, so a child reports at least what its parent held when it was
   started, and the workers' peaks are sampled every 0.2 s while they run). Printed:
   participants/s and ms/participant of the wall time (pool start-up included), the workers'
   ms/participant (compute_run's own time), the file's size, the writer's and a worker's peak
   memory, and the writer's own CPU time per participant (with 2 workers: how busy the parent
   is; under 90 % of the wall time it is not the bottleneck). Targets: the cost per participant
   flat as the sweep and its database grow; the writer's peak memory bounded (--memory-bound,
   MB) whatever the size: results stream, none are kept.
2b. The same at the thesis' sets (4 x 600 s, about 90 episodes a run), 10 to 10,000 runs
   (--thesis-sizes; the 10,000 point is about 900,000 episodes and a 1.4 GB file: minutes).

3. Power runs: `colearn study power`'s path (sweeps/power.py: plan, run through the executor,
   results streamed to power_runs through executor.write_batched, the curve read back a
   replication at a time) for a two-condition design of short blocks (1 x 60 s, cohorts of
   5), 10 to 10,000 simulated participants with 1 and 2 workers, each case in a fresh process
   and file: participants/s, ms/participant, the writer's and a worker's peak memory (the
   writer's after the curve too). Target: the writer's peak flat as the runs grow.

4. Dask: one grid (2 variants x 6 profiles x --dask-seeds seeds, 4 x 60 s) through the spawn
   pool and through a local Dask cluster of as many worker processes: participants/s of each,
   and a sha256 per table of both files (bench/golden.py's, wall stamps left out): the same
   rows, or the tables that differ.

    python bench/sweep_scaling.py [--seeds 20] [--sizes 10,100,1000,10000] [--workers 2]
                                  [--thesis-sizes 10,100,1000,10000] [--dask-seeds 5]
                                  [--power-sizes 10,100,1000,10000] [--skip-growth]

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


def own_peak_mb() -> float:
    """This process's peak resident memory since it was started (VmHWM). ru_maxrss is not
    that on Linux: it is kept over fork and exec, so a fresh `python` started by a parent of
    91 MB reports at least 91 MB whatever it does itself."""
    try:
        return _vm_hwm_kb("self") / 1024
    except OSError:  # no /proc: the best there is
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _vm_hwm_kb(pid: str) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    raise OSError(f"no VmHWM in /proc/{pid}/status")


class ChildPeaks:
    """The largest VmHWM of this process's child processes (the workers), sampled every
    `every` seconds by a thread while they run (a peak reached in a worker's last moments
    before it exits can be missed; a worker's memory grows with its runs, not at its end)."""

    def __init__(self, every: float = 0.2) -> None:
        import threading

        self.peak_kb = 0
        self.every = every
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)

    def __enter__(self) -> ChildPeaks:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _children(self) -> list[str]:
        me = os.getpid()
        out = []
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                with open(f"/proc/{pid}/stat") as f:
                    # the command may hold spaces and parentheses: the ppid follows the last ')'
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == me:
                        out.append(pid)
            except (OSError, ValueError, IndexError):
                continue
        return out

    def _watch(self) -> None:
        while True:
            try:
                for pid in self._children():
                    try:
                        self.peak_kb = max(self.peak_kb, _vm_hwm_kb(pid))
                    except OSError:
                        pass  # it has just exited
            except OSError:
                return  # no /proc
            if self._stop.wait(self.every):
                return

    @property
    def mb(self) -> float | None:
        return self.peak_kb / 1024 if self.peak_kb else None


def cpu_seconds() -> float:
    """This process's own CPU time (user + system), its children's not counted."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timed(
    path: Path, plan: SweepPlan, workers: int, **executor: str
) -> tuple[float, float, int, float, float]:
    """(wall seconds, steady runs/s, runs, seconds spent computing runs in the workers, CPU
    seconds of this process, the writer)."""
    stamps: list[float] = []
    with Store(path, durable=False) as store:
        t, c = time.perf_counter(), cpu_seconds()
        out = run_sweep(
            store,
            plan,
            workers=workers,
            on_run=lambda n: stamps.append(time.perf_counter()),
            **executor,  # type: ignore[arg-type]
        )
        wall, cpu = time.perf_counter() - t, cpu_seconds() - c
    steady = (
        (len(stamps) - 1) / (stamps[-1] - stamps[0])
        if len(stamps) > 1 and stamps[-1] > stamps[0]
        else 0.0
    )
    return wall, steady, out.ran, out.compute_seconds, cpu


def growth_plan(size: int, set_seconds: float) -> SweepPlan:
    short = load_protocol("thesis").with_overrides({"set_seconds": set_seconds}, origin="bench")
    seeds = -(-size // (2 * len(PROFILES)))
    plan = plan_sweep("grow", short, ["lambda=0,0.8"], list(PROFILES), seeds)
    return SweepPlan(**{**plan.__dict__, "runs": plan.runs[:size]})


def one(size: int, workers: int, set_seconds: float) -> None:
    """Part 2's single case, in its own process: prints one JSON line."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "g.db"
        with ChildPeaks() as workers_peak:
            wall, _, ran, compute, cpu = timed(path, growth_plan(size, set_seconds), workers)
        db_mb = path.stat().st_size / 1e6
    print(
        json.dumps(
            {
                "ran": ran,
                "wall": wall,
                "compute": compute,
                "writer_cpu": cpu,
                "db_mb": db_mb,
                "writer_mb": own_peak_mb(),
                "worker_mb": workers_peak.mb if workers > 1 else None,
            }
        )
    )


POWER_DESIGN = """
name = "bench-power"
design = "within"
participants = 5
[blocks]
sets = 1
[conditions.a]
extends = "quick"
set_seconds = 60.0
reset_seconds = 2.0
[conditions.b]
extends = "quick"
set_seconds = 60.0
reset_seconds = 2.0
motion_speed = 0.5
"""


def one_power(size: int, workers: int) -> None:
    """Part 3's single case, in its own process: prints one JSON line."""
    from colearn_cli.analysis.stats import Observation, within_tests
    from colearn_cli.core.design import load_study
    from colearn_cli.sweeps.cohort import EVEN_MIX
    from colearn_cli.sweeps.power import plan_power, power_curve, run_power

    cohort = 5
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "bench-power.toml"
        f.write_text(POWER_DESIGN)
        design = load_study(f)
        plan = plan_power(design, EVEN_MIX, [cohort], max(2, size // cohort))
        path = Path(tmp) / "p.db"
        with Store(path, durable=False) as store, ChildPeaks() as workers_peak:
            t = time.perf_counter()
            out = run_power(store, design, plan, workers=workers)
            wall = time.perf_counter() - t
            run_mb = own_peak_mb()
            compute = store.conn.execute("SELECT SUM(seconds) FROM power_runs").fetchone()[0]
            t = time.perf_counter()
            rows = power_curve(
                design,
                out.results,
                [cohort],
                measure="performance",
                alpha=0.05,
                analyse=lambda obs, conds: within_tests(obs, conds, with_mixed=False),
                observation=Observation,
            )
            curve_s = time.perf_counter() - t
        db_mb = path.stat().st_size / 1e6
    print(
        json.dumps(
            {
                "ran": out.ran,
                "wall": wall,
                "compute": compute,
                "curve_s": curve_s,
                "power": rows[0].power,
                "db_mb": db_mb,
                "writer_mb": run_mb,
                "writer_curve_mb": own_peak_mb(),
                "worker_mb": workers_peak.mb if workers > 1 else None,
            }
        )
    )


def power_part(sizes: list[int], workers_n: int, memory_bound: float) -> None:
    print(
        "\n3. power runs: 2 conditions x 1 block of 60 s, cohorts of 5, each case in a fresh"
        " process and file"
    )
    print(
        "   participants  workers  participants/s  ms/participant  worker ms/participant"
        "    db MB  writer peak MB  after curve MB  worker peak MB"
    )
    worst = 0.0
    for size in sizes:
        for workers in sorted({1, workers_n}):
            cmd = [sys.executable, __file__, "--one-power", str(size), "--workers", str(workers)]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            worst = max(worst, r["writer_curve_mb"])
            worker = f"{r['worker_mb']:14.0f}" if r["worker_mb"] else f"{'-':>14}"
            print(
                f"   {r['ran']:12d}  {workers:7d}  {r['ran'] / r['wall']:14.1f}"
                f"  {1000 * r['wall'] / r['ran']:14.2f}  {1000 * r['compute'] / r['ran']:21.2f}"
                f"  {r['db_mb']:7.1f}  {r['writer_mb']:14.0f}  {r['writer_curve_mb']:14.0f}"
                f"  {worker}",
                flush=True,
            )
    verdict = "within" if worst <= memory_bound else "OVER"
    print(f"   writer peak {worst:.0f} MB: {verdict} the bound of {memory_bound:.0f} MB")


def growth_part(
    title: str, sizes: list[int], workers_n: int, set_seconds: float, memory_bound: float
) -> None:
    print(f"\n{title} growth: sets of 4 x {set_seconds:g} s, each case in a fresh process and file")
    print(
        "   runs  workers  participants/s  ms/participant  worker ms/participant"
        "  writer CPU ms/participant    db MB  writer peak MB  worker peak MB"
    )
    worst = 0.0
    cost: dict[int, list[tuple[int, float, float]]] = {}
    busy: list[float] = []
    for size in sizes:
        for workers in sorted({1, workers_n}):
            cmd = [sys.executable, __file__, "--one", str(size), "--workers", str(workers)]
            cmd += ["--set-seconds", str(set_seconds)]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            worst = max(worst, r["writer_mb"])
            n = r["ran"]
            cost.setdefault(workers, []).append((n, r["wall"] / n, r["compute"] / n))
            if workers > 1:
                # the writer keeps up if its own CPU per run is below the pool's time per run
                busy.append(r["writer_cpu"] / r["wall"])
            worker = f"{r['worker_mb']:14.0f}" if r["worker_mb"] else f"{'-':>14}"
            print(
                f"   {n:5d}  {workers:7d}  {n / r['wall']:14.1f}"
                f"  {1000 * r['wall'] / n:14.2f}  {1000 * r['compute'] / n:21.2f}"
                f"  {1000 * r['writer_cpu'] / n:25.2f}"
                f"  {r['db_mb']:7.1f}  {r['writer_mb']:14.0f}  {worker}",
                flush=True,
            )
    for workers, rows in cost.items():
        comp = [c for _, _, c in rows]
        # the smallest sweeps carry the pool's start-up (about a second) in their wall time
        big = [w for n, w, _ in rows if n >= 100]
        walls, frm = (big, "from 100 runs") if big else ([w for _, w, _ in rows], "over all")
        print(
            f"   {workers} worker(s): compute per participant {1000 * min(comp):.2f}-"
            f"{1000 * max(comp):.2f} ms over {rows[0][0]}-{rows[-1][0]} runs"
            f" (max/min {max(comp) / min(comp):.2f}); wall per participant {frm}"
            f" max/min {max(walls) / min(walls):.2f}"
        )
    if busy:
        print(
            f"   the writer (parent) was busy {100 * min(busy):.0f}-{100 * max(busy):.0f} % of the"
            f" wall time with {workers_n} workers: "
            + ("never the bottleneck" if max(busy) < 0.9 else "AT ITS LIMIT")
        )
    verdict = "within" if worst <= memory_bound else "OVER"
    print(f"   writer peak {worst:.0f} MB: {verdict} the bound of {memory_bound:.0f} MB")


def dask_part(seeds: int, workers: int) -> None:
    """The same grid through the spawn pool and a local Dask cluster: the same rows, and the
    participants/s of each."""
    from golden import table_hashes  # bench/golden.py: a sha256 per table, wall stamps left out

    try:
        from distributed import LocalCluster
    except ImportError:
        print("\n4. Dask: dask.distributed is not installed (pip install 'dask[distributed]')")
        return
    short = load_protocol("thesis").with_overrides({"set_seconds": 60.0}, origin="bench")
    grid = plan_sweep("bench", short, ["lambda=0,0.8"], list(PROFILES), seeds)
    n = len(grid.runs)
    print(
        f"\n4. Dask vs the process pool: {n} runs (4 x 60 s sets), {workers} workers each"
        " (a local Dask cluster of worker processes, one thread each)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        pool = timed(Path(tmp) / "pool.db", grid, workers)
        with LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster:
            dask = timed(
                Path(tmp) / "dask.db",
                grid,
                workers,
                executor="dask",
                scheduler=cluster.scheduler_address,
            )
        a, b = table_hashes(Path(tmp) / "pool.db"), table_hashes(Path(tmp) / "dask.db")
    print(f"   process pool: {n / pool[0]:7.1f} participants/s   wall {pool[0]:6.2f} s")
    print(
        f"   Dask        : {n / dask[0]:7.1f} participants/s   wall {dask[0]:6.2f} s (cluster up)"
    )
    same = [t for t in a if a[t] == b.get(t)]
    differ = sorted(set(a) ^ set(b) | {t for t in a if a[t] != b.get(t)})
    print(
        f"   rows: {len(same)} tables identical (sha256 over every row, wall stamps left out)"
        + (f"; DIFFERENT: {', '.join(differ)}" if differ else "; none differs")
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
    ap.add_argument("--skip-speedup", action="store_true", help="no part 1")
    ap.add_argument("--skip-growth", action="store_true", help="no part 2")
    ap.add_argument("--power-sizes", default="10,100,1000,10000", help="part 3 ('' skips it)")
    ap.add_argument(
        "--thesis-sizes",
        default="10,100,1000,10000",
        help="sweep sizes at the thesis' sets of 4 x 600 s (part 2b; '' skips it)",
    )
    ap.add_argument(
        "--dask-seeds",
        type=int,
        default=5,
        help="seeds per variant and profile in part 4 (0 skips)",
    )
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)  # part 2's case, in a child
    ap.add_argument("--one-power", type=int, help=argparse.SUPPRESS)  # part 3's, in a child
    args = ap.parse_args()
    if args.one:
        one(args.one, args.workers, args.set_seconds)
        return
    if args.one_power:
        one_power(args.one_power, args.workers)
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

    if not args.skip_growth:
        growth_part(
            "2.",
            [int(x) for x in args.sizes.split(",")],
            args.workers,
            args.set_seconds,
            args.memory_bound,
        )
    if args.thesis_sizes:
        growth_part(
            "2b.",
            [int(x) for x in args.thesis_sizes.split(",")],
            args.workers,
            600.0,
            args.memory_bound,
        )
    if args.power_sizes:
        power_part([int(x) for x in args.power_sizes.split(",")], args.workers, args.memory_bound)
    if args.dask_seeds:
        dask_part(args.dask_seeds, args.workers)
    print(f"\nload average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
