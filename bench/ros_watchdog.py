"""How fast the ROS world's watchdog stops the arm (issue 6), through real roslibpy messages.

Against the test rosbridge and its kinematic lab on 127.0.0.1, it trips the watchdog again and
again with each fault (the tracker going silent, frozen stamps, NaN, a jump, the arm state going
silent) while the arm is moving, and prints, from the monotonic timestamps the world records:

- quiet faults: last trustworthy message -> stop command (target: <= quiet limit + 50 ms, 350 ms);
- every fault: detection -> stop command (target: <= 50 ms);
- how many set-points went out after the stop (target: 0).

    PYTHONPATH=. /tmp/venv/bin/python bench/ros_watchdog.py [--repeats 10]
"""

from __future__ import annotations

import argparse
import statistics
import time

from colearn_cli.worlds.base import WorldError
from tests.worlds.rosbridge_server import Lab

FAULTS = {
    "tracker silent": lambda lab: setattr(lab.robot, "glove_mode", "silent"),
    "tracker frozen": lambda lab: setattr(lab.robot, "glove_mode", "frozen"),
    "tracker NaN": lambda lab: setattr(lab.robot, "glove_mode", "nan"),
    "tracker jump": lambda lab: setattr(lab.robot, "glove_mode", "jump"),
    "arm silent": lambda lab: setattr(lab.robot, "arm_silent", True),
}


def heal(lab: Lab) -> None:
    lab.robot.glove_mode = "ok"
    lab.robot.arm_silent = False


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=10)
    args = ap.parse_args()
    lab = Lab(updates={"limits.max_speed_m_s": 0.1})
    try:
        world = lab.world
        limit = lab.hw["watchdog.quiet_limit_s"]
        print(
            f"quiet limit {limit * 1000:.0f} ms, stop within {lab.hw['watchdog.stop_within_s'] * 1000:.0f} ms, "
            f"{args.repeats} trips per fault\n"
        )
        print(
            f"{'fault':<16} {'fresh->stop p50/p95/max ms':>28} {'detect->stop p50/p95/max ms':>30} {'set-points after':>17}"
        )
        for name, fault in FAULTS.items():
            since_fresh, since_detect, after = [], [], 0
            for _ in range(args.repeats):
                heal(lab)
                world.acknowledge()
                world.reset()
                world.start("go_to_human")
                world.advance(lambda s: False, timeout=0.1)
                fault(lab)
                try:
                    world.advance(lambda s: False, timeout=5.0)
                except WorldError:
                    pass
                trip = world.stop_log[-1]
                n = len(world.commands)
                time.sleep(0.2)
                after += sum(1 for _, kind, _ in list(world.commands)[n:] if kind == "setpoint")
                since_detect.append(trip.stop_commanded_at - trip.detected_at)
                if trip.last_fresh_at is not None and not any(
                    w in trip.cause for w in ("NaN", "jump")
                ):
                    since_fresh.append(trip.stop_commanded_at - trip.last_fresh_at)
                world.stop()
            fresh = (
                f"{pct(since_fresh, 0.5) * 1000:6.1f}/{pct(since_fresh, 0.95) * 1000:6.1f}/{max(since_fresh) * 1000:6.1f}"
                if since_fresh
                else "-"
            )
            det = f"{pct(since_detect, 0.5) * 1000:6.2f}/{pct(since_detect, 0.95) * 1000:6.2f}/{max(since_detect) * 1000:6.2f}"
            print(f"{name:<16} {fresh:>28} {det:>30} {after:>17}")
        heal(lab)
        print(
            f"\nmean detect->stop over all trips: {statistics.mean(t.stop_delay_s for t in world.stop_log) * 1000:.2f} ms"
        )
    finally:
        lab.close()


if __name__ == "__main__":
    main()
