"""The episode as the game link's runner side sees it: one state, one lock.

What the runner's world reads (`status()`), what the game's messages change (`apply`),
and what a lost connection means for the episode in progress (`lose_game`)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import replace

from colearn_cli.core.signals import BUTTON, DONE, RUNNING, TaskStatus
from colearn_cli.game import protocol as wire
from colearn_cli.game.protocol import Message


class EpisodeState:
    """Every field is read and written under `lock` (an RLock the link shares)."""

    def __init__(self, mono: Callable[[], float]) -> None:
        self._mono = mono
        self.lock = threading.RLock()
        self.connected = threading.Event()
        self.episode: int | None = None
        self.in_episode = False
        self.lost_mid_episode = False
        self.status = TaskStatus()
        self.lost_at: float | None = None  # runner's clock when tracking_lost arrived
        self.start_msg: Message | None = None  # the episode in progress's episode_start
        self.began: float | None = None  # peer clock when that episode_start went out
        self.held = False  # the button was pressed in the episode in progress

    def current_status(self) -> TaskStatus:
        status = self.status
        if not status.tracking and self.lost_at is not None and status.stage != DONE:
            status = replace(status, lost_for_s=max(0.0, self._mono() - self.lost_at))
        return status

    def begin(self, episode: int, start: Message, began: float) -> None:
        self.episode = episode
        self.in_episode = True
        self.lost_mid_episode = False
        self.held = False
        self.status = TaskStatus(stage=BUTTON, tracking=False, lost_for_s=0.0, failed=False)
        self.lost_at = None
        self.start_msg = start
        self.began = began

    def end(self, episode: int) -> None:
        if episode == self.episode:
            self.in_episode = False
            self.lost_mid_episode = False
            self.status = replace(self.status, stage=DONE)

    def waits_for_a_game(self) -> bool:
        """The episode in progress began without a game (or lost it before anything
        happened): it starts on the next game that says hello."""
        return self.in_episode and not self.lost_mid_episode and self.status.stage == BUTTON

    def apply(self, msg: Message) -> None:
        """A game's in-order, believable message for the episode in progress."""
        t = msg.type
        if not self.in_episode or msg.episode != self.episode:
            return
        if t == wire.BUTTON_HELD:
            self.held = True
        elif t == wire.BUTTON_RELEASED and msg["complete"]:
            self.status = replace(self.status, stage=RUNNING)
        elif t == wire.TRACKING_LOST:
            self.status = replace(self.status, tracking=False)
            self.lost_at = self._mono()
        elif t == wire.TRACKING_REGAINED:
            self.status = replace(self.status, tracking=True, lost_for_s=0.0)
            self.lost_at = None
        elif t == wire.TASK_FAILED:
            self.status = replace(self.status, failed=True, lost_for_s=float(msg["lost_for_s"]))

    def lose_game(self) -> tuple[bool, bool]:
        """The game went away: (begun, waiting). Lost only once the participant has begun
        the episode (pressed the button, or the clock runs); before that the episode waits
        for the game to come back, as one that began with no game does (and the world's
        reset, which may still be homing the arm, never sees an abort)."""
        begun = self.in_episode and (self.held or self.status.stage != BUTTON)
        if begun:
            self.lost_mid_episode = True
        return begun, self.in_episode and not begun
