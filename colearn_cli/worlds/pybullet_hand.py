"""The simulated person in the PyBullet scene: a human hand driven by a HumanModel's intent,
and the person's secondary task (the button, the asteroid).

The hand is a dynamic body pulled towards its target pose by a force-limited constraint at
bounded speed, so it collides and pushes; a grasp is a constraint to the object created when
the hand touches it. The HumanModel hears of a perceived change after its reaction time (as
in worlds/events.py) and again whenever its intent asks to reconsider.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from colearn_cli.core.humans import HumanModel, Intent, Perception
from colearn_cli.core.signals import BUTTON, RUNNING, Signals, detect
from colearn_cli.worlds.pybullet_kinematics import HANDOVER_TCP
from colearn_cli.worlds.pybullet_scene import (
    CATCH_BELOW,
    CONTROL_DT,
    HUMAN_FORCE_N,
    HUMAN_GRIP_N,
    HUMAN_HALF,
    HUMAN_SPEED,
    HUMAN_TURN,
    OBJECT_HALF,
    PULL_M,
    SIDE_GAP,
    Scene,
    clamp,
    human_quat,
)

if TYPE_CHECKING:
    from colearn_cli.worlds.pybullet import PyBulletWorld


def button_released_at(
    human: HumanModel, rng: np.random.Generator, t: float, hold_seconds: float
) -> float:
    """When the button comes up with the bar full: pressed after a reaction from `t`; a press
    released too soon empties the bar and the person presses again after a reaction."""
    pressed = t + human.reaction_time(rng)
    while (held := human.hold_attempt(rng, hold_seconds)) < hold_seconds:
        pressed += held + human.reaction_time(rng)
    return pressed + held


def _falling(scene: Scene, sig: Signals) -> bool:
    if sig.object_contacts:
        return False
    v, _ = scene._pb.getBaseVelocity(scene.object, physicsClientId=scene.cid)
    return bool(v[2] < -0.1)


def touchable(scene: Scene, yes: bool) -> None:
    """Whether the human hand and the object collide: not after a fumble, until the reset (the
    object falls clear of the fingers it slipped from, not onto the palm beside them, which
    would read as held by the human)."""
    scene._pb.setCollisionFilterPair(
        scene.human_hand, scene.object, -1, -1, int(yes), physicsClientId=scene.cid
    )


def object_falls(world: PyBulletWorld, let_go: bool) -> None:
    """The object has left the robot's hand with nobody holding it (`let_go`: the robot opened
    fully; else it slipped from a partly open hand). As in the event world, the model's
    `catches` says whether the person catches it (their skill, their will: team A lets fall
    what the robot did not let go); if so, geometry decides whether the palm is beneath it.
    Otherwise it falls past the hand to the floor."""
    hand = world.hand
    if not (hand.stage == RUNNING and world.human.catches(world.rng, let_go)):
        hand.missed = True
        touchable(world.scene, False)


class HumanPuppet:
    """The human hand and the secondary task of one simulated participant."""

    def __init__(self, world: PyBulletWorld) -> None:
        self.world = world
        self.scene = world.scene
        self.motions = world.motions
        self.reset()

    def reset(self) -> None:
        if getattr(self, "fumbled", False) or getattr(self, "missed", False):
            touchable(self.scene, True)  # the hand and the object collide again
        self.intent = Intent(hand_in_ws=False, hold_button=True)
        self.hand_cmd: tuple[float, float, float] = self.scene.rest
        self.hand_roll = math.pi
        self.grip_anchor: tuple[float, float, float] | None = None
        self.shared = False  # the person grasped the object while the robot held it
        self.received = False  # then it became the person's alone this episode
        self.fumbled = False  # and slipped from their fingers: they do not grasp again
        self.missed = False  # a falling object the person did not catch falls past the hand
        self.stage = BUTTON
        self.t0 = math.inf
        self.tick0 = 0  # the control tick at which the episode clock started
        self.tracking = True
        self.lost_since: float | None = None
        self.failed = False
        self.consult_at = math.inf
        self.last_seen: tuple | None = None

    def begin(self, t: float, idle_s: float = 0.0) -> None:
        """A new episode at `t`: the person's plan, where their hand will wait, the button stage
        (pressed after `idle_s` and a reaction, released after hold_seconds and a reaction)."""
        w = self.world
        w.human.begin_episode(w.human_rng)
        # the human's own handover spot in the workspace, where the hand goes before the robot comes
        lo, hi = w.rules.workspace.lo, w.rules.workspace.hi
        spot = (
            0.62 + w.rng.uniform(-0.04, 0.04),
            w.rng.uniform(-0.08, 0.08),
            0.80 + w.rng.uniform(-0.04, 0.04),
        )
        self.spot = clamp(spot, tuple(a + 0.05 for a in lo), tuple(b - 0.05 for b in hi))
        self.release_at = button_released_at(
            w.human, w.human_rng, t + idle_s, w.protocol.hold_seconds
        )

    def within_reach(self) -> bool:
        """The object is within reach once the robot has brought it, or lies free in the hand."""
        return self.motions.arrived or self.scene.grip is None

    def drive(self) -> None:
        """Move the human hand's target towards what the intent asks, at bounded speed."""
        intent, scene, motions = self.intent, self.scene, self.motions
        hand_in = intent.hand_in_ws and self.stage == RUNNING
        palm_up = intent.palm_up
        reach_x = OBJECT_HALF + HUMAN_HALF[0]  # palm centre to object centre, fingertips touching
        if scene.human_grip is not None and self.grip_anchor is not None:
            ax, ay, az = self.grip_anchor
            target = (ax + PULL_M, ay, az) if intent.pull else (ax, ay, az)
        elif hand_in and intent.grasp and self.within_reach():
            # reach for the object's face on the person's side: level with it first, then in;
            # where the robot still holds it, aim at where the arm carries it (a pushed hand
            # must not be chased)
            if scene.grip is not None:
                rx, ry, rz = scene.carried[0]
            else:
                rx, ry, rz = scene.pose(scene.object)[0]
            level = math.hypot(self.hand_cmd[1] - ry, self.hand_cmd[2] - rz) < 0.005
            target = (rx + reach_x + (0.002 if level else SIDE_GAP), ry, rz)
        elif hand_in and motions.arrived:  # the arm is there, still
            tx, ty, tz = motions.handover or HANDOVER_TCP
            target = (tx, ty, tz - CATCH_BELOW) if palm_up else (tx + reach_x + SIDE_GAP, ty, tz)
        elif hand_in:
            target = self.spot
        else:
            target = scene.rest
        roll_target = 0.0 if palm_up else math.pi
        # out along x (towards the person) first, in along x last: the hand goes round the
        # robot's hand instead of through it
        cx, cy, cz = self.hand_cmd
        if target[0] > cx + 1e-3:
            target = (target[0], cy, cz)
        elif math.hypot(target[1] - cy, target[2] - cz) > 1e-3:
            target = (cx, target[1], target[2])
        dx, dy, dz = target[0] - cx, target[1] - cy, target[2] - cz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        droll = roll_target - self.hand_roll
        if dist < 1e-6 and abs(droll) < 1e-6:
            return
        step = HUMAN_SPEED * CONTROL_DT
        if dist <= step:
            self.hand_cmd = (float(target[0]), float(target[1]), float(target[2]))
        else:
            f = step / dist
            self.hand_cmd = (cx + dx * f, cy + dy * f, cz + dz * f)
        turn = HUMAN_TURN * CONTROL_DT
        self.hand_roll = (
            roll_target if abs(droll) <= turn else self.hand_roll + math.copysign(turn, droll)
        )
        scene._pb.changeConstraint(
            scene.driver,
            self.hand_cmd,
            jointChildFrameOrientation=human_quat(self.hand_roll),
            maxForce=HUMAN_FORCE_N,
            physicsClientId=scene.cid,
        )

    def grasp(self) -> None:
        """The human grasps what the hand touches, and lets go when the intent says so."""
        scene = self.scene
        pb, cid = scene._pb, scene.cid
        if (
            self.shared
            and scene.human_grip is not None
            and scene.grip is None
            and not self.received
        ):
            # the robot's hand no longer holds what the person holds: theirs, unless fumbled
            self.received = True
            w = self.world
            if not w.human.holds_on(
                w.human_rng, self.motions.closure_target == 0.0, self.intent.pull
            ):
                scene.release_human_grip()
                self.grip_anchor = None
                self.fumbled = True
                touchable(scene, False)  # it falls clear of the hand, as in the event world
        wants = (
            self.intent.grasp
            and self.intent.hand_in_ws
            and self.stage == RUNNING
            and not self.fumbled
        )
        if wants and scene.human_grip is None and self.within_reach():
            if pb.getContactPoints(
                scene.human_hand, scene.object, physicsClientId=cid
            ) or pb.getClosestPoints(scene.human_hand, scene.object, 0.004, physicsClientId=cid):
                hp, ho = scene.pose(scene.human_hand)
                op, oo = scene.pose(scene.object)
                ip, io = pb.invertTransform(hp, ho)
                rp, ro = pb.multiplyTransforms(ip, io, op, oo)
                scene.human_grip = pb.createConstraint(
                    scene.human_hand,
                    -1,
                    scene.object,
                    -1,
                    pb.JOINT_FIXED,
                    (0, 0, 0),
                    rp,
                    (0, 0, 0),
                    parentFrameOrientation=ro,
                    physicsClientId=cid,
                )
                pb.changeConstraint(scene.human_grip, maxForce=HUMAN_GRIP_N, physicsClientId=cid)
                self.grip_anchor = (float(hp[0]), float(hp[1]), float(hp[2]))
                self.shared = scene.grip is not None  # taken while the robot holds it too
        elif not wants and scene.human_grip is not None:
            scene.release_human_grip()
            self.grip_anchor = None

    def task(self, t: float, ticks: int, every: int) -> None:
        """The secondary task after a tick at `t`: the button released, the asteroid lost; the
        person is asked every `every` ticks whether anything they perceive has changed."""
        if self.stage == BUTTON and t >= self.release_at - 1e-9:
            self.stage = RUNNING
            self.t0, self.tick0 = t, ticks
            self.consult()
        elif self.stage == RUNNING:
            if (
                self.lost_since is not None
                and t - self.lost_since > self.world.protocol.track_grace_seconds
            ):
                self.failed = True
            if ticks % every == 0:
                self.watch()

    def perception(self, sig: Signals) -> Perception:
        w, motions = self.world, self.motions
        det = detect(sig, w.rules)
        running = self.stage == RUNNING
        # episode time counted in ticks: exact, where now - t0 loses digits late in a study
        t = (w.ticks - self.tick0) * CONTROL_DT if running else -1.0
        episode = w.protocol.episode_seconds
        grasping = self.scene.human_grip is not None
        return Perception(
            t=t,
            time_left=max(0.0, episode - t) if running else episode,
            robot_location=motions.loc,
            robot_orientation=motions.heading,
            closure=motions.closure,
            object_state=det.object_state,
            object_falling=_falling(self.scene, sig),
            hand_in_ws=det.hand_in_ws,
            palm_up=det.palm_up,
            grasping=grasping,
            pulling=grasping and self.intent.pull,
            task_stage=self.stage,
            hand_moving=motions.closure != motions.closure_target,
        )

    def watch(self) -> None:
        """A perceived change reaches the human after a reaction time; `reconsider_after` too."""
        w = self.world
        p = self.perception(w.signals())
        seen = (
            p.robot_location,
            p.robot_orientation,
            round(p.closure, 1),
            p.object_state,
            p.object_falling,
            p.hand_in_ws,
            p.palm_up,
            p.grasping,
            p.pulling,
            p.task_stage,
            p.hand_moving,
        )
        now = w.now()
        # a consultation that fell due since the last look happens now: a change seen at the
        # same look must not put it off by another reaction time (it did: while the robot's
        # hand opened, the closure changed at every look and the person, due to respond to the
        # robot's arrival, responded only once the hand was open, a reaction time late; the
        # event world consults at the moment due, worlds/event_state.py `_changed`)
        due = now >= self.consult_at - 1e-9
        if due:
            self.consult_at = math.inf
        if seen != self.last_seen:
            self.last_seen = seen
            when = now + w.human.reaction_time(w.human_rng)
            if when < self.consult_at:
                self.consult_at = when
        if due:
            self.consult(p)

    def consult(self, perception: Perception | None = None) -> None:
        w = self.world
        p = perception or self.perception(w.signals())
        intent = w.human.act(p, p.t)
        self.intent = intent
        now = w.now()
        if intent.tracking != self.tracking:
            self.tracking = intent.tracking
            self.lost_since = None if intent.tracking else now
        if intent.reconsider_after is not None:
            when = now + max(intent.reconsider_after, 1e-3)
            if when < self.consult_at:
                self.consult_at = when
        w.invalidate()
