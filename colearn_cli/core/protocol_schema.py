"""The protocol's schema: every key a study protocol may hold, with its unit, source and range.

`SCHEMA` is the one list of protocol values (docs/method.md's numbers, each with where it comes
from); core/protocol.py loads TOML files against it and reports a value out of range in one
line that names the key, the file and what is allowed (`Spec.allowed`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

THESIS = "thesis"
DEFAULT = "default"
SOURCES = (THESIS, DEFAULT)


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
    # study: the sets and the episodes (docs/method.md section 1)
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
        18.0,
        "robot back home with the object between episodes",
        lo=0,
        hi=600,
    ),
    # the secondary task (docs/method.md section 1, thesis III-B.2)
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
    # rewards (docs/method.md section 5)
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
    # the learner (docs/method.md section 5)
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
    "td_sign": _s(
        "learning",
        str,
        "rule",
        DEFAULT,
        "standard",
        "standard: delta = target - Q; as_printed: delta = Q - target (equation 4b as printed,"
        " diverging: values move away from their targets)",
        choices=("standard", "as_printed"),
    ),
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
    # exploration (docs/method.md section 5, equation 6)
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
    # the robot (docs/method.md sections 2-3)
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
