"""The secondary task's pure logic: the path, the tracking judge, the bar, the clock, the score."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colearn_cli.core.asteroid import (
    BUTTON_HELD,
    BUTTON_RELEASED,
    EDGE_MARGIN,
    TASK_FAILED,
    TIME_UP,
    TRACKING_LOST,
    TRACKING_REGAINED,
    AsteroidPath,
    LoadingBar,
    SecondaryTask,
    TaskSettings,
    TrackingJudge,
    episode_score,
)
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import BUTTON, DONE, RUNNING


def kinds(events):
    return [e.kind for e in events]


# -- the path -------------------------------------------------------------------------
def test_path_is_seeded():
    a, b = AsteroidPath(7, 0.12), AsteroidPath(7, 0.12)
    assert a.position(12.3) == b.position(12.3)
    assert AsteroidPath(8, 0.12).position(12.3) != a.position(12.3)


@pytest.mark.parametrize("seed", range(5))
def test_path_stays_inside_the_field(seed):
    pts = AsteroidPath(seed, 0.5).positions(np.arange(0, 2000, 0.1))
    assert pts.min() >= EDGE_MARGIN - 1e-9
    assert pts.max() <= 1 - EDGE_MARGIN + 1e-9


@pytest.mark.parametrize("speed", [0.05, 0.12, 0.4])
def test_path_rms_speed_is_the_protocol_speed(speed):
    path = AsteroidPath(3, speed)
    ts = np.arange(0, 3000, 0.02)
    v = np.array([path.velocity(t) for t in ts[::50]])
    rms = math.sqrt(float(np.mean(np.sum(v**2, axis=1))))
    assert rms == pytest.approx(speed, rel=0.1)


def test_path_is_smooth():
    path = AsteroidPath(1, 0.12)
    dt = 1e-3
    pts = path.positions(np.arange(0, 60, dt))
    steps = np.hypot(*np.diff(pts, axis=0).T)
    # no jumps: the largest step over a millisecond is bounded by a few times the speed
    assert steps.max() < 5 * 0.12 * dt
    # the analytic velocity agrees with the finite difference
    fd = (np.array(path.position(10 + dt)) - np.array(path.position(10 - dt))) / (2 * dt)
    assert np.allclose(fd, path.velocity(10), atol=1e-6)


def test_path_never_comes_back_to_its_start():
    # position and velocity together: a periodic path would return to both
    path = AsteroidPath(11, 0.12)
    ts = np.arange(5, 3600, 0.05)
    pos = path.positions(ts)
    p0 = np.array(path.position(0.0))
    v0 = np.array(path.velocity(0.0))
    near = np.hypot(*(pos - p0).T) < 2e-3
    for t in ts[near]:
        assert np.hypot(*(np.array(path.velocity(t)) - v0)) > 1e-3


def test_path_rejects_a_speed_that_is_not_positive():
    with pytest.raises(ValueError, match="speed"):
        AsteroidPath(1, 0.0)


# -- the tracking judge -----------------------------------------------------------------
def test_pointer_within_the_radius_tracks():
    judge = TrackingJudge(radius=0.1, grace_s=1.0)
    assert judge.judge(0.0, (0.55, 0.5), (0.5, 0.5)) == TRACKING_REGAINED
    assert judge.tracking and judge.lost_for(0.5) == 0.0


def test_unknown_pointer_does_not_track():
    judge = TrackingJudge(radius=0.1, grace_s=1.0)
    assert judge.judge(0.0, None, (0.5, 0.5)) is None
    assert not judge.tracking
    assert judge.lost_for(0.4) == pytest.approx(0.4)


def test_lost_for_longer_than_the_grace_fails_and_stays_failed():
    judge = TrackingJudge(radius=0.1, grace_s=1.0)
    judge.judge(0.0, (0.5, 0.5), (0.5, 0.5))
    assert judge.judge(2.0, (0.9, 0.9), (0.5, 0.5)) == TRACKING_LOST
    assert not judge.expired(3.0)  # exactly the grace: not longer
    assert judge.expired(3.01)
    judge.judge(3.5, (0.5, 0.5), (0.5, 0.5))
    assert judge.expired(4.0)


def test_aspect_scales_vertical_distance():
    judge = TrackingJudge(radius=0.1, grace_s=1.0, aspect=2.0)
    assert judge.judge(0, (0.5, 0.56), (0.5, 0.5)) is None  # 0.06 high = 0.12 widths


# -- the loading bar --------------------------------------------------------------------
def test_bar_fills_over_hold_seconds():
    bar = LoadingBar(3.0)
    bar.press(10.0)
    assert bar.fraction(11.5) == pytest.approx(0.5)
    assert bar.fraction(20.0) == 1.0


def test_early_release_empties_the_bar():
    bar = LoadingBar(3.0)
    bar.press(0.0)
    assert bar.release(2.0) == (False, 2.0)
    assert bar.fraction(2.5) == 0.0 and not bar.held


# -- the task's stages ------------------------------------------------------------------
SETTINGS = TaskSettings(
    hold_seconds=3.0,
    track_grace_seconds=1.0,
    asteroid_speed=0.12,
    track_radius=0.08,
    episode_seconds=20.0,
)


def on_target(task: SecondaryTask, t: float):
    return task.move(t, task.asteroid(t))


def started(t0: float = 0.0) -> SecondaryTask:
    task = SecondaryTask(SETTINGS, seed=5)
    task.begin(t0)
    on_target(task, t0)
    task.press(t0)
    on_target(task, t0 + 3.0)
    task.release(t0 + 3.0)
    return task


def test_full_hold_then_release_starts_the_episode_clock():
    task = SecondaryTask(SETTINGS, seed=5)
    task.begin(0.0)
    assert kinds(task.press(0.5)) == [BUTTON_HELD]
    assert task.stage == BUTTON and task.hold_fraction(2.0) == pytest.approx(0.5)
    events = task.release(3.6)
    assert kinds(events) == [BUTTON_RELEASED] and events[0].data["complete"] is True
    assert task.stage == RUNNING
    assert task.time_left(13.6) == pytest.approx(10.0)


def test_early_release_resets_and_keeps_the_button_stage():
    task = SecondaryTask(SETTINGS, seed=5)
    task.begin(0.0)
    task.press(0.0)
    events = task.release(2.9)
    assert events[0].data == {"complete": False, "held_s": 2.9}
    assert task.stage == BUTTON and task.hold_fraction(3.0) == 0.0
    assert task.time_left(10.0) == 20.0


def test_tracking_kept_through_the_episode_never_fails():
    task = started()
    events = []
    for t in np.arange(3.0, 23.1, 0.05):
        events += on_target(task, float(t))
    assert TASK_FAILED not in kinds(events)
    assert TIME_UP in kinds(events)
    assert task.status(22.9).tracking and not task.status(22.9).failed


def test_losing_the_asteroid_past_the_grace_fails_the_episode():
    task = started()
    assert kinds(task.move(5.0, (0.0, 0.0))) == [TRACKING_LOST]
    assert task.tick(5.9) == []
    status = task.status(5.9)
    assert not status.tracking and status.lost_for_s == pytest.approx(0.9)
    events = task.tick(6.05)
    assert kinds(events) == [TASK_FAILED]
    assert task.status(6.05).failed
    # the countdown stops at the failure
    assert task.time_left(10.0) == pytest.approx(20.0 - 3.05)


def test_lost_and_found_within_the_grace_does_not_fail():
    task = started()
    task.move(5.0, (0.0, 0.0))
    events = on_target(task, 5.8)
    assert kinds(events) == [TRACKING_REGAINED]
    assert events[0].data["lost_for_s"] == pytest.approx(0.8)
    assert on_target(task, 8.0) == [] and not task.status(8.0).failed


def test_grace_counts_from_the_clock_start_when_lost_in_the_button_stage():
    task = SecondaryTask(SETTINGS, seed=5)
    task.begin(0.0)
    task.move(0.0, (0.0, 0.0))  # never on target
    task.press(0.0)
    assert task.tick(2.0) == []  # the button stage cannot fail
    task.release(3.0)
    assert task.tick(3.9) == []
    assert kinds(task.tick(4.1)) == [TASK_FAILED]


def test_countdown_reaches_zero_after_episode_seconds():
    task = started()
    assert task.time_left(3.0) == 20.0
    assert task.time_left(13.0) == pytest.approx(10.0)
    assert task.time_left(30.0) == 0.0


def test_finish_shows_the_runners_score():
    task = started()
    task.finish("success", 22.0)
    assert task.stage == DONE and task.score == 22.0
    assert task.status(5.0).stage == DONE
    assert task.tick(6.0) == []


# -- the score --------------------------------------------------------------------------
def test_success_scores_ten_plus_seconds_left():
    assert episode_score(True, 12.0) == 22.0


def test_failure_scores_minus_ten():
    assert episode_score(False, 12.0) == -10.0


def test_score_agrees_with_the_episode_rewards():
    from colearn_cli.core.episode import Rewards

    for success, left in [(True, 12.0), (True, 0.0), (False, 7.5)]:
        assert episode_score(success, left) == Rewards().score(success, left)


def test_settings_come_from_the_protocol():
    settings = TaskSettings.from_mapping(load_protocol("thesis"))
    assert settings.hold_seconds == 3.0 and settings.track_grace_seconds == 1.0
    assert settings.episode_seconds == 20.0 and settings.hold_key == "space"


# -- a key held through auto-repeat --------------------------------------------------------
def test_auto_repeat_presses_count_as_held():
    from colearn_cli.core.asteroid import KeyRepeatHold

    key = KeyRepeatHold(gap_s=0.5, first_gap_s=0.8)
    assert key.press(0.0) is True
    assert key.released(0.7) is None  # within the keyboard's repeat delay
    for t in (0.6, 0.65, 0.7, 1.0, 1.4):
        assert key.press(t) is False
    assert key.released(1.8) is None and key.held
    assert key.released(1.95) == 1.4  # released at the last repeat seen
    assert not key.held


def test_a_single_tap_is_released_after_the_repeat_delay():
    from colearn_cli.core.asteroid import KeyRepeatHold

    key = KeyRepeatHold()
    key.press(2.0)
    assert key.released(2.5) is None
    assert key.released(2.85) == 2.0
