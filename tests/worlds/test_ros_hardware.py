"""Hardware profiles: the shipped ones load, and every wrong value is one line naming file, key, allowed."""

from __future__ import annotations

from pathlib import Path

import pytest

from colearn_cli.worlds.hardware import HARDWARE_DIR, HardwareError, default_profile, load_hardware

SHIPPED = sorted(p.stem for p in HARDWARE_DIR.glob("*.toml"))


def test_profiles_for_both_kuka_stacks_and_natnet_are_shipped():
    assert {"iiwa_stack", "lbr_fri_ros2", "iiwa_stack_natnet"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_profile_loads_and_round_trips(name, tmp_path):
    profile = load_hardware(name)
    assert (
        profile["hand.command_topic"]
        == "/qbhand1/control/qbhand1_synergy_trajectory_controller/command"
    )
    again = tmp_path / "again.toml"
    again.write_text(profile.to_toml())
    assert load_hardware(again).values == profile.values


def test_the_thesis_topics_are_the_ones_the_profiles_name():
    ros1, ros2 = load_hardware("iiwa_stack"), load_hardware("lbr_fri_ros2")
    assert (ros1.arm.command_topic, ros1.arm.state_topic, ros1.arm.wrench_topic) == (
        "/iiwa/command/CartesianPose",
        "/iiwa/state/CartesianPose",
        "/iiwa/state/CartesianWrench",
    )
    assert (ros2.arm.command_topic, ros2.arm.state_topic, ros2.arm.wrench_topic) == (
        "/lbr/command/joint_position",
        "/lbr/state",
        "/lbr/force_torque_broadcaster/wrench",
    )


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "lab.toml"
    p.write_text('name = "lab"\n' + text)
    return p


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            '[arm]\ncommand_type = "std_msgs/String"\n',
            "arm.command_type = 'std_msgs/String' is not a message type colearn speaks; allowed: one of",
        ),
        (
            "[bridge]\nport = 70000\n",
            "bridge.port = 70000 is out of range; allowed: an integer, 1 <= value <= 65535",
        ),
        (
            "[bridge]\nprot = 9090\n",
            "unknown key bridge.prot; allowed in [bridge]: host, port, connect_timeout_s, action_topic",
        ),
        ("[robot]\nx = 1\n", "unknown section [robot]; allowed: bridge"),
        (
            "[calibration]\npalm_axis = [0, 1]\n",
            "calibration.palm_axis = [0, 1] has the wrong shape; allowed: a list of 3 numbers",
        ),
        ("[calibration]\nrotation = [[1,0,0],[0,1,0],[0,0,-1]]\n", "is a reflection"),
        (
            "[poses]\nhome_orientation = [0, 0, 0, 2]\n",
            "has norm 2.0000; allowed: a unit quaternion",
        ),
        (
            "[calibration]\nworkspace_lo = [1, 0, 0]\nworkspace_hi = [0.5, 1, 1]\n",
            "is not below calibration.workspace_hi",
        ),
        (
            '[arm]\ncommand_type = "lbr_fri_idl/msg/LBRJointPositionCommand"\n[poses]\nfollow_hand = false\n',
            "poses.home_joints is empty but arm.command_type",
        ),
        (
            '[arm]\ncommand_type = "lbr_fri_idl/msg/LBRJointPositionCommand"\n',
            "poses.follow_hand = true but arm.command_type",
        ),
        (
            '[watchdog]\nquiet_limit_s = "fast"\n',
            "watchdog.quiet_limit_s = 'fast' has the wrong type; allowed: a number",
        ),
        (
            '[glove]\nsource = "vicon"\n',
            "glove.source = 'vicon' is not allowed; allowed: one of ros, natnet",
        ),
        ("[bridge\n", "not valid TOML"),
    ],
)
def test_a_wrong_value_is_one_line_with_file_key_and_allowed(tmp_path, text, expected):
    path = _write(tmp_path, text)
    with pytest.raises(HardwareError) as info:
        load_hardware(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(path))
    assert expected in msg


def test_an_unknown_profile_name_lists_the_shipped_ones():
    with pytest.raises(HardwareError, match="shipped hardware profiles: .*iiwa_stack"):
        load_hardware("no_such_lab")


def test_ros2_spellings_of_message_types_are_accepted():
    p = default_profile().with_values({"glove.pose_type": "geometry_msgs/msg/PoseStamped"})
    assert p.glove.pose_type == "geometry_msgs/msg/PoseStamped"


def test_quaternions_are_normalised_and_sections_read_as_attributes():
    p = default_profile().with_values({"poses.serve_orientation": [0.0, 0.0, 0.0, 1.0005]})
    assert p.poses.serve_orientation == pytest.approx([0.0, 0.0, 0.0, 1.0])


def test_the_default_poses_are_the_pybullet_worlds():
    """The real robot moves as the simulation does: same points, same orientations, same rule."""
    pb = pytest.importorskip("colearn_cli.worlds.pybullet")
    from colearn_cli.worlds import rosmsg

    p = default_profile()
    assert p.poses.home_position == pytest.approx(pb.HOME_TCP)
    assert p.poses.handover_position == pytest.approx(pb.HANDOVER_TCP)
    assert p.poses.reach_lo == pytest.approx(pb.TCP_REACH_LO) and p.poses.reach_hi == pytest.approx(
        pb.TCP_REACH_HI
    )
    assert p.poses.en_route == pytest.approx(pb.EN_ROUTE)
    assert p.poses.catch_above_m == pytest.approx(pb.CATCH_BELOW)
    for key, name in (
        ("home_orientation", None),
        ("drop_orientation", "drop"),
        ("serve_orientation", "serve"),
    ):
        assert (
            rosmsg.quat_angle(p.poses.values[key], rosmsg.matrix_to_quat(pb.ORIENTATIONS[name]))
            < 1e-6
        )
