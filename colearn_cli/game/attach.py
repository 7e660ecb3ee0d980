"""Shows a simulated participant on the asteroid game: `colearn run --game-view`.

A live participant's game is wired by the runner itself (`colearn run --world ros --game`,
runner.py: the link is the ROS world's task_source). For a simulated world, whose human
plays its own secondary task, `attach_game_view(run)` takes the `runner.LiveRun` that
`open_run` built, starts a GameLink on loopback and wires it in through the run's public
parts only:

- `GameViewWorld` wraps the run's world and forwards the simulated human's task status to
  the game screen (`colearn game --connect HOST:PORT --view`) at every instant the study sees;
- the study's events: "episode_begin" starts the game's episode, "episode_end" shows the
  shared score, and after each "committed" the episode's game events are stored
  (store/game_events.py).
"""

from __future__ import annotations

from typing import Any

from colearn_cli.core.signals import BUTTON, RUNNING, Signals, TaskStatus
from colearn_cli.core.world import Until, World, WorldWrapper
from colearn_cli.errors import EnvironmentFailure, UsageError
from colearn_cli.game.link import LOOPBACK, GameLink
from colearn_cli.store.game_events import write_game_events

#: least world time between two view updates (the game animates the asteroid by itself)
VIEW_EVERY_S = 0.05


class GameViewWorld(WorldWrapper):
    """Wraps a simulated world: the same world, and every instant's task status is shown on
    a game in view mode (`display.show_status`, e.g. a GameLink or a GameApp feed)."""

    def __init__(self, inner: World, display: Any, protocol: Any) -> None:
        super().__init__(inner)
        self.display = display
        self.hold_seconds = float(protocol.hold_seconds)
        self.episode_seconds = float(protocol.episode_seconds)
        self.episode = 0
        self._t_reset = 0.0
        self._t_run: float | None = None
        self._last: tuple[float, TaskStatus] | None = None

    def begin(self, episode: int) -> None:
        self.episode = episode

    def _show(self, sig: Signals) -> None:
        task = sig.task
        if task.stage == RUNNING and self._t_run is None:
            self._t_run = sig.t
        last = self._last
        if last is not None and last[1] == task and sig.t - last[0] < VIEW_EVERY_S:
            return
        self._last = (sig.t, task)
        hold = (
            min(1.0, max(0.0, (sig.t - self._t_reset) / self.hold_seconds))
            if self.hold_seconds > 0
            else 1.0
        )
        left = (
            self.episode_seconds
            if self._t_run is None
            else max(0.0, self.episode_seconds - (sig.t - self._t_run))
        )
        self.display.show_status(
            task,
            episode=self.episode,
            hold_fraction=hold if task.stage == BUTTON else 1.0,
            time_left=left,
        )

    def reset(self) -> Signals:
        sig = self.inner.reset()
        self._t_reset, self._t_run, self._last = sig.t, None, None
        self._show(sig)
        return sig

    def advance(self, until: Until, timeout: float) -> Signals:
        def shown(sig: Signals) -> bool:
            self._show(sig)
            return until(sig)

        sig = self.inner.advance(shown, timeout)
        self._show(sig)
        return sig


def attach_game_view(run: Any, *, port: int | None = None, host: str = LOOPBACK) -> GameLink:
    """Start a game link for `run` (a LiveRun of a simulated world) that shows its simulated
    participant on a view-mode game; returns the running link (close it after the run)."""
    if getattr(run.world, "game_link", None) is not None:
        raise UsageError(
            "--game-view shows a simulated participant; this run already has a live participant's game (--game)"
        )
    link = GameLink(
        run.protocol,
        port=run.protocol.game_port if port is None else port,
        participant=run.pid,
        host=host,
    )
    try:
        link.start_in_thread()
    except OSError as exc:  # the port is another program's: the machine, not the command
        raise EnvironmentFailure(
            f"--game-view cannot listen on {host}:{link.port} ({exc.strerror or exc})"
        ) from None
    viewer = GameViewWorld(run.world, link, run.protocol)
    run.world = run.study.world = viewer
    emit = run.study.emit

    def emit_with_game(kind: str, payload: dict[str, Any]) -> None:
        if emit is not None:
            emit(kind, payload)  # first the run's own bookkeeping
        if kind == "episode_begin":
            viewer.begin(int(payload["episode"]))
        link.study_listener(kind, payload)
        if kind in ("committed", "episode_done"):
            store_new_game_events(run.store, link, run.pid)

    run.study.emit = emit_with_game
    return link


def store_new_game_events(store: Any, link: GameLink, participant: str) -> int:
    """Store what the link logged since the last call (after an episode is committed)."""
    events = link.drain()
    if not events:
        return 0
    with store.atomic():
        return write_game_events(store, events, participant=participant)
