"""Types checked, not assumed (issue 16, findings 5-7): a profile topic of the wrong type is
refused by the world's rosapi check before the first motion, with one line (rosbridge_suite
logs its own refusal and tells the client nothing); a bridge that does send v2 status messages
is heard too; an arm that does not follow its set-points is a fault, never an arrival. (The
refused advertise is in test_ros_bridges.py, which runs it against a real rosbridge too.)"""

from __future__ import annotations

import time

import pytest

from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.hardware import load_hardware
from colearn_cli.worlds.ros import RosWorld
from tests.worlds.rosbridge_server import Lab


@pytest.fixture
def lab_for():
    """A test laboratory whose driver has the types of `lab_profile`; the world under test is
    made by the test with its own (wrong) profile."""
    labs: list[Lab] = []

    def make(lab_profile=None, **kw) -> Lab:
        lab = Lab(profile=lab_profile, world=False, **kw)
        labs.append(lab)
        return lab

    yield make
    for lab in labs:
        lab.close()


def _world(lab: Lab, **updates) -> RosWorld:
    lab.world = RosWorld(lab.protocol, lab.hw.with_values(updates), wait_first_s=1.0)
    return lab.world


def test_the_world_compares_its_types_with_rosapi_before_it_moves(lab_for):
    """Finding 5: the shipped profile of one iiwa_stack era against a driver of the other. The
    arm state is iiwa_msgs/CartesianPose in ROS; the profile says PoseStamped: one line naming
    the key, at once (not 'no valid messages' after the stream timeout)."""
    lab = lab_for(load_hardware("iiwa_stack"))
    while lab.hw["arm.state_topic"] not in lab.server.established:
        time.sleep(0.01)  # the driver is publishing
    old = load_hardware("iiwa_stack_2018").with_values(
        {"bridge.host": "127.0.0.1", "bridge.port": lab.server.port}
    )
    lab.world = w = RosWorld(lab.protocol, old, wait_first_s=3.0)
    t0 = time.monotonic()
    # rosbridge refuses the subscription in its log only: the world's own rosapi comparison
    # is what says so, in one line with both types
    with pytest.raises(WorldError) as info:
        w.reset()
    cause = info.value.cause
    assert "arm state" in cause and "/iiwa/state/CartesianPose" in cause and "\n" not in cause
    assert "iiwa_msgs/CartesianPose" in cause and "geometry_msgs/PoseStamped" in cause
    assert time.monotonic() - t0 < 2.5


def test_an_arm_that_does_not_follow_is_a_fault_not_an_arrival(lab_for):
    """Finding 6: the commands reach nobody (the driver ignores them). A motion is not done
    0.3 s after its last set-point: the arm state never confirms it, and after
    watchdog.follow_within_s the watchdog stops with its own cause."""
    lab = lab_for(updates={"watchdog.follow_within_s": 0.5})
    w = lab.world = RosWorld(lab.protocol, lab.hw)
    w.reset()
    lab.robot.ignore_commands = True
    w.start("go_to_human")
    sig = w.advance(lambda s: s.motion_done, timeout=0.6)
    assert not sig.motion_done
    with pytest.raises(WorldError, match="robot state: the arm did not follow its set-points"):
        w.advance(lambda s: False, timeout=3)
    assert w.stop_log[-1].cause.startswith("robot state: the arm did not follow")


def test_a_bridge_that_sends_status_messages_is_heard_where_rosapi_cannot_tell(lab_for):
    """rosbridge_suite sends no status message, but the v2 protocol describes them and a bridge
    may implement them: with no rosapi to compare types, such a bridge's refusal of the command
    topic stops the world at once with the bridge's words, and no set-point is sent."""
    lab = lab_for()
    lab.server.status_replies = True
    lab.server.services.pop("/rosapi/topics")
    while lab.hw["arm.command_topic"] not in lab.server.established:
        time.sleep(0.01)  # the driver subscribes the command topic
    w = _world(lab, **{"arm.driver": "other", "arm.command_type": "iiwa_msgs/CartesianPose"})
    with pytest.raises(WorldError) as info:
        w.reset()
    cause = info.value.cause
    assert cause.startswith("rosbridge refused the arm command topic /iiwa/command/CartesianPose")
    assert "Tried to register topic /iiwa/command/CartesianPose with type iiwa_msgs" in cause
    assert not [k for _, k, _ in w.commands if k == "setpoint"]


def test_a_second_colearn_on_the_same_robot_is_refused_in_one_line(lab_for):
    """Issue 16, finding 10: another run (another participant) through the same bridge cannot
    command the robot while the first holds its lock on the ROS side."""
    lab = lab_for()
    first = lab.world = RosWorld(lab.protocol, lab.hw)
    first.reset()
    second = RosWorld(lab.protocol, lab.hw)
    try:
        with pytest.raises(
            WorldError,
            match=r"another colearn commands this robot through ws://127\.0\.0\.1:\d+ .* /colearn/lock",
        ):
            second.reset()
        assert not [k for _, k, _ in second.commands if k == "setpoint"]
    finally:
        second.close()
    first.start("go_to_human")  # the first goes on
    assert first.advance(lambda s: s.motion_done, timeout=10).motion_done
