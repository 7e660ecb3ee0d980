"""The game's wire protocol: JSON lines between the runner and `colearn game`, version 1.

Every message is one UTF-8 JSON object on one line, at most `MAX_LINE` bytes::

    {"v": 1, "type": "button_released", "t_mono": 5021.33, "t_wall": 1781380000.12,
     "episode": 3, "complete": true, "held_s": 3.02}

`t_mono` is when the event happened on the sender's `time.monotonic()` (on one machine both
ends share that clock), `t_wall` the same instant on `time.time()`. `parse()` never raises:
anything wrong comes back as a `Violation` naming what, and the receiver logs and ignores it.
`OrderChecker` tracks the conversation's stage and reports messages that make no sense in it
(a button release before any episode, a second hello, a result for another episode).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from typing import Any, Final

VERSION: Final = 1
MAX_LINE: Final = 64 * 1024

GAME: Final = "game"
RUNNER: Final = "runner"
PLAY: Final = "play"
VIEW: Final = "view"  # the game only shows what the runner sends (a simulated human plays)

# Message types (the task events keep the names core/asteroid.py gives them).
HELLO: Final = "hello"
EPISODE_START: Final = "episode_start"
BUTTON_HELD: Final = "button_held"
BUTTON_RELEASED: Final = "button_released"
TRACKING_LOST: Final = "tracking_lost"
TRACKING_REGAINED: Final = "tracking_regained"
TASK_FAILED: Final = "task_failed"
TASK_STATUS: Final = "task_status"
EPISODE_RESULT: Final = "episode_result"
PAUSE: Final = "pause"
RESUME: Final = "resume"
BYE: Final = "bye"

OUTCOMES: Final = ("success", "failure", "aborted")
STAGES: Final = ("button", "running", "done")

# A field's kind: "int" (not bool), "num" (int or float, finite, not bool), "bool", "str", "obj".
_REQUIRED: Final[dict[str, dict[str, str]]] = {
    HELLO: {"role": "str"},
    EPISODE_START: {"episode": "int", "seed": "int"},
    BUTTON_HELD: {"episode": "int"},
    BUTTON_RELEASED: {"episode": "int", "complete": "bool", "held_s": "num"},
    TRACKING_LOST: {"episode": "int"},
    TRACKING_REGAINED: {"episode": "int", "lost_for_s": "num"},
    TASK_FAILED: {"episode": "int", "lost_for_s": "num"},
    TASK_STATUS: {
        "episode": "int",
        "stage": "str",
        "tracking": "bool",
        "lost_for_s": "num",
        "failed": "bool",
    },
    EPISODE_RESULT: {"episode": "int", "outcome": "str", "score": "num"},
    PAUSE: {},
    RESUME: {},
    BYE: {},
}
_OPTIONAL: Final[dict[str, dict[str, str]]] = {
    HELLO: {"mode": "str", "name": "str", "settings": "obj", "participant": "str"},
    EPISODE_START: {"set": "int", "participant": "str"},
    TASK_STATUS: {"hold_fraction": "num", "time_left": "num"},
    EPISODE_RESULT: {"seconds_left": "num", "reason": "str"},
    PAUSE: {"reason": "str"},
    BYE: {"reason": "str"},
}
_CHOICES: Final[dict[tuple[str, str], tuple[str, ...]]] = {
    (HELLO, "role"): (GAME, RUNNER),
    (HELLO, "mode"): (PLAY, VIEW),
    (EPISODE_RESULT, "outcome"): OUTCOMES,
    (TASK_STATUS, "stage"): STAGES,
}
#: who may send each type
SENDERS: Final[dict[str, tuple[str, ...]]] = {
    HELLO: (GAME, RUNNER),
    EPISODE_START: (RUNNER,),
    BUTTON_HELD: (GAME,),
    BUTTON_RELEASED: (GAME,),
    TRACKING_LOST: (GAME,),
    TRACKING_REGAINED: (GAME,),
    TASK_FAILED: (GAME,),
    TASK_STATUS: (RUNNER,),
    EPISODE_RESULT: (RUNNER,),
    PAUSE: (RUNNER,),
    RESUME: (RUNNER,),
    BYE: (GAME, RUNNER),
}
TYPES: Final = tuple(_REQUIRED)
_ENVELOPE: Final = ("v", "type", "t_mono", "t_wall")


@dataclass(frozen=True)
class Message:
    """One valid message: its type, its two timestamps and its other fields."""

    type: str
    t_mono: float
    t_wall: float
    body: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.body[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.body.get(key, default)

    @property
    def episode(self) -> int | None:
        return self.body.get("episode")

    def as_dict(self) -> dict[str, Any]:
        return {
            "v": VERSION,
            "type": self.type,
            "t_mono": self.t_mono,
            "t_wall": self.t_wall,
            **self.body,
        }

    def encode(self) -> bytes:
        return encode(self)


@dataclass(frozen=True)
class Violation:
    """Why a line or a message was not accepted; `kind` is one of the VIOLATIONS."""

    kind: str
    detail: str
    raw: str = ""

    def __str__(self) -> str:
        return f"{self.kind}: {self.detail}"


VIOLATIONS: Final = (
    "too_long",
    "not_utf8",
    "not_json",
    "not_object",
    "version",
    "unknown_type",
    "missing_field",
    "wrong_type",
    "bad_value",
    "out_of_order",
)


def make(
    type_: str, t_mono: float | None = None, t_wall: float | None = None, **body: Any
) -> Message:
    """A message stamped now (or at the given instants); checked like a received one."""
    msg = Message(
        type_,
        time.monotonic() if t_mono is None else float(t_mono),
        time.time() if t_wall is None else float(t_wall),
        body,
    )
    checked = validate(msg.as_dict())
    if isinstance(checked, Violation):
        raise ValueError(f"cannot send {type_}: {checked}")
    return checked


def encode(msg: Message) -> bytes:
    return (json.dumps(msg.as_dict(), separators=(",", ":"), allow_nan=False) + "\n").encode(
        "utf-8"
    )


def _short(raw: str | bytes, n: int = 120) -> str:
    text = raw.decode("utf-8", "replace") if isinstance(raw, (bytes, bytearray)) else raw
    return text if len(text) <= n else text[:n] + "..."


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not JSON")


def parse(line: bytes | str) -> Message | Violation:
    """One line of the wire as a Message, or the Violation that says what is wrong with it."""
    try:
        return _parse(line)
    except Exception as exc:  # the parser must never take the runner down
        return Violation("not_json", f"unreadable line ({type(exc).__name__})", _short(line))


def _parse(line: bytes | str) -> Message | Violation:
    if isinstance(line, (bytes, bytearray)):
        if len(line) > MAX_LINE:
            return Violation(
                "too_long", f"line of {len(line)} bytes; allowed: at most {MAX_LINE}", _short(line)
            )
        try:
            text = bytes(line).decode("utf-8")
        except UnicodeDecodeError:
            return Violation("not_utf8", "line is not UTF-8", _short(line))
    else:
        text = line
        if len(text) > MAX_LINE:
            return Violation(
                "too_long",
                f"line of {len(text)} characters; allowed: at most {MAX_LINE}",
                _short(text),
            )
    text = text.strip()
    if not text:
        return Violation("not_json", "empty line", "")
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:
        return Violation("not_json", f"not JSON ({str(exc)[:80]})", _short(text))
    if not isinstance(data, dict):
        return Violation("not_object", f"a JSON {type(data).__name__}, not an object", _short(text))
    return validate(data, _short(text))


def _kind_ok(kind: str, value: Any) -> bool:
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "num":
        return (
            isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        )
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "str":
        return isinstance(value, str)
    if kind == "obj":
        return isinstance(value, dict)
    return False


_KIND_NAMES: Final = {
    "int": "an integer",
    "num": "a finite number",
    "bool": "true or false",
    "str": "a string",
    "obj": "an object",
}


def validate(data: dict[str, Any], raw: str = "") -> Message | Violation:
    """A decoded JSON object as a Message, or a Violation (version, type, fields)."""
    if "v" not in data:
        return Violation("version", "no version field 'v'; allowed: 1", raw)
    if data["v"] != VERSION or isinstance(data["v"], bool):
        return Violation("version", f"version {data['v']!r}; allowed: {VERSION}", raw)
    type_ = data.get("type")
    if not isinstance(type_, str):
        return Violation(
            "missing_field" if type_ is None else "wrong_type", "field 'type' must be a string", raw
        )
    if type_ not in _REQUIRED:
        return Violation(
            "unknown_type", f"type {_short(type_, 40)!r}; allowed: {', '.join(TYPES)}", raw
        )
    for name in ("t_mono", "t_wall"):
        if name not in data:
            return Violation("missing_field", f"{type_} has no field {name!r}", raw)
        if not _kind_ok("num", data[name]):
            return Violation(
                "wrong_type",
                f"{type_}.{name} = {_short(repr(data[name]), 40)}; allowed: a finite number",
                raw,
            )
    body: dict[str, Any] = {}
    for name in _REQUIRED[type_]:
        if name not in data:
            return Violation("missing_field", f"{type_} has no field {name!r}", raw)
    for name, kind in (_REQUIRED[type_] | _OPTIONAL.get(type_, {})).items():
        if name not in data:
            continue
        value = data[name]
        if not _kind_ok(kind, value):
            return Violation(
                "wrong_type",
                f"{type_}.{name} = {_short(repr(value), 40)}; allowed: {_KIND_NAMES[kind]}",
                raw,
            )
        choices = _CHOICES.get((type_, name))
        if choices and value not in choices:
            return Violation(
                "bad_value",
                f"{type_}.{name} = {_short(repr(value), 40)}; allowed: {', '.join(choices)}",
                raw,
            )
        if kind == "int" and name == "episode" and value < 1:
            return Violation("bad_value", f"{type_}.episode = {value}; allowed: 1 or more", raw)
        body[name] = value
    # fields this version does not know are ignored, so a newer minor sender still talks to us
    return Message(type_, float(data["t_mono"]), float(data["t_wall"]), body)


# -- the order of a conversation ------------------------------------------------------
NO_HELLO: Final = "no_hello"
IDLE: Final = "idle"  # greeted, no episode in progress
BUTTON: Final = "button"
RUNNING: Final = "running"
FAILED: Final = "failed"  # the task failed; waiting for the runner's result
DONE: Final = "done"


@dataclass
class OrderChecker:
    """The stage of one conversation, seen from one end (`me` is GAME or RUNNER).

    Feed it every message: `received(msg)` checks an incoming one against the stage and
    applies it only if it fits (else returns the out-of-order Violation); `sent(msg)` applies
    an outgoing one. Each end then ignores what the checker rejects.
    """

    me: str
    stage: str = NO_HELLO
    episode: int | None = None
    held: bool = False
    tracking: bool = False  # like the game's judge: not tracking until the asteroid is found
    peer_hello: bool = False
    my_hello: bool = False
    paused: bool = False

    def received(self, msg: Message) -> Violation | None:
        peer = RUNNER if self.me == GAME else GAME
        problem = self._problem(msg, peer)
        if problem is not None:
            return Violation("out_of_order", problem, _short(json.dumps(msg.as_dict())))
        self._apply(msg)
        return None

    def sent(self, msg: Message) -> None:
        self._apply(msg)

    def _problem(self, msg: Message, sender: str) -> str | None:
        t = msg.type
        if sender not in SENDERS[t]:
            return f"{t} comes from the {SENDERS[t][0]}, not the {sender}"
        if t == BYE:
            return None
        if t == HELLO:
            if self.peer_hello:
                return "a second hello on the same connection"
            if msg["role"] != sender:
                return f"hello says role {msg['role']!r} but comes from the {sender}"
            return None
        if not self.peer_hello:
            return f"{t} before hello"
        if t in (PAUSE, RESUME, EPISODE_START, TASK_STATUS):
            return None
        if self.episode is None or self.stage in (IDLE, NO_HELLO):
            return f"{t} with no episode in progress"
        if msg.episode != self.episode:
            return f"{t} for episode {msg.episode} during episode {self.episode}"
        if t == EPISODE_RESULT:
            return "a second result for the episode" if self.stage == DONE else None
        if self.stage == DONE:
            return f"{t} after the episode's result"
        if t == BUTTON_HELD:
            if self.stage != BUTTON:
                return f"button_held in stage {self.stage}"
            if self.held:
                return "button_held while the button is already held"
        elif t == BUTTON_RELEASED:
            if self.stage != BUTTON or not self.held:
                return "button_released without button_held"
        elif t == TRACKING_LOST:
            if not self.tracking:
                return "tracking_lost while already lost"
        elif t == TRACKING_REGAINED:
            if self.tracking:
                return "tracking_regained while tracking"
        elif t == TASK_FAILED:
            if self.stage != RUNNING:
                return f"task_failed in stage {self.stage}"
        return None

    def _apply(self, msg: Message) -> None:
        t = msg.type
        if t == HELLO:
            if msg["role"] == self.me:
                self.my_hello = True
            else:
                self.peer_hello = True
            if self.stage == NO_HELLO:
                self.stage = IDLE
        elif t == EPISODE_START:
            self.episode = msg.episode
            self.stage = BUTTON
            self.held = False
            self.tracking = False
        elif t == BUTTON_HELD:
            self.held = True
        elif t == BUTTON_RELEASED:
            self.held = False
            if msg["complete"]:
                self.stage = RUNNING
        elif t == TRACKING_LOST:
            self.tracking = False
        elif t == TRACKING_REGAINED:
            self.tracking = True
        elif t == TASK_FAILED:
            self.stage = FAILED
        elif t == EPISODE_RESULT:
            self.stage = DONE
        elif t == PAUSE:
            self.paused = True
        elif t == RESUME:
            self.paused = False

    @property
    def in_episode(self) -> bool:
        """An episode has started and has no result yet."""
        return self.episode is not None and self.stage in (BUTTON, RUNNING, FAILED)
