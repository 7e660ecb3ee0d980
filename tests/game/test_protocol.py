"""The game's wire protocol: what parses, what is refused and why, and the order of a conversation."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colearn_cli.game.protocol import (
    BUTTON_HELD,
    BUTTON_RELEASED,
    EPISODE_RESULT,
    EPISODE_START,
    GAME,
    HELLO,
    MAX_LINE,
    RUNNER,
    TASK_FAILED,
    TRACKING_LOST,
    TRACKING_REGAINED,
    TYPES,
    VIOLATIONS,
    Message,
    OrderChecker,
    Violation,
    encode,
    make,
    parse,
)

T = {"t_mono": 100.0, "t_wall": 1_700_000_000.0}


def line(**fields) -> bytes:
    return (json.dumps({"v": 1, **T, **fields}) + "\n").encode()


def test_a_message_round_trips():
    msg = make(BUTTON_RELEASED, 5.0, 6.0, episode=3, complete=True, held_s=3.1)
    back = parse(encode(msg))
    assert back == msg
    assert back["complete"] is True and back.episode == 3


def test_every_type_has_an_example_that_parses():
    examples = {
        "hello": {"role": "game", "mode": "play"},
        "episode_start": {"episode": 1, "seed": 9},
        "button_held": {"episode": 1},
        "button_released": {"episode": 1, "complete": False, "held_s": 1.0},
        "tracking_lost": {"episode": 1},
        "tracking_regained": {"episode": 1, "lost_for_s": 0.4},
        "task_failed": {"episode": 1, "lost_for_s": 1.1},
        "task_status": {
            "episode": 1,
            "stage": "running",
            "tracking": True,
            "lost_for_s": 0.0,
            "failed": False,
        },
        "episode_result": {"episode": 1, "outcome": "success", "score": 22.0},
        "pause": {},
        "resume": {},
        "bye": {"reason": "quit"},
    }
    assert set(examples) == set(TYPES)
    for type_, body in examples.items():
        assert isinstance(parse(line(type=type_, **body)), Message), type_


@pytest.mark.parametrize(
    ("raw", "kind"),
    [
        (b"", "not_json"),
        (b"\xff\xfe{", "not_utf8"),
        (b'{"v": 1, "type": "hello"', "not_json"),
        (b"[1, 2]", "not_object"),
        (b'{"type": "hello", "role": "game"}', "version"),
        (line(v=2, type="hello", role="game"), "version"),
        (line(v=True, type="hello", role="game"), "version"),
        (line(type="launch_rocket"), "unknown_type"),
        (line(type="button_held"), "missing_field"),
        (line(type="button_held", episode="3"), "wrong_type"),
        (line(type="button_held", episode=True), "wrong_type"),
        (line(type="button_held", episode=0), "bad_value"),
        (line(type="episode_result", episode=1, outcome="draw", score=0), "bad_value"),
        (b'{"v": 1, "type": "bye", "t_mono": NaN, "t_wall": 1}', "not_json"),
        (b'{"v": 1, "type": "bye", "t_mono": "now", "t_wall": 1}', "wrong_type"),
        (b'{"v": 1, "type": "bye", "t_wall": 1}', "missing_field"),
        (b"x" * (MAX_LINE + 1), "too_long"),
    ],
)
def test_bad_lines_are_refused_with_the_reason(raw, kind):
    result = parse(raw)
    assert isinstance(result, Violation)
    assert result.kind == kind, result


def test_unknown_fields_are_ignored():
    msg = parse(line(type="button_held", episode=2, pressure=0.7))
    assert isinstance(msg, Message) and "pressure" not in msg.body


def test_make_refuses_to_send_a_bad_message():
    with pytest.raises(ValueError, match="episode"):
        make(BUTTON_HELD, episode="one")


# -- fuzz: the parser never raises and only ever returns the two types -------------------
def _never_raises(raw):
    result = parse(raw)
    assert isinstance(result, (Message, Violation))
    if isinstance(result, Violation):
        assert result.kind in VIOLATIONS
    return result


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=300))
def test_fuzz_random_bytes(raw):
    _never_raises(raw)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(TYPES), st.integers(0, 200))
def test_fuzz_truncated_json(type_, cut):
    full = line(
        type=type_,
        episode=1,
        seed=1,
        role="game",
        complete=True,
        held_s=1.0,
        lost_for_s=0.1,
        outcome="failure",
        score=-10,
        stage="done",
        tracking=False,
        failed=True,
    )
    result = _never_raises(full[: min(cut, len(full) - 2)])
    assert isinstance(result, Violation)


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=10),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=10,
)


@settings(max_examples=400, deadline=None)
@given(
    st.one_of(json_values, st.integers(), st.text(max_size=5)),
    st.sampled_from(TYPES),
    st.dictionaries(
        st.sampled_from(
            [
                "episode",
                "seed",
                "role",
                "complete",
                "held_s",
                "score",
                "outcome",
                "stage",
                "tracking",
                "lost_for_s",
                "failed",
                "t_mono",
                "t_wall",
                "settings",
                "mode",
            ]
        ),
        json_values,
        max_size=8,
    ),
)
def test_fuzz_wrong_versions_and_fields(version, type_, fields):
    data = {**T, **fields, "v": version, "type": type_}
    result = _never_raises(json.dumps(data))
    if version != 1 or isinstance(version, bool):
        assert isinstance(result, Violation) and result.kind == "version"


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_fuzz_random_text(text):
    _never_raises(text)


# -- the order of a conversation --------------------------------------------------------
def msg(type_, **body):
    return make(type_, 1.0, 2.0, **body)


def runner_in_episode(episode=1) -> OrderChecker:
    order = OrderChecker(RUNNER)
    order.sent(msg(HELLO, role=RUNNER))
    assert order.received(msg(HELLO, role=GAME)) is None
    order.sent(msg(EPISODE_START, episode=episode, seed=1))
    return order


def test_a_whole_episode_is_in_order():
    order = runner_in_episode()
    for m in [
        msg(TRACKING_REGAINED, episode=1, lost_for_s=0.2),
        msg(BUTTON_HELD, episode=1),
        msg(BUTTON_RELEASED, episode=1, complete=True, held_s=3.0),
        msg(TRACKING_LOST, episode=1),
        msg(TASK_FAILED, episode=1, lost_for_s=1.1),
    ]:
        assert order.received(m) is None, m.type
    order.sent(msg(EPISODE_RESULT, episode=1, outcome="failure", score=-10))
    assert order.stage == "done" and not order.in_episode


@pytest.mark.parametrize(
    ("prelude", "late", "reason"),
    [
        ([], msg(BUTTON_HELD, episode=1), "before hello"),
        ([msg(HELLO, role=GAME)], msg(BUTTON_HELD, episode=1), "no episode"),
        ([msg(HELLO, role=GAME)], msg(HELLO, role=GAME), "second hello"),
        ([msg(HELLO, role=GAME)], msg(EPISODE_START, episode=1, seed=1), "comes from the runner"),
    ],
)
def test_messages_out_of_order_are_reported(prelude, late, reason):
    order = OrderChecker(RUNNER)
    for m in prelude:
        assert order.received(m) is None
    problem = order.received(late)
    assert problem is not None and problem.kind == "out_of_order" and reason in problem.detail


def test_a_release_without_a_hold_is_out_of_order_and_ignored():
    order = runner_in_episode()
    problem = order.received(msg(BUTTON_RELEASED, episode=1, complete=True, held_s=3.0))
    assert problem is not None and "without button_held" in problem.detail
    assert order.stage == "button"  # ignored: the clock did not start


def test_a_message_for_another_episode_is_out_of_order():
    order = runner_in_episode(episode=4)
    problem = order.received(msg(BUTTON_HELD, episode=3))
    assert problem is not None and "episode 3 during episode 4" in problem.detail


def test_task_failed_before_the_clock_runs_is_out_of_order():
    order = runner_in_episode()
    assert order.received(msg(TASK_FAILED, episode=1, lost_for_s=2.0)) is not None


def test_the_game_refuses_a_result_for_another_episode():
    order = OrderChecker(GAME)
    order.sent(msg(HELLO, role=GAME))
    assert order.received(msg(HELLO, role=RUNNER)) is None
    assert order.received(msg(EPISODE_START, episode=2, seed=5)) is None
    assert order.received(msg(EPISODE_RESULT, episode=1, outcome="success", score=20)) is not None
    assert order.received(msg(EPISODE_RESULT, episode=2, outcome="success", score=20)) is None
    assert order.received(msg(EPISODE_RESULT, episode=2, outcome="success", score=20)) is not None
