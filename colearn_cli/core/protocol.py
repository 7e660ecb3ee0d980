"""Study protocols: every value with its unit and source, loaded from TOML data and validated."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from colearn_cli.core.datafile import data_path, read_toml

# The protocols shipped with colearn live beside the package (the repository's protocols/).
PROTOCOL_DIR = Path(__file__).resolve().parents[2] / "protocols"

THESIS = "thesis"
DEFAULT = "default"
SOURCES = (THESIS, DEFAULT)


class ProtocolError(ValueError):
    """A protocol file or override is wrong; the message is one line naming file, key and range."""


@dataclass(frozen=True)
class Spec:
    """What one protocol key may hold."""

    section: str
    kind: type  # int, float, bool, str, list
    unit: str
    source: str
    default: Any
    lo: float | None = None  # inclusive bounds unless open_lo / open_hi
    hi: float | None = None
    open_lo: bool = False
    open_hi: bool = False
    choices: tuple[str, ...] | None = None
    doc: str = ""

    def allowed(self, key: str) -> str:
        if self.choices:
            return f"one of {', '.join(self.choices)}"
        if self.kind is bool:
            return "true or false"
        if self.kind is list:
            return "a list of 3 numbers"
        lo = "" if self.lo is None else f"{self.lo:g} {'<' if self.open_lo else '<='} "
        hi = "" if self.hi is None else f" {'<' if self.open_hi else '<='} {self.hi:g}"
        kind = "an integer" if self.kind is int else "a number"
        return f"{kind}, {lo}{key}{hi}" if (lo or hi) else kind


def _s(section: str, kind: type, unit: str, source: str, default: Any, doc: str, **kw: Any) -> Spec:
    return Spec(section, kind, unit, source, default, doc=doc, **kw)


#: every protocol key; names are unique across sections so `--vary lambda=0` needs no section
SCHEMA: dict[str, Spec] = {
    # study: the sets and the episodes (METHOD.md section 1)
    "sets": _s("study", int, "count", THESIS, 4, "sets per participant", lo=1, hi=20),
    "set_seconds": _s(
        "study", float, "s", THESIS, 600.0, "length of one set", lo=0, open_lo=True, hi=7200
    ),
    "episode_seconds": _s(
        "study",
        float,
        "s",
        THESIS,
        20.0,
        "episode clock, from button release",
        lo=0,
        open_lo=True,
        hi=600,
    ),
    "reset_seconds": _s(
        "study",
        float,
        "s",
        DEFAULT,
        12.0,
        "robot back home with the object between episodes",
        lo=0,
        hi=600,
    ),
    # the secondary task (METHOD.md section 1, thesis III-B.2)
    "hold_seconds": _s(
        "task", float, "s", DEFAULT, 3.0, "button held until the loading bar fills", lo=0, hi=60
    ),
    "track_grace_seconds": _s(
        "task", float, "s", DEFAULT, 1.0, "asteroid lost for longer fails the episode", lo=0, hi=60
    ),
    "asteroid_speed": _s(
        "task",
        float,
        "screen/s",
        DEFAULT,
        0.12,
        "asteroid speed, fractions of the screen width per second",
        lo=0,
        open_lo=True,
        hi=5,
    ),
    "track_radius": _s(
        "task",
        float,
        "screen",
        DEFAULT,
        0.08,
        "pointer within this distance of the asteroid counts as tracking",
        lo=0,
        open_lo=True,
        hi=1,
    ),
    "hold_key": _s("task", str, "key", DEFAULT, "space", "the game's button: a key name, or mouse"),
    "game_port": _s(
        "task",
        int,
        "port",
        DEFAULT,
        8765,
        "loopback port the runner listens on for the game",
        lo=1024,
        hi=65535,
    ),
    # rewards (METHOD.md section 5)
    "success_reward": _s(
        "reward",
        float,
        "points",
        THESIS,
        10.0,
        "terminal reward of a success, before the seconds left",
        lo=0,
        hi=1000,
    ),
    "failure_reward": _s(
        "reward", float, "points", THESIS, -10.0, "terminal reward of a failure", lo=-1000, hi=0
    ),
    "step_penalty": _s(
        "reward", float, "points", THESIS, -1.0, "reward of every action", lo=-100, hi=0
    ),
    "reward": _s(
        "reward",
        str,
        "mode",
        THESIS,
        "shared",
        "shared: success + seconds left; binary: no time bonus",
        choices=("shared", "binary"),
    ),
    # the learner (METHOD.md section 5)
    "decomposition": _s(
        "learning",
        bool,
        "flag",
        THESIS,
        True,
        "phase-decomposed tables (false: the flat 112-value table)",
    ),
    "initial_rows": _s(
        "learning", bool, "flag", THESIS, True, "the initial state as one extra row in every phase"
    ),
    "alpha": _s("learning", float, "1", DEFAULT, 0.3, "learning rate", lo=0, open_lo=True, hi=1),
    "gamma": _s("learning", float, "1", DEFAULT, 0.9, "discount factor", lo=0, hi=1),
    "lambda": _s("learning", float, "1", DEFAULT, 0.8, "eligibility trace decay", lo=0, hi=1),
    "q_init": _s("learning", float, "points", DEFAULT, 0.0, "initial Q-values", lo=-1000, hi=1000),
    "initial_preference": _s(
        "learning",
        float,
        "points",
        DEFAULT,
        0.0,
        "initial P_s = Q(approach, s, drop) - Q(approach, s, serve) in every approach row"
        " (positive: starts preferring drop; half added to drop, half taken from serve)",
        lo=-100,
        hi=100,
    ),
    # exploration (METHOD.md section 5, equation 6)
    "epsilon_start": _s(
        "exploration", float, "1", THESIS, 1.0, "exploration rate of the first episode", lo=0, hi=1
    ),
    "epsilon_decay": _s(
        "exploration", float, "1", THESIS, 0.9, "gamma_e", lo=0, open_lo=True, hi=1
    ),
    "epsilon_floor": _s("exploration", float, "1", THESIS, 0.2, "lowest epsilon", lo=0, hi=1),
    "epsilon_cap": _s(
        "exploration",
        float,
        "1",
        THESIS,
        0.5,
        "highest epsilon after the initial decay",
        lo=0,
        hi=1,
    ),
    "epsilon_rule": _s(
        "exploration",
        str,
        "rule",
        DEFAULT,
        "text",
        "text: success exploits more; as_printed: equation 6 as printed",
        choices=("text", "as_printed"),
    ),
    # the robot (METHOD.md sections 2-3)
    "decision_timeout_s": _s(
        "robot",
        float,
        "s",
        DEFAULT,
        2.0,
        "a wait ends after this long without a change",
        lo=0,
        open_lo=True,
        hi=60,
    ),
    "displacement_m": _s(
        "robot",
        float,
        "m",
        DEFAULT,
        0.03,
        "end-effector displacement that counts as a pull",
        lo=0,
        open_lo=True,
        hi=0.5,
    ),
    "partial_closure": _s(
        "robot",
        float,
        "1",
        DEFAULT,
        0.5,
        "hand closure after open_partial (1 closed, 0 open)",
        lo=0,
        open_lo=True,
        hi=1,
        open_hi=True,
    ),
    # the robot's manner: what a condition such as a patient or an impatient robot changes
    "motion_speed": _s(
        "robot",
        float,
        "1",
        DEFAULT,
        1.0,
        "arm and hand speed as a fraction of the world's nominal speed (never above it)",
        lo=0,
        open_lo=True,
        hi=1,
    ),
    "set_off_s": _s(
        "robot",
        float,
        "s",
        DEFAULT,
        0.0,
        "go_to_human begins no earlier than this into the episode clock (0: at once)",
        lo=0,
        hi=60,
    ),
    "hold_open_s": _s(
        "robot",
        float,
        "s",
        DEFAULT,
        0.0,
        "at the handover pose the hand stays closed at least this long before it may open",
        lo=0,
        hi=60,
    ),
    "workspace_lo": _s(
        "robot",
        list,
        "m",
        DEFAULT,
        [0.35, -0.35, 0.55],
        "workspace box, lower corner, robot base frame",
    ),
    "workspace_hi": _s(
        "robot",
        list,
        "m",
        DEFAULT,
        [0.85, 0.35, 1.15],
        "workspace box, upper corner, robot base frame",
    ),
    # simulated humans
    "human_tick_s": _s(
        "human",
        float,
        "s",
        DEFAULT,
        0.05,
        "how often a simulated human is asked in stepped worlds",
        lo=0.001,
        hi=1,
    ),
    # what follows each set
    "questionnaire": _s(
        "after",
        str,
        "name",
        THESIS,
        "fluency-15",
        "questionnaire after each set (protocols/questionnaires/NAME.toml)",
    ),
    "interview": _s("after", bool, "flag", THESIS, True, "the interview after the last set"),
}

SECTIONS = tuple(dict.fromkeys(spec.section for spec in SCHEMA.values()))


@dataclass(frozen=True)
class Protocol:
    """A validated study protocol. Attribute names are the SCHEMA keys (lambda is `lam`)."""

    name: str = "thesis"
    path: str | None = None
    values: dict[str, Any] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)

    def __getattr__(self, key: str) -> Any:
        if key == "lam":
            key = "lambda"
        try:
            return self.__dict__["values"][key]
        except KeyError:
            raise AttributeError(key) from None

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def with_overrides(self, overrides: dict[str, Any], origin: str = "override") -> Protocol:
        """A copy with some keys replaced; each value validated like a file's."""
        values = dict(self.values)
        sources = dict(self.sources)
        for raw_key, raw in overrides.items():
            key = _resolve_key(raw_key, origin)
            values[key] = _coerce(key, raw, origin, from_text=True)
            sources[key] = origin
        _check_relations(values, origin)
        return replace(self, values=values, sources=sources)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.values)

    def to_toml(self) -> str:
        """The protocol as a self-describing TOML document (value, unit, source per key)."""
        out = [f'name = "{self.name}"']
        for section in SECTIONS:
            out.append(f"\n[{section}]")
            for key, spec in SCHEMA.items():
                if spec.section != section:
                    continue
                out.append(
                    f'{key} = {{ value = {_toml_value(self.values[key])}, unit = "{spec.unit}", '
                    f'source = "{self.sources.get(key, spec.source)}" }}'
                )
        return "\n".join(out) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _resolve_key(raw_key: str, origin: str) -> str:
    key = raw_key.split(".")[-1] if "." in raw_key else raw_key
    if key == "lam":
        key = "lambda"
    if key not in SCHEMA:
        raise ProtocolError(f"{origin}: unknown key {raw_key!r}; allowed keys: {', '.join(SCHEMA)}")
    if "." in raw_key and raw_key.split(".")[0] != SCHEMA[key].section:
        raise ProtocolError(
            f"{origin}: key {raw_key!r} belongs in section [{SCHEMA[key].section}], not [{raw_key.split('.')[0]}]"
        )
    return key


def _parse_text(key: str, raw: str) -> Any:
    """A value given as text on the command line (`--vary lambda=0,0.8`)."""
    spec = SCHEMA[key]
    text = raw.strip()
    if spec.kind is bool:
        if text.lower() in ("true", "1", "yes", "on"):
            return True
        if text.lower() in ("false", "0", "no", "off"):
            return False
        return text
    if spec.kind in (int, float):
        try:
            return int(text) if spec.kind is int and text.lstrip("-").isdigit() else float(text)
        except ValueError:
            return text
    if spec.kind is list:
        try:
            return [float(x) for x in text.strip("[]").split(";")]
        except ValueError:
            return text
    return text


def _coerce(key: str, raw: Any, origin: str, from_text: bool = False) -> Any:
    """Validate one value; `from_text` parses command-line text ("0.8", "true") first."""
    spec = SCHEMA[key]
    where = f"{origin}: {spec.section}.{key}"
    if from_text and isinstance(raw, str) and spec.kind is not str:
        raw = _parse_text(key, raw)
    if spec.kind is bool:
        if not isinstance(raw, bool):
            raise ProtocolError(f"{where} = {raw!r} has the wrong type; allowed: true or false")
        return raw
    if spec.kind is str:
        if not isinstance(raw, str):
            raise ProtocolError(
                f"{where} = {raw!r} has the wrong type; allowed: {spec.allowed(key)}"
            )
        if spec.choices and raw not in spec.choices:
            raise ProtocolError(f"{where} = {raw!r} is not allowed; allowed: {spec.allowed(key)}")
        if not spec.choices and not raw:
            raise ProtocolError(f"{where} is empty; allowed: a non-empty text")
        return raw
    if spec.kind is list:
        if (
            not isinstance(raw, list)
            or len(raw) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in raw)
        ):
            raise ProtocolError(
                f"{where} = {raw!r} has the wrong type; allowed: a list of 3 numbers"
            )
        return [float(x) for x in raw]
    # numbers
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ProtocolError(f"{where} = {raw!r} has the wrong type; allowed: {spec.allowed(key)}")
    if spec.kind is int:
        if isinstance(raw, float) and not raw.is_integer():
            raise ProtocolError(
                f"{where} = {raw!r} has the wrong type; allowed: {spec.allowed(key)}"
            )
        value: Any = int(raw)
    else:
        value = float(raw)
        if not math.isfinite(value):
            raise ProtocolError(f"{where} = {raw!r} is not finite; allowed: {spec.allowed(key)}")
    bad_lo = spec.lo is not None and (value <= spec.lo if spec.open_lo else value < spec.lo)
    bad_hi = spec.hi is not None and (value >= spec.hi if spec.open_hi else value > spec.hi)
    if bad_lo or bad_hi:
        raise ProtocolError(f"{where} = {raw!r} is out of range; allowed: {spec.allowed(key)}")
    return value


def _check_relations(values: dict[str, Any], origin: str) -> None:
    if values["epsilon_floor"] > values["epsilon_cap"]:
        raise ProtocolError(
            f"{origin}: exploration.epsilon_floor = {values['epsilon_floor']} is above "
            f"epsilon_cap = {values['epsilon_cap']}; allowed: epsilon_floor <= epsilon_cap"
        )
    lo, hi = values["workspace_lo"], values["workspace_hi"]
    if not all(a < b for a, b in zip(lo, hi)):
        raise ProtocolError(
            f"{origin}: robot.workspace_lo = {lo} is not below robot.workspace_hi = {hi} on every axis"
        )


def _entry(key: str, raw: Any, origin: str) -> tuple[Any, str]:
    """A file entry is `key = value` or `key = { value = ..., unit = "...", source = "..." }`."""
    spec = SCHEMA[key]
    where = f"{origin}: {spec.section}.{key}"
    if not isinstance(raw, dict):
        return _coerce(key, raw, origin), DEFAULT if spec.source == DEFAULT else spec.source
    unknown = set(raw) - {"value", "unit", "source", "note"}
    if unknown:
        raise ProtocolError(
            f"{where} has unknown field {sorted(unknown)[0]!r}; allowed: value, unit, source, note"
        )
    if "value" not in raw:
        raise ProtocolError(
            f'{where} has no value; allowed: {{ value = ..., unit = "{spec.unit}", source = "thesis|default" }}'
        )
    if "unit" in raw and raw["unit"] != spec.unit:
        raise ProtocolError(f"{where} has unit {raw['unit']!r}; allowed: {spec.unit!r}")
    source = raw.get("source", spec.source)
    if source not in SOURCES:
        raise ProtocolError(f"{where} has source {source!r}; allowed: thesis or default")
    return _coerce(key, raw["value"], origin), source


def resolve_path(name_or_path: str | Path) -> Path:
    """A protocol name (`thesis`, `quick`) or a path to a TOML file."""
    return data_path(name_or_path, PROTOCOL_DIR)


def load_protocol(name_or_path: str | Path = THESIS, _seen: tuple[Path, ...] = ()) -> Protocol:
    """Load and validate a protocol file; `extends = "thesis"` starts from another protocol."""
    path = resolve_path(name_or_path)
    origin = str(path)
    data = read_toml(path, PROTOCOL_DIR, ProtocolError, "protocol")
    name = data.pop("name", path.stem)
    data.pop("description", None)
    extends = data.pop("extends", None)
    if extends is not None:
        base_path = (
            resolve_path(extends) if Path(str(extends)).suffix != ".toml" else path.parent / extends
        )
        if base_path.resolve() in _seen:
            raise ProtocolError(f"{origin}: extends {extends!r} in a loop")
        base = load_protocol(base_path, _seen + (path.resolve(),))
        values, sources = dict(base.values), dict(base.sources)
    else:
        values = {k: spec.default for k, spec in SCHEMA.items()}
        sources = {k: spec.source for k, spec in SCHEMA.items()}
    for section, body in data.items():
        if section not in SECTIONS:
            raise ProtocolError(
                f"{origin}: unknown section [{section}]; allowed: {', '.join(SECTIONS)}"
            )
        if not isinstance(body, dict):
            raise ProtocolError(f"{origin}: [{section}] must be a table of keys")
        for key, raw in body.items():
            if key not in SCHEMA or SCHEMA[key].section != section:
                allowed = [k for k, s in SCHEMA.items() if s.section == section]
                raise ProtocolError(
                    f"{origin}: unknown key {section}.{key}; allowed in [{section}]: {', '.join(allowed)}"
                )
            values[key], sources[key] = _entry(key, raw, origin)
    _check_relations(values, origin)
    return Protocol(name=str(name), path=str(path), values=values, sources=sources)


def protocol_from_dict(values: dict[str, Any], name: str = "custom") -> Protocol:
    """A protocol from plain values (flat keys), e.g. stored with a run; validated."""
    base = Protocol(
        name=name,
        values={k: spec.default for k, spec in SCHEMA.items()},
        sources={k: spec.source for k, spec in SCHEMA.items()},
    )
    return base.with_overrides(values, origin=name)
