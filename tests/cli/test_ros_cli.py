"""`colearn calibrate` and `colearn doctor --world ros` against the test rosbridge and a kinematic lab."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from colearn_cli.cli import calibrate, doctor
from colearn_cli.worlds.hardware import load_hardware
from tests.worlds.rosbridge_server import Lab


@pytest.fixture
def app():
    app = typer.Typer()
    calibrate.register(app)
    doctor.register(app)
    return app


@pytest.fixture
def lab(tmp_path):
    lab = Lab(world=False)
    path = tmp_path / "lab.toml"
    path.write_text(lab.hw.to_toml())
    lab.path = path
    yield lab
    lab.close()


def test_doctor_lists_every_topic_and_says_ready(app, lab):
    lab.robot.set_glove_base((0.6, 0.0, 0.8), palm_up=True)
    res = CliRunner().invoke(
        app, ["doctor", "--world", "ros", "--hardware", str(lab.path), "--seconds", "0.5"]
    )
    assert res.exit_code == 0, res.output
    out = res.output
    assert "connected" in out
    for topic in (
        "/iiwa/state/CartesianPose",
        "/iiwa/state/CartesianWrench",
        "/qbhand1/joint_states",
        "/mocap_node/glove/pose",
    ):
        assert topic in out
    assert "inside the workspace, palm up" in out
    assert "closure 1.00" in out
    assert "subscribed by /test_driver" in out
    assert "ready" in out


def test_doctor_says_plainly_what_is_missing(app, lab):
    lab.robot.glove_mode = "silent"
    lab.robot.hand_silent = True
    lab.server.drivers.pop(lab.hw["hand.command_topic"])  # the hand's controller is not running
    res = CliRunner().invoke(
        app, ["doctor", "--world", "ros", "--hardware", str(lab.path), "--seconds", "0.5"]
    )
    assert res.exit_code == 1
    assert "MISSING:" in res.output
    assert "glove pose: no messages on /mocap_node/glove/pose" in res.output
    assert "hand state: no messages on /qbhand1/joint_states" in res.output
    assert (
        "hand command: nobody subscribes /qbhand1/control/qbhand1_synergy_trajectory_controller/command"
        in res.output
    )


def test_doctor_without_a_bridge_says_so(app, tmp_path):
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # a port nobody listens on
    path = tmp_path / "nobody.toml"
    path.write_text(
        load_hardware("iiwa_stack")
        .with_values(
            {"bridge.host": "127.0.0.1", "bridge.port": port, "bridge.connect_timeout_s": 0.5}
        )
        .to_toml()
    )
    res = CliRunner().invoke(app, ["doctor", "--hardware", str(path), "--seconds", "0.2"])
    assert res.exit_code == 1
    assert "NOT reachable" in res.output and "rosbridge" in res.output


def test_doctor_rejects_a_bad_profile_in_one_line(app, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[bridge]\nport = -1\n')
    res = CliRunner().invoke(app, ["doctor", "--hardware", str(bad)])
    assert res.exit_code == 2
    assert "bridge.port = -1 is out of range" in res.output


def test_calibrate_records_the_workspace_box_and_the_palm_axis(app, lab, monkeypatch):
    """A scripted experimenter: sweeps the glove through a box, then palm up, then palm down.
    The profile's own comments survive (issue 16, finding 10: calibrate rewrote them)."""
    lab.path.write_text(
        "# our laboratory: table 2, glove B\n"
        + lab.path.read_text().replace("[bridge]", "[bridge]\n# the ROS PC under the bench")
    )
    robot = lab.robot
    robot.set_glove_base((0.4, -0.2, 0.6), palm_up=True, jump=True)
    corners = [
        (0.4, -0.2, 0.6),
        (0.8, 0.3, 1.0),
        (0.4, 0.3, 0.6),
        (0.8, -0.2, 1.0),
        (0.6, 0.0, 0.8),
    ]
    stop = threading.Event()

    def experimenter() -> None:
        # the sweep, while the CLI records for 1.5 s (the prompts are answered by CliRunner's input)
        for c in corners:
            robot.set_glove_base(c, palm_up=True, wait=False)
            robot.wait_glove()
            if stop.is_set():
                return

    t = threading.Thread(target=experimenter, daemon=True)
    t.start()
    out = lab.path.parent / "calibrated.toml"
    # the hand turns palm up, then palm down, as the two palm steps begin to record
    from colearn_cli.worlds import calibration

    original = calibration.GloveFeed.record
    calls = {"n": 0}

    def record(self, seconds):
        calls["n"] += 1
        if calls["n"] == 1:  # the sweep
            return original(self, seconds)
        t.join(5)
        robot.set_glove_base((0.6, 0.0, 0.8), palm_up=calls["n"] == 2)
        return original(self, seconds)

    monkeypatch.setattr(calibration.GloveFeed, "record", record)
    try:
        res = CliRunner().invoke(
            app,
            [
                "calibrate",
                "--hardware",
                str(lab.path),
                "--out",
                str(out),
                "--sweep-seconds",
                "1.5",
                "--hold-seconds",
                "0.2",
            ],
            input="\n\n\n",
        )
    finally:
        stop.set()
    assert res.exit_code == 0, res.output
    cal = load_hardware(out)
    lo, hi = np.array(cal["calibration.workspace_lo"]), np.array(cal["calibration.workspace_hi"])
    assert np.all(lo >= np.array([0.39, -0.21, 0.59])) and np.all(
        hi <= np.array([0.81, 0.31, 1.01])
    )
    assert np.all(hi - lo > np.array([0.3, 0.4, 0.3]))  # the sweep covered most of the box
    # the palm axis maps palm-up orientations to +z in the base frame
    assert "palm down reads" in res.output
    text = out.read_text()
    assert text.startswith("# our laboratory: table 2, glove B\n")
    assert "[bridge]\n# the ROS PC under the bench\n" in text
    assert np.allclose(cal["calibration.palm_axis"], lab.hw["calibration.palm_axis"], atol=0.05)


def test_calibrate_refuses_to_overwrite_a_shipped_profile(app):
    res = CliRunner().invoke(app, ["calibrate", "--hardware", "iiwa_stack"])
    assert res.exit_code == 2
    assert "give --out PATH" in res.output


def test_the_transform_fit_recovers_a_known_rotation():
    from colearn_cli.worlds.calibration import fit_transform

    rng = np.random.default_rng(3)
    angle = 0.7
    r = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    t = np.array([0.3, -0.1, 0.05])
    tracker = rng.uniform(-1, 1, (6, 3))
    base = tracker @ r.T + t
    r_fit, t_fit, rms = fit_transform(tracker, base)
    assert np.allclose(r_fit, r, atol=1e-9) and np.allclose(t_fit, t, atol=1e-9) and rms < 1e-9


def test_calibrate_fits_the_tracker_transform_from_glove_on_tool_points(app, tmp_path, monkeypatch):
    """The tracker's frame is turned 90 degrees about z and shifted; three touches recover it."""
    import math

    angle = math.pi / 2
    r_true = [
        [math.cos(angle), -math.sin(angle), 0.0],
        [math.sin(angle), math.cos(angle), 0.0],
        [0.0, 0.0, 1.0],
    ]
    lab = Lab(
        world=False,
        updates={"calibration.rotation": r_true, "calibration.translation_m": [0.1, -0.2, 0.05]},
    )
    try:
        start = lab.hw.with_values(
            {
                "calibration.rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                "calibration.translation_m": [0.0, 0.0, 0.0],
            }
        )
        path = tmp_path / "lab.toml"
        path.write_text(start.to_toml())
        touches = iter([(0.5, 0.0, 0.8), (0.6, 0.2, 0.9), (0.45, -0.2, 1.0)])
        sweep = [(0.4, -0.2, 0.6), (0.8, 0.3, 1.0)]
        from colearn_cli.worlds import calibration

        original = calibration.GloveFeed.record
        calls = {"n": 0}

        def record(self, seconds):
            calls["n"] += 1
            n = calls["n"]
            if n <= 3:  # the experimenter has jogged the arm and touches its tool with the glove
                p = next(touches)
                lab.robot.ee = np.array(p)
                lab.robot.set_glove_base(p, palm_up=True, jump=True)
            elif n == 4:  # the sweep: two far corners
                for c in sweep:
                    lab.robot.set_glove_base(c, palm_up=True)
                self.start_recording()
                for c in sweep:
                    lab.robot.set_glove_base(c, palm_up=True)
                return self.stop_recording()
            else:
                lab.robot.set_glove_base((0.6, 0.0, 0.8), palm_up=n == 5)
            time.sleep(0.1)
            return original(self, seconds)

        monkeypatch.setattr(calibration.GloveFeed, "record", record)
        res = CliRunner().invoke(
            app,
            [
                "calibrate",
                "--hardware",
                str(path),
                "--points",
                "3",
                "--sweep-seconds",
                "0.1",
                "--hold-seconds",
                "0.2",
            ],
            input="\n\n\n\n\n\n",
        )
        assert res.exit_code == 0, res.output
        assert "transform fitted: RMS error" in res.output
        cal = load_hardware(path)  # written back into the profile it started from
        assert np.allclose(cal["calibration.rotation"], r_true, atol=1e-3)
        assert np.allclose(cal["calibration.translation_m"], [0.1, -0.2, 0.05], atol=1e-3)
        assert np.allclose(cal["calibration.workspace_lo"], [0.4, -0.2, 0.6], atol=0.01)
    finally:
        lab.close()


def test_doctor_reads_the_glove_from_natnet(app, tmp_path):
    import socket

    from tests.worlds.test_ros_natnet import build_frame

    lab = Lab(world=False)
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # a free port for the doctor's receiver
    hw = lab.hw.with_values(
        {
            "glove.source": "natnet",
            "glove.natnet_multicast": "",
            "glove.natnet_local": "127.0.0.1",
            "glove.natnet_data_port": port,
            "glove.natnet_server": "127.0.0.1",
            "glove.natnet_command_port": 9,
            "glove.rigid_body_id": 7,
        }
    )
    path = tmp_path / "natnet.toml"
    path.write_text(hw.to_toml())
    stop = threading.Event()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def stream() -> None:
        frame = 0
        while not stop.is_set():
            frame += 1
            sender.sendto(
                build_frame(frame, [(7, (0.6, 0.0, 0.8), (1.0, 0.0, 0.0, 0.0), True)]),
                ("127.0.0.1", port),
            )
            time.sleep(0.01)

    threading.Thread(target=stream, daemon=True).start()
    try:
        res = CliRunner().invoke(app, ["doctor", "--hardware", str(path), "--seconds", "0.5"])
    finally:
        stop.set()
        lab.close()
        sender.close()
    assert "glove (NatNet)" in res.output
    assert "inside the workspace, palm up" in res.output
    assert res.exit_code == 0, res.output


def test_doctor_with_rosapi_down_is_not_ready(app, lab):
    """Issue 16, finding 7: without rosapi neither the types nor the subscribers can be checked."""
    lab.server.services.pop("/rosapi/topics")
    lab.server.services.pop("/rosapi/subscribers")
    res = CliRunner().invoke(
        app, ["doctor", "--world", "ros", "--hardware", str(lab.path), "--seconds", "0.5"]
    )
    assert res.exit_code == 1, res.output
    assert "rosapi: /rosapi/topics did not answer" in res.output
    assert "ready" not in res.output


def test_doctor_fails_on_a_topic_type_that_ros_has_otherwise(app, tmp_path):
    """Issue 16, finding 5: the 2018 profile against a current iiwa_stack driver."""
    lab = Lab(profile=load_hardware("iiwa_stack"), world=False)
    try:
        old = load_hardware("iiwa_stack_2018").with_values(
            {"bridge.host": "127.0.0.1", "bridge.port": lab.server.port}
        )
        path = tmp_path / "old.toml"
        path.write_text(old.to_toml())
        while lab.hw["arm.state_topic"] not in lab.server.established:
            time.sleep(0.01)
        res = CliRunner().invoke(
            app, ["doctor", "--world", "ros", "--hardware", str(path), "--seconds", "0.5"]
        )
        assert res.exit_code == 1, res.output
        assert (
            "arm state: ROS has /iiwa/state/CartesianPose as iiwa_msgs/CartesianPose but the "
            "profile says geometry_msgs/PoseStamped" in res.output
        )
        assert (
            "arm wrench: ROS has /iiwa/state/CartesianWrench as iiwa_msgs/CartesianWrench"
            in res.output
        )
        # rosbridge refused the subscription in its own log only (it sends no status message):
        # the two lines above, from rosapi's types, are what the experimenter reads
        assert "rosbridge refused" not in res.output
    finally:
        lab.close()
