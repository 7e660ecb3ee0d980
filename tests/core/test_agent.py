"""The learner of docs/method.md section 5: hand-worked updates, table sizes, epsilon sequences."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.agent import FlatQLearner, Hyper, PhaseQLearner, next_epsilon
from colearn_cli.core.spaces import decomposed_shape, flat_shape, merged_first_two_phases_sizes


def learner(
    alpha: float = 0.5, gamma: float = 0.9, lam: float = 0.8, seed: int = 0
) -> PhaseQLearner:
    return PhaseQLearner(Hyper(alpha=alpha, gamma=gamma, lam=lam), np.random.default_rng(seed))


def test_table_sizes_match_the_thesis():
    assert decomposed_shape(initial_rows=True).size == 27
    assert decomposed_shape(initial_rows=False).size == 20
    assert flat_shape().size == 112
    assert merged_first_two_phases_sizes() == (12, 8)
    assert learner().q.shape == (27,)
    assert FlatQLearner(Hyper(), np.random.default_rng(0)).q.shape == (112,)


def test_worked_example_of_method_md_three_steps_success_with_12_seconds_left():
    a = learner()
    a.begin_episode()
    # step 1: (start, in_ws, go_to_human), r = -1, next (approach, palm_up): target -1, delta -1
    d1 = a.update("start", "in_ws", "go_to_human", -1.0, "approach", "palm_up", False)
    assert d1 == pytest.approx(-1.0)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(-0.5)
    # step 2: E(go) = 0.72 after step 1; Q(go) += 0.5 * -1 * 0.72 -> -0.86; drop -0.5
    a.update("approach", "palm_up", "drop", -1.0, "transfer", "closed", False)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(-0.86)
    assert a.value("approach", "palm_up", "drop") == pytest.approx(-0.5)
    # step 3, terminal: r = -1 + 10 + 12 = 21, delta 21; E(go) = 0.5184, E(drop) = 0.72
    d3 = a.update("transfer", "closed", "open_full", 21.0, None, None, True)
    assert d3 == pytest.approx(21.0)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(
        -0.86 + 0.5 * 21 * 0.5184
    )  # 4.5832
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(4.5832)
    assert a.value("approach", "palm_up", "drop") == pytest.approx(7.06)
    assert a.value("transfer", "closed", "open_full") == pytest.approx(10.5)
    # every other entry is untouched
    touched = {
        ("start", "in_ws", "go_to_human"),
        ("approach", "palm_up", "drop"),
        ("transfer", "closed", "open_full"),
    }
    for entry, q in zip(a.entries, a.q):
        if entry not in touched:
            assert q == 0.0


def test_two_step_episode_bootstraps_from_the_phase_reached():
    """alpha 0.5, gamma 0.9, lambda 0.8, Q(approach, palm_up, serve) = 4 beforehand.

    step 1 (start, in_ws, go_to_human), r -1: target = -1 + 0.9 * max(0, 4) = 2.6, delta 2.6,
    Q(go) = 1.3. step 2 (approach, palm_up, serve), terminal r = -10: delta = -10 - 4 = -14,
    Q(serve) = 4 - 7 = -3, Q(go) = 1.3 + 0.5 * -14 * 0.72 = -3.74.
    """
    a = learner()
    a.q[a.index[("approach", "palm_up", "serve")]] = 4.0
    a.begin_episode()
    assert a.update(
        "start", "in_ws", "go_to_human", -1.0, "approach", "palm_up", False
    ) == pytest.approx(2.6)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(1.3)
    assert a.update("approach", "palm_up", "serve", -10.0, None, None, True) == pytest.approx(-14.0)
    assert a.value("approach", "palm_up", "serve") == pytest.approx(-3.0)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(-3.74)


def test_traces_reset_at_every_episode():
    a = learner()
    a.begin_episode()
    a.update("start", "in_ws", "go_to_human", -1.0, "approach", "palm_up", False)
    assert a.e.max() > 0
    a.begin_episode()
    assert not a.e.any()


def one_step_q(q: dict, transitions, alpha: float, gamma: float, actions) -> dict:
    """Plain one-step Q-learning written independently of the agent."""
    for phase, s, a, r, np_, ns, done in transitions:
        target = r if done else r + gamma * max(q[(np_, ns, b)] for b in actions[np_])
        q[(phase, s, a)] += alpha * (target - q[(phase, s, a)])
    return q


def test_lambda_zero_is_one_step_q_learning():
    rng = np.random.default_rng(5)
    a = learner(alpha=0.3, gamma=0.9, lam=0.0)
    shape = a.shape
    ref = {e: 0.0 for e in a.entries}
    for _ in range(200):  # random episodes through the phases
        a.begin_episode()
        episode = []
        phase = "start"
        for k in range(6):
            s = shape.states[phase][rng.integers(len(shape.states[phase]))]
            act = shape.actions[phase][rng.integers(len(shape.actions[phase]))]
            nxt = {"go_to_human": "approach", "drop": "transfer", "serve": "transfer"}.get(
                act, phase
            )
            done = act == "open_full" or k == 5
            ns = None if done else shape.states[nxt][rng.integers(len(shape.states[nxt]))]
            r = float(rng.normal(0, 5))
            episode.append((phase, s, act, r, None if done else nxt, ns, done))
            a.update(phase, s, act, r, None if done else nxt, ns, done)
            if done:
                break
            phase = nxt
        one_step_q(ref, episode, 0.3, 0.9, shape.actions)
    np.testing.assert_allclose(a.q, [ref[e] for e in a.entries], rtol=0, atol=1e-12)


def epsilons(outcomes, rule="text"):
    h = Hyper(epsilon_rule=rule)
    eps, out = 1.0, [1.0]
    for success in outcomes:
        eps = next_epsilon(eps, success, h)
        out.append(eps)
    return out


@pytest.mark.parametrize("rule", ["text", "as_printed"])
@pytest.mark.parametrize("outcomes", [[True] * 7, [False] * 7, [True, False] * 4])
def test_epsilon_decays_below_half_after_exactly_seven_episodes(rule, outcomes):
    seq = epsilons(outcomes[:7], rule)
    expected = [1.0, 0.9, 0.81, 0.729, 0.6561, 0.59049, 0.531441, 0.4782969]
    assert seq == pytest.approx(expected)
    assert all(e > 0.5 for e in seq[:7]) and seq[7] < 0.5


def test_text_rule_success_exploits_more_failure_explores_more_capped_at_half():
    h = Hyper(epsilon_rule="text")
    assert next_epsilon(0.4782969, True, h) == pytest.approx(0.43046721)
    assert next_epsilon(0.4782969, False, h) == pytest.approx(0.5)  # 0.531441 capped
    assert next_epsilon(0.5, False, h) == 0.5  # failures in a row stay at the cap
    assert next_epsilon(0.21, True, h) == 0.2  # the floor


def test_as_printed_rule_swaps_the_cases():
    h = Hyper(epsilon_rule="as_printed")
    assert next_epsilon(0.4782969, True, h) == pytest.approx(0.5)
    assert next_epsilon(0.4782969, False, h) == pytest.approx(0.43046721)


@pytest.mark.parametrize("rule", ["text", "as_printed"])
def test_epsilon_stays_in_bounds_and_never_reaches_zero(rule):
    rng = np.random.default_rng(1)
    seq = epsilons([bool(x) for x in rng.integers(0, 2, 500)], rule)
    assert all(0.2 <= e <= 0.5 + 1e-12 for e in seq[7:])


def test_resumed_agent_continues_bit_for_bit():
    a = learner(seed=3)
    for _ in range(20):
        a.choose("start", "initial")
        a.update("start", "initial", "wait", -1.0, "start", "in_ws", False)
        a.end_episode(True)
    b = learner(seed=999)
    b.load_state_dict(a.state_dict())
    for _ in range(50):
        ca, cb = a.choose("transfer", "closed"), b.choose("transfer", "closed")
        assert ca == cb
        a.update("transfer", "closed", ca.action, 1.0, "transfer", "partly_open", False)
        b.update("transfer", "closed", cb.action, 1.0, "transfer", "partly_open", False)
    assert np.array_equal(a.q, b.q) and a.epsilon == b.epsilon


def test_state_of_another_layout_is_refused():
    a = learner()
    flat = FlatQLearner(Hyper(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="layout"):
        flat.load_state_dict(a.state_dict())


def test_greedy_choice_takes_the_best_action_and_breaks_ties_at_random():
    a = learner()
    a.epsilon = 0.0
    a.q[a.index[("transfer", "pulled_closed", "open_full")]] = 3.0
    assert {a.choose("transfer", "pulled_closed").action for _ in range(20)} == {"open_full"}
    ties = {a.choose("start", "out_ws").action for _ in range(50)}
    assert ties == {"wait", "go_to_human"}
    assert not a.choose("start", "out_ws").explored


def test_td_sign_as_printed_is_equation_4b_as_printed_and_moves_values_away_from_targets():
    """docs/method.md's worked example with delta = Q - target (equation 4b as printed), by hand:
    step 1: target -1, delta 0 - (-1) = +1, Q(go) = 0.5; step 2: delta +1, Q(go) = 0.5 +
    0.5 * 1 * 0.72 = 0.86, Q(drop) = 0.5; step 3 (terminal, target 21): delta 0 - 21 = -21,
    Q(go) = 0.86 - 0.5 * 21 * 0.5184 = -4.5832, Q(drop) = 0.5 - 0.5 * 21 * 0.72 = -7.06,
    Q(open_full) = -10.5: the success of 22 points makes every value it touched negative."""
    a = PhaseQLearner(
        Hyper(alpha=0.5, gamma=0.9, lam=0.8, td_sign="as_printed"), np.random.default_rng(0)
    )
    a.begin_episode()
    assert a.update("start", "in_ws", "go_to_human", -1.0, "approach", "palm_up", False) == 1.0
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(0.5)
    a.update("approach", "palm_up", "drop", -1.0, "transfer", "closed", False)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(0.86)
    assert a.value("approach", "palm_up", "drop") == pytest.approx(0.5)
    d3 = a.update("transfer", "closed", "open_full", 21.0, None, None, True)
    assert d3 == pytest.approx(-21.0)
    assert a.value("start", "in_ws", "go_to_human") == pytest.approx(-4.5832)
    assert a.value("approach", "palm_up", "drop") == pytest.approx(-7.06)
    assert a.value("transfer", "closed", "open_full") == pytest.approx(-10.5)


@pytest.mark.parametrize(
    "sign, gaps", [("standard", [-10.0, -5.0, -2.5]), ("as_printed", [-10.0, -15.0, -22.5])]
)
def test_one_terminal_entry_repeated_converges_with_the_standard_sign_and_diverges_as_printed(
    sign, gaps
):
    """Q - target after each update, target 10, alpha 0.5, from Q = 0: the standard sign halves
    the gap (Q += 0.5 * (10 - Q)); as printed it grows by half (Q += 0.5 * (Q - 10))."""
    a = PhaseQLearner(Hyper(alpha=0.5, td_sign=sign), np.random.default_rng(0))
    seen = []
    for _ in range(3):
        seen.append(a.value("transfer", "closed", "open_full") - 10.0)
        a.begin_episode()
        a.update("transfer", "closed", "open_full", 10.0, None, None, True)
    assert seen == pytest.approx(gaps)


def test_td_sign_comes_from_the_protocol_and_a_wrong_value_is_refused():
    from colearn_cli.core.protocol import ProtocolError, load_protocol

    p = load_protocol("thesis")
    assert p.td_sign == "standard" and Hyper.from_protocol(p).td_sign == "standard"
    q = p.with_overrides({"td_sign": "as_printed"}, origin="test")
    assert Hyper.from_protocol(q).td_sign == "as_printed"
    with pytest.raises(ProtocolError, match="td_sign.*one of standard, as_printed"):
        p.with_overrides({"td_sign": "reversed"}, origin="test")
