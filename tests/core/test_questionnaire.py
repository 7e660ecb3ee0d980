"""The fluency questionnaire: the file matches docs/method.md section 6, and scoring is worked by hand."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colearn_cli.core.questionnaire import (
    AnswerError,
    QuestionnaireError,
    format_answers,
    load_questionnaire,
    questionnaire_from_dict,
)

Q = load_questionnaire("fluency-15")
SUB = [s.key for s in Q.subscales]
answers_15 = st.lists(st.integers(1, 7), min_size=15, max_size=15)

# docs/method.md section 6, item number -> (subscale numbers, reversed)
METHOD_ITEMS = {
    1: ({5}, False),
    2: ({1}, False),
    3: ({1, 5}, False),
    4: ({5}, False),
    5: ({1}, False),
    6: ({3}, False),
    7: ({4}, False),
    8: ({3, 4}, False),
    9: ({4}, False),
    10: ({2}, True),
    11: ({2}, False),
    12: ({2}, True),
    13: ({2}, False),
    14: ({6}, True),
    15: ({6}, False),
}


def test_the_file_holds_the_fifteen_items_of_method_section_6() -> None:
    assert Q.n_items == 15 and Q.version
    assert [s.name for s in Q.subscales] == [
        "Collaboration fluency",
        "Relative contribution",
        "Trust in robot",
        "Positive teammate traits",
        "Perception of improvement",
        "Perception of shared goal",
    ]
    for item in Q.items:
        numbers, reversed_ = METHOD_ITEMS[item.id]
        assert {SUB.index(k) + 1 for k in item.subscales} == numbers, item.id
        assert item.reversed is reversed_, item.id
    assert Q.items[9].text == "I had to carry the weight to make the human-robot team better"
    assert Q.scale.labels[0] == "Strongly disagree" and Q.scale.labels[-1] == "Strongly agree"
    assert Q.scale.points == (1, 2, 3, 4, 5, 6, 7)


def test_all_fours_give_four_everywhere() -> None:
    s = Q.score([4] * 15)
    assert s.scored == (4,) * 15
    assert all(v == 4.0 for v in s.subscales.values()) and s.overall == 4.0


def test_all_sevens_give_one_on_each_reversed_item() -> None:
    s = Q.score([7] * 15)
    assert [s.scored[i - 1] for i in (10, 12, 14)] == [1, 1, 1]
    assert all(s.scored[i - 1] == 7 for i in range(1, 16) if i not in (10, 12, 14))
    # relative contribution: (1 + 7 + 1 + 7) / 4 = 4; shared goal: (1 + 7) / 2 = 4; the rest 7
    assert s.subscales["relative_contribution"] == 4.0
    assert s.subscales["perception_of_shared_goal"] == 4.0
    assert s.subscales["collaboration_fluency"] == 7.0
    # overall: (7 + 4 + 7 + 7 + 7 + 4) / 6 = 36 / 6 = 6
    assert s.overall == 6.0


def test_all_ones_by_hand() -> None:
    s = Q.score([1] * 15)
    # reversed items score 8 - 1 = 7; relative contribution (7+1+7+1)/4 = 4, shared goal (7+1)/2 = 4
    assert s.subscales == {
        "collaboration_fluency": 1.0,
        "relative_contribution": 4.0,
        "trust_in_robot": 1.0,
        "positive_teammate_traits": 1.0,
        "perception_of_improvement": 1.0,
        "perception_of_shared_goal": 4.0,
    }
    assert s.overall == 2.0  # (1 + 4 + 1 + 1 + 1 + 4) / 6


def test_disagreeing_with_the_reversed_items_only_gives_seven_everywhere() -> None:
    raw = [1 if i in (10, 12, 14) else 7 for i in range(1, 16)]
    s = Q.score(raw)
    assert s.scored == (7,) * 15 and s.overall == 7.0


def test_a_descending_pattern_by_hand() -> None:
    raw = [7, 6, 5, 4, 3, 2, 1, 7, 6, 5, 4, 3, 2, 1, 7]
    s = Q.score(raw)
    # reversed: item 10 5 -> 3, item 12 3 -> 5, item 14 1 -> 7
    assert s.scored == (7, 6, 5, 4, 3, 2, 1, 7, 6, 3, 4, 5, 2, 7, 7)
    expected = {
        "collaboration_fluency": 14 / 3,  # items 2, 3, 5: 6 + 5 + 3
        "relative_contribution": 3.5,  # items 10..13: 3 + 4 + 5 + 2 = 14, / 4
        "trust_in_robot": 4.5,  # items 6, 8: 2 + 7
        "positive_teammate_traits": 14 / 3,  # items 7, 8, 9: 1 + 7 + 6
        "perception_of_improvement": 16 / 3,  # items 1, 3, 4: 7 + 5 + 4
        "perception_of_shared_goal": 7.0,  # items 14, 15: 7 + 7
    }
    for key, value in expected.items():
        assert s.subscales[key] == pytest.approx(value), key
    # overall: (14/3 + 3.5 + 4.5 + 14/3 + 16/3 + 7) / 6 = (44/3 + 15) / 6 = 89/18
    assert s.overall == pytest.approx(89 / 18)


def test_answers_by_item_id_score_like_a_list() -> None:
    raw = [7, 6, 5, 4, 3, 2, 1, 7, 6, 5, 4, 3, 2, 1, 7]
    assert Q.score({i + 1: v for i, v in enumerate(raw)}) == Q.score(raw)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (",".join(["4"] * 14), "got 14 answers"),
        (",".join(["4"] * 16), "got 16 answers"),
        (",".join(["0"] + ["4"] * 14), "answer 1 is 0"),
        (",".join(["4"] * 14 + ["8"]), "answer 15 is 8"),
        (",".join(["4", "3.5"] + ["4"] * 13), "answer 2 is '3.5', not an integer"),
        (",".join(["4", "four"] + ["4"] * 13), "answer 2 is 'four', not an integer"),
        ("", "no answers given"),
        ("   ", "no answers given"),
        (",".join(["4"] * 15) + ",", "answer 16 is empty"),
        (",".join(["-1"] + ["4"] * 14), "answer 1 is '-1'"),
    ],
)
def test_bad_answer_text_is_refused_in_one_line(text: str, fragment: str) -> None:
    with pytest.raises(AnswerError) as exc:
        Q.parse_answers(text)
    message = str(exc.value)
    assert fragment in message and "\n" not in message
    assert "1..7" in message


def test_answer_text_allows_spaces_after_commas() -> None:
    assert Q.parse_answers(" 7, 6,5 ,4,3,2,1,7,6,5,4,3,2,1,7 ") == (
        7,
        6,
        5,
        4,
        3,
        2,
        1,
        7,
        6,
        5,
        4,
        3,
        2,
        1,
        7,
    )


@pytest.mark.parametrize("bad", [True, 3.0, "4", None])
def test_non_integer_python_answers_are_refused(bad: object) -> None:
    with pytest.raises(AnswerError, match="answer 3 is"):
        Q.validate_answers([4, 4, bad] + [4] * 12)


def test_a_missing_item_in_a_mapping_is_named() -> None:
    answers = {i: 4 for i in range(1, 16) if i != 9}
    with pytest.raises(AnswerError, match="item 9 is unanswered"):
        Q.validate_answers(answers)


def _data() -> dict:
    import tomllib

    return tomllib.loads(Path(Q.path).read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    ("mutate", "fragment"),
    [
        (lambda d: d.update(colour="red"), "colour: unknown key"),
        (lambda d: d.pop("version"), "version: must be a non-empty string"),
        (lambda d: d["scale"]["labels"].pop(), "scale.labels: must be 7"),
        (lambda d: d["items"][2].update(id=7), "items[2].id: must be 3"),
        (lambda d: d["items"][0].update(subscales=["speed"]), "unknown subscale 'speed'"),
        (
            lambda d: d["items"][0].update(reversed="yes"),
            "items[0].reversed: must be true or false",
        ),
        (lambda d: d["items"][4].update(weight=2), "items[4].weight: unknown key"),
        (
            lambda d: d["subscales"].append({"key": "empty", "name": "Empty"}),
            "subscales.empty: has no items",
        ),
    ],
)
def test_a_wrong_questionnaire_file_is_refused_in_one_line(mutate, fragment: str) -> None:
    data = _data()
    mutate(data)
    with pytest.raises(QuestionnaireError) as exc:
        questionnaire_from_dict(data, where="x.toml")
    assert fragment in str(exc.value) and str(exc.value).startswith("x.toml: ")
    assert "\n" not in str(exc.value)


def test_an_unknown_questionnaire_name_lists_the_shipped_ones() -> None:
    with pytest.raises(QuestionnaireError, match="fluency-15"):
        load_questionnaire("no-such-scale")


# --- properties ------------------------------------------------------------------------------


@given(answers_15)
def test_every_score_lies_on_the_scale(raw: list[int]) -> None:
    s = Q.score(raw)
    assert all(1 <= x <= 7 for x in s.scored)
    assert all(1.0 <= v <= 7.0 for v in s.subscales.values())
    assert 1.0 <= s.overall <= 7.0


@given(answers_15)
def test_reversed_items_and_their_raw_answers_sum_to_eight(raw: list[int]) -> None:
    s = Q.score(raw)
    for item, r, x in zip(Q.items, s.raw, s.scored):
        assert x == (8 - r if item.reversed else r)


@given(answers_15)
def test_overall_is_the_mean_of_the_six_subscales(raw: list[int]) -> None:
    s = Q.score(raw)
    assert len(s.subscales) == 6
    assert s.overall == pytest.approx(sum(s.subscales.values()) / 6)
    for key, value in s.subscales.items():
        items = Q.items_of(key)
        assert value == pytest.approx(sum(s.scored[i.id - 1] for i in items) / len(items))


@given(st.integers(1, 7))
def test_a_consistent_attitude_scores_that_attitude(x: int) -> None:
    # agreeing x with every positive item and 8 - x with every reversed one is attitude x
    s = Q.score([8 - x if item.reversed else x for item in Q.items])
    assert all(v == x for v in s.subscales.values()) and s.overall == x


@given(answers_15, st.integers(0, 14))
def test_agreeing_more_raises_a_positive_items_subscales_and_lowers_a_reversed_ones(
    raw: list[int], i: int
) -> None:
    if raw[i] == 7:
        return
    higher = list(raw)
    higher[i] += 1
    before, after = Q.score(raw), Q.score(higher)
    for key in Q.items[i].subscales:
        if Q.items[i].reversed:
            assert after.subscales[key] < before.subscales[key]
        else:
            assert after.subscales[key] > before.subscales[key]
    untouched = set(SUB) - set(Q.items[i].subscales)
    assert all(after.subscales[k] == before.subscales[k] for k in untouched)


@given(answers_15)
def test_the_paper_form_text_round_trips(raw: list[int]) -> None:
    assert Q.parse_answers(format_answers(raw)) == tuple(raw)


@settings(max_examples=200)
@given(st.lists(st.integers(-3, 12), min_size=0, max_size=20))
def test_only_fifteen_values_on_the_scale_are_accepted(raw: list[int]) -> None:
    ok = len(raw) == 15 and all(1 <= x <= 7 for x in raw)
    try:
        Q.parse_answers(format_answers(raw))
    except AnswerError as exc:
        assert not ok and "\n" not in str(exc)
    else:
        assert ok
