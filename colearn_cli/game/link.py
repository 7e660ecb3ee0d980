"""The runner's end of the game link over loopback TCP: `GameLink`.

The runner's side is what a live World reads: `GameLink.status()` is the participant's
TaskStatus as the game last reported it (a `task_source`). The link also sends each
episode's start and result, logs every message and connection event with monotonic and
wall-clock timestamps (`events_for(episode)`, one dict a row, the columns of
`EVENT_COLUMNS`), and notices a game that goes away in the middle of an episode:
the runner aborts the episode and pauses the set (`abort_cause()`, `on_disconnect`,
or `check()` raising GameDisconnected, a WorldError). A game that connects again is
greeted afresh and gets the next episode.

The link runs on an asyncio loop: the caller's (`await link.start()`, e.g. inside the Textual
console) or its own thread (`link.start_in_thread()`, for a synchronous study loop). Every
public method other than start/aclose may be called from any thread.

Its parts: server.py (the socket, the one slot, hello deadline and limits), framing.py
(lines and the rate), guard.py (the range of every value a game sends), events.py (the
bounded event log); the game's end is client.py (`GameClient`, re-exported here).
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.core.signals import TaskStatus
from colearn_cli.core.world import WorldError
from colearn_cli.game import protocol as wire
from colearn_cli.game.client import GameClient
from colearn_cli.game.episode import EpisodeState
from colearn_cli.game.events import EVENT_COLUMNS, SUPPRESSED, EventLog
from colearn_cli.game.inbound import (
    CONNECTED,
    DISCONNECTED,
    GAME_DISCONNECTED,
    INVALID,
    OUT_OF_ORDER,
    REFUSED,
    REJECTED,
    Inbound,
    log_event,
)
from colearn_cli.game.protocol import RUNNER, VIEW, Message
from colearn_cli.game.server import LinkServer

__all__ = [
    "CONNECTED",
    "DISCONNECTED",
    "EVENT_COLUMNS",
    "GAME_DISCONNECTED",
    "INVALID",
    "NO_GAME",
    "OUT_OF_ORDER",
    "REFUSED",
    "REJECTED",
    "SUPPRESSED",
    "GameClient",
    "GameDisconnected",
    "GameLink",
    "LinkState",
]

LOOPBACK: Final = "127.0.0.1"

# Event types the link adds to the message types (wire.TYPES); inbound.py logs most.
NO_GAME: Final = "no_game"  # an episode began with no game connected: it waits for one


class GameDisconnected(WorldError):
    """The game went away during an episode: abort the episode and pause the set."""

    def __init__(self, cause: str = GAME_DISCONNECTED) -> None:
        super().__init__(cause)


def parse_address(text: str) -> tuple[str, int]:
    """`HOST:PORT` (or just `PORT`) as (host, port); ValueError with one line if not."""
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host, port_text = LOOPBACK, text
    host = host.strip("[]") or LOOPBACK
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(
            f"--connect {text!r}: the port is not a number; allowed: HOST:PORT, e.g. 127.0.0.1:8765"
        ) from None
    if not 1 <= port <= 65535:
        raise ValueError(f"--connect {text!r}: port {port} is out of range; allowed: 1..65535")
    return host, port


@dataclass(frozen=True)
class LinkState:
    """What a display needs to know about the link; reading it never raises."""

    connected: bool
    mode: str | None  # the connected game's mode: play or view
    episode: int | None
    in_episode: bool
    status: TaskStatus
    disconnected_mid_episode: bool


class GameLink:
    """The runner's end: a TCP server on loopback that one game at a time joins.

    `mono`/`wall` stamp what the runner logs and sends; `peer_mono`/`peer_wall` are the
    clocks a game's stamps are checked against (the machine's, which both ends share)."""

    def __init__(
        self,
        settings: TaskSettings | Any,
        *,
        port: int,
        host: str = LOOPBACK,
        participant: str = "",
        mono: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
        peer_mono: Callable[[], float] = time.monotonic,
        peer_wall: Callable[[], float] = time.time,
    ) -> None:
        self.settings = (
            settings if isinstance(settings, TaskSettings) else TaskSettings.from_mapping(settings)
        )
        self.participant = participant
        self.mono, self.wall = mono, wall
        self.peer_mono, self.peer_wall = peer_mono, peer_wall
        self.ep = EpisodeState(mono)
        self.server = LinkServer(self, host, port)
        self.log = EventLog(participant)
        self.inbound = Inbound(self)
        self._on_disconnect: list[Callable[[bool], None]] = []
        self._on_connect: list[Callable[[str], None]] = []

    # -- lifecycle (server.py) ----------------------------------------------------------
    @property
    def host(self) -> str:
        return self.server.host

    @property
    def port(self) -> int:
        return self.server.port

    @port.setter
    def port(self, value: int) -> None:
        self.server.port = value

    async def start(self) -> int:
        """Listen; returns the port (useful with port=0 in tests)."""
        return await self.server.start()

    async def aclose(self) -> None:
        bye = wire.make(wire.BYE, self.mono(), self.wall(), reason="runner closing")
        if self.server.slot is not None:
            self.log_event(bye, RUNNER)
        await self.server.aclose(bye)

    def start_in_thread(self, timeout: float = 5.0) -> int:
        """Run the link on its own loop in a daemon thread; returns the port."""
        return self.server.start_in_thread(timeout)

    def close(self) -> None:
        """Stop a link started with start_in_thread()."""
        self.server.close()

    # -- what the runner reads ----------------------------------------------------
    @property
    def connected(self) -> bool:
        return self.ep.connected.is_set()

    def wait_connected(self, timeout: float | None = None) -> bool:
        """Block until a game has said hello (from a thread other than the link's)."""
        return self.ep.connected.wait(timeout)

    def status(self) -> TaskStatus:
        """The participant's secondary task now, as the game last reported it (the World's
        task_source). Never raises; see `check()` and `abort_cause()` for a lost game."""
        with self.ep.lock:
            return self.ep.current_status()

    def reset(self) -> None:
        """The TaskSource hook a World calls at reset; the episode itself begins with
        `begin_episode` (or the study's "episode_begin" event, see `study_listener`)."""
        return None

    def abort_cause(self) -> str | None:
        """ "game disconnected" while the episode in progress has lost its game, else None
        (poll it with the study's abort: the episode is then kept as aborted)."""
        with self.ep.lock:
            return GAME_DISCONNECTED if self.ep.in_episode and self.ep.lost_mid_episode else None

    def check(self) -> None:
        """Raise GameDisconnected (a WorldError) if the episode in progress lost its game."""
        if self.abort_cause() is not None:
            raise GameDisconnected()

    def on_disconnect(self, callback: Callable[[bool], None]) -> None:
        """`callback(mid_episode)` when the game goes away (on the link's thread): abort the
        episode and pause the set when `mid_episode` is true."""
        self._on_disconnect.append(callback)

    def on_connect(self, callback: Callable[[str], None]) -> None:
        """`callback(mode)` when a game has said hello (again): the set may resume."""
        self._on_connect.append(callback)

    def state(self) -> LinkState:
        with self.ep.lock:
            slot = self.server.slot
            return LinkState(
                self.connected,
                slot.mode if slot is not None and self.connected else None,
                self.ep.episode,
                self.ep.in_episode,
                self.ep.current_status(),
                self.ep.in_episode and self.ep.lost_mid_episode,
            )

    # -- what the runner says -------------------------------------------------------
    def begin_episode(self, episode: int, seed: int, set_number: int | None = None) -> None:
        """A new episode: the game resets to its button stage with this asteroid seed.

        With no game connected the episode waits in its button stage: the game gets it as
        soon as it connects (the runner's world sees the button stage until then)."""
        body: dict[str, Any] = {"episode": episode, "seed": seed}
        if set_number is not None:
            body["set"] = set_number
        if self.participant:
            body["participant"] = self.participant
        start = wire.make(wire.EPISODE_START, self.mono(), self.wall(), **body)
        with self.ep.lock:
            self.ep.begin(episode, start, self.peer_mono())
            if not self.connected:
                self.log_event(NO_GAME, "link", cause="no game connected; the episode waits for it")
            self._post(start)

    def end_episode(
        self,
        episode: int,
        outcome: str,
        score: float,
        seconds_left: float | None = None,
        reason: str = "",
    ) -> None:
        """The episode's result (success, failure or aborted): the game shows the score."""
        body: dict[str, Any] = {"episode": episode, "outcome": outcome, "score": float(score)}
        if seconds_left is not None:
            body["seconds_left"] = float(seconds_left)
        if reason:
            body["reason"] = reason
        msg = wire.make(wire.EPISODE_RESULT, self.mono(), self.wall(), **body)
        with self.ep.lock:
            self.ep.end(episode)
            self._post(msg)
            slot = self.server.slot
            if slot is not None:
                self.inbound.suppressed(slot, episode)

    def pause(self, reason: str = "") -> None:
        body = {"reason": reason} if reason else {}
        with self.ep.lock:
            self._post(wire.make(wire.PAUSE, self.mono(), self.wall(), **body))

    def resume(self) -> None:
        with self.ep.lock:
            self._post(wire.make(wire.RESUME, self.mono(), self.wall()))

    def show_status(
        self,
        status: TaskStatus,
        *,
        episode: int,
        hold_fraction: float | None = None,
        time_left: float | None = None,
    ) -> None:
        """Drive a game in view mode with a simulated human's task status (--game-view).

        A game in play mode is not sent these: it judges its own participant."""
        slot = self.server.slot
        if slot is None or slot.mode != VIEW or not self.connected:
            return
        body: dict[str, Any] = {
            "episode": episode,
            "stage": status.stage,
            "tracking": status.tracking,
            "lost_for_s": float(status.lost_for_s),
            "failed": status.failed,
        }
        if hold_fraction is not None:
            body["hold_fraction"] = float(min(1.0, max(0.0, hold_fraction)))
        if time_left is not None:
            body["time_left"] = float(max(0.0, time_left))
        # view updates are frequent and carry no event: they are sent but not logged
        self._post(wire.make(wire.TASK_STATUS, self.mono(), self.wall(), **body), log=False)

    def _post(self, msg: Message, log: bool = True) -> None:
        """Log `msg` now (in the caller's order) and write it on the link's loop."""
        conn = self.server.slot if self.connected else None
        if conn is None:
            if log:
                self.log_event(msg, RUNNER, sent=False)
            return
        if log:
            self.log_event(msg, RUNNER)
        self.server.call(conn.write, msg)

    # -- the log (events.py) --------------------------------------------------------------
    @property
    def events(self) -> list[dict[str, Any]]:
        return self.log.events

    def events_for(self, episode: int) -> list[dict[str, Any]]:
        """Every logged event of one episode, in order (what the store keeps with it)."""
        return self.log.events_for(episode)

    def drain(self) -> list[dict[str, Any]]:
        """Every event logged since the last drain, in order: what the runner stores with the
        episode it has just committed (store/game_events.write_game_events)."""
        return self.log.drain()

    def subscribe(self, listener: Callable[[dict[str, Any]], None]) -> None:
        """Call `listener(event)` for every event logged from now on."""
        self.log.subscribe(listener)

    def log_event(self, msg_or_type: Message | str, source: str, **kw: Any) -> Any:
        """Log one event (inbound.log_event: the row's episode is the one in progress)."""
        return log_event(self, msg_or_type, source, **kw)

    def connect_callbacks(self, mode: str | None) -> None:
        for callback in list(self._on_connect):
            _quietly(callback, mode)

    def disconnect_callbacks(self, mid_episode: bool) -> None:
        for callback in list(self._on_disconnect):
            _quietly(callback, mid_episode)

    # -- the study's events -----------------------------------------------------------
    def study_listener(self, kind: str, payload: dict[str, Any]) -> None:
        """A study.py listener: "episode_begin" starts the game's episode, "episode_end"
        shows its result. Chain it with the console's listener."""
        if kind == "episode_begin":
            episode = int(payload["episode"])
            self.begin_episode(episode, episode_seed(self.participant, episode), payload.get("set"))
        elif kind == "episode_end":
            res = payload["result"]
            with self.ep.lock:
                current = self.ep.episode
            if current is None:
                return
            score = 0.0 if res.score is None else float(res.score)
            self.end_episode(current, res.outcome, score, res.seconds_left, reason=res.end_cause)


def episode_seed(participant: str, episode: int) -> int:
    """The asteroid path's seed of one episode: stable, different for every episode."""
    return zlib.crc32(f"{participant}:{episode}".encode()) & 0x7FFFFFFF


def _quietly(callback: Callable[..., None], *args: Any) -> None:
    try:
        callback(*args)
    except Exception:  # a callback's bug must not take the link down
        pass
