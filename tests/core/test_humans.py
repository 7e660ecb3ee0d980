"""Simulated participants: the six profiles learn from the shared score; user models load by name."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest

from colearn_cli.core.humans import (
    LATE_SET3,
    PROFILES,
    PULL,
    SET4,
    TAKE,
    HumanModel,
    Intent,
    Perception,
    make_profile_human,
)
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.wiring import WiringError, load_human, simulated_participant


class ToyHuman(HumanModel):
    """A user's own model, loaded as module:Class."""

    name = "toy"

    def begin_episode(self, rng):
        self.rng = rng

    def act(self, perception, t):
        return Intent(
            hand_in_ws=perception.task_stage == "running",
            palm_up=True,
            hold_button=perception.task_stage != "running",
        )

    def end_episode(self, score):
        pass


def test_six_named_profiles_each_described_in_a_line():
    assert list(PROFILES) == ["trainer", "puller", "taker", "overloaded", "switcher", "explorer"]
    assert all(p.description and "\n" not in p.description for p in PROFILES.values())


def test_a_user_model_loads_from_module_and_class(tmp_path):
    human = load_human("tests.core.test_humans:ToyHuman")
    assert isinstance(human, ToyHuman)
    with Store(tmp_path / "u.db") as store:
        simulated_participant(
            store,
            load_protocol("quick"),
            "sim-toy",
            "tests.core.test_humans:ToyHuman",
            seed=1,
            index=0,
        ).run()
        assert store.last_episode("sim-toy") > 0


@pytest.mark.parametrize(
    "spec, needle",
    [
        ("tests.core.test_humans:Nope", "has no 'Nope'"),
        ("no_such_module:X", "cannot import module"),
        ("tests.core.test_humans:pytest", "not a colearn HumanModel"),
        ("robot", "unknown human 'robot'"),
    ],
)
def test_bad_human_specs_are_one_clear_line(spec, needle):
    with pytest.raises(WiringError, match=needle):
        load_human(spec)


def test_the_value_of_the_tried_strategy_moves_towards_the_score():
    h = make_profile_human("puller")
    h.begin_episode(np.random.default_rng(0))
    arm = h._arm
    before = h.values[arm]
    h.end_episode(25.0)
    assert h.profile.learning_rate == 0.1  # the puller's, bench/calibrate_profiles.py
    assert h.values[arm] == pytest.approx(before + 0.1 * (25.0 - before))
    others = np.delete(h.values, arm)
    assert np.array_equal(others, np.delete(make_profile_human("puller").values, arm))


def test_a_human_who_always_fails_with_a_strategy_stops_choosing_it():
    h = make_profile_human("taker")
    rng = np.random.default_rng(3)
    counts = Counter()
    for i in range(300):
        h.begin_episode(rng)
        s = h.arms[h._arm][0]
        if i >= 200:
            counts[s] += 1
        h.end_episode(-10.0 if s == "take" else 20.0)
    assert counts["take"] < 10


def test_the_explorer_never_settles_and_the_trainer_does():
    # in sets 1-2 (48 episodes): from set 3 on the trainer holds the palm down to teach the
    # robot, whatever it learned (test_the_trainer_teaches_the_robot_to_drop_then_to_serve...)
    from colearn_cli.core.humans import SET3

    def shares(name):
        h, rng, c = make_profile_human(name), np.random.default_rng(1), Counter()
        for _ in range(SET3):
            h.begin_episode(rng)
            c[h.arms[h._arm]] += 1
            h.end_episode(20.0 if h.arms[h._arm] == h.arms[0] else 12.0)
        return max(c.values()) / SET3

    assert shares("trainer") > 0.8
    assert shares("explorer") < 0.5


def test_the_switcher_turns_to_training_the_robot_at_the_start_of_set_four():
    # thesis V-C: team D changed its objective between the third and the fourth session
    h = make_profile_human("switcher")
    rng = np.random.default_rng(0)
    for _ in range(SET4 - 1):
        h.begin_episode(rng)
        h.end_episode(20.0)
    h.begin_episode(rng)
    assert not h.switching
    h.end_episode(20.0)
    h.begin_episode(rng)
    assert h.switching and h.strategy == "pull (training)"
    # training: only a release on a pull is accepted, anything else is let fall
    assert h.holds_on(rng, released=True, pulling=True)
    assert not h.holds_on(rng, released=False, pulling=True)


def test_an_episode_count_set_from_outside_takes_effect_at_once():
    # the switch and practice are worked out when the count changes (not at every
    # consultation): a count given from outside (a resume, a test) changes them too
    h = make_profile_human("switcher")
    rng = np.random.default_rng(3)
    h.episodes = SET4
    assert not h.holds_on(rng, released=False, pulling=True)  # training: a pull-out falls
    assert h.chance(0.5) == 0.5 * h.profile.practice**SET4
    h.load_state_dict({**h.state_dict(), "episodes": 0})
    assert not h.switching and h.chance(0.5) == 0.5


def test_every_mistake_falls_with_practice_except_in_the_teams_that_did_not_improve():
    # thesis V-B: team C's human 'did not improve its policy at all'; VI-A: team E showed no
    # increase in performance
    for name, p in PROFILES.items():
        h = make_profile_human(name)
        first = [h.chance(x) for x in (p.absent, p.late, p.early_release, p.fumble, p.yank)]
        h.episodes = 60
        later = [h.chance(x) for x in (p.absent, p.late, p.early_release, p.fumble, p.yank)]
        if name in ("overloaded", "explorer"):
            assert later == first
        else:
            assert all(b < a for a, b in zip(first, later) if a > 0), name


def test_a_fumble_happens_at_the_profiles_chance_and_a_pull_adds_the_yank():
    h = make_profile_human("overloaded")  # practice 1: the chances stay put
    rng = np.random.default_rng(4)
    n = 4000
    plain = sum(not h.holds_on(rng, released=True, pulling=False) for _ in range(n)) / n
    pulled = sum(not h.holds_on(rng, released=False, pulling=True) for _ in range(n)) / n
    p = h.profile
    assert plain == pytest.approx(p.fumble, abs=0.03)
    assert pulled == pytest.approx(p.fumble + p.yank, abs=0.03)


def test_a_button_released_too_soon_is_shorter_than_the_bar():
    h = make_profile_human("overloaded")
    rng = np.random.default_rng(5)
    holds = [h.hold_attempt(rng, 3.0) for _ in range(2000)]
    early = [x for x in holds if x < 3.0]
    assert len(early) / len(holds) == pytest.approx(h.profile.early_release, abs=0.03)
    assert all(0.2 * 3.0 <= x <= 0.8 * 3.0 for x in early)
    assert min(x for x in holds if x >= 3.0) >= 3.0 + 0.08  # the full hold, then a reaction


def test_the_contract_defaults_make_no_mistakes():
    h = ToyHuman()
    rng = np.random.default_rng(0)
    assert h.hold_attempt(rng, 3.0) == pytest.approx(3.0 + h.reaction_time(rng))
    assert h.holds_on(rng, released=True, pulling=True)


def test_a_trainer_lets_a_slipping_object_fall_and_catches_one_let_go():
    # thesis V-C: team A 'never let the task succeed if the robot did not let go'
    h = make_profile_human("trainer")
    rng = np.random.default_rng(1)
    assert not any(h.catches(rng, let_go=False) for _ in range(50))
    assert sum(h.catches(rng, let_go=True) for _ in range(1000)) > 800


def test_each_profile_stands_for_a_thesis_team():
    assert sorted(p.team for p in PROFILES.values()) == list("ABCDEF")
    assert all(p.description.startswith(f"team {p.team}:") for p in PROFILES.values())


def test_human_state_round_trips_for_resume():
    a = make_profile_human("overloaded")
    rng = np.random.default_rng(2)
    for _ in range(5):
        a.begin_episode(rng)
        a.end_episode(15.0)
    b = make_profile_human("overloaded")
    b.load_state_dict(a.state_dict())
    assert np.array_equal(a.values, b.values) and a.lapse_rate == b.lapse_rate


def test_a_change_of_mind_holds_through_the_failures_that_follow_it():
    # thesis V (R4): teams B and F changed their preferred strategy between the last two sets.
    # The taker comes to prefer pulling at LATE_SET3; before, one failed pull (-10) brought the
    # pull's value (best + 6) back below the take's and the person took again: in 20 simulated
    # takers 282 of set 4's episodes were takes and 168 pulls, and the late change was 0.3
    for name, prefer in (("taker", PULL), ("puller", TAKE)):
        h = make_profile_human(name)
        rng = np.random.default_rng(5)
        h.episodes = LATE_SET3
        chosen = []
        for _ in range(20):
            h.begin_episode(rng)
            chosen.append(h.strategy)
            h.end_episode(-10.0)  # every attempt fails
        assert chosen == [prefer] * 20, (name, Counter(chosen))


def _pulling(closure: float, moving: bool) -> Perception:
    return Perception(
        t=3.0,
        time_left=17.0,
        robot_location="at_human",
        robot_orientation="drop",
        closure=closure,
        object_state="held_by_both",
        object_falling=False,
        hand_in_ws=True,
        palm_up=False,
        grasping=True,
        pulling=True,
        task_stage="running",
        hand_moving=moving,
    )


def test_a_pull_under_way_goes_on_while_the_robot_hand_opens_under_it():
    # A person who pulls only a closed hand does not start a pull on a half-open one, but a
    # pull already under way goes on while the hand opens: the robot letting go is what the
    # pull asked for. Before, the person let go at the first look at a hand no longer closed
    # (closure <= 0.95), so with a hand that opens over 0.4 s (core/hand.py) the object the
    # robot released under the pull fell (S2 failed 27 times in 42 in set 4 of 20 takers)
    h = make_profile_human("puller")  # pulls_closed_only
    h.begin_episode(np.random.default_rng(1))
    h._arm = h.arms.index((PULL, False))
    for closure, moving in ((0.6, True), (0.5, False), (0.2, True)):
        intent = h.act(_pulling(closure, moving), 3.0)
        assert intent.grasp and intent.pull, (closure, moving)
    not_yet = dataclasses.replace(_pulling(0.5, False), grasping=False, pulling=False)
    assert not h.act(not_yet, 3.0).pull  # a half-open hand is not one waiting for the pull


def _served() -> Perception:
    """The robot served the object and let go of it: it lies on the robot's open palm."""
    return dataclasses.replace(
        _pulling(0.0, False),
        t=4.0,
        time_left=16.0,
        robot_orientation="serve",
        object_state="resting",
        grasping=False,
        pulling=False,
    )


def test_the_trainer_teaches_the_robot_to_drop_then_to_serve_a_palm_held_down():
    # thesis V-C and V-D (team A): the person's goal was to train the robot to their way; the
    # robot dropped whatever the palm in sets 1-2 and served the palm held down from just after
    # the start of set 3. So until set 3 the trainer leaves an object served on the robot's
    # open palm lying in leaves_served (0.5) of its episodes (of 2,000: 1,000, three standard
    # deviations 67); from set 3 it always takes it, and holds the palm down in keeps_palm_down
    # (0.7) of its episodes even when it has learned that a palm held up pays: with catch/up
    # worth 30 and catch/down 0 at temperature 2 the softmax alone gives the palm down with
    # chance e^-15 (none in 2,000), so the palm is down in 0.7 of them (1,400, 3 sd 61)
    from colearn_cli.core.humans import SET3

    h = make_profile_human("trainer")
    p = h.profile
    assert (p.leaves_served, p.keeps_palm_down, p.adapts_palm_until) == (0.5, 0.7, SET3)
    rng = np.random.default_rng(7)
    h.values[:] = [30.0 if up else 0.0 for _, up in h.arms]
    for done in (0, SET3 - 1, SET3, SET3 + 30):
        h.episodes = done
        takes = downs = 0
        for _ in range(2000):
            h.begin_episode(rng)
            takes += h.act(_served(), 4.0).grasp
            downs += not h._palm_up
        if done < SET3:
            assert abs(takes - 1000) <= 67 and downs == 0, (done, takes, downs)
        else:
            assert takes == 2000 and abs(downs - 1400) <= 61, (done, takes, downs)
