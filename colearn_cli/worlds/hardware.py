"""Hardware profiles: the real robot's bridge, topics, poses, calibration and limits, as validated TOML data.

A profile (protocols/hardware/*.toml) says everything the ROS world needs to know about one
laboratory: where rosbridge listens, which topics carry which message types, the predetermined
poses of the seven actions, the calibration transform from the tracker's frame to the robot
base frame, the workspace box and the palm axis, the speed limits and the watchdog limits.
Every key is checked on load; a wrong one is reported in one line (file, key, allowed).
The keys themselves, with their defaults and ranges, are in worlds/hardware_schema.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from colearn_cli.core.datafile import data_path, file_name, read_toml
from colearn_cli.worlds.hardware_schema import (
    ARM_COMMAND_TYPES,
    ARM_STATE_TYPES,
    GLOVE_POSE_TYPES,
    GRASP_TYPES,
    HAND_COMMAND_TYPES,
    HAND_STATE_TYPES,
    JOINT_COMMAND_TYPES,
    JOINT_STATE_TYPES,
    POSE_TYPES,
    SCHEMA,
    SECTIONS,
    WRENCH_TYPES,
    Key,
    normalise_type,
)

__all__ = [
    "ARM_COMMAND_TYPES",
    "ARM_STATE_TYPES",
    "GLOVE_POSE_TYPES",
    "GRASP_TYPES",
    "HAND_COMMAND_TYPES",
    "HAND_STATE_TYPES",
    "HARDWARE_DIR",
    "JOINT_COMMAND_TYPES",
    "JOINT_STATE_TYPES",
    "POSE_TYPES",
    "SCHEMA",
    "SECTIONS",
    "WRENCH_TYPES",
    "HardwareError",
    "HardwareProfile",
    "Key",
    "Section",
    "default_profile",
    "joint_command",
    "load_hardware",
    "normalise_type",
    "profile_from_dict",
    "resolve_hardware_path",
]

HARDWARE_DIR = Path(__file__).resolve().parents[2] / "protocols" / "hardware"


class HardwareError(ValueError):
    """A hardware profile is wrong; the message is one line naming file, key and what is allowed."""


def _fail(origin: str, key: str, value: Any, why: str) -> HardwareError:
    return HardwareError(f"{origin}: {key} = {value!r} {why}; allowed: {SCHEMA[key].allowed()}")


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x))


def _coerce(key: str, raw: Any, origin: str) -> Any:
    spec = SCHEMA[key]
    kind = spec.kind
    if kind == "bool":
        if not isinstance(raw, bool):
            raise _fail(origin, key, raw, "has the wrong type")
        return raw
    if kind == "str":
        if not isinstance(raw, str):
            raise _fail(origin, key, raw, "has the wrong type")
        if not raw:
            if spec.optional:
                return raw
            raise _fail(origin, key, raw, "is empty")
        if spec.choices and raw not in spec.choices:
            raise _fail(origin, key, raw, "is not allowed")
        if spec.types and normalise_type(raw) not in spec.types:
            raise _fail(origin, key, raw, "is not a message type colearn speaks")
        return raw
    if kind in ("int", "float"):
        if not _number(raw) or (kind == "int" and float(raw) != int(raw)):
            raise _fail(origin, key, raw, "has the wrong type")
        value = int(raw) if kind == "int" else float(raw)
        if (spec.lo is not None and value < spec.lo) or (spec.hi is not None and value > spec.hi):
            raise _fail(origin, key, raw, "is out of range")
        return value
    if kind == "names":
        if not isinstance(raw, list) or not raw or not all(isinstance(x, str) and x for x in raw):
            raise _fail(origin, key, raw, "has the wrong type")
        return list(raw)
    if not isinstance(raw, list):
        raise _fail(origin, key, raw, "has the wrong type")
    if kind == "joints":
        if not raw and spec.optional:
            return []
        if len(raw) != 7 or not all(_number(x) for x in raw):
            raise _fail(origin, key, raw, "has the wrong shape")
        return [float(x) for x in raw]
    if kind == "vec3":
        if len(raw) != 3 or not all(_number(x) for x in raw):
            raise _fail(origin, key, raw, "has the wrong shape")
        return [float(x) for x in raw]
    if kind == "quat":
        if len(raw) != 4 or not all(_number(x) for x in raw):
            raise _fail(origin, key, raw, "has the wrong shape")
        norm = math.sqrt(sum(float(x) ** 2 for x in raw))
        if abs(norm - 1.0) > 1e-3:
            raise _fail(origin, key, raw, f"has norm {norm:.4f}")
        # renormalise only what needs it, so that a profile written back reads back the same
        return [float(x) / norm for x in raw] if abs(norm - 1.0) > 1e-9 else [float(x) for x in raw]
    if kind == "mat3":
        if len(raw) != 3 or not all(
            isinstance(r, list) and len(r) == 3 and all(_number(x) for x in r) for r in raw
        ):
            raise _fail(origin, key, raw, "has the wrong shape")
        m = [[float(x) for x in r] for r in raw]
        for i in range(3):
            for j in range(3):
                dot = sum(m[i][k] * m[j][k] for k in range(3))
                if abs(dot - (1.0 if i == j else 0.0)) > 1e-3:
                    raise _fail(origin, key, raw, "is not orthonormal")
        det = (
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        )
        if det < 0:
            raise _fail(origin, key, raw, "is a reflection (determinant -1)")
        return m
    raise AssertionError(kind)  # pragma: no cover - the schema only holds the kinds above


def joint_command(profile: HardwareProfile) -> bool:
    """Whether set-points are joint positions (then the poses need their *_joints values)."""
    return normalise_type(profile.arm.command_type) in JOINT_COMMAND_TYPES


def _check_relations(values: dict[str, Any], origin: str) -> None:
    lo, hi = values["calibration.workspace_lo"], values["calibration.workspace_hi"]
    if not all(a < b for a, b in zip(lo, hi)):
        raise HardwareError(
            f"{origin}: calibration.workspace_lo = {lo} is not below calibration.workspace_hi = {hi}; "
            "allowed: lo < hi on every axis"
        )
    axis = values["calibration.palm_axis"]
    if math.sqrt(sum(x * x for x in axis)) < 1e-6:
        raise HardwareError(
            f"{origin}: calibration.palm_axis = {axis} is zero; allowed: a non-zero vector"
        )
    rlo, rhi = values["poses.reach_lo"], values["poses.reach_hi"]
    if not all(a <= b for a, b in zip(rlo, rhi)):
        raise HardwareError(
            f"{origin}: poses.reach_lo = {rlo} is above poses.reach_hi = {rhi}; allowed: lo <= hi on every axis"
        )
    if values["watchdog.pause_after_s"] >= values["watchdog.quiet_limit_s"]:
        raise HardwareError(
            f"{origin}: watchdog.pause_after_s = {values['watchdog.pause_after_s']:g} is not below "
            f"watchdog.quiet_limit_s = {values['watchdog.quiet_limit_s']:g}; allowed: a pause "
            "shorter than the quiet limit (the set-points pause before the watchdog trips)"
        )
    command = normalise_type(values["arm.command_type"])
    if (
        values["arm.driver"] == "iiwa_stack"
        and command not in JOINT_COMMAND_TYPES
        and command != "geometry_msgs/PoseStamped"
    ):
        raise HardwareError(
            f"{origin}: arm.command_type = {values['arm.command_type']!r} but iiwa_stack's "
            "Cartesian command topic has always been geometry_msgs/PoseStamped (its state and "
            "wrench changed type in 2019, not the command); allowed: geometry_msgs/PoseStamped"
        )
    if command in JOINT_COMMAND_TYPES:
        if values["poses.follow_hand"]:
            raise HardwareError(
                f"{origin}: poses.follow_hand = true but arm.command_type = {values['arm.command_type']!r} "
                "sends joint positions (colearn solves no inverse kinematics); allowed: false"
            )
        for name in ("home", "handover", "drop", "serve"):
            key = f"poses.{name}_joints"
            if not values[key]:
                raise HardwareError(
                    f"{origin}: {key} is empty but arm.command_type = {values['arm.command_type']!r} "
                    "sends joint positions; allowed: a list of 7 joint angles in rad"
                )
    if (
        values["glove.source"] == "natnet"
        and values["glove.natnet_data_port"] == 0
        and values["glove.natnet_multicast"]
    ):
        raise HardwareError(
            f"{origin}: glove.natnet_data_port = 0 with multicast; allowed: the port Motive streams to (1511)"
        )


@dataclass(frozen=True)
class Section:
    """One [section] of a profile with attribute access to its keys."""

    values: dict[str, Any]

    def __getattr__(self, key: str) -> Any:
        try:
            return self.__dict__["values"][key]
        except KeyError:
            raise AttributeError(key) from None


@dataclass(frozen=True)
class HardwareProfile:
    """A validated hardware profile. `profile.arm.command_topic`, `profile["arm.command_topic"]`."""

    name: str
    path: str | None
    values: dict[str, Any] = field(default_factory=dict)
    description: str = ""

    def __getattr__(self, section: str) -> Section:
        if section in SECTIONS:
            prefix = section + "."
            return Section(
                {
                    k[len(prefix) :]: v
                    for k, v in self.__dict__["values"].items()
                    if k.startswith(prefix)
                }
            )
        raise AttributeError(section)

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def with_values(self, updates: dict[str, Any], origin: str = "update") -> HardwareProfile:
        """A copy with some `section.key` values replaced, each validated like a file's."""
        values = dict(self.values)
        for key, raw in updates.items():
            if key not in SCHEMA:
                raise HardwareError(f"{origin}: unknown key {key!r}; allowed: {', '.join(SCHEMA)}")
            values[key] = _coerce(key, raw, origin)
        _check_relations(values, origin)
        return replace(self, values=values)

    def to_toml(self) -> str:
        """The profile as TOML, one commented key a line, in schema order."""
        out = [f"name = {_toml(self.name)}"]
        if self.description:
            out.append(f"description = {_toml(self.description)}")
        for section in SECTIONS:
            out.append(f"\n[{section}]")
            for key, spec in SCHEMA.items():
                if spec.section == section:
                    out.append(f"# {spec.doc}")
                    out.append(f"{key.split('.', 1)[1]} = {_toml(self.values[key])}")
        return "\n".join(out) + "\n"


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    return repr(v)


def updated_toml(text: str, values: dict[str, Any]) -> str:
    """The profile TOML `text` with some `section.key` values replaced, every comment, blank
    line and key order kept (tomlkit round-trips them); the values must be validated already."""
    import tomlkit  # noqa: PLC0415 - only calibrate writes profiles

    doc = tomlkit.parse(text)
    for full, value in values.items():
        section, key = full.split(".", 1)
        if section not in doc:
            doc[section] = tomlkit.table()
        doc[section][key] = value  # type: ignore[index]
    return tomlkit.dumps(doc)


def resolve_hardware_path(name_or_path: str | Path) -> Path:
    """A shipped profile name (`iiwa_stack`) or a path to a TOML file."""
    return data_path(name_or_path, HARDWARE_DIR)


def load_hardware(name_or_path: str | Path) -> HardwareProfile:
    """Load and validate a hardware profile; unknown or wrong keys give one line each."""
    path = resolve_hardware_path(name_or_path)
    origin = str(path)
    data = read_toml(path, HARDWARE_DIR, HardwareError, "hardware profile")
    name = file_name(data, origin, HardwareError, "hardware profile", "mylab")
    return profile_from_dict(data, origin=origin, path=str(path), default_name=name)


def profile_from_dict(
    data: dict[str, Any],
    origin: str = "profile",
    path: str | None = None,
    default_name: str = "custom",
) -> HardwareProfile:
    """A profile from nested TOML-like data (sections of keys); missing keys take their defaults."""
    data = dict(data)
    name = data.pop("name", default_name)
    description = data.pop("description", "")
    values = {k: spec.default for k, spec in SCHEMA.items()}
    for section, body in data.items():
        if section not in SECTIONS:
            raise HardwareError(
                f"{origin}: unknown section [{section}]; allowed: {', '.join(SECTIONS)}"
            )
        if not isinstance(body, dict):
            raise HardwareError(f"{origin}: [{section}] must be a table of keys")
        for key, raw in body.items():
            full = f"{section}.{key}"
            if full not in SCHEMA:
                allowed = [k.split(".", 1)[1] for k, s in SCHEMA.items() if s.section == section]
                raise HardwareError(
                    f"{origin}: unknown key {full}; allowed in [{section}]: {', '.join(allowed)}"
                )
            values[full] = _coerce(full, raw, origin)
    _check_relations(values, origin)
    return HardwareProfile(name=str(name), path=path, values=values, description=str(description))


def default_profile() -> HardwareProfile:
    """The schema's defaults (an iiwa_stack laboratory on localhost), for tests and templates."""
    return profile_from_dict({}, origin="defaults", default_name="defaults")
