"""The real robot world through real roslibpy messages, against the test rosbridge and a kinematic lab.

The S1 sequence of issue 16 (a hand lingering at the open hand) is in test_ros_bridges.py."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from colearn_cli.core import signals as sg
from colearn_cli.core.signals import detect
from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import load_hardware
from colearn_cli.worlds.ros import DROP, SUCCESS, protocol_overrides
from tests.worlds.rosbridge_server import Lab


@pytest.fixture
def lab():
    lab = Lab()
    yield lab
    lab.close()


def done(s):
    return s.motion_done


def _in_order_within(received: list, made: list) -> bool:
    it = iter(made)
    return all(any(r == m for m in it) for r in received)


def test_reset_goes_home_with_the_hand_closed_and_the_clock_running(lab):
    sig = lab.world.reset()
    assert sig.motion_done
    assert sig.closure == pytest.approx(1.0)
    assert sg.ROBOT_HAND in sig.object_contacts
    assert sig.task.stage == sg.RUNNING
    assert np.allclose(lab.robot.actual_ee(), lab.hw["poses.home_position"], atol=0.01)
    det = detect(sig, lab.world.rules)
    assert det.object_state == sg.HELD_BY_ROBOT
    assert not det.hand_in_ws and not det.palm_up


def test_go_to_human_sets_off_towards_the_handover_point_within_the_speed_limit(lab):
    lab.world.reset()
    lab.server.received.clear()
    lab.world.start("go_to_human")
    sig = lab.world.advance(done, timeout=10)
    assert sig.motion_done
    home, there = (
        np.array(lab.hw["poses.home_position"]),
        np.array(lab.hw["poses.handover_position"]),
    )
    assert np.allclose(
        lab.robot.actual_ee(), home + lab.hw["poses.en_route"] * (there - home), atol=0.01
    )
    msgs = [m for _, m in lab.server.messages(lab.hw["arm.command_topic"])]
    points = [np.array([m["pose"]["position"][k] for k in "xyz"]) for m in msgs]
    seqs = [m["header"]["seq"] for m in msgs]
    assert len(points) >= 2
    assert seqs == sorted(set(seqs))  # numbered, in order, none twice
    max_step = lab.hw["limits.max_speed_m_s"] / lab.hw["arm.command_rate_hz"]
    # one step per set-point; a gap in the numbers (a late one not sent) is as many steps
    for a, b, sa, sb in zip(points, points[1:], seqs, seqs[1:]):
        assert float(np.linalg.norm(b - a)) <= max_step * (sb - sa) + 1e-9


def test_drop_and_serve_arrive_turned_palm_down_or_up(lab):
    w = lab.world
    w.reset()
    w.start("go_to_human")
    w.advance(done, timeout=10)
    w.start("drop")
    w.advance(done, timeout=10)
    assert np.allclose(lab.robot.actual_ee(), lab.hw["poses.handover_position"], atol=0.01)
    assert rosmsg.quat_angle(lab.robot.ee_q, lab.hw["poses.drop_orientation"]) < 0.05
    assert w.robot_state == {"location": "at_human", "orientation": "drop", "action": "drop"}
    w.start("serve")  # already there: only the wrist turns
    w.advance(done, timeout=10)
    assert rosmsg.quat_angle(lab.robot.ee_q, lab.hw["poses.serve_orientation"]) < 0.05


def test_the_handover_point_is_above_a_hand_in_the_workspace(lab):
    w = lab.world
    w.reset()
    lab.robot.set_glove_base((0.62, 0.1, 0.75), palm_up=True)
    w.start("go_to_human")
    w.advance(done, timeout=10)
    w.start("serve")
    w.advance(done, timeout=10)
    # above the hand by catch_above_m, clamped into the reach box (z >= 0.85)
    assert np.allclose(lab.robot.actual_ee(), (0.62, 0.1, 0.89), atol=0.01)


def test_the_glove_gives_hand_in_workspace_and_palm_up_in_the_base_frame(lab):
    lab.world.reset()
    lab.robot.set_glove_base((0.6, 0.0, 0.8), palm_up=True)
    det = detect(lab.world.signals(), lab.world.rules)
    assert det.hand_in_ws and det.palm_up
    lab.robot.set_glove_base((0.6, 0.0, 0.8), palm_up=False)
    det = detect(lab.world.signals(), lab.world.rules)
    assert det.hand_in_ws and not det.palm_up


def test_a_pull_on_the_object_is_displacement_of_the_end_effector(lab):
    lab.world.reset()
    lab.world.start("go_to_human")
    lab.world.advance(done, timeout=10)
    lab.robot.pull_goal = np.array([0.05, 0.0, 0.0])
    sig = lab.world.advance(lambda s: s.ee_displacement_m > 0.05 - 1e-7, timeout=5)
    assert detect(sig, lab.world.rules).displaced
    assert sig.ee_displacement_m == pytest.approx(0.05, abs=1e-6)


def test_open_full_with_the_hand_at_the_object_is_a_success(lab):
    w = lab.world
    w.reset()
    w.start("go_to_human")
    w.advance(done, timeout=10)
    w.start("serve")
    w.advance(done, timeout=10)
    lab.robot.glove_at_robot_hand(palm_up=True)
    sig = w.signals()
    assert detect(sig, w.rules).object_state == sg.HELD_BY_BOTH
    w.start("open_full")
    sig = w.advance(lambda s: sg.is_success(detect(s, w.rules)), timeout=5)
    assert sg.is_success(detect(sig, w.rules))
    assert sig.closure <= w.rules.holds_above


def test_open_full_with_nobody_at_the_object_drops_it(lab):
    w = lab.world
    w.reset()
    w.start("go_to_human")
    w.advance(done, timeout=10)
    w.start("open_full")
    sig = w.advance(lambda s: sg.is_dropped(detect(s, w.rules)), timeout=5)
    assert sg.is_dropped(detect(sig, w.rules))


def test_the_human_taking_the_object_out_of_a_partly_open_hand_is_inferred(lab):
    w = lab.world
    w.reset()
    w.start("go_to_human")
    w.advance(done, timeout=10)
    w.start("open_partial")
    w.advance(done, timeout=5)
    lab.robot.glove_at_robot_hand()
    assert detect(w.signals(), w.rules).object_state == sg.HELD_BY_BOTH
    lab.robot.glove_at_robot_hand(offset=-0.2)  # the grasping hand leaves with the object
    sig = w.signals()
    assert sig.closure > w.rules.holds_above
    assert sg.is_success(detect(sig, w.rules))


def test_the_experimenter_mark_overrides_the_inference(lab):
    w = lab.world
    w.reset()
    w.operator_mark(DROP)
    assert sg.is_dropped(detect(w.signals(), w.rules))
    w.operator_mark(SUCCESS)
    assert sg.is_success(detect(w.signals(), w.rules))
    with pytest.raises(ValueError, match="allowed: success, drop"):
        w.operator_mark("maybe")
    w.reset()
    assert detect(w.signals(), w.rules).object_state == sg.HELD_BY_ROBOT


def test_operator_mode_infers_no_outcome_after_a_release():
    lab = Lab(profile=None)
    try:
        lab.world.close()
        from colearn_cli.worlds.ros import RosWorld

        hw = lab.hw.with_values({"outcome.mode": "operator"})
        w = lab.world = RosWorld(lab.protocol, hw)
        w.reset()
        w.start("open_full")
        sig = w.advance(done, timeout=5)
        sig = w.advance(lambda s: False, timeout=hw["outcome.fall_s"] * 2)
        assert detect(sig, w.rules).object_state == sg.IN_AIR
        w.operator_mark(DROP)
        assert sg.is_dropped(detect(w.signals(), w.rules))
    finally:
        lab.close()


def test_wait_lets_time_pass_until_the_timeout(lab):
    w = lab.world
    w.reset()
    t0 = w.now()
    w.start("wait")
    sig = w.advance(lambda s: False, timeout=0.1)
    assert sig.t - t0 >= 0.1


def test_ros2_joint_position_driver_reaches_the_same_poses():
    lab = Lab(profile=load_hardware("lbr_fri_ros2"))
    try:
        w = lab.world
        sig = w.reset()
        assert sig.motion_done
        assert np.allclose(lab.robot.q, lab.hw["poses.home_joints"], atol=0.05)
        lab.server.received.clear()
        w.start("go_to_human")
        w.advance(done, timeout=10)
        w.advance(lambda s: s.ee_displacement_m < 1e-6, timeout=5)
        home, there = (
            np.array(lab.hw["poses.home_joints"]),
            np.array(lab.hw["poses.handover_joints"]),
        )
        assert np.allclose(lab.robot.q, home + lab.hw["poses.en_route"] * (there - home), atol=1e-9)
        cmds = [m["joint_position"] for _, m in lab.server.messages(lab.hw["arm.command_topic"])]
        made = [m["joint_position"] for _, k, m in w.commands if k == "setpoint"]
        max_step = lab.hw["limits.max_joint_speed_rad_s"] / lab.hw["arm.command_rate_hz"]
        made_steps = [np.max(np.abs(np.subtract(b, a))) for a, b in zip(made, made[1:])]
        assert max(made_steps) <= max_step + 1e-9
        # what reached the driver is what was made, in order (a late one dropped, none invented)
        assert _in_order_within(cmds, made)
        w.start("serve")
        w.advance(done, timeout=10)
        # once the last set-point has arrived, measured (forward kinematics) and commanded agree
        sig = w.advance(lambda s: s.ee_displacement_m < 1e-6, timeout=5)
        assert sig.ee_displacement_m < 1e-6
        assert np.allclose(lab.robot.q, lab.hw["poses.serve_joints"], atol=1e-9)
        assert np.allclose(lab.robot.actual_ee(), lab.hw["poses.handover_position"], atol=1e-3)
    finally:
        lab.close()


def test_the_calibrated_workspace_goes_to_the_protocol():
    hw = load_hardware("iiwa_stack").with_values({"calibration.workspace_lo": [0.4, -0.2, 0.6]})
    over = protocol_overrides(hw)
    assert over["workspace_lo"] == [0.4, -0.2, 0.6]
    assert all(math.isfinite(x) for x in over["workspace_hi"])


def test_a_task_source_that_went_away_aborts_the_advance():
    from colearn_cli.core.signals import TaskStatus
    from colearn_cli.worlds.base import WorldError

    class Game:
        gone = False

        def status(self):
            return TaskStatus(stage=sg.RUNNING)

        def check(self):
            if self.gone:
                raise WorldError("game disconnected")

    game = Game()
    lab = Lab(task_source=game)
    try:
        lab.world.reset()
        game.gone = True
        with pytest.raises(WorldError, match="game disconnected"):
            lab.world.advance(lambda s: False, timeout=2)
    finally:
        lab.close()


def test_the_world_takes_the_studys_clock():
    from colearn_cli.core.clock import RealClock

    lab = Lab(clock=RealClock())
    try:
        sig = lab.world.reset()
        assert sig.t == pytest.approx(RealClock().now(), abs=5.0)
    finally:
        lab.close()


def test_the_current_iiwa_stack_state_and_wrench_types_work_the_same():
    """Since 2019 iiwa_stack publishes its state as iiwa_msgs/CartesianPose and its wrench as
    iiwa_msgs/CartesianWrench; the command stays geometry_msgs/PoseStamped (the shipped
    iiwa_stack profile is that era)."""
    hw = load_hardware("iiwa_stack")
    assert hw["arm.command_type"] == "geometry_msgs/PoseStamped"
    assert hw["arm.state_type"] == "iiwa_msgs/CartesianPose"
    assert hw["arm.wrench_type"] == "iiwa_msgs/CartesianWrench"
    lab = Lab(profile=hw)
    try:
        w = lab.world
        w.reset()
        w.start("go_to_human")
        w.advance(done, timeout=10)
        w.start("drop")
        w.advance(done, timeout=10)
        assert np.allclose(lab.robot.actual_ee(), lab.hw["poses.handover_position"], atol=0.01)
        _, msg = lab.server.messages(lab.hw["arm.command_topic"])[-1]
        assert set(msg) == {"header", "pose"}  # a PoseStamped
        lab.robot.force_n = 12.5
        sig = w.advance(lambda s: s.ee_force_n > 12.0, timeout=2)
        assert sig.ee_force_n == pytest.approx(12.5)
    finally:
        lab.close()


def test_the_2018_iiwa_stack_profile_reads_pose_stamped_state_and_wrench_stamped():
    hw = load_hardware("iiwa_stack_2018")
    assert hw["arm.state_type"] == "geometry_msgs/PoseStamped"
    assert hw["arm.wrench_type"] == "geometry_msgs/WrenchStamped"
    assert hw["arm.command_type"] == "geometry_msgs/PoseStamped"


def test_an_iiwa_stack_cartesian_command_of_another_type_is_refused_in_one_line():
    from colearn_cli.worlds.hardware import HardwareError

    with pytest.raises(
        HardwareError, match=r"arm.command_type .* always been geometry_msgs/PoseStamped"
    ):
        load_hardware("iiwa_stack").with_values({"arm.command_type": "iiwa_msgs/CartesianPose"})


def test_closing_in_the_middle_of_a_motion_holds_the_arm():
    lab = Lab(updates={"limits.max_speed_m_s": 0.1})
    try:
        w = lab.world
        w.reset()
        w.start("go_to_human")
        w.advance(lambda s: False, timeout=0.2)
        w.close()
        kinds = [kind for _, kind, _ in list(w.commands)]
        assert kinds[-2:] == ["close", "close_hand"]
    finally:
        lab.close()


def test_iiwa_stack_joint_position_commands_work_too():
    joints = load_hardware("lbr_fri_ros2")
    lab = Lab(
        updates={
            "arm.command_topic": "/iiwa/command/JointPosition",
            "arm.command_type": "iiwa_msgs/JointPosition",
            "arm.state_topic": "/iiwa/state/JointPosition",
            "arm.state_type": "iiwa_msgs/JointPosition",
            "poses.follow_hand": False,
            **{
                f"poses.{n}_joints": joints[f"poses.{n}_joints"]
                for n in ("home", "handover", "drop", "serve")
            },
        }
    )
    try:
        w = lab.world
        w.reset()
        w.start("go_to_human")
        w.advance(done, timeout=10)
        w.start("drop")
        w.advance(done, timeout=10)
        w.advance(lambda s: s.ee_displacement_m < 1e-6, timeout=5)
        assert np.allclose(lab.robot.q, lab.hw["poses.drop_joints"], atol=1e-9)
        _, msg = lab.server.messages(lab.hw["arm.command_topic"])[-1]
        assert set(msg["position"]) == {f"a{i}" for i in range(1, 8)}
    finally:
        lab.close()


def test_no_set_point_is_lost_at_the_bridges_publisher_queue():
    """Issue 16, finding 8: a driver served every 50 ms (2.5 command periods) from the bridge's
    publisher queue loses nothing: the command topic is advertised with a queue of one second
    of set-points (a queue of 1 dropped one whenever two met: a double step)."""
    lab = Lab(updates={"limits.max_speed_m_s": 0.25})
    try:
        lab.server.deliver_every_s = 0.05
        w = lab.world
        w.reset()
        n_before = len(lab.robot.accepted)
        lab.server.received.clear()
        since = w.clock()
        w.start("go_to_human")
        w.advance(done, timeout=10)
        w.advance(lambda s: False, timeout=0.2)
        sent = [m for t, k, m in list(w.commands) if k == "setpoint" and t >= since]
        at_bridge = [m for m in lab.server.messages(lab.hw["arm.command_topic"])]
        got = lab.robot.accepted[n_before:]
        assert len(sent) > 10
        assert lab.server.queue_drops == 0
        assert len(got) == len(at_bridge)  # all the bridge got reached the driver
        assert lab.server.queue_sizes[lab.hw["arm.command_topic"]] >= lab.hw["arm.command_rate_hz"]
    finally:
        lab.close()


def test_closing_the_bridge_returns_once_what_it_queued_is_written_and_the_socket_closed():
    """roslibpy's publish and close only queue writes for its reactor thread; close() used to
    return at once, and a process that ended then (the robot process does) lost the hold it
    had just queued. close() returns when the close handshake has ended the connection, so
    the bridge has read everything written before it."""
    from colearn_cli.worlds.ros.bridge import RoslibpyBridge
    from tests.worlds.rosbridge_server import RosbridgeServer

    server = RosbridgeServer()
    try:
        b = RoslibpyBridge("127.0.0.1", server.port)
        publish = b.publisher("/colearn_test/hold", "std_msgs/String")
        publish({"data": "hold"})
        b.close()
        assert not b.ros.is_connected  # the connection is over when close() returns
        got: list = []
        for _ in range(100):  # the server's handler reads its queue of frames a moment later
            got = [m for _, m in server.messages("/colearn_test/hold")]
            if got:
                break
            time.sleep(0.01)
        assert got == [{"data": "hold"}]
    finally:
        server.close()
