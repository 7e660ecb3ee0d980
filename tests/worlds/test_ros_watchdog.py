"""The watchdog: a quiet, stale, NaN or jumping stream, or a dropped bridge, stops the arm and aborts.

The 300 + 50 ms contract is checked on the monotonic timestamps the world itself records
(when the last trustworthy message came, when the stop went out), not on the test's clock.
A silent tracker and the arm state's loss during a motion are in test_ros_bridges.py (run
against a real rosbridge too), with the helpers below.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.watchdog import ROBOT, TRACKING, Watchdog
from tests.worlds.rosbridge_server import Lab

LIMIT = 0.3
STOP_WITHIN = 0.05


# ---------------------------------------------------------------- the bookkeeping alone
def test_a_stream_quiet_for_longer_than_the_limit_trips():
    wd = Watchdog(quiet_limit_s=LIMIT)
    wd.add(TRACKING)
    wd.arm(0.0)
    wd.feed(TRACKING, 0.1, (1.0,), stamp=1.0)
    assert wd.check(0.39) is None
    trip = wd.check(0.41)
    assert trip is not None and trip.stream == TRACKING and "quiet" in trip.cause
    assert trip.last_fresh_at == 0.1


def test_frames_that_repeat_an_old_stamp_do_not_keep_a_stream_alive():
    wd = Watchdog(quiet_limit_s=LIMIT)
    wd.add(TRACKING)
    wd.arm(0.0)
    wd.feed(TRACKING, 0.0, stamp=5.0)
    for i in range(1, 40):
        wd.feed(TRACKING, i * 0.01, stamp=5.0)
    trip = wd.check(0.40)
    assert trip is not None and "stale" in trip.cause


def test_nan_and_jumps_trip_at_once():
    wd = Watchdog(quiet_limit_s=LIMIT)
    wd.add(TRACKING, max_jump=0.25)
    wd.add(ROBOT)
    wd.arm(0.0)
    assert wd.feed(TRACKING, 0.01, position=(0.5, 0.0, 0.8), stamp=1) is None
    trip = wd.feed(TRACKING, 0.02, position=(1.5, 0.0, 0.8), stamp=2)
    assert trip is not None and "jumped" in trip.cause
    wd2 = Watchdog(quiet_limit_s=LIMIT)
    wd2.add(ROBOT)
    wd2.arm(0.0)
    trip = wd2.feed(ROBOT, 0.01, (math.nan,))
    assert trip is not None and "NaN" in trip.cause


def test_invalid_tracking_counts_as_quiet_unless_told_otherwise():
    wd = Watchdog(quiet_limit_s=LIMIT)
    wd.add(TRACKING)
    wd.arm(0.0)
    for i in range(40):
        wd.feed(TRACKING, i * 0.01, stamp=i, valid=False)
    assert "tracking invalid" in wd.check(0.40).cause
    lenient = Watchdog(quiet_limit_s=LIMIT, tracking_invalid_trips=False)
    lenient.add(TRACKING)
    lenient.arm(0.0)
    for i in range(40):
        lenient.feed(TRACKING, i * 0.01, stamp=i, valid=False)
    assert lenient.check(0.40) is None


def test_a_disarmed_watchdog_judges_nothing():
    wd = Watchdog(quiet_limit_s=LIMIT)
    wd.add(TRACKING)
    assert wd.feed(TRACKING, 0.0, (math.nan,)) is None
    assert wd.check(100.0) is None


# ---------------------------------------------------------------- the world through rosbridge
@pytest.fixture
def lab():
    lab = Lab(updates={"limits.max_speed_m_s": 0.1})  # a slow motion, so faults hit it under way
    lab.world.reset()
    yield lab
    lab.close()


def _moving(lab: Lab) -> None:
    """The arm is on its way to the human (slowly, so the fault hits a motion in progress)."""
    lab.world.start("go_to_human")
    lab.world.advance(lambda s: False, timeout=0.05)


def _expect_abort(lab: Lab, match: str) -> WorldError:
    with pytest.raises(WorldError, match=match) as info:
        lab.world.advance(lambda s: False, timeout=5.0)
    return info.value


def _assert_stopped_in_time(lab: Lab) -> None:
    trip = lab.world.stop_log[-1]
    assert trip.stop_commanded_at is not None
    if trip.last_fresh_at is not None and any(
        w in trip.cause for w in ("quiet", "stale", "invalid")
    ):
        assert trip.stop_commanded_at - trip.last_fresh_at <= LIMIT + STOP_WITHIN
    assert trip.stop_commanded_at - trip.detected_at <= STOP_WITHIN
    kinds = [kind for _, kind, _ in list(lab.world.commands)]
    assert "watchdog_stop" in kinds
    # after the stop no set-point of the old motion goes out: motion never restarts by itself
    stop_index = kinds.index("watchdog_stop")
    time.sleep(0.2)
    later = [kind for _, kind, _ in list(lab.world.commands)[stop_index:]]
    assert "setpoint" not in later


def test_a_tracker_that_hangs_and_recovers_stays_stopped(lab):
    _moving(lab)
    lab.robot.glove_mode = "silent"  # the tracker hangs ...
    _expect_abort(lab, "tracking: quiet")
    lab.robot.glove_mode = "ok"  # ... and comes back: nothing moves by itself
    before = len(lab.world.commands)
    time.sleep(0.3)
    with pytest.raises(WorldError, match="tracking: quiet"):
        lab.world.advance(lambda s: False, timeout=0.1)
    assert len(lab.world.commands) == before
    _assert_stopped_in_time(lab)


def test_the_tracker_sending_stale_frames_stops_the_arm(lab):
    _moving(lab)
    lab.robot.glove_mode = "frozen"
    _expect_abort(lab, "tracking: stale")
    _assert_stopped_in_time(lab)


def test_nan_from_the_tracker_stops_the_arm(lab):
    _moving(lab)
    lab.robot.glove_mode = "nan"
    _expect_abort(lab, "tracking: NaN")
    _assert_stopped_in_time(lab)


def test_a_tracker_jump_stops_the_arm(lab):
    _moving(lab)
    lab.robot.glove_mode = "jump"
    _expect_abort(lab, "tracking: jumped")
    _assert_stopped_in_time(lab)


def test_the_arm_state_going_quiet_stops_the_arm(lab):
    _moving(lab)
    lab.robot.arm_silent = True
    _expect_abort(lab, "robot state: quiet")
    _assert_stopped_in_time(lab)


def test_nan_in_the_arm_state_stops_the_arm(lab):
    _moving(lab)
    lab.robot.arm_nan = True
    _expect_abort(lab, "robot state: NaN")
    _assert_stopped_in_time(lab)


def test_the_hand_state_going_quiet_stops_the_arm(lab):
    _moving(lab)
    lab.robot.hand_silent = True
    _expect_abort(lab, "hand state: quiet")
    _assert_stopped_in_time(lab)


def test_the_bridge_dropping_aborts(lab):
    _moving(lab)
    lab.server.drop_clients(refuse=True)
    err = _expect_abort(lab, "bridge|quiet")
    assert err.cause.startswith("watchdog: ")
    trip = lab.world.stop_log[-1]
    assert trip.stop_commanded_at - trip.detected_at <= STOP_WITHIN


def _progress(lab: Lab, positions) -> list[float]:
    """How far along the way from home towards the hand-over point each position is, m."""
    home = np.array(lab.hw["poses.home_position"])
    way = np.array(lab.hw["poses.handover_position"]) - home
    way = way / np.linalg.norm(way)
    return [float((np.array(p) - home) @ way) for p in positions]


def _setpoints(lab: Lab, since: float = 0.0) -> list[tuple[float, str, dict]]:
    return [(t, k, m) for t, k, m in list(lab.world.commands) if t >= since]


def test_the_hold_is_the_last_commanded_set_point(lab):
    _moving(lab)
    lab.robot.glove_mode = "silent"
    _expect_abort(lab, "tracking")
    kinds = [(k, m) for _, k, m in lab.world.commands if k in ("setpoint", "watchdog_stop")]
    i = next(i for i, (k, _) in enumerate(kinds) if k == "watchdog_stop")
    hold, last = kinds[i][1], kinds[i - 1][1]
    assert hold["pose"] == last["pose"]
    assert not np.allclose(
        [hold["pose"]["position"][k] for k in "xyz"], lab.hw["poses.handover_position"], atol=1e-3
    )


def test_a_hung_bridge_replays_no_motion_after_the_stop(lab):
    """Issue 16, finding 3: rosbridge stops (SIGSTOP) with the socket open for 1 s during a
    motion. The watchdog stops on the quiet streams; what colearn wrote meanwhile is a few
    set-points at most (none once the streams are stale), and the driver-side TTL check drops
    every one that arrives late. On resume the arm advances by nothing and never goes back."""
    lab.robot.ttl_s = lab.hw["arm.setpoint_ttl_s"]
    _moving(lab)
    lab.world.advance(lambda s: False, timeout=0.2)
    where = lab.robot.actual_ee().copy()
    n_before = len(lab.robot.accepted)
    t_hang = lab.world.clock()
    lab.server.hang()
    _expect_abort(lab, "quiet")
    time.sleep(0.7)
    lab.server.resume()
    time.sleep(0.3)  # what sat in the socket is read now
    written = [k for _, k, _ in _setpoints(lab, since=t_hang)]
    pause, rate = lab.hw["watchdog.pause_after_s"], lab.hw["arm.command_rate_hz"]
    assert written.count("setpoint") <= pause * rate + 2
    late = lab.robot.accepted[n_before:]
    assert late == []  # every late one expired at the driver
    assert lab.robot.expired >= 1
    assert np.allclose(lab.robot.actual_ee(), where, atol=0.1 / rate + 1e-6)
    # and what was written never points backwards (without the driver check it would be applied)
    cmds = [m for t, k, m in _setpoints(lab, since=t_hang) if k in ("setpoint", "watchdog_stop")]
    progress = _progress(lab, [[m["pose"]["position"][k] for k in "xyz"] for m in cmds])
    assert all(b >= a - 1e-9 for a, b in zip(progress, progress[1:])), progress


def test_after_a_trip_nothing_moves_until_the_experimenter_resets(lab):
    _moving(lab)
    lab.robot.glove_mode = "silent"
    _expect_abort(lab, "tracking")
    with pytest.raises(WorldError):
        lab.world.start("go_to_human")
    lab.robot.glove_mode = "ok"
    assert "tracking" in lab.world.awaiting_experimenter
    # a study loop that goes straight on to the next episode waits in reset, the arm still
    import threading

    before = len(lab.world.commands)
    resetting = threading.Thread(target=lab.world.reset, daemon=True)
    resetting.start()
    resetting.join(0.5)
    assert resetting.is_alive()
    assert len(lab.world.commands) == before  # not a single command while it waits
    lab.world.acknowledge()  # the experimenter's decision, after the cause is fixed
    resetting.join(10)
    assert not resetting.is_alive() and lab.world.awaiting_experimenter is None
    assert np.allclose(lab.robot.actual_ee(), lab.hw["poses.home_position"], atol=0.01)


def test_reset_says_which_stream_never_spoke():
    lab = Lab(world=False)
    try:
        lab.robot.glove_mode = "silent"
        from colearn_cli.worlds.ros import RosWorld

        lab.world = RosWorld(lab.protocol, lab.hw, wait_first_s=0.3)
        with pytest.raises(
            WorldError, match=r"no valid messages .* tracking \(/mocap_node/glove/pose\)"
        ):
            lab.world.reset()
    finally:
        lab.close()


def test_a_watchdog_stop_aborts_the_episode_with_its_cause(lab):
    import threading

    from colearn_cli.core.episode import ABORTED, run_episode
    from tests.worlds.scripted import ScriptedRobot, policy

    agent = ScriptedRobot(policy(start="go_to_human", approach="serve", transfer="open_full"))
    q_before = agent.q.copy()
    lab.robot.set_glove_base((0.62, 0.0, 0.95), palm_up=True)
    # the tracker dies while the arm goes to the human
    threading.Timer(0.5, lambda: setattr(lab.robot, "glove_mode", "silent")).start()
    result = run_episode(lab.world, agent, lab.protocol, lab.world.rules)
    assert result.outcome == ABORTED
    assert "tracking" in result.end_cause
    assert np.array_equal(agent.q, q_before)  # nothing learned from an aborted episode
    assert lab.world.stop_log


def test_after_the_bridge_comes_back_the_experimenter_can_go_on(lab):
    _moving(lab)
    lab.server.drop_clients(refuse=False)  # the bridge restarts at once; roslibpy reconnects
    _expect_abort(lab, "bridge|quiet")
    lab.world.acknowledge()
    sig = lab.world.reset()  # waits for fresh messages over the new connection
    assert sig.motion_done
    assert np.allclose(lab.robot.actual_ee(), lab.hw["poses.home_position"], atol=0.01)
