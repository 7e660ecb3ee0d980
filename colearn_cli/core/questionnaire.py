"""The post-set questionnaire as data: loading, answer validation, reverse scoring, subscales (docs/method.md section 6)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from colearn_cli.core.datafile import data_path, read_toml
from colearn_cli.core.protocol import PROTOCOL_DIR

#: the questionnaires shipped with colearn (protocols/questionnaires/NAME.toml)
QUESTIONNAIRE_DIR = PROTOCOL_DIR / "questionnaires"
#: the thesis' questionnaire (thesis appendix C)
FLUENCY_15 = "fluency-15"


class QuestionnaireError(ValueError):
    """A questionnaire file is wrong; the message is one line naming the file, the key and what is allowed."""


class AnswerError(ValueError):
    """A set of answers is wrong; the message is one line naming the answer and what is allowed."""


@dataclass(frozen=True, slots=True)
class Scale:
    """The Likert scale: integers min..max, one label per point."""

    min: int
    max: int
    labels: tuple[str, ...]

    @property
    def points(self) -> tuple[int, ...]:
        return tuple(range(self.min, self.max + 1))

    def label(self, value: int) -> str:
        return self.labels[value - self.min]

    def reverse(self, value: int) -> int:
        """Reverse-scored value: 8 - x on the 1..7 scale (min + max - x in general)."""
        return self.min + self.max - value


@dataclass(frozen=True, slots=True)
class Subscale:
    key: str  # identifier used in the store and the export
    name: str  # the name as the thesis prints it


@dataclass(frozen=True, slots=True)
class Item:
    id: int  # 1-based, the item number of docs/method.md section 6
    text: str
    subscales: tuple[str, ...]  # Subscale keys
    reversed: bool


@dataclass(frozen=True, slots=True)
class Scores:
    """One participant's answers to one set's questionnaire, scored."""

    raw: tuple[int, ...]  # as answered, item order
    scored: tuple[int, ...]  # reversed items as 8 - x
    subscales: dict[str, float]  # subscale key -> mean of its scored items, subscale order
    overall: float  # mean of the subscale scores


@dataclass(frozen=True)
class Questionnaire:
    """A validated questionnaire: items, subscales and scale, with the version stored beside each answer."""

    name: str
    version: str
    title: str
    instructions: str
    scale: Scale
    subscales: tuple[Subscale, ...]
    items: tuple[Item, ...]
    source: str = ""
    path: str | None = None

    @property
    def n_items(self) -> int:
        return len(self.items)

    def allowed(self) -> str:
        return f"{self.n_items} integers {self.scale.min}..{self.scale.max} separated by commas"

    def items_of(self, subscale: str) -> tuple[Item, ...]:
        return tuple(item for item in self.items if subscale in item.subscales)

    def validate_answers(self, values: Sequence[Any] | Mapping[int, Any]) -> tuple[int, ...]:
        """Answers as a sequence in item order, or a mapping item id -> value; exactly one integer per item."""
        if isinstance(values, Mapping):
            missing = [item.id for item in self.items if item.id not in values]
            extra = sorted(set(values) - {item.id for item in self.items}, key=str)
            if extra:
                raise AnswerError(
                    f"answers name unknown item {extra[0]!r}; items are 1..{self.n_items}"
                )
            if missing:
                raise AnswerError(f"item {missing[0]} is unanswered; expected {self.allowed()}")
            values = [values[item.id] for item in self.items]
        values = list(values)
        for position, value in enumerate(values, start=1):
            self._check_value(position, value)
        if len(values) != self.n_items:
            raise AnswerError(f"got {len(values)} answers; expected {self.allowed()}")
        return tuple(int(v) for v in values)

    def _check_value(self, position: int, value: Any) -> None:
        lo, hi = self.scale.min, self.scale.max
        if isinstance(value, bool) or not isinstance(value, int):
            raise AnswerError(
                f"answer {position} is {value!r}, not an integer; allowed integers {lo}..{hi}"
            )
        if not lo <= value <= hi:
            raise AnswerError(
                f"answer {position} is {value}, outside the scale; allowed integers {lo}..{hi}"
            )

    def parse_answers(self, text: str) -> tuple[int, ...]:
        """The paper-form text `7,6,5,...` (commas, optional spaces) as validated answers."""
        if text is None or not text.strip():
            raise AnswerError(f"no answers given; expected {self.allowed()}")
        tokens = [token.strip() for token in text.split(",")]
        values: list[int] = []
        lo, hi = self.scale.min, self.scale.max
        for position, token in enumerate(tokens, start=1):
            if not token:
                raise AnswerError(f"answer {position} is empty; expected {self.allowed()}")
            if not (token.isascii() and token.isdigit()):
                raise AnswerError(
                    f"answer {position} is {token!r}, not an integer; allowed integers {lo}..{hi}"
                )
            values.append(int(token))
        return self.validate_answers(values)

    def score(self, answers: Sequence[Any] | Mapping[int, Any]) -> Scores:
        raw = self.validate_answers(answers)
        scored = tuple(
            self.scale.reverse(x) if item.reversed else x for item, x in zip(self.items, raw)
        )
        by_id = {item.id: x for item, x in zip(self.items, scored)}
        subscales = {
            sub.key: math.fsum(by_id[item.id] for item in self.items_of(sub.key))
            / len(self.items_of(sub.key))
            for sub in self.subscales
        }
        overall = math.fsum(subscales.values()) / len(subscales)
        return Scores(raw=raw, scored=scored, subscales=subscales, overall=overall)


def format_answers(answers: Sequence[int]) -> str:
    """The inverse of Questionnaire.parse_answers."""
    return ",".join(str(int(a)) for a in answers)


def questionnaire_path(name_or_path: str | Path) -> Path:
    """A shipped questionnaire by name (`fluency-15`) or a file path."""
    return data_path(name_or_path, QUESTIONNAIRE_DIR)


def load_questionnaire(name_or_path: str | Path = FLUENCY_15) -> Questionnaire:
    path = questionnaire_path(name_or_path)
    data = read_toml(path, QUESTIONNAIRE_DIR, QuestionnaireError, "questionnaire")
    return questionnaire_from_dict(data, where=str(path))


_TOP_KEYS = {"name", "version", "title", "instructions", "source", "scale", "subscales", "items"}
_ITEM_KEYS = {"id", "text", "subscales", "reversed"}


def questionnaire_from_dict(
    data: Mapping[str, Any], where: str = "<questionnaire>"
) -> Questionnaire:
    def fail(key: str, what: str) -> QuestionnaireError:
        return QuestionnaireError(f"{where}: {key}: {what}")

    def text_of(mapping: Mapping[str, Any], key: str, label: str, required: bool = True) -> str:
        value = mapping.get(key, None if required else "")
        if not isinstance(value, str) or (required and not value.strip()):
            raise fail(label, "must be a non-empty string" if required else "must be a string")
        return value

    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown key; allowed: {', '.join(sorted(_TOP_KEYS))}")
    name = text_of(data, "name", "name")
    version = text_of(data, "version", "version")
    title = text_of(data, "title", "title", required=False) or name
    instructions = text_of(data, "instructions", "instructions", required=False)
    source = text_of(data, "source", "source", required=False)

    scale_data = data.get("scale")
    if not isinstance(scale_data, Mapping):
        raise fail("scale", "missing table [scale] with min, max, labels")
    lo, hi, labels = scale_data.get("min"), scale_data.get("max"), scale_data.get("labels")
    if isinstance(lo, bool) or not isinstance(lo, int):
        raise fail("scale.min", "must be an integer")
    if isinstance(hi, bool) or not isinstance(hi, int):
        raise fail("scale.max", "must be an integer")
    if not lo < hi:
        raise fail("scale", f"min ({lo}) must be below max ({hi})")
    if (
        not isinstance(labels, list)
        or len(labels) != hi - lo + 1
        or not all(isinstance(x, str) and x for x in labels)
    ):
        raise fail(
            "scale.labels", f"must be {hi - lo + 1} non-empty strings, one per point {lo}..{hi}"
        )
    scale = Scale(lo, hi, tuple(labels))

    subs_data = data.get("subscales")
    if not isinstance(subs_data, list) or not subs_data:
        raise fail("subscales", "must be a non-empty list of {key, name} tables")
    subscales: list[Subscale] = []
    for i, sub in enumerate(subs_data):
        label = f"subscales[{i}]"
        if not isinstance(sub, Mapping) or set(sub) != {"key", "name"}:
            raise fail(label, "must be a table with exactly key and name")
        key = text_of(sub, "key", f"{label}.key")
        if not key.isidentifier():
            raise fail(f"{label}.key", f"{key!r} must be an identifier (letters, digits, _)")
        if any(s.key == key for s in subscales):
            raise fail(f"{label}.key", f"{key!r} appears twice")
        subscales.append(Subscale(key, text_of(sub, "name", f"{label}.name")))
    keys = [s.key for s in subscales]

    items_data = data.get("items")
    if not isinstance(items_data, list) or not items_data:
        raise fail("items", "must be a non-empty list of [[items]] tables")
    items: list[Item] = []
    for i, item in enumerate(items_data):
        label = f"items[{i}]"
        if not isinstance(item, Mapping):
            raise fail(label, "must be a table")
        unknown = sorted(set(item) - _ITEM_KEYS)
        if unknown:
            raise fail(
                f"{label}.{unknown[0]}", f"unknown key; allowed: {', '.join(sorted(_ITEM_KEYS))}"
            )
        item_id = item.get("id")
        if isinstance(item_id, bool) or item_id != i + 1:
            raise fail(f"{label}.id", f"must be {i + 1} (items numbered 1, 2, ... in order)")
        text = text_of(item, "text", f"{label}.text")
        subs = item.get("subscales")
        if not isinstance(subs, list) or not subs or not all(isinstance(s, str) for s in subs):
            raise fail(f"{label}.subscales", "must be a non-empty list of subscale keys")
        for s in subs:
            if s not in keys:
                raise fail(
                    f"{label}.subscales", f"unknown subscale {s!r}; allowed: {', '.join(keys)}"
                )
        if len(set(subs)) != len(subs):
            raise fail(f"{label}.subscales", "lists a subscale twice")
        rev = item.get("reversed")
        if not isinstance(rev, bool):
            raise fail(f"{label}.reversed", "must be true or false")
        items.append(Item(item_id, text, tuple(subs), rev))

    for sub in subscales:
        if not any(sub.key in item.subscales for item in items):
            raise fail(f"subscales.{sub.key}", "has no items")
    return Questionnaire(
        name=name,
        version=version,
        title=title,
        instructions=instructions,
        scale=scale,
        subscales=tuple(subscales),
        items=tuple(items),
        source=source,
        path=where,
    )
