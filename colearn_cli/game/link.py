"""Both ends of the game link over loopback TCP: the runner's `GameLink` server and the
game's `GameClient`.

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
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Final

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.core.signals import BUTTON, DONE, RUNNING, TaskStatus
from colearn_cli.core.world import WorldError
from colearn_cli.game import protocol as wire
from colearn_cli.game.protocol import (
    GAME,
    MAX_LINE,
    PLAY,
    RUNNER,
    VIEW,
    Message,
    OrderChecker,
    Violation,
)

LOOPBACK: Final = "127.0.0.1"
GAME_DISCONNECTED: Final = "game disconnected"
#: the columns of one logged game event (the store's game_events table, game_events.csv)
EVENT_COLUMNS: Final = ("participant", "episode", "seq", "type", "t_monotonic", "t_wall", "payload")

# Event types the link adds to the message types (wire.TYPES).
CONNECTED: Final = "connected"
DISCONNECTED: Final = "disconnected"
NO_GAME: Final = "no_game"  # an episode began with no game connected: it waits for one
REJECTED: Final = "rejected"  # a second game tried to connect while one is connected
INVALID: Final = "invalid"  # a line that is not a valid message (the payload says why)
OUT_OF_ORDER: Final = "out_of_order"  # a valid message that makes no sense now; ignored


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
    """The runner's end: a TCP server on loopback that one game at a time joins."""

    def __init__(
        self,
        settings: TaskSettings | Any,
        *,
        port: int,
        host: str = LOOPBACK,
        participant: str = "",
        mono: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self.settings = (
            settings if isinstance(settings, TaskSettings) else TaskSettings.from_mapping(settings)
        )
        self.host = host
        self.port = port
        self.participant = participant
        self._mono = mono
        self._wall = wall
        self._lock = threading.RLock()
        self._events: list[dict[str, Any]] = []
        self._listeners: list[Callable[[dict[str, Any]], None]] = []
        self._on_disconnect: list[Callable[[bool], None]] = []
        self._on_connect: list[Callable[[str], None]] = []
        self._connected = threading.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: asyncio.base_events.Server | None = None
        self._thread: threading.Thread | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._order: OrderChecker | None = None
        self._mode: str | None = None
        # the episode as the runner sees it
        self._episode: int | None = None
        self._in_episode = False
        self._lost_mid_episode = False
        self._status = TaskStatus()
        self._lost_at: float | None = None  # runner's clock when tracking_lost arrived
        self._seq = 0
        self._drained = 0
        self._serving: set[asyncio.Task] = set()
        self._start_msg: Message | None = None  # the episode in progress's episode_start
        self._held = False  # the button was pressed in the episode in progress

    # -- lifecycle ------------------------------------------------------------------
    async def start(self) -> int:
        """Listen; returns the port (useful with port=0 in tests)."""
        self._loop = asyncio.get_running_loop()
        self._server = await asyncio.start_server(
            self._serve, self.host, self.port, limit=MAX_LINE + 2
        )
        self.port = self._server.sockets[0].getsockname()[1]
        return self.port

    async def aclose(self) -> None:
        writer = self._writer
        if writer is not None:
            self._send(wire.make(wire.BYE, self._mono(), self._wall(), reason="runner closing"))
            try:
                await asyncio.wait_for(writer.drain(), 1.0)
            except (TimeoutError, ConnectionError, OSError):
                pass
            writer.close()
        if self._server is not None:
            self._server.close()
        for task in list(self._serving):
            task.cancel()
        if self._serving:
            await asyncio.gather(*self._serving, return_exceptions=True)
        if self._server is not None:
            await self._server.wait_closed()
            self._server = None

    def start_in_thread(self, timeout: float = 5.0) -> int:
        """Run the link on its own loop in a daemon thread; returns the port."""
        ready = threading.Event()
        failure: list[BaseException] = []

        def main() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self.start())
            except BaseException as exc:  # e.g. the port is in use: hand it to the caller
                failure.append(exc)
                ready.set()
                loop.close()
                return
            ready.set()
            loop.run_forever()
            loop.run_until_complete(self.aclose())
            loop.close()

        self._thread = threading.Thread(target=main, name="colearn-game-link", daemon=True)
        self._thread.start()
        ready.wait(timeout)
        if failure:
            raise failure[0]
        return self.port

    def close(self) -> None:
        """Stop a link started with start_in_thread()."""
        if self._thread is not None and self._loop is not None:
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(5.0)
            self._thread = None

    # -- what the runner reads ----------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    def wait_connected(self, timeout: float | None = None) -> bool:
        """Block until a game has said hello (from a thread other than the link's)."""
        return self._connected.wait(timeout)

    def status(self) -> TaskStatus:
        """The participant's secondary task now, as the game last reported it (the World's
        task_source). Never raises; see `check()` and `abort_cause()` for a lost game."""
        with self._lock:
            return self._current_status()

    def reset(self) -> None:
        """The TaskSource hook a World calls at reset; the episode itself begins with
        `begin_episode` (or the study's "episode_begin" event, see `study_listener`)."""
        return None

    def abort_cause(self) -> str | None:
        """ "game disconnected" while the episode in progress has lost its game, else None
        (poll it with the study's abort: the episode is then kept as aborted)."""
        with self._lock:
            return GAME_DISCONNECTED if self._in_episode and self._lost_mid_episode else None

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
        with self._lock:
            return LinkState(
                self.connected,
                self._mode,
                self._episode,
                self._in_episode,
                self._current_status(),
                self._in_episode and self._lost_mid_episode,
            )

    def _current_status(self) -> TaskStatus:
        status = self._status
        if not status.tracking and self._lost_at is not None and status.stage != DONE:
            status = replace(status, lost_for_s=max(0.0, self._mono() - self._lost_at))
        return status

    # -- what the runner says -------------------------------------------------------
    def begin_episode(self, episode: int, seed: int, set_number: int | None = None) -> None:
        """A new episode: the game resets to its button stage with this asteroid seed.

        With no game connected the episode waits in its button stage: the game gets it as
        soon as it connects (the runner's world sees the button stage until then)."""
        with self._lock:
            self._episode = episode
            self._in_episode = True
            self._lost_mid_episode = False
            self._held = False
            self._status = TaskStatus(stage=BUTTON, tracking=False, lost_for_s=0.0, failed=False)
            self._lost_at = None
            waiting = not self.connected
        if waiting:
            self._log(NO_GAME, "link", cause="no game connected; the episode waits for it")
        body: dict[str, Any] = {"episode": episode, "seed": seed}
        if set_number is not None:
            body["set"] = set_number
        if self.participant:
            body["participant"] = self.participant
        start = wire.make(wire.EPISODE_START, self._mono(), self._wall(), **body)
        with self._lock:
            self._start_msg = start
        self._call(self._send, start)

    def end_episode(
        self,
        episode: int,
        outcome: str,
        score: float,
        seconds_left: float | None = None,
        reason: str = "",
    ) -> None:
        """The episode's result (success, failure or aborted): the game shows the score."""
        with self._lock:
            if episode == self._episode:
                self._in_episode = False
                self._lost_mid_episode = False
                self._status = replace(self._status, stage=DONE)
        body: dict[str, Any] = {"episode": episode, "outcome": outcome, "score": float(score)}
        if seconds_left is not None:
            body["seconds_left"] = float(seconds_left)
        if reason:
            body["reason"] = reason
        msg = wire.make(wire.EPISODE_RESULT, self._mono(), self._wall(), **body)
        if self.connected:
            self._call(self._send, msg)
        else:
            self._log(msg, "runner", sent=False)

    def pause(self, reason: str = "") -> None:
        body = {"reason": reason} if reason else {}
        self._call(self._send, wire.make(wire.PAUSE, self._mono(), self._wall(), **body))

    def resume(self) -> None:
        self._call(self._send, wire.make(wire.RESUME, self._mono(), self._wall()))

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
        if self._mode != VIEW or not self.connected:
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
        self._call(
            self._send, wire.make(wire.TASK_STATUS, self._mono(), self._wall(), **body), False
        )

    # -- the log --------------------------------------------------------------------
    @property
    def events(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self._events)

    def events_for(self, episode: int) -> list[dict[str, Any]]:
        """Every logged event of one episode, in order (what the store keeps with it)."""
        with self._lock:
            return [e for e in self._events if e["episode"] == episode]

    def drain(self) -> list[dict[str, Any]]:
        """Every event logged since the last drain, in order: what the runner stores with the
        episode it has just committed (store/game_events.write_game_events)."""
        with self._lock:
            fresh = self._events[self._drained :]
            self._drained = len(self._events)
            return fresh

    def subscribe(self, listener: Callable[[dict[str, Any]], None]) -> None:
        """Call `listener(event)` for every event logged from now on (on the link's thread)."""
        self._listeners.append(listener)

    def _log(
        self,
        msg_or_type: Message | str,
        source: str,
        *,
        sent: bool = True,
        t_mono: float | None = None,
        t_wall: float | None = None,
        **extra: Any,
    ) -> dict[str, Any]:
        if isinstance(msg_or_type, Message):
            msg = msg_or_type
            type_, episode = msg.type, msg.episode
            t_mono, t_wall = msg.t_mono, msg.t_wall
            payload = {"from": source, **msg.body, **extra}
            if not sent:
                payload["delivered"] = False
        else:
            type_, episode = msg_or_type, None
            payload = {"from": source, **extra}
        if source == GAME:
            payload["received_mono"] = round(self._mono(), 6)
        with self._lock:
            self._seq += 1
            event = {
                "participant": self.participant,
                "episode": episode
                if episode is not None
                else (self._episode if self._in_episode else None),
                "seq": self._seq,
                "type": type_,
                "t_monotonic": self._mono() if t_mono is None else t_mono,
                "t_wall": self._wall() if t_wall is None else t_wall,
                "payload": json.dumps(payload, separators=(",", ":"), sort_keys=True),
            }
            self._events.append(event)
        for listener in list(self._listeners):
            _quietly(listener, event)
        return event

    # -- the connection -------------------------------------------------------------
    def _call(self, fn: Callable[..., None], *args: Any) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is loop:
            fn(*args)
        else:
            loop.call_soon_threadsafe(fn, *args)

    def _send(self, msg: Message, log: bool = True) -> None:
        writer, order = self._writer, self._order
        if writer is None or order is None or writer.is_closing():
            if log:
                self._log(msg, RUNNER, sent=False)
            return
        order.sent(msg)
        writer.write(msg.encode())
        if log:
            self._log(msg, RUNNER)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._serving.add(task)
            task.add_done_callback(self._serving.discard)
        peer = writer.get_extra_info("peername")
        if self._writer is not None:
            self._log(REJECTED, "link", peer=str(peer), reason="a game is already connected")
            writer.write(
                wire.make(
                    wire.BYE, self._mono(), self._wall(), reason="a game is already connected"
                ).encode()
            )
            writer.close()
            return
        self._writer = writer
        self._order = OrderChecker(RUNNER)
        self._send(
            wire.make(
                wire.HELLO,
                self._mono(),
                self._wall(),
                role=RUNNER,
                name="colearn run",
                settings=self.settings.as_dict(),
                participant=self.participant,
            )
        )
        try:
            while True:
                try:
                    line = await reader.readline()
                except ValueError:  # longer than MAX_LINE; the reader skipped it
                    self._log(
                        INVALID, "link", kind="too_long", detail=f"a line over {MAX_LINE} bytes"
                    )
                    continue
                if not line:
                    break
                if not line.endswith(b"\n"):
                    self._log(
                        INVALID,
                        "link",
                        kind="not_json",
                        detail="truncated line at the end of the stream",
                    )
                    break
                self._receive(line)
                if self._order.stage == "closed":
                    break
        except (ConnectionError, OSError, asyncio.CancelledError):
            pass
        finally:
            self._drop(writer)

    def _receive(self, line: bytes) -> None:
        order = self._order
        assert order is not None
        msg = wire.parse(line)
        if isinstance(msg, Violation):
            self._log(INVALID, "link", kind=msg.kind, detail=msg.detail, raw=msg.raw)
            return
        problem = order.received(msg)
        if problem is not None:
            self._log(
                OUT_OF_ORDER,
                "link",
                message=msg.type,
                detail=problem.detail,
                t_mono=msg.t_mono,
                t_wall=msg.t_wall,
                episode_field=msg.episode,
            )
            return
        self._log(msg, GAME)
        self._apply(msg)

    def _apply(self, msg: Message) -> None:
        t = msg.type
        if t == wire.HELLO:
            with self._lock:
                self._mode = msg.get("mode", PLAY)
                self._connected.set()
                # an episode that began before this game connected (and never lost a game):
                # it starts on this game now, still in its button stage
                late_start = (
                    self._start_msg
                    if (
                        self._in_episode
                        and not self._lost_mid_episode
                        and self._status.stage == BUTTON
                    )
                    else None
                )
            self._log(CONNECTED, "link", mode=self._mode, name=msg.get("name", ""))
            if late_start is not None:
                self._send(late_start)
            for callback in list(self._on_connect):
                _quietly(callback, self._mode)
            return
        with self._lock:
            if t == wire.BYE:
                assert self._order is not None
                self._order.stage = "closed"
                return
            if not self._in_episode or msg.episode != self._episode:
                return
            if t == wire.BUTTON_HELD:
                self._held = True
            elif t == wire.BUTTON_RELEASED and msg["complete"]:
                self._status = replace(self._status, stage=RUNNING)
            elif t == wire.TRACKING_LOST:
                self._status = replace(self._status, tracking=False)
                self._lost_at = self._mono()
            elif t == wire.TRACKING_REGAINED:
                self._status = replace(self._status, tracking=True, lost_for_s=0.0)
                self._lost_at = None
            elif t == wire.TASK_FAILED:
                self._status = replace(
                    self._status, failed=True, lost_for_s=float(msg["lost_for_s"])
                )

    def _drop(self, writer: asyncio.StreamWriter) -> None:
        with self._lock:
            if self._writer is not writer:
                return
            self._writer = None
            self._order = None
            self._mode = None
            was_connected = self._connected.is_set()
            self._connected.clear()
            # Lost only once the participant has begun the episode (pressed the button, or
            # the clock runs); before that the episode waits for the game to come back, as
            # one that began with no game does (and the world's reset, which may still be
            # homing the arm, never sees an abort).
            begun = self._in_episode and (self._held or self._status.stage != BUTTON)
            waiting = self._in_episode and not begun
            if begun:
                self._lost_mid_episode = True
        try:
            writer.close()
        except Exception:
            pass
        if was_connected or begun:
            self._log(
                DISCONNECTED, "link", mid_episode=begun, waiting=waiting, cause=GAME_DISCONNECTED
            )
            for callback in list(self._on_disconnect):
                _quietly(callback, begun)

    # -- the study's events -----------------------------------------------------------
    def study_listener(self, kind: str, payload: dict[str, Any]) -> None:
        """A study.py listener: "episode_begin" starts the game's episode, "episode_end"
        shows its result. Chain it with the console's listener."""
        if kind == "episode_begin":
            episode = int(payload["episode"])
            self.begin_episode(episode, episode_seed(self.participant, episode), payload.get("set"))
        elif kind == "episode_end":
            res = payload["result"]
            with self._lock:
                episode = self._episode
            if episode is None:
                return
            score = 0.0 if res.score is None else float(res.score)
            self.end_episode(episode, res.outcome, score, res.seconds_left, reason=res.end_cause)


def episode_seed(participant: str, episode: int) -> int:
    """The asteroid path's seed of one episode: stable, different for every episode."""
    return zlib.crc32(f"{participant}:{episode}".encode()) & 0x7FFFFFFF


def _quietly(callback: Callable[..., None], *args: Any) -> None:
    try:
        callback(*args)
    except Exception:  # a listener's bug must not take the link down
        pass


class GameClient:
    """The game's end: connects to the runner, reconnects when the link drops.

    `on_message(msg)` gets every valid, in-order message from the runner; `on_link(state,
    detail)` hears "connecting", "connected" and "disconnected". Both run on the loop
    that runs `run()` (the Textual app's)."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        on_message: Callable[[Message], None],
        on_link: Callable[[str, str], None] = lambda state, detail: None,
        mode: str = PLAY,
        mono: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
        retry_s: float = 1.0,
        on_violation: Callable[[Violation], None] = lambda v: None,
    ) -> None:
        self.host, self.port, self.mode = host, port, mode
        self._on_message, self._on_link, self._on_violation = on_message, on_link, on_violation
        self._mono, self._wall = mono, wall
        self.retry_s = retry_s
        self._writer: asyncio.StreamWriter | None = None
        self._order: OrderChecker | None = None
        self._closing = False
        self.settings: dict[str, Any] | None = None

    @property
    def connected(self) -> bool:
        return self._writer is not None and self._order is not None and self._order.peer_hello

    def send(self, type_: str, t_mono: float | None = None, **body: Any) -> Message | None:
        """Send one message stamped at `t_mono` (the event's time on the game's clock)."""
        writer, order = self._writer, self._order
        if writer is None or order is None or writer.is_closing():
            return None
        msg = wire.make(type_, self._mono() if t_mono is None else t_mono, self._wall(), **body)
        order.sent(msg)
        writer.write(msg.encode())
        return msg

    async def run(self) -> None:
        """Connect, talk, and reconnect after `retry_s` until `close()`."""
        while not self._closing:
            self._on_link("connecting", f"{self.host}:{self.port}")
            try:
                reader, writer = await asyncio.open_connection(
                    self.host, self.port, limit=MAX_LINE + 2
                )
            except OSError as exc:
                self._on_link(
                    "disconnected",
                    f"cannot reach the runner at {self.host}:{self.port} ({exc.strerror or exc})",
                )
                await asyncio.sleep(self.retry_s)
                continue
            self._writer, self._order = writer, OrderChecker(GAME)
            self.send(wire.HELLO, role=GAME, mode=self.mode, name="colearn game")
            try:
                await self._talk(reader)
            except (ConnectionError, OSError):
                pass
            finally:
                self._writer, self._order = None, None
                writer.close()
            if not self._closing:
                self._on_link("disconnected", "the runner went away; reconnecting")
                await asyncio.sleep(self.retry_s)

    async def _talk(self, reader: asyncio.StreamReader) -> None:
        while True:
            try:
                line = await reader.readline()
            except ValueError:
                self._on_violation(Violation("too_long", f"a line over {MAX_LINE} bytes"))
                continue
            if not line:
                return
            msg = wire.parse(line)
            if isinstance(msg, Violation):
                self._on_violation(msg)
                continue
            assert self._order is not None
            problem = self._order.received(msg)
            if problem is not None:
                self._on_violation(problem)
                continue
            if msg.type == wire.HELLO:
                self.settings = msg.get("settings")
                self._on_link("connected", f"{self.host}:{self.port}")
            if msg.type == wire.BYE:
                self._on_link("disconnected", f"the runner said bye: {msg.get('reason', '')}")
                if msg.get("reason") == "a game is already connected":
                    await asyncio.sleep(self.retry_s)
                return
            self._on_message(msg)

    async def aclose(self) -> None:
        self._closing = True
        if self._writer is not None:
            self.send(wire.BYE, reason="game closed")
            try:
                await self._writer.drain()
            except (ConnectionError, OSError):
                pass
            self._writer.close()
