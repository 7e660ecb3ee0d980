"""What the runner believes of a game's message: every value range-checked before it is
acted on. `parse` (protocol.py) already refused what is not a finite number of the right
type; this refuses what is a number but cannot be true:

- the times: a game's `t_mono` never goes backwards on one connection, and both stamps are
  near the runner's clocks (on one machine both ends read the same `time.monotonic()`):
  at most `CLOCK_BEHIND_S` old and `CLOCK_AHEAD_S` in the future, `t_wall` within
  `WALL_SLACK_S`;
- `held_s` (button_released) is within the hold: not negative, at least the protocol's
  `hold_seconds` when the bar was full and less when it was not, and no longer than the
  episode has been going (since its `episode_start` went out, give or take CLOCK_BEHIND_S);
- `lost_for_s` (tracking_regained, task_failed) is within the episode: not negative, no
  longer than the episode has been going, and for task_failed no longer than
  `episode_seconds`.

A refused message comes back as a Violation of kind `out_of_range`; the link logs it (as
`refused`) and ignores it: it changes no state and the conversation's order checker never
sees it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Final

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.game import protocol as wire
from colearn_cli.game.protocol import Message, Violation

CLOCK_BEHIND_S: Final = 5.0  # a game's stamp may be this old when it arrives
CLOCK_AHEAD_S: Final = 1.0  # and this far in the future
WALL_SLACK_S: Final = 300.0  # wall clocks may step (NTP); only absurd stamps are refused
HOLD_SLACK_S: Final = 0.05  # the game rounds held_s to 1e-4 s and samples its key at frame rate
OUT_OF_RANGE: Final = "out_of_range"


class ValueGuard:
    """The checks of one connection (it remembers the game's last `t_mono`)."""

    def __init__(
        self,
        settings: TaskSettings,
        *,
        mono: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self.settings = settings
        self._mono, self._wall = mono, wall
        self.last_t_mono: float | None = None

    def check(self, msg: Message, episode_began: float | None) -> Violation | None:
        """None if `msg` may be believed; `episode_began` is when (on this guard's monotonic
        clock) the episode in progress's episode_start went out, None if none is."""
        now = self._mono()
        problem = self._times(msg, now) or self._values(msg, now, episode_began)
        if problem is not None:
            return Violation(OUT_OF_RANGE, f"{msg.type}.{problem}", _raw(msg))
        self.last_t_mono = msg.t_mono
        return None

    def _times(self, msg: Message, now: float) -> str | None:
        t = msg.t_mono
        if self.last_t_mono is not None and t < self.last_t_mono:
            return f"t_mono = {t:g} goes back from {self.last_t_mono:g}; allowed: never backwards"
        if not now - CLOCK_BEHIND_S <= t <= now + CLOCK_AHEAD_S:
            return (
                f"t_mono = {t:g} is {t - now:+.3g} s from the runner's clock; allowed: "
                f"-{CLOCK_BEHIND_S:g} to +{CLOCK_AHEAD_S:g} s"
            )
        wall = self._wall()
        if abs(msg.t_wall - wall) > WALL_SLACK_S:
            return (
                f"t_wall = {msg.t_wall:g} is {msg.t_wall - wall:+.3g} s from the runner's "
                f"clock; allowed: within {WALL_SLACK_S:g} s"
            )
        return None

    def _values(self, msg: Message, now: float, began: float | None) -> str | None:
        s = self.settings
        # how long the episode can have been going when the game stamped this message (with
        # the clocks' tolerance: the two ends' stamps are compared)
        going = None if began is None else max(0.0, msg.t_mono - began) + CLOCK_BEHIND_S
        if msg.type == wire.BUTTON_RELEASED:
            held = float(msg["held_s"])
            if msg["complete"]:
                lo, hi = s.hold_seconds - HOLD_SLACK_S, going
            else:
                lo, hi = 0.0, s.hold_seconds + HOLD_SLACK_S
                hi = hi if going is None else min(hi, going)
            return _within("held_s", held, max(0.0, lo), hi)
        if msg.type in (wire.TRACKING_REGAINED, wire.TASK_FAILED):
            hi = going
            if msg.type == wire.TASK_FAILED:
                cap = s.episode_seconds + HOLD_SLACK_S
                hi = cap if hi is None else min(hi, cap)
            return _within("lost_for_s", float(msg["lost_for_s"]), 0.0, hi)
        return None


def _within(name: str, value: float, lo: float, hi: float | None) -> str | None:
    if value < lo or (hi is not None and value > hi):
        top = "" if hi is None else f" to {hi:.4g}"
        return f"{name} = {value:.6g}; allowed: {lo:.4g}{top} s"
    return None


def _raw(msg: Message) -> str:
    text = msg.encode().decode("utf-8").strip()
    return text if len(text) <= 120 else text[:120] + "..."
