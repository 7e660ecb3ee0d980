"""A flood of glove frames between two looks of the ROS world: memory, the queue, a look's cost.

The world runs on a bridge whose subscriptions this script calls itself (the frames are rosbridge
JSON messages, through the adapters and the watchdog as in the field), on a clock it moves. The
arm and the hand send one frame each, then the glove sends N frames 10 us apart (a tracker gone
wild) before the world looks once. Printed: resident memory before and after, the frames queued
and dropped (the bound is frames.MAX_FRAMES), the time of that look against the look of an
idle queue in the same process (ratio), and the object state it judged (the last glove frame is
at the object: held by both).

Usage: python -m bench.ros_frames_flood [--frames 200000]  (from the repository's root)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from colearn_cli.worlds.ros.frames import MAX_FRAMES
from tests.worlds.test_ros_frames import WALL, Recording


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def timed_look(rec: Recording, at: float) -> tuple[float, str]:
    t0 = time.perf_counter()
    state = rec.look(at)
    return time.perf_counter() - t0, state


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200_000)
    n = ap.parse_args().frames
    rec = Recording()
    try:
        frames = rec.world.frames
        rec.arm(WALL, 100.0)
        rec.hand(WALL, 100.0, 1.0)
        rec.glove(WALL, 100.0, 0.05)
        idle = min(timed_look(rec, 100.0 + k * 1e-3)[0] for k in range(1, 50))
        before = rss_mb()
        t0 = time.perf_counter()
        for k in range(n):
            rec.glove(WALL + 0.1 + 1e-5 * k, 100.1 + 1e-5 * k, 0.20 if k < n - 1 else 0.05)
        fed = time.perf_counter() - t0
        queued, dropped, after = len(frames), frames.dropped, rss_mb()
        flooded, state = timed_look(rec, 100.1 + 1e-5 * n + 0.01)
        print(
            f"{n} glove frames fed in {fed:.2f} s ({fed / n * 1e6:.0f} us each, adapter and watchdog)"
        )
        print(f"resident memory: {before:.1f} MB before, {after:.1f} MB after the flood")
        print(f"queued {queued} (bound {MAX_FRAMES}), dropped unjudged {dropped}")
        print(
            f"look: idle {idle * 1e3:.3f} ms, after the flood {flooded * 1e3:.1f} ms "
            f"({flooded / idle:.0f}x, {flooded / queued * 1e6:.1f} us per judged frame)"
        )
        print(f"judged: {state} (the last glove frame is at the object: held_by_both)")
    finally:
        rec.close()


if __name__ == "__main__":
    main()
