"""fast_init keeps a frozen dataclass what it was: fields, defaults, factories, frozen-ness."""

from __future__ import annotations

import copy
import dataclasses
import pickle
from dataclasses import dataclass, field

import pytest

from colearn_cli.core.agent import Choice
from colearn_cli.core.episode import Step, Transition
from colearn_cli.core.records import fast_init
from colearn_cli.core.signals import Signals, TaskStatus
from colearn_cli.core.spaces import Observation


def _twin(fast: bool) -> type:
    @dataclass(frozen=True, slots=True)
    class Record:
        a: float
        b: str
        c: tuple[int, ...] = (1, 2)
        d: list[int] = field(default_factory=lambda: [7])
        e: int = field(default=5, init=False)

    return fast_init(Record) if fast else Record


def test_a_fast_record_equals_the_dataclass_built_one_field_for_field():
    fast, plain = _twin(True), _twin(False)
    for args, kw in [((1.0, "x"), {}), ((2.0,), {"b": "y", "c": (3,)}), ((), {"a": 0, "b": ""})]:
        f, p = fast(*args, **kw), plain(*args, **kw)
        assert dataclasses.astuple(f) == dataclasses.astuple(p)
        assert repr(f).replace("Record", "") == repr(p).replace("Record", "")
    one, two = fast(1.0, "x"), fast(1.0, "x")
    assert one == two and hash(one.c) == hash(two.c) and one.d is not two.d  # a fresh factory list
    assert dataclasses.replace(one, b="z").b == "z" and one.e == 5


def test_a_fast_record_stays_frozen_and_refuses_missing_or_unknown_arguments():
    fast = _twin(True)
    r = fast(1.0, "x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.a = 2.0
    with pytest.raises(TypeError):
        fast(1.0)
    with pytest.raises(TypeError):
        fast(1.0, "x", f=3)


def test_only_frozen_slotted_dataclasses_are_taken():
    @dataclass(frozen=True)
    class NoSlots:
        a: int

    @dataclass(slots=True)
    class NotFrozen:
        a: int

    for cls in (NoSlots, NotFrozen):
        with pytest.raises(TypeError, match="frozen dataclass with slots"):
            fast_init(cls)


def test_the_hot_records_are_built_as_their_fields_say():
    obs = Observation(True, False, False, True)
    sig = Signals(1.5, None, None, 0.0, 1.0, frozenset(), False, True)
    assert (
        sig.task == TaskStatus()
        and sig.ee_force_n == 0.0
        and sig.task is not Signals(0, None, None, 0, 1, frozenset(), False, True).task
    )
    step = Step(
        1, "start", "in_ws", "wait", False, 0.5, -1.0, "start", "in_ws", False, 0, 1, 0, obs
    )
    assert step.observation is obs and step.next_state == "in_ws"
    assert Transition(-1.0, False, "start", "in_ws", 0.0, 1.0, None).end_cause is None
    assert Choice("wait", True, 0.4) == Choice(action="wait", explored=True, epsilon=0.4)


def test_a_fast_record_is_of_its_class_and_survives_copy_and_pickle():
    # the pybullet and ROS worlds send Signals between processes (pickle)
    sig = Signals(1.5, (0.1, 0.2, 0.3), None, 0.01, 0.5, frozenset({"human_hand"}), True, False)
    for again in (pickle.loads(pickle.dumps(sig)), copy.copy(sig), copy.deepcopy(sig)):
        assert type(again) is Signals and again == sig and hash(again) == hash(sig)
    assert type(sig) is Signals and isinstance(sig.task, TaskStatus)
    assert dataclasses.replace(sig, t=2.0) == Signals(
        2.0, (0.1, 0.2, 0.3), None, 0.01, 0.5, frozenset({"human_hand"}), True, False
    )
