"""Study protocols: every value with its unit and source, loaded from TOML data and validated.

The keys, units, sources and ranges are in core/protocol_schema.py (`SCHEMA`); this module
loads a protocol file (or a dict, or overrides) against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from colearn_cli.core.datafile import data_path, file_name, read_toml
from colearn_cli.core.protocol_schema import DEFAULT, SCHEMA, SECTIONS, SOURCES, THESIS, Spec

__all__ = [
    "DEFAULT",
    "PROTOCOL_DIR",
    "SCHEMA",
    "SECTIONS",
    "SOURCES",
    "THESIS",
    "Protocol",
    "ProtocolError",
    "Spec",
    "load_protocol",
    "protocol_from_dict",
    "resolve_path",
]

# The protocols shipped with colearn live beside the package (the repository's protocols/).
PROTOCOL_DIR = Path(__file__).resolve().parents[2] / "protocols"


class ProtocolError(ValueError):
    """A protocol file or override is wrong; the message is one line naming file, key and range."""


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
    if not data:
        raise ProtocolError(
            f'{origin}: the file is empty; a protocol names itself (name = "...") and '
            'says what it changes (e.g. extends = "thesis" and a [study] table)'
        )
    name = file_name(data, origin, ProtocolError, "protocol", "quick")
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
