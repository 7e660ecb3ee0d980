"""The handover in PyBullet: a KUKA iiwa, a soft hand, an object, a table, a floor and a human hand.

Physics, stepped at a fixed `DT`; headless (DIRECT) for simulated studies and CI, or with a
window (`gui=True`) paced to the wall clock for demonstrations. The physical semantics are the
ones every world shares (docs/pybullet.md, and worlds/events.py for the event-level version):

- the arm is position controlled (stiff joint motors); the compliance of the iiwa's
  impedance mode is lumped into the force-limited coupling between the flange and the soft
  hand, so a human pull stronger than `WRIST_YIELD_N` displaces the hand from where the arm
  carries it; that distance is `ee_displacement_m`;
- the soft hand holds the object with a fixed constraint whose force limit is
  `GRIP_N * closure` (the qb SoftHand's single synergy value); at or below
  `DetectRules.holds_above` the hand no longer wraps the object and the constraint goes;
  a pull stronger than the limit slides the object out of the fingers;
- the human hand is a dynamic body driven towards its target pose by a force-limited
  constraint (bounded speed), so it collides and pushes; a grasp is a constraint to the
  object created when the hand touches it.

pybullet is imported inside the constructor only (DESIGN.md: optional heavy imports are lazy).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from colearn_cli.core.humans import AT_HUMAN, HOME, MOVING, HumanModel, Intent, Perception
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import (
    BUTTON,
    DONE,
    FLOOR,
    HUMAN_HAND,
    ROBOT_HAND,
    RUNNING,
    TABLE,
    DetectRules,
    Signals,
    TaskStatus,
    Workspace,
    detect,
)
from colearn_cli.worlds.base import Until, World

# -- simulation rates ------------------------------------------------------------------------
DT: Final = (
    1.0 / 120.0
)  # physics step, s (120 Hz holds these masses and grips; half the cost of 240)
CONTROL_EVERY: Final = 2  # physics steps per control tick (60 Hz): setpoints, grasps, `until`
CONTROL_DT: Final = DT * CONTROL_EVERY
SOLVER_ITERATIONS: Final = 20

# -- the robot ---------------------------------------------------------------------------------
ROBOT_URDF: Final = "kuka_iiwa/model.urdf"  # pybullet_data: LBR iiwa 14 R820 geometry
FLANGE_LINK: Final = 6  # the last link (joint 7's child)
N_JOINTS: Final = 7
JOINT_SPEED: Final = 1.0  # rad/s, per joint (about 55 % of the iiwa 7's slowest axis, HRI speed)
MOTOR_FORCE: Final = 300.0  # N m, the URDF's effort limit: the arm tracks its setpoints stiffly
TCP_OFFSET: Final = 0.15  # m along the flange axis: 0.045 flange + soft hand, to the object centre
CLOSURE_RATE: Final = 2.0  # 1/s: the hand opens fully in 0.5 s
GRIP_N: Final = 70.0  # N, holding force of the closed soft hand (scales with closure)
WRIST_YIELD_N: Final = 45.0  # N, above this the hand yields (the arm's impedance, lumped)
HAND_MASS: Final = 0.5  # kg, the soft hand
SLIP_M: Final = 0.03  # m, the object pulled this far from the fingers has left the hand

# -- the object, the human hand ----------------------------------------------------------------
OBJECT_HALF: Final = 0.03  # m, a 6 cm cube
OBJECT_MASS: Final = 0.2  # kg
HUMAN_HALF: Final = (0.05, 0.04, 0.013)  # m, palm box: fingers (x), width (y), thickness (z)
HUMAN_MASS: Final = 0.4  # kg
HUMAN_FORCE_N: Final = 55.0  # N, the arm behind the hand: it pushes and pulls up to this
HUMAN_GRIP_N: Final = 100.0  # N, a human grasp holds the object firmly
HUMAN_SPEED: Final = 0.6  # m/s: into the workspace in about 0.8 s
HUMAN_TURN: Final = 2.0 * math.pi  # rad/s: the palm turns over in 0.5 s
PULL_M: Final = 0.15  # m, a pull draws the grasping hand this far away from the robot
CATCH_BELOW: Final = 0.14  # m, a palm held up waits this far beneath the object
SIDE_GAP: Final = 0.025  # m, a palm held down waits this far beside the object
MISS_M: Final = 0.12  # m, a misplaced palm-up hand is this far to the side: the object misses it

# -- poses, robot base frame (the world frame; the floor is z = 0) ------------------------------
HOME_TCP: Final = (0.35, -0.25, 0.75)
HANDOVER_TCP: Final = (0.60, 0.0, 0.92)  # the fixed handover point when no hand is in the workspace
TCP_REACH_LO: Final = (0.50, -0.25, 0.85)  # handover targets are clamped into this box, where
TCP_REACH_HI: Final = (0.70, 0.25, 0.98)  # the arm reaches every orientation within 3 mm
REACH_TOLERANCE_M: Final = 0.002  # an IK solution further off than this is retried from other seeds
ROTATION_TOLERANCE_RAD: Final = 0.01  # (about half a degree)
#: further IK seeds (elbow and wrist configurations) tried when the first seed falls short
IK_SEEDS: Final = (
    (0.0, 0.6, 0.0, -1.4, 0.0, -0.8, 0.0),
    (0.0, -0.3, 0.0, -1.8, 0.0, 0.6, 0.0),
    (0.0, 0.3, 0.0, -1.2, 0.0, 1.6, 0.0),
    (0.0, 0.8, 0.0, -1.0, 0.0, 1.3, 0.0),
    (0.4, 0.7, -0.5, -1.3, 0.3, 1.0, 0.0),
    (-0.4, 0.7, 0.5, -1.3, -0.3, 1.0, 0.0),
)
EN_ROUTE: Final = 0.6  # go_to_human goes this fraction of the way; drop/serve arrive
HUMAN_REST: Final = (1.15, 0.20, 0.80)  # the hand, out of the workspace, beside the body
TABLE_CENTRE: Final = (
    1.25,
    0.75,
)  # the participant's desk (screen and mouse), off the handover line
TABLE_HALF: Final = (0.40, 0.30, 0.36)

# Orientations of the flange frame (columns: x, y = palm normal, z = flange axis), world frame.
# The hand is mounted with its palm normal along the flange's y axis, so that from the neutral
# pose (palm sideways, joint 7 near 0 over the handover area) drop and serve are a quarter
# turn of the wrist either way, both well inside joint 7's +-175 degrees.
_NEUTRAL = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # palm sideways (+y)
_DROP = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # palm down
_SERVE = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # palm up
ORIENTATIONS: Final = {None: _NEUTRAL, "drop": _DROP, "serve": _SERVE}

ARM_ACTIONS: Final = ("go_to_human", "drop", "serve")
ACTIONS: Final = ("wait", "go_to_human", "drop", "serve", "open_partial", "open_full")


@dataclass(frozen=True, slots=True)
class Reach:
    """The inverse kinematics of one target, checked by forward kinematics."""

    target: tuple[float, float, float]
    orientation: str | None
    position_error_m: float
    rotation_error_rad: float


def _quat_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix as a pybullet quaternion (x, y, z, w)."""
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        w, x, y, z = (
            0.25 * s,
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (
            (m[2, 1] - m[1, 2]) / s,
            0.25 * s,
            (m[0, 1] + m[1, 0]) / s,
            (m[0, 2] + m[2, 0]) / s,
        )
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (
            (m[0, 2] - m[2, 0]) / s,
            (m[0, 1] + m[1, 0]) / s,
            0.25 * s,
            (m[1, 2] + m[2, 1]) / s,
        )
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (
            (m[1, 0] - m[0, 1]) / s,
            (m[0, 2] + m[2, 0]) / s,
            (m[1, 2] + m[2, 1]) / s,
            0.25 * s,
        )
    return (x, y, z, w)


def _human_quat(roll: float) -> tuple[float, float, float, float]:
    """The human hand's orientation: fingers towards the robot (-x), palm rolled about x.

    roll 0: palm up (normal +z); roll pi: palm down. Rx(roll) * Rz(pi) as a quaternion.
    """
    # Rx(roll) = (sin, 0, 0, cos) times Rz(pi) = (0, 0, 1, 0), as (x, y, z, w)
    return (0.0, -math.sin(roll / 2), math.cos(roll / 2), 0.0)


def _clamp(
    p: tuple[float, float, float], lo: tuple[float, ...], hi: tuple[float, ...]
) -> tuple[float, float, float]:
    return (
        min(max(p[0], lo[0]), hi[0]),
        min(max(p[1], lo[1]), hi[1]),
        min(max(p[2], lo[2]), hi[2]),
    )


def _smooth(tau: float) -> tuple[float, float]:
    """A smoothstep profile s(tau) and its derivative; peak speed 1.5x the mean."""
    tau = min(max(tau, 0.0), 1.0)
    return 3 * tau * tau - 2 * tau * tau * tau, 6 * tau - 6 * tau * tau


def _turned(q: np.ndarray, now: str | None, then: str | None) -> np.ndarray:
    """An IK seed: `q` with the wrist (joint 7) turned from one hand orientation to another.

    drop is the neutral pose turned -pi/2 about the flange axis, serve +pi/2."""
    angle = {None: 0.0, "drop": -math.pi / 2, "serve": math.pi / 2}
    seed = np.array(q, dtype=float)
    seed[6] += angle[then] - angle[now]
    return seed


def _rngs(
    rng: int | np.random.Generator | None, human_rng: np.random.Generator | None
) -> tuple[np.random.Generator, np.random.Generator]:
    """The world's and the human's random streams, separate (DESIGN.md: seeded streams)."""
    if isinstance(rng, np.random.Generator):
        world = rng
        human = human_rng if human_rng is not None else rng.spawn(1)[0]
    else:
        world_seq, human_seq = np.random.SeedSequence(rng).spawn(2)
        world = np.random.default_rng(world_seq)
        human = human_rng if human_rng is not None else np.random.default_rng(human_seq)
    return world, human


class PyBulletWorld(World):
    """The handover setup as a rigid-body simulation, with a simulated human."""

    name = "pybullet"

    def __init__(
        self,
        protocol: Protocol,
        human: HumanModel,
        rng: int | np.random.Generator | None = None,
        gui: bool = False,
        human_rng: np.random.Generator | None = None,
        rules: DetectRules | None = None,
        realtime: bool = False,
    ) -> None:
        import pybullet as pb
        import pybullet_data

        self.protocol = protocol
        self.human = human
        self.gui = gui
        # keep simulated time from running ahead of the wall clock (a demonstration from Python;
        # `colearn run` paces the world itself, at its --speed)
        self.realtime = realtime
        self.rng, self.human_rng = _rngs(rng, human_rng)
        self.rules = rules or DetectRules(
            Workspace(tuple(protocol.workspace_lo), tuple(protocol.workspace_hi)),
            displacement_m=protocol.displacement_m,
        )
        if (
            gui
            and sys.platform.startswith("linux")
            and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        ):
            # pybullet would print "cannot connect to X server" and end the whole process
            from colearn_cli.errors import UsageError

            raise UsageError(
                "--gui: no display (DISPLAY is not set); allowed: run without --gui, "
                "or `colearn snapshot` for a picture"
            )
        self._pb = pb
        self.cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        self._ik_cid = pb.connect(pb.DIRECT)  # a kinematic twin for IK and FK checks
        self._human_every = max(1, round(protocol.human_tick_s / CONTROL_DT))
        # the hand's rest pose must lie outside the workspace, whatever box the protocol sets
        hi = self.rules.workspace.hi
        self.rest = (
            HUMAN_REST
            if not self.rules.workspace.contains(HUMAN_REST)
            else (hi[0] + 0.3, HUMAN_REST[1], HUMAN_REST[2])
        )
        self.reaches: deque[Reach] = deque(
            maxlen=1000
        )  # the IK solutions used lately, with their errors
        self._build(pybullet_data.getDataPath())
        self._ticks = 0  # control ticks since the world was built: the world's clock
        self.physics_wall_s = (
            0.0  # wall seconds spent inside stepSimulation (the benchmark's baseline)
        )
        self._t = 0.0
        self._reset_state()

    # -- the scene --------------------------------------------------------------------------
    def _build(self, data: str) -> None:
        pb, cid = self._pb, self.cid
        for c in (cid, self._ik_cid):
            pb.setAdditionalSearchPath(data, physicsClientId=c)
        if self.gui:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=cid)
            pb.resetDebugVisualizerCamera(1.9, 60, -22, (0.55, 0.1, 0.7), physicsClientId=cid)
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        pb.setTimeStep(DT, physicsClientId=cid)
        # 20 solver iterations (pybullet default 50) hold these few constraints and contacts as well
        pb.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1,
            numSolverIterations=SOLVER_ITERATIONS,
            physicsClientId=cid,
        )

        self.floor = pb.loadURDF("plane.urdf", physicsClientId=cid)
        tx, ty = TABLE_CENTRE
        hx, hy, hz = TABLE_HALF
        top = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(hx, hy, 0.02), physicsClientId=cid)
        top_v = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=(hx, hy, 0.02),
            rgbaColor=(0.55, 0.40, 0.25, 1),
            physicsClientId=cid,
        )
        leg_v = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=(0.025, 0.025, hz - 0.02),
            rgbaColor=(0.35, 0.25, 0.15, 1),
            physicsClientId=cid,
        )
        legs = [(sx * (hx - 0.05), sy * (hy - 0.05), -hz) for sx in (-1, 1) for sy in (-1, 1)]
        self.table = pb.createMultiBody(
            0,
            top,
            top_v,
            (tx, ty, 2 * hz - 0.02),
            linkMasses=[0] * 4,
            linkCollisionShapeIndices=[-1] * 4,
            linkVisualShapeIndices=[leg_v] * 4,
            linkPositions=legs,
            linkOrientations=[(0, 0, 0, 1)] * 4,
            linkInertialFramePositions=[(0, 0, 0)] * 4,
            linkInertialFrameOrientations=[(0, 0, 0, 1)] * 4,
            linkParentIndices=[0] * 4,
            linkJointTypes=[pb.JOINT_FIXED] * 4,
            linkJointAxis=[(0, 0, 1)] * 4,
            physicsClientId=cid,
        )
        screen_v = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=(0.02, 0.22, 0.14),
            rgbaColor=(0.1, 0.1, 0.12, 1),
            physicsClientId=cid,
        )
        pb.createMultiBody(0, -1, screen_v, (tx + 0.2, ty, 2 * hz + 0.14), physicsClientId=cid)

        # no self-collision (the predetermined motions never fold the arm onto itself), and the
        # arm never reaches the floor it stands on: both would only cost collision checks
        self.robot = pb.loadURDF(ROBOT_URDF, useFixedBase=True, physicsClientId=cid)
        for link in range(-1, N_JOINTS):
            pb.setCollisionFilterPair(self.robot, self.floor, link, -1, 0, physicsClientId=cid)
        self._ik_robot = pb.loadURDF(ROBOT_URDF, useFixedBase=True, physicsClientId=self._ik_cid)
        info = [pb.getJointInfo(self.robot, j, physicsClientId=cid) for j in range(N_JOINTS)]
        self.q_lo = np.array([i[8] for i in info])
        self.q_hi = np.array([i[9] for i in info])

        # the soft hand: a palm plate beside the flange axis and two finger rims; the object's
        # centre (the tool centre point) lies on the flange axis, so the wrist turns it in place
        palm = (0.0, -(OBJECT_HALF + 0.012), 0.0)
        rims = [(s * (OBJECT_HALF + 0.008), -0.0075, 0.0) for s in (-1, 1)]
        # the palm ends flush with the object, so a hand reaching for the object's face meets no edge
        halves = [(0.045, 0.012, OBJECT_HALF), (0.008, 0.0225, 0.025), (0.008, 0.0225, 0.025)]
        col = pb.createCollisionShapeArray(
            [pb.GEOM_BOX] * 3,
            halfExtents=halves,
            collisionFramePositions=[palm, *rims],
            physicsClientId=cid,
        )
        grey = (0.25, 0.25, 0.28, 1)
        vis = pb.createVisualShapeArray(
            [pb.GEOM_BOX] * 3 + [pb.GEOM_CYLINDER],
            halfExtents=halves + [(0, 0, 0)],
            radii=[0, 0, 0, 0.035],
            lengths=[0, 0, 0, 0.07],
            rgbaColors=[grey, (0.85, 0.3, 0.2, 1), (0.85, 0.3, 0.2, 1), (0.6, 0.6, 0.62, 1)],
            visualFramePositions=[palm, *rims, (0.0, -0.02, -0.085)],
            physicsClientId=cid,
        )
        self.robot_hand = pb.createMultiBody(HAND_MASS, col, vis, HOME_TCP, physicsClientId=cid)
        for link in range(-1, N_JOINTS):
            pb.setCollisionFilterPair(self.robot, self.robot_hand, link, -1, 0, physicsClientId=cid)

        box = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=(OBJECT_HALF,) * 3, physicsClientId=cid
        )
        box_v = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=(OBJECT_HALF,) * 3,
            rgbaColor=(0.15, 0.45, 0.9, 1),
            physicsClientId=cid,
        )
        self.object = pb.createMultiBody(OBJECT_MASS, box, box_v, HOME_TCP, physicsClientId=cid)
        pb.changeDynamics(
            self.object, -1, lateralFriction=0.9, restitution=0.0, physicsClientId=cid
        )

        hx, hy, hz = HUMAN_HALF
        skin = (0.93, 0.75, 0.62, 1)
        h_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=HUMAN_HALF, physicsClientId=cid)
        h_vis = pb.createVisualShapeArray(
            [pb.GEOM_BOX, pb.GEOM_CYLINDER, pb.GEOM_BOX],
            halfExtents=[HUMAN_HALF, (0, 0, 0), (0.02, 0.012, 0.012)],
            radii=[0, 0.032, 0],
            lengths=[0, 0.30, 0],
            rgbaColors=[skin, (0.3, 0.45, 0.7, 1), skin],
            visualFramePositions=[
                (0, 0, 0),
                (-hx - 0.15, 0, 0),
                (0.0, hy + 0.01, hz),
            ],  # palm, sleeve, thumb
            visualFrameOrientations=[
                (0, 0, 0, 1),
                (0, math.sqrt(0.5), 0, math.sqrt(0.5)),
                (0, 0, 0, 1),
            ],
            physicsClientId=cid,
        )
        self.human_hand = pb.createMultiBody(
            HUMAN_MASS, h_col, h_vis, self.rest, _human_quat(math.pi), physicsClientId=cid
        )
        for body in (self.robot_hand, self.human_hand):
            pb.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=cid)
        self._names = {
            self.robot_hand: ROBOT_HAND,
            self.human_hand: HUMAN_HAND,
            self.floor: FLOOR,
            self.table: TABLE,
        }

        # home: the IK of the home pose, seeded from a folded rest pose
        self.q_rest = np.array([0.0, 0.45, 0.0, -1.6, 0.0, 1.1, 0.0])
        self.q_home, _ = self._ik(HOME_TCP, None, self.q_rest)
        # The wrist: the hand is held at the pose the arm's commanded joints put it (forward
        # kinematics of the setpoint) by a force-limited constraint to the world. A constraint
        # to the arm's link would pull the whole articulation into the solver (4x slower steps);
        # the arm is stiff, so the arm's link and the setpoint agree to well under a millimetre.
        self._carried = self._fk(self.q_home)
        self._coupling = pb.createConstraint(
            self.robot_hand,
            -1,
            -1,
            -1,
            pb.JOINT_FIXED,
            (0, 0, 0),
            (0, 0, 0),
            self._carried[0],
            childFrameOrientation=self._carried[1],
            physicsClientId=cid,
        )
        pb.changeConstraint(self._coupling, maxForce=WRIST_YIELD_N, physicsClientId=cid)
        self._driver = pb.createConstraint(
            self.human_hand,
            -1,
            -1,
            -1,
            pb.JOINT_FIXED,
            (0, 0, 0),
            (0, 0, 0),
            self.rest,
            childFrameOrientation=_human_quat(math.pi),
            physicsClientId=cid,
        )
        pb.changeConstraint(self._driver, maxForce=HUMAN_FORCE_N, physicsClientId=cid)
        self._grip: int | None = None
        self._human_grip: int | None = None
        self._place_home()
        for _ in range(60):  # settle the constraints once; every reset restores this state
            pb.stepSimulation(physicsClientId=cid)
        self._home_state = pb.saveState(physicsClientId=cid)

    def _place_home(self) -> None:
        """Robot at home holding the object (closure 1), the human hand at rest."""
        pb, cid = self._pb, self.cid
        for j in range(N_JOINTS):
            pb.resetJointState(self.robot, j, float(self.q_home[j]), 0.0, physicsClientId=cid)
        self._command(self.q_home, np.zeros(N_JOINTS))
        pos, orn = self._tcp_pose()
        for body in (self.robot_hand, self.object):
            pb.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=cid)
            pb.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=cid)
        pb.resetBasePositionAndOrientation(
            self.human_hand, self.rest, _human_quat(math.pi), physicsClientId=cid
        )
        pb.resetBaseVelocity(self.human_hand, (0, 0, 0), (0, 0, 0), physicsClientId=cid)
        pb.changeConstraint(
            self._driver,
            self.rest,
            jointChildFrameOrientation=_human_quat(math.pi),
            maxForce=HUMAN_FORCE_N,
            physicsClientId=cid,
        )
        if self._human_grip is not None:
            pb.removeConstraint(self._human_grip, physicsClientId=cid)
            self._human_grip = None
        if self._grip is None:
            self._grip = pb.createConstraint(
                self.robot_hand,
                -1,
                self.object,
                -1,
                pb.JOINT_FIXED,
                (0, 0, 0),
                (0, 0, 0),
                (0, 0, 0),
                physicsClientId=cid,
            )
        pb.changeConstraint(self._grip, maxForce=GRIP_N, physicsClientId=cid)

    # -- kinematics -------------------------------------------------------------------------
    def _ik(
        self, tcp: tuple[float, float, float], orientation: str | None, seed: np.ndarray
    ) -> tuple[np.ndarray, Reach]:
        """Joint positions that put the tool centre point at `tcp` with `orientation`,
        seeded from `seed` (then from IK_SEEDS if it falls short); the reach error is checked
        by forward kinematics and kept in `self.reaches`."""

        def miss(r: Reach) -> float:  # metres, a degree of rotation counted as ~1 mm
            return r.position_error_m + 0.05 * r.rotation_error_rad

        best: tuple[np.ndarray, Reach] | None = None
        wrist_turns = [
            np.array(q) + (0, 0, 0, 0, 0, 0, d)
            for q in IK_SEEDS
            for d in (math.pi / 2, -math.pi / 2)
        ]
        for start in (seed, *IK_SEEDS, *wrist_turns):
            q, reach = self._ik_from(tcp, orientation, np.asarray(start, dtype=float))
            if best is None or miss(reach) < miss(best[1]):
                best = (q, reach)
            if (
                reach.position_error_m <= REACH_TOLERANCE_M
                and reach.rotation_error_rad <= ROTATION_TOLERANCE_RAD
            ):
                break
        assert best is not None
        self.reaches.append(best[1])
        return best

    def _ik_from(
        self, tcp: tuple[float, float, float], orientation: str | None, seed: np.ndarray
    ) -> tuple[np.ndarray, Reach]:
        pb, ik = self._pb, self._ik_cid
        rot = ORIENTATIONS[orientation]
        flange = np.asarray(tcp) - rot[:, 2] * TCP_OFFSET
        quat = _quat_from_matrix(rot)
        q = np.clip(seed, self.q_lo, self.q_hi)
        ranges = (self.q_hi - self.q_lo).tolist()
        limits = dict(
            lowerLimits=self.q_lo.tolist(), upperLimits=self.q_hi.tolist(), jointRanges=ranges
        )
        for i in range(6):
            # re-solving from the last solution refines the damped least squares; the null-space
            # passes keep the joints near the seed, the plain passes then polish the residual
            for j in range(N_JOINTS):
                pb.resetJointState(self._ik_robot, j, float(q[j]), physicsClientId=ik)
            extra = dict(limits, restPoses=q.tolist()) if i < 3 else {}
            sol = pb.calculateInverseKinematics(
                self._ik_robot,
                FLANGE_LINK,
                flange.tolist(),
                quat,
                maxNumIterations=200,
                residualThreshold=1e-6,
                physicsClientId=ik,
                **extra,
            )
            q = np.clip(np.array(sol[:N_JOINTS]), self.q_lo, self.q_hi)
        for j in range(N_JOINTS):
            pb.resetJointState(self._ik_robot, j, float(q[j]), physicsClientId=ik)
        state = pb.getLinkState(
            self._ik_robot, FLANGE_LINK, computeForwardKinematics=True, physicsClientId=ik
        )
        got = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        pos = np.array(state[4]) + got[:, 2] * TCP_OFFSET
        cos = (np.trace(got.T @ rot) - 1.0) / 2.0
        reach = Reach(
            tuple(float(x) for x in tcp),
            orientation,
            float(np.linalg.norm(pos - np.asarray(tcp))),
            float(math.acos(max(-1.0, min(1.0, cos)))),
        )
        return q, reach

    def reach(self, tcp: tuple[float, float, float], orientation: str | None = None) -> Reach:
        """The IK reach error of a target, solved as the motions solve it: the neutral pose
        seeded from the rest pose, a drop or serve pose seeded from that with the wrist turned."""
        q, r = self._ik(tcp, None, self.q_rest)
        if orientation is None:
            return r
        return self._ik(tcp, orientation, _turned(q, None, orientation))[1]

    def _fk(self, q: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The tool centre point's pose for joint positions `q` (on the kinematic twin)."""
        pb, ik = self._pb, self._ik_cid
        for j in range(N_JOINTS):
            pb.resetJointState(self._ik_robot, j, float(q[j]), physicsClientId=ik)
        st = pb.getLinkState(
            self._ik_robot, FLANGE_LINK, computeForwardKinematics=True, physicsClientId=ik
        )
        return pb.multiplyTransforms(st[4], st[5], (0, 0, TCP_OFFSET), (0, 0, 0, 1))

    def reach_report(self) -> dict[str, float]:
        """The IK solutions used so far (the last 1000): how many, and the worst errors."""
        if not self.reaches:
            return {"solutions": 0, "max_position_error_m": 0.0, "max_rotation_error_rad": 0.0}
        return {
            "solutions": len(self.reaches),
            "max_position_error_m": max(r.position_error_m for r in self.reaches),
            "max_rotation_error_rad": max(r.rotation_error_rad for r in self.reaches),
        }

    def _tcp_pose(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Where the arm carries the tool centre point (the commanded hand pose)."""
        return self._carried

    def _command(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Joint setpoints for the arm, and the hand's commanded pose that goes with them."""
        pb = self._pb
        pb.setJointMotorControlArray(
            self.robot,
            list(range(N_JOINTS)),
            pb.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=[MOTOR_FORCE] * N_JOINTS,
            physicsClientId=self.cid,
        )
        if hasattr(self, "_coupling"):
            self._carried = self._fk(q)
            pb.changeConstraint(
                self._coupling,
                self._carried[0],
                jointChildFrameOrientation=self._carried[1],
                maxForce=WRIST_YIELD_N,
                physicsClientId=self.cid,
            )

    # -- episode state ----------------------------------------------------------------------
    def _reset_state(self) -> None:
        self._loc = HOME
        self._orient: str | None = None
        self._closure = 1.0
        self._closure_target = 1.0
        self._motion: tuple[float, float, np.ndarray, np.ndarray] | None = None  # t0, T, q0, q1
        self._motion_until = -1.0  # a motion without arm movement (opening) ends at this time
        self._motion_done = True
        self._after_motion: tuple[str, str | None] | None = None  # location, orientation at the end
        self._q_cmd = self.q_home.copy()
        self._handover: tuple[float, float, float] | None = None
        self._intent = Intent(hand_in_ws=False, hold_button=True)
        self._hand_cmd: tuple[float, float, float] = self.rest
        self._hand_roll = math.pi
        self._grip_anchor: tuple[float, float, float] | None = None
        self._catch_offset = 0.0
        self._stage = BUTTON
        self._t0 = math.inf
        self._tracking = True
        self._lost_since: float | None = None
        self._failed = False
        self._consult_at = math.inf
        self._last_seen: tuple | None = None
        self._sig: Signals | None = None

    def reset(self) -> Signals:
        pb, cid = self._pb, self.cid
        if self._human_grip is not None:
            pb.removeConstraint(self._human_grip, physicsClientId=cid)
            self._human_grip = None
        pb.restoreState(self._home_state, physicsClientId=cid)
        self._reset_state()
        self._place_home()
        self.human.begin_episode(self.human_rng)
        # the human's own handover spot in the workspace, where the hand goes before the robot comes
        lo, hi = self.rules.workspace.lo, self.rules.workspace.hi
        spot = (
            0.62 + self.rng.uniform(-0.04, 0.04),
            self.rng.uniform(-0.08, 0.08),
            0.80 + self.rng.uniform(-0.04, 0.04),
        )
        self._spot = _clamp(spot, tuple(a + 0.05 for a in lo), tuple(b - 0.05 for b in hi))
        # a palm held up beneath the object fumbles the catch with the human's 1 - catch_skill (as
        # the event world samples a catch): as the robot opens fully, the hand drifts off to one
        # side, where the falling object misses it
        skill = float(getattr(self.human, "catch_skill", 0.9))
        miss = self.rng.random() >= skill
        self._catch_offset = (MISS_M if self.rng.random() < 0.5 else -MISS_M) if miss else 0.0
        # the button stage: pressed after a reaction, full after hold_seconds, released after a reaction
        down = self.human.reaction_time(self.human_rng)
        self._release_at = (
            self._t + down + self.protocol.hold_seconds + self.human.reaction_time(self.human_rng)
        )
        return self.signals()

    def now(self) -> float:
        return self._t

    # -- actions ----------------------------------------------------------------------------
    def start(self, action: str) -> None:
        if action not in ACTIONS:
            raise ValueError(f"unknown action {action!r}; allowed: {', '.join(ACTIONS)}")
        self._sig = None
        self._motion_done = True
        if action == "wait":
            return
        self._motion_done = False
        if action == "go_to_human":
            if self._loc != HOME:
                self._motion_until = self._t + 0.1  # already on the way: nothing to do
                return
            target = self._handover_target()
            home = np.array(HOME_TCP)
            via = tuple(home + EN_ROUTE * (np.asarray(target) - home))
            self._move_to(via, None, MOVING, None)
        elif action in ("drop", "serve"):
            if self._loc == HOME:
                self._move_to(HOME_TCP, action, HOME, action)  # the flat learner: turn at home
            elif self._loc == MOVING:
                self._handover = None  # the hand may have come in since the robot set off
                self._move_to(self._handover_target(), action, AT_HUMAN, action)
            else:  # already at the human: only the wrist turns
                self._move_to(self._handover or HANDOVER_TCP, action, AT_HUMAN, action)
        elif action == "open_partial":
            target = self.protocol.partial_closure
            if self._closure <= target:
                self._motion_until = self._t + 0.1
            else:
                self._closure_target = target
        elif action == "open_full":
            self._closure_target = 0.0

    def _handover_target(self) -> tuple[float, float, float]:
        """Above the human hand if it is in the workspace, else the fixed handover point."""
        if self._handover is None:
            hand = self.signals().hand_position
            if hand is not None and self.rules.workspace.contains(hand):
                target = (hand[0], hand[1], hand[2] + CATCH_BELOW)
            else:
                target = HANDOVER_TCP
            self._handover = _clamp(target, TCP_REACH_LO, TCP_REACH_HI)
        return self._handover

    def _move_to(
        self,
        tcp: tuple[float, float, float],
        orientation: str | None,
        loc: str,
        orient_after: str | None,
    ) -> None:
        q1, _ = self._ik(tcp, orientation, _turned(self._q_cmd, self._orient, orientation))
        q0 = self._q_cmd.copy()
        span = float(np.max(np.abs(q1 - q0)))
        speed = JOINT_SPEED * self.protocol.motion_speed  # the protocol's motion_speed <= 1
        duration = max(0.3, 1.5 * span / speed)  # smoothstep peaks at 1.5x the mean speed
        self._motion = (self._t, duration, q0, q1)
        if loc == MOVING:
            self._loc = MOVING
        self._after_motion = (loc, orient_after)

    # -- time -------------------------------------------------------------------------------
    def advance(self, until: Until, timeout: float) -> Signals:
        pb, cid = self._pb, self.cid
        # whole control ticks, rounded up: an advance always makes progress, overshooting a
        # timeout that is not a multiple of the tick by less than one tick
        ticks = max(0, math.ceil(max(0.0, timeout) / CONTROL_DT - 1e-6))
        wall0, sim0 = time.monotonic(), self._t
        sig = self.signals()
        if until(sig):
            return sig
        clock = time.perf_counter
        for _ in range(ticks):
            self._control()
            w0 = clock()
            for _ in range(CONTROL_EVERY):
                pb.stepSimulation(physicsClientId=cid)
            self.physics_wall_s += clock() - w0
            self._ticks += 1
            self._t = self._ticks * CONTROL_DT
            self._after_step()
            if self.realtime:
                lag = (self._t - sim0) - (time.monotonic() - wall0)
                if lag > 0:
                    time.sleep(lag)
            sig = self.signals()
            if until(sig):
                return sig
        return sig

    def _control(self) -> None:
        """Setpoints for this control tick: the arm's trajectory, the hand's closure, the human."""
        pb, cid = self._pb, self.cid
        if self._motion is not None:
            t0, duration, q0, q1 = self._motion
            tau = (self._t + CONTROL_DT - t0) / duration
            s, ds = _smooth(tau)
            self._q_cmd = q0 + s * (q1 - q0)
            qd = (ds / duration) * (q1 - q0) if tau < 1.0 else np.zeros(N_JOINTS)
            self._command(self._q_cmd, qd)
        if self._closure != self._closure_target:
            step = CLOSURE_RATE * self.protocol.motion_speed * CONTROL_DT
            c = self._closure
            c = (
                max(self._closure_target, c - step)
                if c > self._closure_target
                else min(self._closure_target, c + step)
            )
            self._closure = c
            if self._grip is not None:
                if c <= self.rules.holds_above:
                    pb.removeConstraint(
                        self._grip, physicsClientId=cid
                    )  # the fingers no longer wrap it
                    self._grip = None
                else:
                    pb.changeConstraint(self._grip, maxForce=GRIP_N * c, physicsClientId=cid)
        self._drive_human()

    def _after_step(self) -> None:
        """Bookkeeping after the physics steps of one control tick."""
        pb, cid = self._pb, self.cid
        self._sig = None
        t = self._t
        if self._motion is not None and t >= self._motion[0] + self._motion[1] - 1e-9:
            self._motion = None
            loc, orient = self._after_motion or (self._loc, self._orient)
            self._loc, self._orient = loc, orient
            self._motion_done = True
        if not self._motion_done and self._motion is None:
            opening_done = self._closure == self._closure_target and self._closure_target < 1.0
            if (self._motion_until >= 0 and t >= self._motion_until - 1e-9) or (
                self._motion_until < 0 and opening_done
            ):
                self._motion_done = True
                self._motion_until = -1.0
        # the object pulled out of the fingers
        if self._grip is not None and self._closure < 1.0:
            hp, ho = pb.getBasePositionAndOrientation(self.robot_hand, physicsClientId=cid)
            op, _ = pb.getBasePositionAndOrientation(self.object, physicsClientId=cid)
            if math.dist(hp, op) > SLIP_M:
                pb.removeConstraint(self._grip, physicsClientId=cid)
                self._grip = None
        # the human grasps what the hand touches
        wants = self._intent.grasp and self._intent.hand_in_ws and self._stage == RUNNING
        if wants and self._human_grip is None and self._within_reach():
            if pb.getContactPoints(
                self.human_hand, self.object, physicsClientId=cid
            ) or pb.getClosestPoints(self.human_hand, self.object, 0.004, physicsClientId=cid):
                hp, ho = pb.getBasePositionAndOrientation(self.human_hand, physicsClientId=cid)
                op, oo = pb.getBasePositionAndOrientation(self.object, physicsClientId=cid)
                ip, io = pb.invertTransform(hp, ho)
                rp, ro = pb.multiplyTransforms(ip, io, op, oo)
                self._human_grip = pb.createConstraint(
                    self.human_hand,
                    -1,
                    self.object,
                    -1,
                    pb.JOINT_FIXED,
                    (0, 0, 0),
                    rp,
                    (0, 0, 0),
                    parentFrameOrientation=ro,
                    physicsClientId=cid,
                )
                pb.changeConstraint(self._human_grip, maxForce=HUMAN_GRIP_N, physicsClientId=cid)
                self._grip_anchor = tuple(hp)
        elif not wants and self._human_grip is not None:
            pb.removeConstraint(self._human_grip, physicsClientId=cid)
            self._human_grip = None
            self._grip_anchor = None
        # the secondary task
        if self._stage == BUTTON and t >= self._release_at - 1e-9:
            self._stage = RUNNING
            self._t0 = t
            self._consult()
        elif self._stage == RUNNING:
            if (
                self._lost_since is not None
                and t - self._lost_since > self.protocol.track_grace_seconds
            ):
                self._failed = True
            if self._ticks % self._human_every == 0:
                self._watch_human()

    # -- the human ----------------------------------------------------------------------------
    def _drive_human(self) -> None:
        """Move the human hand's target towards what the intent asks, at bounded speed."""
        intent = self._intent
        hand_in = intent.hand_in_ws and self._stage == RUNNING
        palm_up = intent.palm_up
        reach_x = OBJECT_HALF + HUMAN_HALF[0]  # palm centre to object centre, fingertips touching
        if self._human_grip is not None and self._grip_anchor is not None:
            ax, ay, az = self._grip_anchor
            target = (ax + PULL_M, ay, az) if intent.pull else (ax, ay, az)
        elif hand_in and intent.grasp and self._within_reach():
            # reach for the object's face on the person's side: level with it first, then in;
            # where the robot still holds it, aim at where the arm carries it (a pushed hand
            # must not be chased)
            if self._grip is not None:
                rx, ry, rz = self._tcp_pose()[0]
            else:
                rx, ry, rz = self._pb.getBasePositionAndOrientation(
                    self.object, physicsClientId=self.cid
                )[0]
            level = math.hypot(self._hand_cmd[1] - ry, self._hand_cmd[2] - rz) < 0.005
            target = (rx + reach_x + (0.002 if level else SIDE_GAP), ry, rz)
        elif hand_in and self._loc == AT_HUMAN and self._motion is None:  # the arm is there, still
            tx, ty, tz = self._handover or HANDOVER_TCP
            fumble = self._catch_offset if self._closure_target == 0.0 else 0.0
            target = (
                (tx, ty + fumble, tz - CATCH_BELOW)
                if palm_up
                else (tx + reach_x + SIDE_GAP, ty, tz)
            )
        elif hand_in:
            target = self._spot
        else:
            target = self.rest
        roll_target = 0.0 if palm_up else math.pi
        # out along x (towards the person) first, in along x last: the hand goes round the
        # robot's hand instead of through it
        cx, cy, cz = self._hand_cmd
        if target[0] > cx + 1e-3:
            target = (target[0], cy, cz)
        elif math.hypot(target[1] - cy, target[2] - cz) > 1e-3:
            target = (cx, target[1], target[2])
        dx, dy, dz = target[0] - cx, target[1] - cy, target[2] - cz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        droll = roll_target - self._hand_roll
        if dist < 1e-6 and abs(droll) < 1e-6:
            return
        step = HUMAN_SPEED * CONTROL_DT
        if dist <= step:
            self._hand_cmd = (float(target[0]), float(target[1]), float(target[2]))
        else:
            f = step / dist
            self._hand_cmd = (cx + dx * f, cy + dy * f, cz + dz * f)
        turn = HUMAN_TURN * CONTROL_DT
        self._hand_roll = (
            roll_target if abs(droll) <= turn else self._hand_roll + math.copysign(turn, droll)
        )
        self._pb.changeConstraint(
            self._driver,
            self._hand_cmd,
            jointChildFrameOrientation=_human_quat(self._hand_roll),
            maxForce=HUMAN_FORCE_N,
            physicsClientId=self.cid,
        )

    def _within_reach(self) -> bool:
        """The human reaches for the object once the robot has brought it (as in worlds/events.py),
        or when it lies free in the open hand."""
        return (self._loc == AT_HUMAN and self._motion is None) or self._grip is None

    def _perception(self, sig: Signals) -> Perception:
        det = detect(sig, self.rules)
        running = self._stage == RUNNING
        t = self._t - self._t0 if running else -1.0
        episode = self.protocol.episode_seconds
        return Perception(
            t=t,
            time_left=max(0.0, episode - t) if running else episode,
            robot_location=self._loc,
            robot_orientation=self._orient,
            closure=self._closure,
            object_state=det.object_state,
            object_falling=self._falling(sig),
            hand_in_ws=det.hand_in_ws,
            palm_up=det.palm_up,
            grasping=self._human_grip is not None,
            pulling=self._human_grip is not None and self._intent.pull,
            task_stage=self._stage,
        )

    def _falling(self, sig: Signals) -> bool:
        if sig.object_contacts:
            return False
        v, _ = self._pb.getBaseVelocity(self.object, physicsClientId=self.cid)
        return v[2] < -0.1

    def _watch_human(self) -> None:
        """A perceived change reaches the human after a reaction time (as in worlds/events.py);
        `reconsider_after` asks again on the human's own schedule."""
        p = self._perception(self.signals())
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
        )
        if seen != self._last_seen:
            self._last_seen = seen
            when = self._t + self.human.reaction_time(self.human_rng)
            if when < self._consult_at or self._consult_at <= self._t:
                self._consult_at = when
        if self._t >= self._consult_at - 1e-9:
            self._consult_at = math.inf
            self._consult(p)

    def _consult(self, perception: Perception | None = None) -> None:
        p = perception or self._perception(self.signals())
        intent = self.human.act(p, p.t)
        self._intent = intent
        if intent.tracking != self._tracking:
            self._tracking = intent.tracking
            self._lost_since = None if intent.tracking else self._t
        if intent.reconsider_after is not None:
            when = self._t + max(intent.reconsider_after, 1e-3)
            if when < self._consult_at:
                self._consult_at = when
        self._sig = None

    # -- signals ------------------------------------------------------------------------------
    def signals(self) -> Signals:
        sig = self._sig
        if sig is not None:
            return sig
        pb, cid = self._pb, self.cid
        hand_pos, hand_orn = pb.getBasePositionAndOrientation(self.human_hand, physicsClientId=cid)
        m = pb.getMatrixFromQuaternion(hand_orn)
        normal = (m[2], m[5], m[8])
        actual, _ = pb.getBasePositionAndOrientation(self.robot_hand, physicsClientId=cid)
        carried, _ = self._tcp_pose()
        contacts = {
            self._names.get(c[2]) for c in pb.getContactPoints(self.object, physicsClientId=cid)
        }
        contacts.discard(None)
        if self._grip is not None:
            contacts.add(ROBOT_HAND)  # the soft hand wraps the object: a grasp is a contact
        if self._human_grip is not None:
            contacts.add(HUMAN_HAND)
        running = self._stage == RUNNING
        lost = self._t - self._lost_since if (running and self._lost_since is not None) else 0.0
        force = 0.0
        if self._closure > 0.0 or self._grip is not None:
            f = pb.getConstraintState(self._coupling, physicsClientId=cid)
            force = max(
                0.0, math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2) - 9.81 * (HAND_MASS + OBJECT_MASS)
            )
        sig = Signals(
            t=self._t,
            hand_position=tuple(hand_pos),
            palm_normal=normal,
            ee_displacement_m=math.dist(actual, carried),
            closure=self._closure,
            object_contacts=frozenset(contacts),
            human_grasping=self._human_grip is not None,
            motion_done=self._motion_done,
            task=TaskStatus(self._stage, self._tracking, lost, self._failed),
            ee_force_n=force,
        )
        self._sig = sig
        return sig

    # -- the rest of the seam -----------------------------------------------------------------
    def end_episode(self, score: float) -> None:
        self._stage = DONE
        self._sig = None
        self.human.end_episode(score)

    def stop(self) -> None:
        """Hold the arm where it is, the hand as it is."""
        q = np.array(
            [
                s[0]
                for s in self._pb.getJointStates(
                    self.robot, list(range(N_JOINTS)), physicsClientId=self.cid
                )
            ]
        )
        self._motion = None
        self._q_cmd = q
        self._command(q, np.zeros(N_JOINTS))
        self._closure_target = self._closure
        self._motion_done = True
        self._sig = None

    def use_protocol(self, protocol: Protocol) -> None:
        """A study's next block: motion_speed, partial_closure, ... are read from it at use."""
        self.protocol = protocol

    def close(self) -> None:
        for c in (self.cid, self._ik_cid):
            try:
                self._pb.disconnect(physicsClientId=c)
            except Exception:  # already gone (a closed GUI window)
                pass

    def state_dict(self) -> dict:
        return {
            "t": self._t,
            "ticks": self._ticks,
            "rng": self.rng.bit_generator.state,
            "human_rng": self.human_rng.bit_generator.state,
            "human": self.human.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self._ticks = int(state["ticks"])
        self._t = float(state["t"])
        self.rng.bit_generator.state = state["rng"]
        self.human_rng.bit_generator.state = state["human_rng"]
        self.human.load_state_dict(state["human"])

    # -- pictures -------------------------------------------------------------------------------
    def render(
        self,
        width: int = 480,
        height: int = 360,
        eye: tuple[float, float, float] = (1.40, -1.00, 1.20),
        target: tuple[float, float, float] = (0.50, 0.02, 0.58),
    ) -> np.ndarray:
        """The scene as an RGB image (height, width, 3), rendered without a window."""
        pb = self._pb
        view = pb.computeViewMatrix(eye, target, (0, 0, 1))
        proj = pb.computeProjectionMatrixFOV(45, width / height, 0.05, 10)
        img = pb.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            lightDirection=(1.0, -0.6, 2.0),
            shadow=1,
            physicsClientId=self.cid,
        )
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

    def bare_steps(self, n: int) -> None:
        """`n` plain stepSimulation calls over this scene (the benchmark's baseline)."""
        pb, cid = self._pb, self.cid
        for _ in range(n):
            pb.stepSimulation(physicsClientId=cid)


def make_pybullet_world(
    protocol: Protocol,
    human: HumanModel,
    rng: int | np.random.Generator | None = None,
    gui: bool = False,
    human_rng: np.random.Generator | None = None,
    realtime: bool = False,
) -> PyBulletWorld:
    """The PyBullet world as `--world pybullet` builds it (wiring.py calls this).

    `rng`: the world's random stream (a Generator, or a seed from which the world's and the
    human's streams are spawned); `human_rng`: the human's stream; `gui`: a window;
    `realtime`: pace `advance` to the wall clock (for a window driven from Python)."""
    return PyBulletWorld(protocol, human, rng, gui=gui, human_rng=human_rng, realtime=realtime)


def debug_state(world: PyBulletWorld) -> dict[str, Any]:
    """Positions of the scene's bodies, for tests and the snapshot captions."""
    pb, cid = world._pb, world.cid
    out: dict[str, Any] = {}
    for name, body in (
        ("object", world.object),
        ("robot_hand", world.robot_hand),
        ("human_hand", world.human_hand),
    ):
        out[name] = pb.getBasePositionAndOrientation(body, physicsClientId=cid)[0]
    return out
