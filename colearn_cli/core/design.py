"""Study designs: conditions as protocol variants, blocks, counterbalanced orders, assignment.

A study file (`studies/NAME.toml`) names its conditions (each a protocol with `extends` and
overrides), the design (`within`: every participant meets every condition, in blocks;
`between`: each participant one condition), the order scheme, the target number of
participants, and what follows the blocks. It is checked on load like a protocol: one line
naming the file, the key and what is allowed. Pure: no database, no UI.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from colearn_cli.core.datafile import data_path, file_name, read_toml
from colearn_cli.core.protocol import SCHEMA, Protocol, ProtocolError, load_protocol, resolve_path

STUDY_DIR = Path(__file__).resolve().parents[2] / "studies"

WITHIN = "within"
BETWEEN = "between"
DESIGNS = (WITHIN, BETWEEN)
LATIN = "balanced_latin_square"
RANDOM = "random"
FIXED = "fixed"
ORDER_SCHEMES = {WITHIN: (LATIN, RANDOM, FIXED), BETWEEN: (RANDOM, FIXED)}
FRESH = "fresh"
CARRY = "carry"
LEARNERS = (FRESH, CARRY)

_TOP_KEYS = (
    "name",
    "description",
    "design",
    "participants",
    "order",
    "seed",
    "orders",
    "questionnaire",
    "interview",
    "blocks",
    "conditions",
)
_BLOCK_KEYS = ("per_condition", "sets", "questionnaire", "learner")
_CONDITION_KEYS = ("extends", "description")


class StudyError(ProtocolError):
    """A study file is wrong; the message is one line naming file, key and what is allowed.
    (A protocol error too: a study's conditions are protocols.)"""


def balanced_latin_square(n: int) -> list[list[int]]:
    """Williams' balanced Latin square over conditions 0..n-1.

    Row 0 is 0, 1, n-1, 2, n-2, ...; row i adds i (mod n). With n even the n rows are balanced
    for first-order carry-over: every condition is immediately preceded by every other exactly
    once. With n odd that needs the n mirrored rows too (2n rows, each pair preceded twice).
    """
    if n < 1:
        raise ValueError("a Latin square needs at least one condition")
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [[(c + i) % n for c in first] for i in range(n)]
    if n % 2:
        rows += [list(reversed(r)) for r in rows]
    return rows


def carryover_counts(orders: Iterable[Sequence[Any]]) -> Counter[tuple[Any, Any]]:
    """How often each (previous, next) pair of conditions occurs in the orders."""
    pairs: Counter[tuple[Any, Any]] = Counter()
    for order in orders:
        pairs.update(zip(order, order[1:]))
    return pairs


@dataclass(frozen=True)
class Condition:
    name: str
    protocol: Protocol
    overrides: dict[str, Any]
    description: str = ""


@dataclass(frozen=True)
class Blocks:
    per_condition: int = 1  # blocks of each condition (within: the order is walked this often)
    sets: int = 1  # sets per block
    questionnaire: bool = True  # the questionnaire after each block (else after each set)
    learner: str = FRESH  # fresh: the robot starts over each block; carry: keeps its Q-table


@dataclass(frozen=True)
class Block:
    """One block of a participant's plan; sets are numbered across blocks from 1."""

    index: int  # 1-based, in the participant's order
    condition: str
    position: int  # where this condition comes in the participant's order (1 = met first)
    repetition: int  # which block of this condition (1..per_condition)
    first_set: int
    last_set: int

    @property
    def sets(self) -> range:
        return range(self.first_set, self.last_set + 1)


@dataclass(frozen=True)
class Assignment:
    """What enrolment gives a participant: the order (within) or the group (between)."""

    sequence: int  # the participant's number in the study, from 1
    order_index: int  # row of the orders (within) or index of the group (between)
    order: tuple[str, ...]  # the conditions in the participant's order; one for between


@dataclass(frozen=True)
class StudyDesign:
    name: str
    path: str | None
    design: str
    conditions: tuple[Condition, ...]
    participants: int
    order_scheme: str
    seed: int = 1
    fixed_orders: tuple[tuple[str, ...], ...] = ()
    blocks: Blocks = field(default_factory=Blocks)
    questionnaire: str = "fluency-15"
    interview: bool = True
    description: str = ""

    @property
    def condition_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.conditions)

    def condition(self, name: str) -> Condition:
        for c in self.conditions:
            if c.name == name:
                return c
        raise StudyError(
            f"{self.name}: no condition {name!r}; allowed: {', '.join(self.condition_names)}"
        )

    def orders(self) -> list[tuple[str, ...]]:
        """The orders enrolment cycles through (within), or the groups (between, one each).
        Empty for `random` within, where every participant gets a fresh permutation."""
        names = self.condition_names
        if self.design == BETWEEN:
            return [(n,) for n in names]
        if self.order_scheme == LATIN:
            return [tuple(names[i] for i in row) for row in balanced_latin_square(len(names))]
        if self.order_scheme == FIXED:
            return list(self.fixed_orders)
        return []

    def plan(self, order: Sequence[str]) -> list[Block]:
        """The blocks of a participant with this order, sets numbered across blocks."""
        if self.design == BETWEEN:
            sets = self.condition(order[0]).protocol.sets
            return [Block(1, order[0], 1, 1, 1, sets)]
        out: list[Block] = []
        s = 1
        per, n = self.blocks.per_condition, self.blocks.sets
        for rep in range(1, per + 1):
            for pos, cond in enumerate(order, start=1):
                out.append(Block(len(out) + 1, cond, pos, rep, s, s + n - 1))
                s += n
        return out

    def total_sets(self) -> int:
        if self.design == BETWEEN:
            longest: int = max(c.protocol.sets for c in self.conditions)
            return longest
        return len(self.conditions) * self.blocks.per_condition * self.blocks.sets

    def block_protocol(self, block: Block, total_sets: int | None = None) -> Protocol:
        """The protocol a block runs: its condition's, with `sets` the participant's total so
        that set numbers run on across blocks, and the study's questionnaire and interview."""
        p = self.condition(block.condition).protocol
        after = {"questionnaire": self.questionnaire, "interview": self.interview}
        if self.design == WITHIN:
            after["sets"] = total_sets if total_sets is not None else block.last_set
        v = p.with_overrides(after, origin=f"study {self.name}")
        return Protocol(p.name, p.path, v.values, v.sources)

    def assign(self, existing: Sequence[Assignment]) -> Assignment:
        """The next participant's order or group: deterministic given those already enrolled.

        Balanced schemes give the least-used order (or group), the first of them on a tie,
        so a full cycle of orders completes before one repeats and a withdrawn participant's
        order is the next to be given. `random` (within) draws a permutation from the study
        seed and the participant's sequence number; `random` between uses permuted blocks of
        the groups, seeded the same way.
        """
        import numpy as np  # here: loading a design (its status, a listing) needs none

        sequence = 1 + max((a.sequence for a in existing), default=0)
        names = self.condition_names
        if self.design == WITHIN and self.order_scheme == RANDOM:
            rng = np.random.default_rng([self.seed, sequence])
            perm = tuple(names[i] for i in rng.permutation(len(names)))
            return Assignment(sequence, -1, perm)
        orders = self.orders()
        used = Counter(a.order_index for a in existing)
        if self.design == BETWEEN and self.order_scheme == RANDOM:
            k = len(names)
            cycle = (sequence - 1) // k
            shuffled = np.random.default_rng([self.seed, cycle]).permutation(k)
            in_cycle = Counter(a.order_index for a in existing if (a.sequence - 1) // k == cycle)
            free = [int(i) for i in shuffled if in_cycle[int(i)] == 0]
            index = free[0] if free else min(range(k), key=lambda i: (used[i], i))
            return Assignment(sequence, index, orders[index])
        index = min(range(len(orders)), key=lambda i: (used[i], i))
        return Assignment(sequence, index, orders[index])


def balance(design: StudyDesign, orders: Sequence[Sequence[str]]) -> dict[str, Any]:
    """How far a set of participants' orders is from balance.

    Per condition, how often it comes at each position; the carry-over pairs; and the
    imbalance: the largest minus the smallest count over positions (0 = balanced) and over
    carry-over pairs.
    """
    names = design.condition_names
    k = len(names) if design.design == WITHIN else 1
    by_position = {c: [0] * k for c in names}
    for order in orders:
        for pos, c in enumerate(order):
            if c in by_position and pos < k:
                by_position[c][pos] += 1
    cells = [n for counts in by_position.values() for n in counts]
    pairs = carryover_counts(orders)
    all_pairs = [pairs.get((a, b), 0) for a, b in itertools.permutations(names, 2)]
    return {
        "by_position": by_position,
        "position_imbalance": (max(cells) - min(cells)) if cells else 0,
        "carryover": dict(pairs),
        "carryover_imbalance": (max(all_pairs) - min(all_pairs))
        if design.design == WITHIN and all_pairs
        else 0,
    }


# -- loading ---------------------------------------------------------------------------
def study_path(name_or_path: str | Path) -> Path:
    """A study name (`personalities`) or a path to a TOML file."""
    return data_path(name_or_path, STUDY_DIR)


def _want(origin: str, key: str, value: Any, kind: type, allowed: str) -> Any:
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        raise StudyError(f"{origin}: {key} = {value!r} has the wrong type; allowed: {allowed}")
    return value


def _unknown(origin: str, where: str, got: Iterable[str], allowed: Sequence[str]) -> None:
    extra = sorted(set(got) - set(allowed))
    if extra:
        raise StudyError(f"{origin}: unknown key {where}{extra[0]}; allowed: {', '.join(allowed)}")


def _condition(origin: str, study: str, name: str, body: Any, base: str) -> Condition:
    where = f"conditions.{name}"
    if not isinstance(body, dict):
        raise StudyError(f"{origin}: [{where}] must be a table (extends and protocol keys)")
    extends = body.get("extends", base)
    _want(origin, f"{where}.extends", extends, str, "a protocol name or file")
    description = _want(origin, f"{where}.description", body.get("description", ""), str, "text")
    try:
        path = resolve_path(extends)
        if Path(str(extends)).suffix == ".toml" and not path.is_absolute() and origin:
            path = Path(origin).parent / extends
        protocol = load_protocol(path)
    except ProtocolError as exc:
        raise StudyError(f"{origin}: {where}.extends: {exc}") from None
    overrides: dict[str, Any] = {}
    for key, raw in body.items():
        if key in _CONDITION_KEYS:
            continue
        if key not in SCHEMA and key != "lam":
            raise StudyError(
                f"{origin}: unknown key {where}.{key}; allowed: extends, description, or a "
                "protocol key (see `colearn protocol show`)"
            )
        value = raw
        if isinstance(raw, dict):  # { value = ..., unit = "...", note = "..." }
            _unknown(origin, f"{where}.{key}.", raw, ("value", "unit", "source", "note"))
            if "value" not in raw:
                raise StudyError(f"{origin}: {where}.{key} has no value")
            if "unit" in raw and raw["unit"] != SCHEMA[key].unit:
                raise StudyError(
                    f"{origin}: {where}.{key} has unit {raw['unit']!r}; allowed: {SCHEMA[key].unit!r}"
                )
            value = raw["value"]
        if isinstance(value, str) and SCHEMA[key].kind is not str:
            raise StudyError(
                f"{origin}: {where}.{key} = {value!r} has the wrong type; allowed: "
                f"{SCHEMA[key].allowed(key)}"
            )
        overrides[key] = value
    try:
        variant = protocol.with_overrides(overrides, origin=f"{origin}: {where}")
    except ProtocolError as exc:
        raise StudyError(str(exc)) from None
    named = Protocol(f"{study}:{name}", variant.path, variant.values, variant.sources)
    return Condition(name, named, overrides, description)


def load_study(name_or_path: str | Path) -> StudyDesign:
    """Load and check a study file; every condition's protocol is validated."""
    path = study_path(name_or_path)
    origin = str(path)
    if not path.exists():
        shipped = ", ".join(sorted(p.stem for p in STUDY_DIR.glob("*.toml")))
        raise StudyError(f"{path}: no such study file; shipped studies: {shipped}")
    data = read_toml(path, STUDY_DIR, StudyError, "study")
    _unknown(origin, "", data, _TOP_KEYS)
    name = file_name(dict(data), origin, StudyError, "study", "personalities")
    design = data.get("design")
    if design not in DESIGNS:
        raise StudyError(f"{origin}: design = {design!r} is not allowed; allowed: within, between")
    target = _want(origin, "participants", data.get("participants"), int, "an integer >= 1")
    if target < 1:
        raise StudyError(f"{origin}: participants = {target} is out of range; allowed: 1 or more")
    scheme = data.get("order", LATIN if design == WITHIN else FIXED)
    if scheme not in ORDER_SCHEMES[design]:
        raise StudyError(
            f"{origin}: order = {scheme!r} is not allowed for a {design} design; allowed: "
            + ", ".join(ORDER_SCHEMES[design])
        )
    seed = _want(origin, "seed", data.get("seed", 1), int, "an integer")
    questionnaire = _want(
        origin,
        "questionnaire",
        data.get("questionnaire", "fluency-15"),
        str,
        "a questionnaire name",
    )
    from colearn_cli.core.questionnaire import QUESTIONNAIRE_DIR

    if not data_path(questionnaire, QUESTIONNAIRE_DIR).exists():
        shipped = ", ".join(sorted(p.stem for p in QUESTIONNAIRE_DIR.glob("*.toml")))
        raise StudyError(
            f"{origin}: questionnaire = {questionnaire!r} does not exist; shipped: {shipped}"
        )
    interview = _want(origin, "interview", data.get("interview", True), bool, "true or false")
    raw_conditions = data.get("conditions")
    if not isinstance(raw_conditions, dict) or not raw_conditions:
        raise StudyError(
            f"{origin}: no [conditions.NAME] tables; a study needs at least one condition"
        )
    if design == WITHIN and len(raw_conditions) < 2:
        raise StudyError(f"{origin}: a within design needs at least two conditions")
    conditions = tuple(
        _condition(origin, name, cname, body, "thesis") for cname, body in raw_conditions.items()
    )
    raw_blocks = data.get("blocks", {})
    if not isinstance(raw_blocks, dict):
        raise StudyError(f"{origin}: [blocks] must be a table of {', '.join(_BLOCK_KEYS)}")
    if design == BETWEEN and raw_blocks:
        raise StudyError(
            f"{origin}: [blocks] is for within designs; a between design runs its condition's sets"
        )
    _unknown(origin, "blocks.", raw_blocks, _BLOCK_KEYS)
    per = _want(
        origin, "blocks.per_condition", raw_blocks.get("per_condition", 1), int, "an integer, 1..10"
    )
    sets = _want(origin, "blocks.sets", raw_blocks.get("sets", 1), int, "an integer, 1..20")
    if not 1 <= per <= 10:
        raise StudyError(f"{origin}: blocks.per_condition = {per} is out of range; allowed: 1..10")
    if not 1 <= sets <= 20:
        raise StudyError(f"{origin}: blocks.sets = {sets} is out of range; allowed: 1..20")
    q_after = _want(
        origin, "blocks.questionnaire", raw_blocks.get("questionnaire", True), bool, "true or false"
    )
    learner = raw_blocks.get("learner", FRESH)
    if learner not in LEARNERS:
        raise StudyError(
            f"{origin}: blocks.learner = {learner!r} is not allowed; allowed: fresh, carry"
        )
    layouts = {(c.protocol.decomposition, c.protocol.initial_rows) for c in conditions}
    if len(layouts) > 1:
        raise StudyError(
            f"{origin}: the conditions need one Q-table layout (decomposition and initial_rows "
            "alike in every condition), so that blocks can be compared and carried over"
        )
    fixed: tuple[tuple[str, ...], ...] = ()
    if "orders" in data:
        if scheme != FIXED:
            raise StudyError(f"{origin}: orders is only for order = 'fixed'")
        fixed = _fixed_orders(origin, data["orders"], [c.name for c in conditions], design)
    elif scheme == FIXED:
        fixed = (
            tuple((c.name,) for c in conditions)
            if design == BETWEEN
            else (tuple(c.name for c in conditions),)
        )
    return StudyDesign(
        name=name,
        path=origin,
        design=design,
        conditions=conditions,
        participants=target,
        order_scheme=scheme,
        seed=seed,
        fixed_orders=fixed,
        blocks=Blocks(per, sets, q_after, learner),
        questionnaire=questionnaire,
        interview=interview,
        description=_want(origin, "description", data.get("description", ""), str, "text"),
    )


def _fixed_orders(
    origin: str, raw: Any, names: list[str], design: str
) -> tuple[tuple[str, ...], ...]:
    if design == BETWEEN:
        raise StudyError(
            f"{origin}: orders is for within designs; a between design cycles its groups"
        )
    if not isinstance(raw, list) or not raw:
        raise StudyError(
            f'{origin}: orders must be a list of orders, e.g. [["a", "b"], ["b", "a"]]'
        )
    out = []
    for i, order in enumerate(raw, start=1):
        if not isinstance(order, list) or sorted(order) != sorted(names):
            raise StudyError(
                f"{origin}: orders[{i}] = {order!r} is not an order of the conditions; allowed: "
                f"each of {', '.join(names)} exactly once"
            )
        out.append(tuple(order))
    return tuple(out)
