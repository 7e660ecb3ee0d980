"""The arm's set-points on their way out: numbered, stamped, paced, and stopped for good by a hold.

Every command period the streamer moves the arm's current motion on by what the Pacer allows
(never faster than the speed limits over any window, never catching up after a late tick) and
sends the set-point, unless a stream is stale (older than watchdog.pause_after_s), the watchdog
has tripped or the bridge is down. Each set-point carries header.seq and a wall-clock stamp; it
is written only within arm.setpoint_ttl_s and while its epoch lasts (a hold ends the epoch, so
nothing queued behind a stop goes out).
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.watchdog import ROBOT

if TYPE_CHECKING:
    from colearn_cli.worlds.ros.arm import Arm


class Streamer:
    def __init__(self, arm: Arm) -> None:
        self.arm = arm
        #: a set-point was dropped as too late: the latest one goes out again at the next tick (a
        #: motion's last set-point must arrive, or the arm stops short of its goal)
        self.resend = False
        #: the last set-point written to the bridge (position or joints, orientation)
        self.delivered: tuple[tuple[float, ...], tuple[float, ...] | None] | None = None
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._stream, name="colearn-setpoints", daemon=True)

    def publish(
        self,
        setpoint: tuple[float, ...],
        orientation: tuple[float, ...] | None,
        kind: str,
        *,
        t: float | None = None,
        hold: bool = False,
        after: tuple[float, ...] | None = None,
    ) -> None:
        """One set-point (or a hold), numbered and stamped with the wall time: the driver side
        can drop one whose stamp is older than `arm.setpoint_ttl_s` (see docs/ros.md). A
        set-point is only written while its epoch lasts (a stop ends it), within its TTL, and
        right after the one it steps on from (`after`): when one waiting in the bridge's queue is
        dropped as too late, those queued behind it, computed from it, are dropped too (else the
        driver gets two steps at once), and the motion goes on from the last one written."""
        arm = self.arm
        t = arm.clock() if t is None else t
        arm.seq += 1
        wall = time.time()
        hw = arm.hw
        if arm.joint_mode:
            msg = rosmsg.joint_command(
                hw["arm.command_type"], setpoint, hw["arm.frame_id"], wall, seq=arm.seq
            )
        else:
            msg = rosmsg.pose_command(
                hw["arm.command_type"],
                setpoint,
                orientation or (0, 0, 0, 1),
                hw["arm.frame_id"],
                wall,
                seq=arm.seq,
            )
        assert arm.publish is not None
        point = (tuple(setpoint), None if orientation is None else tuple(orientation))
        if hold:
            arm.publish(msg)
            self.delivered = point  # written unconditionally: the driver's last set-point now
        else:
            epoch, made, ttl = arm.epoch, time.monotonic(), arm.setpoint_ttl_s

            def valid(writable: bool) -> bool:
                if arm.epoch != epoch:
                    return False  # a stop came: never written
                if after is not None and self.delivered is not None and self.delivered[0] != after:
                    self.resend = True  # the one it steps on from was dropped: so is this one
                    return False
                if not writable or time.monotonic() - made > ttl:
                    # too late, or the bridge could not take it: dropped; the motion goes on
                    # from the last set-point written, so that the driver never sees more than
                    # one step between two of ours
                    self.resend = True
                    return False
                self.delivered = point
                return True

            arm.publish(msg, valid=valid)
        arm.commands.append((t, kind, msg))

    def start(self) -> None:
        self._thread.start()

    def _stream(self) -> None:
        """Send the next set-point of the current motion every command period."""
        arm = self.arm
        period = 1.0 / arm.rate_hz
        next_t = arm.clock()
        while not self._halt.is_set():
            self.tick()
            next_t += period
            delay = next_t - arm.clock()
            if delay < 0:
                next_t = arm.clock()
                delay = 0
            self._halt.wait(delay)

    def _stale_streams(self, now: float) -> list[str]:
        """The required streams without a fresh message for longer than the pause limit: no
        set-point goes out while one is stale (the arm state may be old, the human unseen)."""
        feed, limit = self.arm.feed, self.arm.pause_after_s
        with feed.guard.lock:
            return [
                st.name
                for st in feed.watchdog.streams.values()
                if st.required and (st.last_fresh is None or now - st.last_fresh > limit)
            ]

    def tick(self) -> None:
        self._tick()
        arm = self.arm
        if arm.feed.watchdog.armed and arm.feed.watchdog.trip is None:
            why = arm.stalled(arm.clock())
            if why is not None:  # outside the world's lock: the guard's lock is taken first
                arm.feed.lost(ROBOT, arm.clock(), why)

    def _tick(self) -> None:
        arm = self.arm
        now = arm.clock()
        # the guard's lock before (never inside) the world's: the guard takes them in that order
        stale = self._stale_streams(now)
        tripped = arm.feed.watchdog.trip is not None
        with arm.lock:
            motion = arm.motion
            if arm.halted or tripped or not arm.connected():
                return
            if self.resend and not stale and self.delivered is not None and motion is not None:
                # set-points were dropped as too late: back to the last one written and on from
                # there to the same goal (a finished motion's goal is thereby sent again)
                self.resend = False
                arm.setpoint, q = self.delivered
                arm.setpoint_q = q if q is not None else arm.setpoint_q
                arm.replan(motion)
                motion = arm.motion
            if motion is None or motion.finished:
                return
            if stale:
                arm.paused_ticks += 1
                return
            allowed = arm.pacer.allowance(now)
            if allowed <= 0.0:
                return
            before = motion.elapsed_s
            previous = None if arm.setpoint is None else tuple(arm.setpoint)
            p, q = motion.advance(allowed)
            arm.pacer.spent(now, motion.elapsed_s - before)
            arm.setpoint, arm.setpoint_q = p, (q if q is not None else arm.setpoint_q)
            self.publish(p, arm.setpoint_q, "setpoint", t=now, after=previous)
            if motion.finished:
                motion.finished_at = now

    def hold(self, kind: str) -> None:
        """Stop streaming and command the arm to stay at its last commanded set-point.

        Never at a measured pose: after a stream went quiet that pose is old, and a hold there
        moves the arm backwards. Set-points still queued towards the bridge are dropped (their
        epoch is over). Nothing is sent for an arm that was never commanded."""
        arm = self.arm
        with arm.lock:
            arm.halted = True
            arm.motion = None
            arm.epoch += 1  # anything queued behind this stop is not sent
            if arm.setpoint is not None:
                try:
                    self.publish(arm.setpoint, arm.setpoint_q, kind, hold=True)
                except Exception:
                    pass  # a dead bridge: the controller holds the last set-point on its own

    def close(self) -> None:
        self._halt.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)
