"""Receipt gaps of the ROS world's streams with and without a GIL-hogging study process (issue 16).

The test lab (rosbridge, arm, hand, glove at 100 Hz) runs in a process of its own, as a real
driver and tracker do. For each way of running the world (the robot loop in the study process,
and in its own robot process, as `colearn run` does), it records the receipt time of every
arm, hand and glove message for `--seconds` with the study process idle, then as long again
with a thread in the study process that holds the GIL (long C calls, `sum(range(N))`, about
100 ms each, the gaps a busy console caused), and prints the gaps between receipts (p50 / p99 /
max, ms), the watchdog trips, and the ratio loaded / idle of the worst gap.

    PYTHONPATH=. .venv/bin/python bench/ros_receipts.py [--seconds 3] [--hog 3000000]
"""

from __future__ import annotations

import argparse
import threading
import time
from typing import Any

from colearn_cli.worlds.ros import RosWorld
from colearn_cli.worlds.ros.client import RosWorldClient
from tests.worlds.lab_process import LabProcess


def hog(stop: threading.Event, n: int) -> None:
    while not stop.is_set():
        sum(range(n))  # one C call: the GIL is held throughout


def gaps(receipts: list[tuple[str, float]], t0: float, t1: float) -> list[float]:
    out: list[float] = []
    for stream in {s for s, _ in receipts}:
        ts = [t for s, t in receipts if s == stream and t0 <= t <= t1]
        out += [b - a for a, b in zip(ts, ts[1:])]
    return sorted(out)


def pct(xs: list[float], q: float) -> float:
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))] if xs else float("nan")


def measure(world, receipts, seconds: float, n: int) -> tuple[list[float], list[float], int]:
    world.reset()
    t0 = time.monotonic()
    time.sleep(seconds)
    t1 = time.monotonic()
    stop = threading.Event()
    th = threading.Thread(target=hog, args=(stop, n), daemon=True)
    th.start()
    time.sleep(seconds)
    stop.set()
    th.join()
    t2 = time.monotonic()
    r = list(receipts())
    return gaps(r, t0, t1), gaps(r, t1, t2), len(world.stop_log)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--hog", type=int, default=3_000_000, help="N of each sum(range(N))")
    args = ap.parse_args()
    t = time.perf_counter()
    sum(range(args.hog))
    print(f"each hog call holds the GIL {(time.perf_counter() - t) * 1000:.0f} ms")
    lab = LabProcess()
    from colearn_cli.core.protocol import load_protocol

    protocol = load_protocol("thesis")
    try:
        print(
            f"\n{'world':<16} {'load':<6} {'gaps p50/p99/max ms':>22} {'trips':>6}  "
            "max gap loaded/idle"
        )
        for label in ("study process", "robot process"):
            w: Any
            if label == "study process":
                w = RosWorld(protocol, lab.hw)
                receipts = w.arm.feed.receipts.copy
            else:
                w = RosWorldClient(protocol, lab.hw)
                receipts = w.receipts
            try:
                idle, loaded, trips = measure(w, receipts, args.seconds, args.hog)
            finally:
                w.close()
            for name, g in (("idle", idle), ("hog", loaded)):
                print(
                    f"{label:<16} {name:<6} {pct(g, 0.5) * 1000:6.1f} / {pct(g, 0.99) * 1000:6.1f} "
                    f"/ {max(g) * 1000:6.1f} {trips if name == 'hog' else '':>6}"
                    + (f"  {max(loaded) / max(idle):6.1f}x" if name == "hog" else "")
                )
    finally:
        lab.close()


if __name__ == "__main__":
    main()
