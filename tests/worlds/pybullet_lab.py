"""The test rosbridge backed by the PyBullet world: physics behind real roslibpy messages.

The PyBullet world is action-level (it plans its own motions), so the lab listens to the
action the ROS world announces on `bridge.action_topic` and starts the same action in
PyBullet, steps the physics at the wall clock, and publishes what PyBullet's sensors say:

- the arm state: the ROS world's own last set-point, displaced by PyBullet's measured end-effector
  displacement (a pull in the physics is a pull through ROS; both worlds plan the same points,
  so the set-points agree with the physics' path up to timing);
- the hand state: PyBullet's closure;
- the glove: PyBullet's human hand position and palm normal (identity calibration).

The lab is also the ROS world's task source: a reset of the ROS world resets PyBullet (the
object back in the hand, the human's button stage), and the task stage is PyBullet's.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any

import numpy as np

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import HardwareProfile
from tests.worlds.rosbridge_server import RosbridgeServer


def _quat_for_normal(
    axis: np.ndarray, normal: tuple[float, float, float]
) -> tuple[float, float, float, float]:
    """A glove orientation whose palm axis points along `normal`."""
    a = axis / np.linalg.norm(axis)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    v, c = np.cross(a, n), float(a @ n)
    if np.linalg.norm(v) < 1e-6 or 1.0 + c < 1e-6:
        if c > 0:
            return (0.0, 0.0, 0.0, 1.0)
        perp = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        perp = perp - (perp @ a) * a
        perp /= np.linalg.norm(perp)
        return (float(perp[0]), float(perp[1]), float(perp[2]), 0.0)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return rosmsg.matrix_to_quat(np.eye(3) + vx + vx @ vx / (1 + c))


class PyBulletLab:
    def __init__(
        self, server: RosbridgeServer, hw: HardwareProfile, protocol: Any, human: Any, seed: int = 0
    ) -> None:
        from colearn_cli.worlds.pybullet import CONTROL_DT, make_pybullet_world

        self.server, self.hw = server, hw
        # the ROS world brings the robot home itself: the lab's physics adds no reset time
        physics = protocol.with_overrides({"reset_seconds": 0.0})
        self.pb = make_pybullet_world(
            physics, human, np.random.default_rng(seed), human_rng=np.random.default_rng(seed + 1)
        )
        self.dt = CONTROL_DT
        self.setpoint = np.array(hw["poses.home_position"], float)
        self.setpoint_q = tuple(hw["poses.home_orientation"])
        self.lock = threading.Lock()
        self.sig = self.pb.signals()
        self.actions: list[str] = []
        self._jobs: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._seq = 0
        server.on(hw["arm.command_topic"], self._on_setpoint, hw["arm.command_type"])
        server.on(hw["hand.command_topic"], lambda msg: None, hw["hand.command_type"])
        server.on(hw["bridge.action_topic"], self._on_action, "std_msgs/String")
        self._thread = threading.Thread(target=self._run, name="test-pybullet-lab", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------- from the ROS world
    def _on_setpoint(self, msg: dict) -> None:
        r = rosmsg.read_pose(msg, self.hw["arm.command_type"])
        with self.lock:
            self.setpoint, self.setpoint_q = np.array(r.position), r.orientation

    def _on_action(self, msg: dict) -> None:
        self.actions.append(msg["data"])
        self._jobs.put(("start", msg["data"]))

    # the task source
    def reset(self) -> None:
        done = threading.Event()
        self._jobs.put(("reset", done))
        done.wait(10)

    def status(self) -> Any:
        with self.lock:
            return self.sig.task

    # ---------------------------------------------------------- the physics at the wall clock
    def _run(self) -> None:
        self.pb.reset()  # the object in the hand, so that the sensors have something to say
        next_t = time.monotonic()
        while not self._stop.is_set():
            while True:
                try:
                    job, arg = self._jobs.get_nowait()
                except queue.Empty:
                    break
                if job == "reset":
                    self.pb.reset()
                    arg.set()
                else:
                    self.pb.start(arg)
            sig = self.pb.advance(lambda s: False, self.dt)
            with self.lock:
                self.sig = sig
            self._publish(sig)
            next_t += self.dt
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_t = time.monotonic()

    def _publish(self, sig: Any) -> None:
        hw = self.hw
        self._seq += 1
        now = time.time()
        with self.lock:
            p = self.setpoint + np.array([sig.ee_displacement_m, 0.0, 0.0])
            q = self.setpoint_q
        self.server.publish(
            hw["arm.state_topic"],
            rosmsg.pose_command(hw["arm.state_type"], p, q, hw["arm.frame_id"], now),
            hw["arm.state_type"],
        )
        self.server.publish(
            hw["hand.state_topic"],
            {
                "header": rosmsg.header("", now, False),
                "name": [hw["hand.joint_name"]],
                "position": [sig.closure],
                "velocity": [],
                "effort": [],
            },
            hw["hand.state_type"],
        )
        if sig.hand_position is not None and sig.palm_normal is not None:
            quat = _quat_for_normal(np.array(hw["calibration.palm_axis"], float), sig.palm_normal)
            self.server.publish(
                hw["glove.pose_topic"],
                {
                    "header": rosmsg.header("tracker", now, False),
                    "pose": {
                        "position": dict(zip("xyz", sig.hand_position)),
                        "orientation": dict(zip("xyzw", quat)),
                    },
                },
                hw["glove.pose_type"],
            )

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.pb.close()
