"""Study designs: the balanced Latin square, the study file's checks, assignment, blocks."""

from __future__ import annotations

import itertools
from collections import Counter
from pathlib import Path

import pytest

from colearn_cli.core.design import (
    Assignment,
    StudyError,
    balance,
    balanced_latin_square,
    carryover_counts,
    load_study,
)


@pytest.mark.parametrize("n", range(2, 9))
def test_balanced_latin_square_each_condition_preceded_by_every_other_equally_often(n):
    rows = balanced_latin_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for row in rows:  # every row is an order of all conditions
        assert sorted(row) == list(range(n))
    for col in range(n):  # every condition equally often at every position
        counts = Counter(row[col] for row in rows)
        assert set(counts) == set(range(n)) and len(set(counts.values())) == 1
    pairs = carryover_counts(rows)
    expected = 1 if n % 2 == 0 else 2
    assert {pairs[(a, b)] for a, b in itertools.permutations(range(n), 2)} == {expected}
    assert all(a != b for a, b in pairs)


def test_the_four_condition_square_is_williams_published_design():
    # Williams (1949): A B D C / B C A D / C D B A / D A C B
    letters = ["".join("ABCD"[i] for i in row) for row in balanced_latin_square(4)]
    assert letters == ["ABDC", "BCAD", "CDBA", "DACB"]


def test_the_shipped_personalities_study():
    d = load_study("personalities")
    assert d.design == "within" and d.participants == 24
    assert d.condition_names == ("leader", "follower", "patient", "impatient")
    assert len(d.orders()) == 4
    patient, impatient = d.condition("patient").protocol, d.condition("impatient").protocol
    assert patient.motion_speed < impatient.motion_speed
    assert patient.hold_open_s > impatient.hold_open_s and patient.set_off_s > impatient.set_off_s
    assert d.condition("leader").protocol.initial_preference < 0  # starts preferring serve
    # sets run on across blocks: four blocks of one 5-minute set
    blocks = d.plan(d.orders()[0])
    assert [(b.condition, b.first_set, b.last_set) for b in blocks] == [
        ("leader", 1, 1),
        ("follower", 2, 2),
        ("impatient", 3, 3),
        ("patient", 4, 4),
    ]
    p = d.block_protocol(blocks[2], d.total_sets())
    assert p.sets == 4 and p.set_seconds == 300.0 and p.name == "personalities:impatient"


def assign_many(d, n):
    out: list[Assignment] = []
    for _ in range(n):
        out.append(d.assign(out))
    return out


def test_24_participants_get_each_of_the_four_orders_six_times_in_cycles():
    d = load_study("personalities")
    got = assign_many(d, 24)
    assert [a.order_index for a in got] == [0, 1, 2, 3] * 6
    assert [a.sequence for a in got] == list(range(1, 25))
    b = balance(d, [a.order for a in got])
    assert b["position_imbalance"] == 0 and b["carryover_imbalance"] == 0
    assert assign_many(d, 24) == got  # deterministic


def test_a_withdrawn_participants_order_is_the_next_one_given():
    d = load_study("personalities")
    got = assign_many(d, 6)  # orders 0 1 2 3 0 1
    without = [a for a in got if a.sequence != 3]  # the one with order 2 withdrew
    nxt = d.assign(without)
    assert nxt.order_index == 2 and nxt.sequence == 7


def write(tmp_path: Path, body: str) -> Path:
    f = tmp_path / "s.toml"
    f.write_text(body)
    return f


BASE = """
name = "t"
design = "{design}"
participants = 6
{extra}
[conditions.a]
extends = "quick"
[conditions.b]
extends = "quick"
alpha = 0.5
[conditions.c]
extends = "quick"
lambda = 0
"""


def test_random_orders_are_seeded_permutations(tmp_path):
    d = load_study(
        write(tmp_path, BASE.format(design="within", extra='order = "random"\nseed = 7'))
    )
    got = assign_many(d, 12)
    assert assign_many(d, 12) == got
    assert all(sorted(a.order) == ["a", "b", "c"] for a in got)
    assert len({a.order for a in got}) > 1


def test_between_groups_are_balanced_in_permuted_blocks(tmp_path):
    d = load_study(write(tmp_path, BASE.format(design="between", extra='order = "random"')))
    got = assign_many(d, 9)
    for cycle in range(3):
        assert sorted(a.order_index for a in got[3 * cycle : 3 * cycle + 3]) == [0, 1, 2]
    fixed = load_study(write(tmp_path, BASE.format(design="between", extra="")))
    assert [a.order for a in assign_many(fixed, 4)] == [("a",), ("b",), ("c",), ("a",)]
    assert fixed.plan(("b",))[0].last_set == 4  # the condition's own four sets


def test_three_conditions_cycle_through_the_six_rows_of_the_odd_square(tmp_path):
    d = load_study(write(tmp_path, BASE.format(design="within", extra="")))
    assert len(d.orders()) == 6
    got = assign_many(d, 12)
    b = balance(d, [a.order for a in got])
    assert b["carryover_imbalance"] == 0 and b["position_imbalance"] == 0


def test_two_blocks_per_condition_walk_the_order_twice(tmp_path):
    extra = "[blocks]\nper_condition = 2\nsets = 2\nlearner = 'carry'\n"
    d = load_study(write(tmp_path, BASE.format(design="within", extra=extra)))
    blocks = d.plan(("b", "a", "c"))
    assert [(b.condition, b.repetition, b.position, b.first_set) for b in blocks] == [
        ("b", 1, 1, 1),
        ("a", 1, 2, 3),
        ("c", 1, 3, 5),
        ("b", 2, 1, 7),
        ("a", 2, 2, 9),
        ("c", 2, 3, 11),
    ]
    assert d.total_sets() == 12 and d.blocks.learner == "carry"


@pytest.mark.parametrize(
    "design, extra, conditions, needle",
    [
        ("inside", "", "", "design = 'inside' is not allowed; allowed: within, between"),
        ("within", 'order = "latin"', "", "order = 'latin' is not allowed for a within design"),
        ("between", 'order = "balanced_latin_square"', "", "allowed: random, fixed"),
        ("within", "colour = 1", "", "unknown key colour; allowed: name, description"),
        ("within", "[blocks]\nsets = 0", "", "blocks.sets = 0 is out of range; allowed: 1..20"),
        ("within", "[blocks]\nlearner = 'keep'", "", "blocks.learner = 'keep' is not allowed"),
        ("within", "[blocks]\nrest = 1", "", "unknown key blocks.rest"),
        ("within", "", "[conditions.d]\nextends = 'nope'", "no such protocol file"),
        (
            "within",
            "",
            "[conditions.d]\nalpha = 2.0",
            "conditions.d: learning.alpha = 2.0 is out of range",
        ),
        ("within", "", "[conditions.d]\nspeed = 2.0", "unknown key conditions.d.speed"),
        (
            "within",
            "",
            "[conditions.d]\nalpha = '0.5'",
            "conditions.d.alpha = '0.5' has the wrong type",
        ),
        (
            "within",
            "",
            "[conditions.d]\nset_off_s = { value = 1, unit = 'ms' }",
            "has unit 'ms'; allowed: 's'",
        ),
        (
            "within",
            'order = "fixed"\norders = [["a", "b"]]',
            "",
            "orders[1] = ['a', 'b'] is not an order",
        ),
        ("within", 'questionnaire = "nasa-tlx"', "", "questionnaire = 'nasa-tlx' does not exist"),
        (
            "within",
            "[blocks]\nlearner = 'carry'",
            "[conditions.d]\ndecomposition = false",
            "the conditions need one Q-table layout",
        ),
    ],
)
def test_a_wrong_study_file_is_one_line_naming_file_key_and_allowed(
    tmp_path, design, extra, conditions, needle
):
    f = write(tmp_path, BASE.format(design=design, extra=extra) + conditions)
    with pytest.raises(StudyError) as err:
        load_study(f)
    msg = str(err.value)
    assert needle in msg and "\n" not in msg and str(f) in msg


def test_a_missing_study_names_the_shipped_ones():
    with pytest.raises(StudyError, match="no such study file; shipped studies: personalities"):
        load_study("nonesuch")
