"""The real robot world: KUKA iiwa and qb SoftHand through rosbridge (roslibpy), the glove over ROS or NatNet.

`RosWorld` makes colearn the "main script" of the thesis' laboratory. It composes the arm, hand
and glove adapters (arm.py, hand.py, glove.py), the seven actions (actions.py), the watchdog's
stops (stops.py) and the episode's inferred outcome (outcome.py): it streams the predetermined
motions as speed-limited set-points, reads the arm pose and wrench for `displaced`, commands and
reads the hand closure, and turns the glove's pose into the hand position and palm normal in the
robot base frame. A watchdog stops the arm when a stream goes quiet, stale, NaN or jumps, and
the world then raises WorldError(cause) so that the episode is aborted; it never restarts motion
by itself. A study tool is not a safety system: the controller's limits and e-stop stay in charge.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any

from colearn_cli.core.signals import DetectRules, Signals, Workspace
from colearn_cli.worlds.base import Until, World, WorldError
from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.actions import Actions
from colearn_cli.worlds.ros.arm import Arm
from colearn_cli.worlds.ros.bridge import Bridge, RoslibpyBridge
from colearn_cli.worlds.ros.feed import Feed
from colearn_cli.worlds.ros.frames import Frames
from colearn_cli.worlds.ros.glove import Glove
from colearn_cli.worlds.ros.hand import Hand
from colearn_cli.worlds.ros.lock import RobotLock
from colearn_cli.worlds.ros.outcome import MARKS, EpisodeOutcome, Judge
from colearn_cli.worlds.ros.stops import Stops
from colearn_cli.worlds.ros.task import ImmediateTask, TaskSource
from colearn_cli.worlds.ros.topics import connect_topics, refusal
from colearn_cli.worlds.watchdog import BRIDGE, HAND, ROBOT, TRACKING, Trip, Watchdog


class RosWorld(World):
    """The real handover setup over rosbridge. See docs/ros.md for the laboratory side."""

    name = "ros"

    def __init__(
        self,
        protocol: Any,
        hardware: HardwareProfile,
        *,
        bridge: Bridge | None = None,
        task_source: TaskSource | None = None,
        rules: DetectRules | None = None,
        clock: Any = time.monotonic,
        natnet_receiver: Any = None,
        wait_first_s: float | None = None,
    ) -> None:
        self.protocol = protocol
        self.hw = hw = hardware
        # a core Clock (its monotonic now()) or a plain callable; time.monotonic by default
        self.clock = clock.now if hasattr(clock, "now") else clock
        self.task_source = task_source if task_source is not None else ImmediateTask()
        ws = Workspace(tuple(hw["calibration.workspace_lo"]), tuple(hw["calibration.workspace_hi"]))
        self.rules = rules or DetectRules(
            workspace=ws, displacement_m=float(protocol.displacement_m)
        )
        # the protocol's motion_speed (<= 1) only ever slows the hardware profile's limits
        speed = min(1.0, float(getattr(protocol, "motion_speed", 1.0)))
        self.sensor_period = 1.0 / float(hw["watchdog.sensor_rate_hz"])
        self.wait_first_s = (
            float(hw["bridge.connect_timeout_s"]) if wait_first_s is None else wait_first_s
        )
        self.lock = threading.RLock()
        self.watchdog = Watchdog(
            quiet_limit_s=float(hw["watchdog.quiet_limit_s"]),
            tracking_invalid_trips=bool(hw["watchdog.tracking_invalid_trips"]),
        )
        self.watchdog.add(TRACKING, max_jump=float(hw["watchdog.max_hand_jump_m"]))
        self.watchdog.add(ROBOT, max_jump=float(hw["watchdog.max_ee_jump_m"]))
        if hw["hand.state_topic"]:
            self.watchdog.add(HAND)
        #: (t, kind, msg) of the latest commands (set-points, hand, stops), for the record and the tests
        self.commands: deque[tuple[float, str, dict]] = deque(maxlen=5000)
        # the stops exist before the first message can arrive (the callbacks use the guard's lock)
        self.stops = Stops(self.watchdog, hw, self.clock, self._hold)
        self.guard = self.stops.guard
        feed = Feed(self.watchdog, self.guard, self.clock)
        self.bridge = (
            bridge
            if bridge is not None
            else RoslibpyBridge(
                hw["bridge.host"], int(hw["bridge.port"]), float(hw["bridge.connect_timeout_s"])
            )
        )
        self.frames = frames = Frames()  # every accepted frame, queued for the outcome's judge
        args = (hw, feed, self.lock, self.clock, self.commands)
        self.arm = Arm(*args, lambda: self.bridge.connected, speed, frames)
        self.hand = Hand(*args, speed, frames)
        self.glove = Glove(hw, feed, self.lock, self.clock, frames)
        # the episode's object state (a new one at every episode start), judged at every frame
        self.episode = EpisodeOutcome()
        self.judge = Judge(self.frames, self.glove.at, self.rules, hw)
        self._closed = False
        self.bridge.on_status(self._on_status)  # before the advertisements it may refuse
        self._pub_action, self._natnet = connect_topics(
            self.bridge, hw, self.arm, self.hand, self.glove, natnet_receiver
        )
        self.bridge.on_close(self._on_bridge_closed)
        self.robot_lock = RobotLock(self.bridge, hw)
        self.actions = Actions(
            hw,
            self.arm,
            self.hand,
            self.glove,
            self.rules.workspace,
            float(protocol.partial_closure),
            self.lock,
            self._pub_action,
        )
        self.arm.start()

    def _on_bridge_closed(self) -> None:
        if not self._closed:
            self.arm.feed.lost(BRIDGE, self.clock(), "rosbridge connection closed")

    def _on_status(self, m: dict) -> None:
        cause = refusal(m, self.hw)
        if cause is not None:
            self.stops.refuse(cause)

    # ------------------------------------------------------------ stops
    def _hold(self, kind: str) -> float:
        """Stop streaming, hold the arm at its last commanded set-point and the hand where it is."""
        self.arm.hold(kind)
        try:
            self.hand.command(self.hand.closure(), kind + "_hand")
        except Exception:
            pass
        return self.clock()

    @property
    def stop_log(self) -> list[Trip]:
        return self.stops.log

    @property
    def paused_ticks(self) -> int:
        return self.arm.paused_ticks

    @property
    def wait_for_acknowledge(self) -> bool:
        return self.stops.wait_for_acknowledge

    @wait_for_acknowledge.setter
    def wait_for_acknowledge(self, value: bool) -> None:
        self.stops.wait_for_acknowledge = value

    @property
    def robot_state(self) -> dict[str, str | None]:
        """Location (home / moving / at_human), orientation and action, for the console."""
        return self.actions.robot_state()

    @property
    def awaiting_experimenter(self) -> str | None:
        """The watchdog's cause until the experimenter acknowledges it, else None."""
        return self.stops.awaiting_experimenter

    def acknowledge(self) -> None:
        """The experimenter saw the stop: the next reset may move the arm (it waits until then)."""
        self.stops.acknowledged.set()

    def stop(self) -> None:
        self._hold("stop")

    def preflight(self) -> None:
        """Stops.preflight: the robot lock, the types, rosbridge's refusals (before a run writes)."""
        self.stops.preflight(self.robot_lock, self.bridge)

    # ------------------------------------------------------------ the World interface
    def now(self) -> float:
        return self.clock()

    def reset(self) -> Signals:
        """Go home and close the hand. After a watchdog stop this first waits until the
        experimenter calls `acknowledge()`, then clears the trip (with `wait_for_acknowledge`
        False it raises the unacknowledged cause instead of waiting)."""
        self.stops.clear_for_reset(lambda: self._closed)
        self.preflight()  # the first reset: the robot lock, then the types
        self.stops.wait_for_streams(
            self.wait_first_s, lambda: self.bridge.connected, lambda: self.arm.position is not None
        )
        self.stops.arm()
        with self.lock:
            self.arm.halted = False
            # what the move home sees is judged against a throw-away record, never the new episode's
            self._begin_episode()
            self.actions.action = None
        self.hand.command(1.0)
        self.actions.go_home()
        deadline = self.clock() + max(30.0, float(getattr(self.protocol, "reset_seconds", 8.0)) * 4)
        sig = self.advance(lambda s: s.motion_done, timeout=deadline - self.clock())
        if not sig.motion_done:
            self.stop()
            raise WorldError("the arm did not reach home in time")
        self._begin_episode()  # the episode starts here, with nothing seen yet
        # the secondary task's button stage begins once the robot is home with the object
        reset_task = getattr(self.task_source, "reset", None)
        if callable(reset_task):
            reset_task()
        return self.signals()

    def start(self, action: str) -> None:
        self.stops.raise_if_tripped()
        self.actions.start(action)

    def advance(self, until: Until, timeout: float) -> Signals:
        deadline = self.clock() + max(0.0, timeout)
        # the game link raises if the game went away
        check_task = getattr(self.task_source, "check", None)
        while True:
            self.stops.raise_if_tripped()
            if callable(check_task):
                check_task()
            sig = self.signals()
            if until(sig) or self.clock() >= deadline:
                return sig
            time.sleep(min(self.sensor_period, max(0.0, deadline - self.clock())))

    def _begin_episode(self) -> None:
        """A new record of the object: frames measured before now never mark it."""
        with self.lock:
            self.episode = EpisodeOutcome()
            self.judge.begin(self.clock())

    def operator_mark(self, outcome: str) -> None:
        """The experimenter's judgement of the object: `success` (the human holds it) or `drop`."""
        if outcome not in MARKS:
            raise ValueError(f"unknown mark {outcome!r}; allowed: {', '.join(MARKS)}")
        with self.lock:
            self.episode.mark = outcome

    def signals(self) -> Signals:
        t = self.clock()
        glove = self.glove.state()
        closure = self.hand.closure()
        displacement = self.arm.displacement()
        motion_done = self.arm.arrived(t, displacement) and self.hand.settled(t)
        with self.lock:
            ee, force = self.arm.position, self.arm.force_n
        _, grasping = self.glove.at(glove, ee)
        # every frame since the last look, in the order measured (frames.py)
        contacts = self.judge.look(t, self.episode)
        return Signals(
            t=t,
            hand_position=glove.position if glove.valid else None,
            palm_normal=glove.normal if glove.valid else None,
            ee_displacement_m=displacement,
            closure=closure,
            object_contacts=contacts,
            human_grasping=bool(grasping),
            motion_done=bool(motion_done),
            task=self.task_source.status(),
            ee_force_n=force,
        )

    def use_protocol(self, protocol: Any) -> None:
        """A study's next block: its hand opening and speed (the workspace stays the run's)."""
        self.protocol = protocol
        # the protocol's motion_speed (<= 1) only ever slows the hardware profile's limits
        speed = min(1.0, float(getattr(protocol, "motion_speed", 1.0)))
        self.arm.speed = self.hand.speed = speed
        self.actions.partial_closure = float(protocol.partial_closure)

    def end_episode(self, score: float) -> None:
        return None

    def close(self) -> None:
        if self._closed:
            return
        if self.arm.moving() and self.bridge.connected:
            self._hold("close")  # leave the arm holding where it is, not half-way through a motion
        self._closed = True
        self.robot_lock.close()
        self.arm.close()
        self.stops.close()
        if self._natnet is not None:
            self._natnet.close()
        self.bridge.close()


def protocol_overrides(hardware: HardwareProfile) -> dict[str, list[float]]:
    """The protocol keys a hardware profile decides: the calibrated workspace box.

    detect() judges `hand_in_ws` with the protocol's workspace; a study on the real robot
    should use the box recorded by `colearn calibrate`: protocol.with_overrides(these).
    """
    return {
        "workspace_lo": list(hardware["calibration.workspace_lo"]),
        "workspace_hi": list(hardware["calibration.workspace_hi"]),
    }
