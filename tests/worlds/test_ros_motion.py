"""Motion limits over time, not per tick (issue 16, finding 9): after a late tick the set-point
streamer never catches up, so the commanded speed over any window stays within the limit."""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

from colearn_cli.worlds.ros import Bridge, Pacer
from tests.worlds.rosbridge_server import Lab

SPEED = 0.25  # m/s, the thesis' laboratory limit
RATE = 50.0  # Hz
WINDOW = 0.1  # s, the window of the measurement


def test_the_pacer_gives_a_late_tick_one_period_and_an_early_one_its_own_time():
    p = Pacer(period_s=0.02, window_s=0.1)
    assert p.allowance(0.0) == pytest.approx(0.02)  # the first set-point: one period's worth
    p.spent(0.0, 0.02)
    assert p.allowance(0.035) == pytest.approx(0.02)  # late by 15 ms: still one period, no more
    p.spent(0.035, 0.02)
    assert p.allowance(0.040) == pytest.approx(0.005)  # the catch-up tick moves 5 ms' worth


def test_the_pacer_keeps_every_window_within_its_budget():
    p = Pacer(period_s=0.02, window_s=0.1)
    t, spent = 0.0, []
    for dt in [0.02, 0.02, 0.001, 0.02, 0.02, 0.02, 0.001, 0.02, 0.02]:
        t += dt
        u = p.allowance(t)
        p.spent(t, u)
        spent.append((t, u))
    for t0, _ in spent:
        inside = sum(u for t1, u in spent if t0 - 0.1 < t1 <= t0)
        assert inside <= 0.1 + 1e-12


def setpoint_steps(msgs: list[dict]) -> tuple[list[np.ndarray], list[float]]:
    """The positions of the pose set-points among `msgs` and the step between each two (m)."""
    points = [np.array([m["pose"]["position"][k] for k in "xyz"]) for m in msgs if "pose" in m]
    return points, [float(np.linalg.norm(b - a)) for a, b in zip(points, points[1:])]


def _commanded_speeds(times: list[float], points: list[np.ndarray], window: float) -> list[float]:
    """The speed of the commanded set-point (a step function of time) over every window: from the
    set-point in force at the window's start to the last one sent before its end."""
    speeds = []
    for k in range(len(times) - 1):
        # the worst window starts just before set-point k+1 goes out (set-point k in force)
        end = times[k + 1] + window
        m = max(i for i in range(len(times)) if times[i] < end)
        speeds.append(float(np.linalg.norm(points[m] - points[k])) / window)
    return speeds


def test_with_a_jittery_clock_the_commanded_speed_over_100_ms_stays_within_the_limit():
    """The streamer's clock is late now and then by up to 1.5 command periods (a busy machine);
    the set-points of go_to_human, as the world sent them, never exceed 0.25 m/s over any 100 ms
    window, nor a 5 mm step in one tick."""
    rng = random.Random(16)

    def jittery() -> float:
        if threading.current_thread().name == "colearn-setpoints" and rng.random() < 0.3:
            time.sleep(rng.uniform(0.0, 1.5 / RATE))
        return time.monotonic()

    lab = Lab(updates={"limits.max_speed_m_s": SPEED}, clock=jittery)
    try:
        w = lab.world
        w.reset()
        since = w.clock()
        w.start("go_to_human")
        assert w.advance(lambda s: s.motion_done, timeout=10).motion_done
        sent = [(t, m) for t, k, m in list(w.commands) if k == "setpoint" and t >= since]
        times = [t for t, _ in sent]
        points, steps = setpoint_steps([m for _, m in sent])
        assert len(points) > 10
        assert max(steps) <= SPEED / RATE + 1e-9
        assert max(_commanded_speeds(times, points, WINDOW)) <= SPEED * (1 + 1e-6)
    finally:
        lab.close()


class HeldBridge(Bridge):
    """A bridge that holds every published message until the test writes (or drops) it."""

    def __init__(self) -> None:
        self.pending: list[tuple[dict, object]] = []
        self.written: list[dict] = []

    @property
    def connected(self) -> bool:
        return True

    def subscribe(self, topic, msg_type, callback) -> None:
        return None

    def publisher(self, topic, msg_type, queue_size=10):
        return lambda msg, valid=None: self.pending.append((msg, valid))

    def on_close(self, callback) -> None:
        return None

    def write(self) -> None:
        for msg, valid in self.pending:
            if valid is None or valid(True):
                self.written.append(msg)
        self.pending.clear()

    def close(self) -> None:
        return None


@contextmanager
def _ttl_world(dx: float) -> Iterator[tuple[Any, HeldBridge, tuple[float, float, float]]]:
    """A world whose set-points wait in a HeldBridge (written when the test says) with a 10 ms
    TTL, its streamer ticked by hand, moving dx metres from home."""
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.worlds.hardware import default_profile
    from colearn_cli.worlds.ros import RosWorld

    hw = default_profile().with_values({"arm.setpoint_ttl_s": 0.01})
    bridge = HeldBridge()
    w = RosWorld(load_protocol("thesis"), hw, bridge=bridge)
    try:
        w.arm.streamer.close()  # the test ticks by hand
        home = tuple(hw["poses.home_position"])
        w.arm.position, w.arm.orientation = np.array(home), tuple(hw["poses.home_orientation"])
        goal = (home[0] + dx, home[1], home[2])
        w.stops.arm()
        w.arm.move_to(goal)
        yield w, bridge, goal
    finally:
        w.close()


def test_a_last_set_point_dropped_as_too_late_goes_out_again():
    """A motion's final set-point that waited past its TTL is not written; the streamer sends
    the latest set-point again, so the arm is not left short of its goal."""
    with _ttl_world(0.012) as (w, bridge, goal):  # 12 mm: three ticks at 0.25 m/s, 50 Hz

        def fresh() -> None:
            for name in w.watchdog.streams:
                w.watchdog.streams[name].last_fresh = w.clock()

        while w.arm.motion is not None and not w.arm.motion.finished:
            fresh()
            w.arm.tick()
            if not w.arm.motion.finished:
                bridge.write()
            time.sleep(1.0 / RATE)
        time.sleep(0.02)  # the last one waited past its TTL
        bridge.write()
        pos = [[m["pose"]["position"][k] for k in "xyz"] for m in bridge.written if "pose" in m]
        assert not np.allclose(pos[-1], goal)  # it was dropped
        fresh()
        w.arm.tick()
        bridge.write()
        pos = [[m["pose"]["position"][k] for k in "xyz"] for m in bridge.written if "pose" in m]
        assert np.allclose(pos[-1], goal)


def test_set_points_dropped_as_too_late_never_make_a_jump_at_the_driver():
    """Several set-points in a row wait past their TTL (a starved bridge thread) and are not
    written; the motion goes on from the last one written, so no two written set-points are
    more than one step apart (else the driver sees a jump: the arm state jumped 53 mm)."""
    with _ttl_world(0.05) as (w, bridge, goal):  # 10 steps at 0.25 m/s, 50 Hz
        n = 0
        while w.arm.motion is not None and not (w.arm.motion.finished and not bridge.pending):
            for s in w.watchdog.streams.values():
                s.last_fresh = w.clock()
            w.arm.tick()
            n += 1
            if 3 <= n <= 6:
                time.sleep(0.015)  # these wait past their TTL
            bridge.write()
            time.sleep(1.0 / RATE)
            assert n < 100
        pos, steps = setpoint_steps(bridge.written)
        assert max(steps) <= SPEED / RATE + 1e-9
        assert np.allclose(pos[-1], goal)


def test_a_set_point_queued_behind_one_dropped_as_too_late_is_dropped_too():
    """Two set-points wait in the bridge's queue; the first is past its TTL when the writer
    comes, the second is not. Writing the second alone gave the driver two steps at once (seen
    on a loaded machine: 19 mm where 10 mm was the limit); now it is dropped with the first and
    the motion goes on from the last one written, one step at a time, to its goal."""
    with _ttl_world(0.05) as (w, bridge, goal):  # 10 steps at 0.25 m/s, 50 Hz

        def tick() -> None:
            for s in w.watchdog.streams.values():
                s.last_fresh = w.clock()
            w.arm.tick()

        tick()
        bridge.write()  # the first goes out
        time.sleep(1.0 / RATE)
        tick()  # this one waits past its TTL ...
        time.sleep(0.015)
        tick()  # ... and this one, queued behind it, is still fresh when the writer comes
        bridge.write()
        n = 0
        while w.arm.motion is not None and not (w.arm.motion.finished and not bridge.pending):
            time.sleep(1.0 / RATE)
            tick()
            bridge.write()
            n += 1
            assert n < 100
        pos, steps = setpoint_steps(bridge.written)
        assert max(steps) <= SPEED / RATE + 1e-9, steps
        assert np.allclose(pos[-1], goal)


def test_a_busy_reactor_never_makes_the_driver_take_two_steps_at_once():
    """The real path (roslibpy's reactor thread writes the set-points): the reactor is busy for
    five command periods, as on a loaded machine, so the set-points queued meanwhile are
    written in one turn of it. The bridge used to drop every one after the first (something of
    ours waiting in the socket) after it had counted as written, so the next one out stepped on
    from a set-point the driver never got: 20 mm in one step where 10 mm was the limit, twice in
    four runs of the motion-speed knob's test. Every step at the driver stays within one."""
    from twisted.internet import reactor

    lab = Lab(protocol_overrides={"motion_speed": 0.5})
    try:
        w, topic = lab.world, lab.hw["arm.command_topic"]
        w.reset()
        lab.server.received.clear()
        w.start("go_to_human")
        w.advance(lambda s: False, timeout=0.2)
        reactor.callFromThread(time.sleep, 5 / RATE)  # below the 0.2 s TTL: nothing is late
        assert w.advance(lambda s: s.motion_done, timeout=20).motion_done
        _, steps = setpoint_steps([m for _, m in lab.server.messages(topic)])
        limit = 0.5 * lab.hw["limits.max_speed_m_s"] / lab.hw["arm.command_rate_hz"]
        assert max(steps) <= limit + 1e-9, [round(s * 1000, 1) for s in steps if s > limit + 1e-9]
    finally:
        lab.close()
