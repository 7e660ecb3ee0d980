"""The live run's coupling to the participant's asteroid game (`colearn run --world ros --game`).

The game's link is the ROS world's task source (`GameLink`); the run tells it every study
event, stores what it logged after each committed episode, refuses to start a set while the
game is away, pauses the set when the game goes away mid-episode, and goes on by itself when
the game comes back to a set that the game's loss paused.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from colearn_cli.game.inbound import GAME_DISCONNECTED as GAME_LOST_CAUSE
from colearn_cli.live import states as st

if TYPE_CHECKING:
    from colearn_cli.live.liverun import LiveRun

GAME_DISCONNECTED = "game_disconnected"  # the pause reason


def is_game_abort(end_cause: str) -> bool:
    """Whether an episode was aborted because the game was lost (its WorldError's cause)."""
    return GAME_LOST_CAUSE in end_cause


class GameCoupling:
    """One LiveRun's game link (None when the participant plays no game on a second terminal)."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        self.link = getattr(run.world, "game_link", None)
        if self.link is not None:
            self.link.on_disconnect(self.lost)
            self.link.on_connect(self.back)

    def refusal(self) -> str | None:
        """Why a set cannot start now (the game is not connected), else None."""
        if self.link is not None and not self.link.connected:
            return (
                f"the participant's game is not connected: colearn game --connect "
                f"127.0.0.1:{self.link.port}"
            )
        return None

    def wait_connected(self) -> None:
        """Headless: the first set starts once the participant's game is there."""
        if self.link is not None:
            self.run.forward("waiting_for_game", {"port": self.link.port})
            self.link.wait_connected()

    def lost(self, mid_episode: bool) -> None:
        """The participant's game went away: the world aborts the episode (the link raises in
        it); the set pauses once that episode is stored."""
        run = self.run
        with run.mutex:
            if mid_episode and run.machine.fire("game_lost"):
                run.control.running.clear()
                run.records.pending_pause = GAME_DISCONNECTED
        run.forward("state", {})

    def back(self, mode: str) -> None:
        """The game connected again: a set the game's loss paused goes on by itself."""
        run = self.run
        with run.mutex:
            resume = run.state == st.PAUSED and run.records.pause_reason == GAME_DISCONNECTED
        if resume:
            run.start()

    def episode_stored_aborted(self, end_cause: str, set_clock: Any) -> None:
        """(Under the run's lock, at commit.) An episode the game's loss aborted: no more
        episodes until it is back."""
        run = self.run
        if (
            run.state == st.RUNNING
            and is_game_abort(end_cause)
            and set_clock is not None
            and set_clock.left() > 0
        ):
            run.control.running.clear()
            run.machine.fire("game_lost")
            run.records.pending_pause = GAME_DISCONNECTED

    def tell(self, kind: str, payload: dict[str, Any]) -> None:
        """Every study event, to the game (its stage, score and clock follow the run's)."""
        if self.link is not None:
            self.link.study_listener(kind, payload)

    def store_events(self) -> None:
        """What the link logged since the last committed episode, into the store."""
        if self.link is not None:
            from colearn_cli.game.attach import store_new_game_events

            store_new_game_events(self.run.store, self.link, self.run.pid)

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
