"""Plugs the asteroid game into a live run: the participant plays it, or a person watches a
simulated participant play it (`--game-view`).

`attach_game(run, ...)` takes a `runner.LiveRun` as `open_run` built it, starts a GameLink on
loopback and wires it in through the run's public parts only:

- the study's events: "episode_begin" starts the game's episode, "episode_end" shows the
  shared score, "committed" stores the episode's game events (store/game_events.py);
- play mode (a person plays, `--world ros`): the link is the world's `task_source`, so the
  secondary-task stage and a tracking failure come from the game; a game that disconnects
  mid-episode aborts the episode ("game disconnected") and pauses the set, and its return
  resumes the set if that pause was the game's;
- view mode (a simulated world): `GameViewWorld` forwards the simulated human's task status
  to the game screen at every instant the study sees.
"""

from __future__ import annotations

import threading
from typing import Any

from colearn_cli.core.signals import BUTTON, RUNNING, Signals, TaskStatus
from colearn_cli.core.world import Until, World
from colearn_cli.errors import UsageError
from colearn_cli.game.link import GAME_DISCONNECTED, LOOPBACK, GameLink
from colearn_cli.store.game_events import write_game_events

#: least world time between two view updates (the game animates the asteroid by itself)
VIEW_EVERY_S = 0.05


class GameViewWorld(World):
    """Wraps a simulated world: the same world, and every instant's task status is shown on
    a game in view mode (`display.show_status`, e.g. a GameLink or a GameApp feed)."""

    def __init__(self, inner: World, display: Any, protocol: Any) -> None:
        self.inner = inner
        self.display = display
        self.name = inner.name
        self.hold_seconds = float(protocol.hold_seconds)
        self.episode_seconds = float(protocol.episode_seconds)
        self.episode = 0
        self._t_reset = 0.0
        self._t_run: float | None = None
        self._last: tuple[float, TaskStatus] | None = None

    def __getattr__(self, name: str) -> Any:  # interrupt, human, ...: the inner world's
        return getattr(self.__dict__["inner"], name)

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
        hold = min(1.0, max(0.0, (sig.t - self._t_reset) / self.hold_seconds)) if self.hold_seconds > 0 else 1.0
        left = self.episode_seconds if self._t_run is None else max(0.0, self.episode_seconds - (sig.t - self._t_run))
        self.display.show_status(task, episode=self.episode,
                                 hold_fraction=hold if task.stage == BUTTON else 1.0, time_left=left)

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

    def start(self, action: str) -> None:
        self.inner.start(action)

    def signals(self) -> Signals:
        return self.inner.signals()

    def now(self) -> float:
        return self.inner.now()

    def end_episode(self, score: float) -> None:
        self.inner.end_episode(score)

    def stop(self) -> None:
        self.inner.stop()

    def close(self) -> None:
        self.inner.close()

    def state_dict(self) -> dict:
        return self.inner.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.inner.load_state_dict(state)


def attach_game(run: Any, *, port: int | None = None, view: bool = False, host: str = LOOPBACK) -> GameLink:
    """Start the game link for `run` (a LiveRun) and wire it in; returns the running link.

    Raises UsageError for play mode on a world that has no `task_source` (a simulated world's
    human plays the task itself there: watch it with view=True)."""
    world = run.world
    if not view and not hasattr(world, "task_source"):
        raise UsageError(
            f"--game-port: the game plays the secondary task of a real participant, which --world "
            f"{run.opts.world} does not have (its simulated human plays it); use --game-view to watch, or --world ros"
        )
    link = GameLink(run.protocol, port=run.protocol.game_port if port is None else port,
                    participant=run.pid, host=host)
    link.start_in_thread()
    viewer: GameViewWorld | None = None
    # Our abort must reach only the episode it is for: a world that calls link.check() may
    # abort that episode first, and an abort left pending would end the next one at once.
    episode_lock = threading.Lock()
    episode_open = {"yes": False}
    paused_by_game = {"yes": False}

    def dropped(mid_episode: bool) -> None:
        with episode_lock:
            if mid_episode and episode_open["yes"]:
                run.abort_episode(GAME_DISCONNECTED)
        if run.pause():
            paused_by_game["yes"] = True

    def episode_ended() -> None:
        with episode_lock:
            episode_open["yes"] = False
            control = getattr(run, "control", None)
            if control is not None and control.abort_cause == GAME_DISCONNECTED:
                control.take_abort()

    if view:
        viewer = GameViewWorld(world, link, run.protocol)
        run.world = run.study.world = viewer
    else:
        world.task_source = link

        def joined(_mode: str) -> None:
            if paused_by_game["yes"]:
                paused_by_game["yes"] = False
                run.start()

        link.on_disconnect(dropped)
        link.on_connect(joined)

    emit = run.study.emit

    def emit_with_game(kind: str, payload: dict[str, Any]) -> None:
        if emit is not None:
            emit(kind, payload)  # first the run's own bookkeeping (it marks the episode begun)
        if kind == "episode_begin":
            if viewer is not None:
                viewer.begin(int(payload["episode"]))
            with episode_lock:
                episode_open["yes"] = True
        elif kind == "episode_end":
            episode_ended()
        link.study_listener(kind, payload)
        if kind == "episode_begin" and not view and not link.connected:
            dropped(True)  # no game to play the episode: abort it and wait for the game
        if kind in ("committed", "episode_done"):
            events = link.drain()
            if events:
                with run.store.atomic():
                    write_game_events(run.store, events, participant=run.pid)

    run.study.emit = emit_with_game
    return link
