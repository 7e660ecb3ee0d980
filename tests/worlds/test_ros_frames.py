"""The ROS world judges the object from every frame it received, in the order the frames were
measured, not from the latest value of each stream at the moment it looks.

The frames are recorded sequences fed through the world's own subscriptions (rosbridge JSON
messages with header stamps), on a clock the test moves; the world looks once, after the hand
has opened. The expectations are the inference rules of docs/ros.md worked by hand with the
default profile's numbers: the robot hand holds above closure 0.2 (holds_above) and is partly
open at or below 0.95; the glove is at the object within grasp_radius_m = 0.16 m of the tool;
a hand that opens past 0.2 with the glove at the object gives it to the human (success); a
glove that was at the partly open hand and leaves it by more than take_away_m = 0.12 m took it.
"""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core import signals as sg
from colearn_cli.core.signals import detect
from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import default_profile
from colearn_cli.worlds.ros import Bridge, RosWorld
from colearn_cli.worlds.ros import world as world_module
from colearn_cli.worlds.ros.frames import Frames, StampClock

EE = np.array([0.6, 0.0, 0.92])  # the tool at the handover position
DOWN = (1.0, 0.0, 0.0, 0.0)  # the robot's palm down (any orientation does here)


class FrameBridge(Bridge):
    """A bridge whose subscriptions the test calls itself; what the world publishes is dropped."""

    def __init__(self) -> None:
        self.callbacks: dict[str, object] = {}

    @property
    def connected(self) -> bool:
        return True

    def subscribe(self, topic, msg_type, callback) -> None:
        self.callbacks[topic] = callback

    def publisher(self, topic, msg_type, queue_size=10):
        return lambda msg, valid=None: None

    def on_close(self, callback) -> None:
        return None

    def close(self) -> None:
        return None


class Recording:
    """A world on a FrameBridge and a clock that stands still until a frame is delivered."""

    def __init__(self, hw=None) -> None:
        from colearn_cli.core.protocol import load_protocol

        self.hw = hw or default_profile()
        self.now = 100.0
        self.bridge = FrameBridge()
        self.world = RosWorld(
            load_protocol("thesis"), self.hw, bridge=self.bridge, clock=lambda: self.now
        )
        self.world.arm.streamer.close()  # nothing is commanded here

    def deliver(self, topic_key: str, msg: dict, received: float) -> None:
        self.now = received
        self.bridge.callbacks[self.hw[topic_key]](msg)  # type: ignore[operator]

    def arm(self, stamp: float, received: float, pos=EE) -> None:
        msg = rosmsg.pose_command(self.hw["arm.state_type"], pos, DOWN, "", stamp)
        self.deliver("arm.state_topic", msg, received)

    def hand(self, stamp: float, received: float, closure: float) -> None:
        msg = {
            "header": rosmsg.header("", stamp, False),
            "name": [self.hw["hand.joint_name"]],
            "position": [closure],
            "velocity": [],
            "effort": [],
        }
        self.deliver("hand.state_topic", msg, received)

    def glove(self, stamp: float, received: float, dx: float) -> None:
        """The glove dx metres from the tool along x (identity calibration: tracker = base)."""
        p = EE + np.array([dx, 0.0, 0.0])
        msg = {
            "header": rosmsg.header("tracker", stamp, False),
            "pose": {
                "position": dict(zip("xyz", (float(v) for v in p))),
                "orientation": dict(zip("xyzw", (0.0, 0.0, 0.0, 1.0))),
            },
        }
        self.deliver("glove.pose_topic", msg, received)

    def look(self, at: float) -> str:
        self.now = at
        return detect(self.world.signals(), self.world.rules).object_state

    def close(self) -> None:
        self.world.close()


@pytest.fixture
def rec():
    r = Recording()
    yield r
    r.close()


WALL = 1_766_000_000.0  # the ROS machines' clock (header stamps); the world's clock reads 100 s


def test_a_release_and_the_glove_leaving_in_one_tick_is_a_handover_not_a_drop(rec):
    """The lab's S2 under load: the person pulls at the closed hand, the robot opens fully, the
    person's hand stays at the object while it opens and leaves with it. The arm, the hand and
    the glove publish once per 10 ms tick; in the tick where the closure passes 0.2 the glove
    is also past the 0.16 m radius. Judged by hand: in the tick before, closure 0.25 (holding,
    partly open) with the glove 0.10 m away (at the object, grasping: no grasp signal); in the
    release tick the hand frame (0.10, released) comes before that tick's glove frame, so the
    glove is still at the object when the hand lets go: the human holds it, a success. (Had
    the glove's frame come first, the glove would have left the partly open hand by more than
    0.12 m after being at it: taken out, a success too.)"""
    ticks = [  # closure, glove distance from the tool
        (1.0, 0.05),
        (1.0, 0.05),  # pulling at the closed hand
        (0.85, 0.06),  # open_full: partly open from here
        (0.55, 0.08),
        (0.25, 0.10),
        (0.10, 0.18),  # released, and the glove is past the radius: one tick
        (0.0, 0.20),
        (0.0, 0.20),
    ]
    for k, (closure, dx) in enumerate(ticks):
        stamp, received = WALL + 0.01 * k, 100.0 + 0.01 * k + 0.002
        rec.arm(stamp, received)
        rec.hand(stamp, received, closure)
        rec.glove(stamp, received, dx)
    # one look, after the window: its latest values alone (closure 0, glove 0.20 m away) say
    # nobody was there when the hand opened
    assert rec.look(100.0 + 0.01 * len(ticks) + 0.005) == sg.HELD_BY_HUMAN


def test_frames_are_judged_in_the_order_they_were_measured_not_received(rec):
    """The glove (a mocap PC whose clock is 3.2 s ahead) and the hand arrive in a different
    order than they were measured: the hand's frames of the opening wait 120 ms in a busy
    receive path and arrive after the glove's. Measured: hand closure 0.6 (partly open) at
    +0.10 s with the glove 0.05 m from the tool (at the object) since +0.00; the glove 0.14 m
    away at +0.13 s (still inside 0.16: at the object); closure 0.15 (released) at +0.15 s;
    the glove 0.30 m away at +0.16 s. By hand, in stamp order: at the release (+0.15 s) the
    latest glove frame (+0.13 s, 0.14 m) is at the object: the human holds it. In the order
    received the glove would be 0.30 m away before the hand even opened (no partly open
    frame at the object, no take-away) and the release would find nobody: a drop."""
    mocap = WALL + 3.2
    rec.arm(WALL, 100.0)
    for k in range(5):  # the hand closed, the glove pulling at it; both arrive promptly
        rec.hand(WALL + 0.02 * k, 100.002 + 0.02 * k, 1.0)
        rec.glove(mocap + 0.02 * k, 100.003 + 0.02 * k, 0.05)
    rec.arm(WALL + 0.09, 100.092)
    rec.glove(mocap + 0.13, 100.133, 0.14)
    rec.glove(mocap + 0.16, 100.163, 0.30)
    rec.hand(WALL + 0.10, 100.22, 0.6)  # waited 120 ms
    rec.hand(WALL + 0.15, 100.221, 0.15)
    rec.hand(WALL + 0.17, 100.222, 0.0)
    assert rec.look(100.23) == sg.HELD_BY_HUMAN


def test_a_glove_that_left_before_the_hand_opened_still_lets_the_object_fall(rec):
    """The same streams, the glove gone (0.30 m) 50 ms before the hand opens at all: nobody was
    at the object while it was partly open or released, so it falls: in the air at the first
    look, on the floor fall_s (0.5 s) after the release."""
    rec.arm(WALL, 100.0)
    for k in range(5):
        rec.hand(WALL + 0.02 * k, 100.002 + 0.02 * k, 1.0)
        rec.glove(WALL + 0.02 * k, 100.003 + 0.02 * k, 0.05 if k < 2 else 0.30)
    rec.hand(WALL + 0.10, 100.102, 0.6)
    rec.hand(WALL + 0.15, 100.152, 0.1)
    assert rec.look(100.16) == sg.IN_AIR
    rec.hand(WALL + 0.60, 100.602, 0.0)
    assert rec.look(100.66) == sg.ON_FLOOR


def test_frames_measured_before_the_episode_began_do_not_mark_it():
    """A hand that lingered at the open hand on the way home (docs/ros.md: the S1 sequence) is
    measured before the episode begins; frames of it still queued when the episode begins, or
    received after with earlier stamps, do not make it a handover."""
    rec = Recording()
    try:
        w = rec.world
        rec.arm(WALL, 100.0)
        rec.glove(WALL, 100.001, 0.05)
        rec.hand(WALL, 100.002, 0.0)  # the hand open, the person's hand at it
        rec.now = 100.01
        w._begin_episode()  # the end of a reset: the episode starts here
        rec.hand(WALL + 0.005, 100.02, 0.0)  # measured before the start, received after
        rec.hand(WALL + 0.02, 100.022, 1.0)
        rec.glove(WALL + 0.02, 100.023, 0.30)
        assert rec.look(100.03) == sg.HELD_BY_ROBOT
    finally:
        rec.close()


def test_a_flood_of_frames_keeps_the_queue_bounded_and_the_latest_view(monkeypatch):
    """A tracker gone wild: 1000 glove frames between two looks, on a queue bounded at 64
    frames (the world's own bound, MAX_FRAMES, is larger). The queue never holds more than its
    bound, the overflow is counted, and the look still knows where the arm is (its one frame was
    pushed out by the flood) and sees the latest glove frame: at the object, held by both."""
    monkeypatch.setattr(world_module, "Frames", lambda: Frames(maxlen=64))
    rec = Recording()
    try:
        frames = rec.world.frames
        rec.arm(WALL, 100.0)
        rec.hand(WALL, 100.0, 1.0)
        n = 1000
        for k in range(n):
            rec.glove(WALL + 1e-4 * k, 100.0 + 1e-4 * k, 0.20 if k < n - 1 else 0.05)
            assert len(frames) <= 64
        assert frames.dropped == n + 2 - 64
        assert rec.look(100.5) == sg.HELD_BY_BOTH
    finally:
        rec.close()


def test_a_stamp_clock_maps_the_senders_time_by_its_least_delayed_frame():
    c = StampClock(window_s=1.0)
    assert c.place(10.0, 500.0) == 10.0  # the first frame: offset -490
    assert c.place(10.11, 500.1) == pytest.approx(10.1)  # 10 ms late: placed at its stamp
    assert c.place(10.3, 500.15) == pytest.approx(10.15)  # waited 150 ms: keeps its place
    assert c.place(10.2, None) == 10.2  # no stamp: its receipt
    # the sender's clock was set 0.1 s back: the offsets from before leave the window
    assert c.place(12.0, 501.9) == pytest.approx(12.0)
    assert c.place(12.05, 501.9) == pytest.approx(12.0)  # a frame that waited 50 ms
