"""Simulated participants: the six profiles learn from the shared score; user models load by name."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from colearn_cli.core.humans import PROFILES, HumanModel, Intent, make_profile_human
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
    assert h.values[arm] == pytest.approx(before + 0.2 * (25.0 - before))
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
    def shares(name):
        h, rng, c = make_profile_human(name), np.random.default_rng(1), Counter()
        for _ in range(200):
            h.begin_episode(rng)
            c[h.arms[h._arm]] += 1
            h.end_episode(20.0 if h.arms[h._arm] == h.arms[0] else 12.0)
        return max(c.values()) / 200

    assert shares("trainer") > 0.8
    assert shares("explorer") < 0.5


def test_the_switcher_turns_to_pulling_after_thirty_episodes():
    h = make_profile_human("switcher")
    rng = np.random.default_rng(0)
    for _ in range(30):
        h.begin_episode(rng)
        h.end_episode(20.0)
    h.begin_episode(rng)
    assert h.switching and h.strategy == "pull (training)"


def test_human_state_round_trips_for_resume():
    a = make_profile_human("overloaded")
    rng = np.random.default_rng(2)
    for _ in range(5):
        a.begin_episode(rng)
        a.end_episode(15.0)
    b = make_profile_human("overloaded")
    b.load_state_dict(a.state_dict())
    assert np.array_equal(a.values, b.values) and a.lapse_rate == b.lapse_rate
