"""The iiwa's inverse and forward kinematics, on a kinematic twin of the arm (PyBullet world).

A second DIRECT client holds an arm that never steps: IK is solved there, checked by forward
kinematics, and retried from other seeds when it falls short (worlds/pybullet.py).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

ROBOT_URDF: Final = "kuka_iiwa/model.urdf"  # pybullet_data: LBR iiwa 14 R820 geometry
FLANGE_LINK: Final = 6  # the last link (joint 7's child)
N_JOINTS: Final = 7
TCP_OFFSET: Final = 0.15  # m along the flange axis: 0.045 flange + soft hand, to the object centre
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

# Orientations of the flange frame (columns: x, y = palm normal, z = flange axis), world frame.
# The hand is mounted with its palm normal along the flange's y axis, so that from the neutral
# pose (palm sideways, joint 7 near 0 over the handover area) drop and serve are a quarter
# turn of the wrist either way, both well inside joint 7's +-175 degrees.
_NEUTRAL = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # palm sideways (+y)
_DROP = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # palm down
_SERVE = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # palm up
ORIENTATIONS: Final = {None: _NEUTRAL, "drop": _DROP, "serve": _SERVE}


@dataclass(frozen=True, slots=True)
class Reach:
    """The inverse kinematics of one target, checked by forward kinematics."""

    target: tuple[float, float, float]
    orientation: str | None
    position_error_m: float
    rotation_error_rad: float


def quat_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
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


def turned(q: np.ndarray, now: str | None, then: str | None) -> np.ndarray:
    """An IK seed: `q` with the wrist (joint 7) turned from one hand orientation to another.

    drop is the neutral pose turned -pi/2 about the flange axis, serve +pi/2."""
    angle = {None: 0.0, "drop": -math.pi / 2, "serve": math.pi / 2}
    seed = np.array(q, dtype=float)
    seed[6] += angle[then] - angle[now]
    return seed


class Kinematics:
    """IK and FK of the arm's tool centre point, on the kinematic twin in client `cid`."""

    def __init__(self, pb: Any, cid: int) -> None:
        self._pb = pb
        self._ik_cid = cid
        self._ik_robot = pb.loadURDF(ROBOT_URDF, useFixedBase=True, physicsClientId=cid)
        self.reaches: deque[Reach] = deque(
            maxlen=1000
        )  # the IK solutions used lately, with their errors
        self.q_lo = np.zeros(N_JOINTS)
        self.q_hi = np.zeros(N_JOINTS)
        self.q_rest = np.array([0.0, 0.45, 0.0, -1.6, 0.0, 1.1, 0.0])

    def set_limits(self, q_lo: np.ndarray, q_hi: np.ndarray) -> None:
        """The joint limits (read from the simulated arm's URDF)."""
        self.q_lo, self.q_hi = q_lo, q_hi

    def ik(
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
            q, reach = self.ik_from(tcp, orientation, np.asarray(start, dtype=float))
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

    def ik_from(
        self, tcp: tuple[float, float, float], orientation: str | None, seed: np.ndarray
    ) -> tuple[np.ndarray, Reach]:
        pb, ik = self._pb, self._ik_cid
        rot = ORIENTATIONS[orientation]
        flange = np.asarray(tcp) - rot[:, 2] * TCP_OFFSET
        quat = quat_from_matrix(rot)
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
            (float(tcp[0]), float(tcp[1]), float(tcp[2])),
            orientation,
            float(np.linalg.norm(pos - np.asarray(tcp))),
            float(math.acos(max(-1.0, min(1.0, cos)))),
        )
        return q, reach

    def reach(self, tcp: tuple[float, float, float], orientation: str | None = None) -> Reach:
        """The IK reach error of a target, solved as the motions solve it: the neutral pose
        seeded from the rest pose, a drop or serve pose seeded from that with the wrist turned."""
        q, r = self.ik(tcp, None, self.q_rest)
        if orientation is None:
            return r
        return self.ik(tcp, orientation, turned(q, None, orientation))[1]

    def fk(self, q: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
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
