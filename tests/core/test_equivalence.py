"""The fast paths give the numbers of the plain ones, bit for bit.

The learner updates only the entries whose trace is live and reads single Q-values as Python
floats; the episode works out each Signals object's detection once; detect() and the
observations hand out shared instances. Each is checked here against the plain formulation
(docs/method.md section 5 over whole numpy vectors; a world that never hands out the same Signals
object twice), with exact equality, not a tolerance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from colearn_cli.core.agent import FlatQLearner, Hyper, PhaseQLearner, QLearner
from colearn_cli.core.episode import run_episode
from colearn_cli.core.humans import PROFILES, make_profile_human
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import Detection, DetectRules, Signals, TaskStatus, detect
from colearn_cli.core.spaces import Observation, observation
from colearn_cli.core.stepper import _Watch
from colearn_cli.core.world import Until, WorldWrapper
from colearn_cli.worlds.events import EventWorld

P = load_protocol("thesis")
RULES = DetectRules.from_protocol(P)


class WholeVectorLearner:
    """docs/method.md section 5 as written: every update over the whole Q and E vectors (numpy),
    greedy values as numpy scalars; the same random draws as QLearner."""

    def __init__(self, agent: QLearner, rng: np.random.Generator) -> None:
        self.a = agent  # for its layout only
        self.rng = rng
        self.q = np.full(len(agent.entries), agent.hyper.q_init)
        self.e = np.zeros(len(agent.entries))

    def choose(self, phase: str, state: str, eps: float) -> tuple[str, bool]:
        actions = self.a.shape.actions[phase]
        if self.rng.random() < eps:
            return actions[int(self.rng.integers(len(actions)))], True
        idx = self.a.row[(phase, state)]
        best = max(self.q[i] for i in idx)
        ties = [k for k, i in enumerate(idx) if self.q[i] == best]
        k = ties[0] if len(ties) == 1 else ties[int(self.rng.integers(len(ties)))]
        return actions[k], False

    def update(self, phase, state, action, reward, next_phase, next_state, done) -> float:
        h = self.a.hyper
        i = self.a.index[(phase, state, action)]
        target = reward
        if not done:
            target += h.gamma * max(self.q[j] for j in self.a.row[(next_phase, next_state)])
        delta = target - self.q[i]  # (4a, 4b)
        self.e[i] = 1.0  # replacing trace
        self.q += (h.alpha * delta) * self.e  # (5)
        self.e *= h.gamma * h.lam  # (3)
        return float(delta)


def random_episodes(agent: QLearner, episodes: int, seed: int) -> list[tuple]:
    """Drive `agent` and the whole-vector reference side by side through random transitions;
    returns every (choice, delta) pair of the agent and asserts the reference's are equal."""
    ref = WholeVectorLearner(agent, np.random.default_rng(seed))
    env = np.random.default_rng(seed + 1000)
    shape = agent.shape
    out = []
    for _ in range(episodes):
        agent.begin_episode()
        ref.e[:] = 0.0
        phase = agent.first_phase()
        state = shape.states[phase][int(env.integers(len(shape.states[phase])))]
        for k in range(8):
            eps = agent.epsilon
            choice = agent.choose(phase, state)
            assert (choice.action, choice.explored) == ref.choose(phase, state, eps)
            nxt = agent.next_phase(phase, choice.action)
            done = nxt is None or k == 7
            reward = float(env.normal(-1.0, 6.0)) if done else -1.0
            ns = None if done else shape.states[nxt][int(env.integers(len(shape.states[nxt])))]
            args = (phase, state, choice.action, reward, None if done else nxt, ns, done)
            delta = agent.update(*args)
            assert delta == ref.update(*args)
            assert np.array_equal(agent.q, ref.q) and np.array_equal(agent.e, ref.e)
            out.append((choice, delta))
            if done:
                break
            phase, state = nxt, ns
        agent.end_episode(bool(env.random() < 0.6))
    return out


@pytest.mark.parametrize("lam", [0.0, 0.8, 1.0])
def test_live_trace_updates_equal_the_whole_vector_update_of_method_md(lam):
    agent = PhaseQLearner(Hyper(lam=lam), np.random.default_rng(21))
    random_episodes(agent, 300, seed=21)


def test_the_flat_learner_s_112_entries_update_as_the_whole_vector_does():
    agent = FlatQLearner(Hyper(q_init=0.5), np.random.default_rng(4))
    random_episodes(agent, 200, seed=4)


def test_values_written_into_q_and_e_from_outside_are_what_the_learner_uses():
    agent = PhaseQLearner(Hyper(), np.random.default_rng(0))
    agent.epsilon = 0.0
    agent.q[agent.index[("start", "in_ws", "go_to_human")]] = 2.0
    assert agent.choose("start", "in_ws").action == "go_to_human"
    agent.q = np.arange(27, dtype=float)  # assignment writes into the learner's table
    assert agent.value("transfer", "initial", "open_full") == 14.0
    state = agent.state_dict()
    state["e"][3] = 0.5  # a checkpoint taken with a live trace
    b = PhaseQLearner(Hyper(), np.random.default_rng(0))
    b.load_state_dict(state)
    b.update("start", "in_ws", "wait", -1.0, "start", "in_ws", False)
    assert b.e[3] == 0.5 * 0.9 * 0.8  # the loaded trace decays with the others
    b.begin_episode()
    assert not b.e.any()


class FreshSignals(WorldWrapper):
    """The same world, but every look at it is a new (equal) Signals object."""

    def reset(self) -> Signals:
        return dataclasses.replace(self.inner.reset())

    def signals(self) -> Signals:
        return dataclasses.replace(self.inner.signals())

    def advance(self, until: Until, timeout: float) -> Signals:
        return dataclasses.replace(
            self.inner.advance(lambda s: until(dataclasses.replace(s)), timeout)
        )


@pytest.mark.parametrize("profile", ["taker", "overloaded", "switcher"])
def test_an_episode_judges_equal_signals_alike_whether_or_not_they_are_one_object(profile):
    def study(fresh: bool):
        world = EventWorld(
            P, make_profile_human(profile), np.random.default_rng(3), np.random.default_rng(4)
        )
        w = FreshSignals(world) if fresh else world
        agent = PhaseQLearner(Hyper(), np.random.default_rng(5))
        results = [run_episode(w, agent, P, RULES) for _ in range(40)]
        return [dataclasses.replace(r, steps=tuple(r.steps)) for r in results], agent.q.copy()

    (plain, q_plain), (fresh, q_fresh) = study(False), study(True)
    assert plain == fresh and np.array_equal(q_plain, q_fresh)
    assert {r.outcome for r in plain} >= {"success", "failure"}


def test_shared_detections_and_observations_equal_fresh_ones():
    sig = Signals(
        t=1.0,
        hand_position=tuple(np.mean([P.workspace_lo, P.workspace_hi], axis=0)),
        palm_normal=(0.0, 0.0, 1.0),
        ee_displacement_m=np.float64(0.05),  # numpy values, as a physics world reports them
        closure=np.float64(0.5),
        object_contacts=frozenset({"robot_hand", "human_hand"}),
        human_grasping=True,
        motion_done=True,
        task=TaskStatus("running"),
    )
    det = detect(sig, RULES)
    assert det == Detection(True, True, True, True, "held_by_both")
    assert all(type(v) is bool for v in det.bits())
    assert detect(dataclasses.replace(sig), RULES) is det
    assert det.observation(False) == Observation(True, True, True, True, False)
    assert observation(np.True_, False, False, False, True) == Observation(
        True, False, False, False, True
    )
    assert set(PROFILES)  # the profiles the episode test above draws on exist


def test_detect_remembers_only_what_cannot_change_under_it():
    inside = list(np.mean([P.workspace_lo, P.workspace_hi], axis=0))
    sig = Signals(1.0, inside, (0.0, 0.0, 1.0), 0.0, 1.0, frozenset({"robot_hand"}), False, True)
    assert detect(sig, RULES).hand_in_ws
    inside[0] += 5.0  # a world that moves its list in place: the next look must see it
    assert not detect(dataclasses.replace(sig, t=2.0), RULES).hand_in_ws
    hand = tuple(np.mean([P.workspace_lo, P.workspace_hi], axis=0).tolist())
    still = Signals(3.0, hand, (0.0, 0.0, 1.0), 0.0, 1.0, frozenset({"robot_hand"}), False, True)
    assert detect(still, RULES).hand_in_ws
    assert detect(dataclasses.replace(still, t=4.0), RULES).hand_in_ws  # the same objects
    tight = dataclasses.replace(RULES, closed_above=1.5)  # other rules, other answer
    assert detect(dataclasses.replace(still, t=5.0), tight).partly_open
    assert not detect(dataclasses.replace(still, t=6.0), RULES).partly_open


class EveryInstant(WorldWrapper):
    """The same world, judged on whole signals at every instant: its `until` has no quiet()."""

    def advance(self, until: Until, timeout: float) -> Signals:
        return self.inner.advance(lambda s: until(s), timeout)


@pytest.mark.parametrize("profile", list(PROFILES))
def test_instants_judged_by_their_time_alone_end_each_advance_where_whole_signals_would(
    profile, monkeypatch
):
    # the event world asks the episode's watch about an instant at which only the time moved
    # (a consultation that changed nothing) by its time alone; the abort is polled as often
    quiet_calls = []
    judge = _Watch.quiet
    monkeypatch.setattr(_Watch, "quiet", lambda self, t: quiet_calls.append(t) or judge(self, t))

    def study(every_instant: bool):
        world = EventWorld(
            P, make_profile_human(profile), np.random.default_rng(8), np.random.default_rng(9)
        )
        w = EveryInstant(world) if every_instant else world
        agent = PhaseQLearner(Hyper(), np.random.default_rng(10))
        polls = 0

        def abort() -> str | None:
            nonlocal polls
            polls += 1
            return "operator" if polls in (150, 151, 600) else None

        results = [run_episode(w, agent, P, RULES, abort=abort) for _ in range(30)]
        return [dataclasses.replace(r, steps=tuple(r.steps)) for r in results], agent.q, polls

    plain, q_plain, polls_plain = study(False)
    assert quiet_calls  # the shortcut was taken
    every, q_every, polls_every = study(True)
    assert plain == every and np.array_equal(q_plain, q_every) and polls_plain == polls_every
    assert [r.outcome for r in plain].count("aborted") >= 2
