"""Console latency and set-clock accuracy of `colearn run` (issue 8).

1. Time from an event in the study thread to the first screen refresh of the console that
   shows it, over a simulated human at real speed: the episode's end (the episode box shows
   the score), the log row (shown once the episode is committed, fsync included), and every
   robot decision (the Q-table highlight). Targets: p99 < 50 ms.
2. The set clock's end against time.monotonic over a real set: when SetClock.expired() first
   holds (polled every 1 ms by a watcher thread) against the start of the set + its length,
   and when the console first shows 00:00. Target: within 10 ms of the deadline. The set's
   last episode is finished after the deadline by design (docs/method.md section 1); that overrun is shown too.

Usage: python bench/console_latency.py [--seconds 60] [--human puller]
"""

from __future__ import annotations

import argparse
import asyncio
import tempfile
import threading
import time
from pathlib import Path

from colearn_cli.core.protocol import load_protocol
from colearn_cli.live.participants import enrol
from colearn_cli.live.runner import RUNNING, WAITING, RunOptions, open_run
from colearn_cli.store import Store
from colearn_cli.tui.console import make_console

PID = "P-BENC"


def pct(values: list[float], q: float) -> float:
    xs = sorted(values)
    if not xs:
        return float("nan")
    k = min(len(xs) - 1, max(0, round(q / 100 * (len(xs) - 1))))
    return xs[k]


async def bench(seconds: float, human: str) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="colearn-bench-"))
    proto = tmp / "bench.toml"
    proto.write_text(
        f'name = "bench"\nextends = "thesis"\n[study]\nsets = 1\nset_seconds = {seconds}\n'
        "reset_seconds = 1.0\n"
    )
    db = tmp / "bench.db"
    with Store(db) as store:
        enrol(store, load_protocol(proto), PID)
        store.conn.execute("UPDATE participants SET seed = 1 WHERE id = ?", (PID,))
    run = open_run(RunOptions(PID, db=db, human=human, speed=1.0))
    app = make_console(run)
    expired_at: list[float] = []
    zero_shown: list[float] = []
    set_end: list[float] = []
    stop = threading.Event()

    def watch() -> None:
        # sleep until 50 ms before the deadline, then poll every 1 ms (a 1 kHz poll for the
        # whole set would take the GIL from the console a thousand times a second)
        while not stop.is_set():
            sc = run.study.set_clock
            if sc is not None and run.state == RUNNING:
                if sc.expired():
                    expired_at.append(time.monotonic())
                    return
                if sc.left() > 0.05:
                    time.sleep(min(sc.left() - 0.05, 0.5))
                    continue
            time.sleep(0.001)

    async with app.run_test(size=(160, 48)) as pilot:
        while run.state != WAITING or run.study.set_clock is None:
            await pilot.pause(0.01)
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        await pilot.press("space")
        t_start = run.started_mono
        deadline = run.study.set_clock.deadline
        while not app.ended and run.state != "between_sets":
            await pilot.pause(0.05)  # light: the bench shares the console's event loop
        set_end.append(time.monotonic())
        if app.zero_shown_at is not None:
            zero_shown.append(app.zero_shown_at)
        stop.set()
        latencies = list(app.latencies)
    run.close()

    print(f"console latency over a {seconds:.0f} s set, human {human} at real speed (ms)")
    for what in ("episode_end", "log_row", "log_row_from_commit", "decision"):
        xs = [1000 * v for k, v in latencies if k == what]
        if xs:
            print(
                f"  {what:<19} n={len(xs):4d}  p50 {pct(xs, 50):6.2f}  p99 {pct(xs, 99):6.2f}  max {max(xs):6.2f}"
            )
    print("set clock against time.monotonic (ms)")
    print(
        f"  deadline set at start + {seconds:.0f} s: off by {1000 * (deadline - (t_start + seconds)):+.3f} "
        "(SetClock.resume at the space bar)"
    )
    if expired_at:
        print(
            f"  expired() first seen {1000 * (expired_at[0] - deadline):+.3f} after the deadline (1 ms poll)"
        )
    if zero_shown:
        print(
            f"  console showed 00:00 {1000 * (zero_shown[0] - deadline):+.1f} after the deadline (0.05 s tick)"
        )
    print(
        f"  the set ended (seen by a 50 ms poll) {set_end[0] - deadline:+.2f} s after the deadline (its last episode is finished)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--seconds", type=float, default=60.0, help="length of the real set (default 60)"
    )
    ap.add_argument("--human", default="puller", help="simulated human profile (default puller)")
    args = ap.parse_args()
    asyncio.run(bench(args.seconds, args.human))


if __name__ == "__main__":
    main()
