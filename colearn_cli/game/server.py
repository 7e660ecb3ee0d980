"""The game link's socket side: a TCP server that treats every client as hostile.

- **One slot, taken at hello**: a connection only holds the game's slot once it has said a
  valid `hello`; until then it waits, at most `HELLO_TIMEOUT_S` and `MAX_WAITING` at a
  time, so a client that connects and stays silent (or sends junk) never keeps the
  participant's game out. While a game holds the slot, a new connection is told `bye`.
- **Framing and limits**: lines of at most MAX_LINE bytes, resynchronised at a newline
  (framing.LineFramer), `LINE_RATE` lines a second (more are discarded unparsed), at most
  `MAX_WAITING_JUNK` refused lines before hello, and a peer that does not read what the
  runner sends is dropped once `MAX_WRITE_BUFFER` bytes wait for it.
- TCP keepalive on every connection, so a peer that vanished without a FIN is noticed.

What a line *means* is the link's business (link.GameLink.receive); this module only
hands it over.
"""

from __future__ import annotations

import asyncio
import socket
import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Final

from colearn_cli.game.events import Sampler
from colearn_cli.game.framing import CHUNK, LineFramer, RateLimit
from colearn_cli.game.guard import ValueGuard
from colearn_cli.game.protocol import RUNNER, Message, OrderChecker, Violation

if TYPE_CHECKING:
    from colearn_cli.game.link import GameLink

HELLO_TIMEOUT_S: Final = 5.0
MAX_WAITING: Final = 4  # connections that have not said hello yet
MAX_WAITING_JUNK: Final = 8  # refused lines before hello: not a game, closed
MAX_WRITE_BUFFER: Final = 256 * 1024
ALREADY_CONNECTED: Final = "a game is already connected"


@dataclass(eq=False)
class Connection:
    """One client: its socket, its conversation, its limits."""

    writer: asyncio.StreamWriter
    peer: str
    guard: ValueGuard
    order: OrderChecker = field(default_factory=lambda: OrderChecker(RUNNER))
    framer: LineFramer = field(default_factory=LineFramer)
    rate: RateLimit = field(default_factory=RateLimit)
    sampler: Sampler = field(default_factory=Sampler)
    mode: str | None = None
    greeted: bool = False  # holds the slot (said a valid hello)
    closed: bool = False

    def write(self, msg: Message) -> bool:
        """Send one message (on the link's loop); False if the peer is gone or not reading."""
        w = self.writer
        if self.closed or w.is_closing():
            return False
        transport = w.transport
        if transport is not None and transport.get_write_buffer_size() > MAX_WRITE_BUFFER:
            self.close()  # it does not read what we send: let it go, never buffer without end
            return False
        self.order.sent(msg)
        w.write(msg.encode())
        return True

    def close(self) -> None:
        self.closed = True
        try:
            self.writer.close()
        except Exception:
            pass


class LinkServer:
    """Accepts connections for a GameLink, one game at a time."""

    def __init__(self, link: GameLink, host: str, port: int) -> None:
        self.link = link
        self.host, self.port = host, port
        self.hello_timeout_s = HELLO_TIMEOUT_S
        self.loop: asyncio.AbstractEventLoop | None = None
        self.slot: Connection | None = None
        self.waiting: set[Connection] = set()
        self._server: asyncio.base_events.Server | None = None
        self._thread: threading.Thread | None = None
        self._serving: set[asyncio.Task[Any]] = set()

    # -- lifecycle ------------------------------------------------------------------
    async def start(self) -> int:
        self.loop = asyncio.get_running_loop()
        self._server = await asyncio.start_server(self._serve, self.host, self.port)
        self.port = self._server.sockets[0].getsockname()[1]
        return self.port

    async def aclose(self, bye: Message | None) -> None:
        conn = self.slot
        if conn is not None and bye is not None:
            conn.write(bye)
            try:
                await asyncio.wait_for(conn.writer.drain(), 1.0)
            except (TimeoutError, ConnectionError, OSError):
                pass
            conn.close()
        for waiting in list(self.waiting):
            waiting.close()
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
        """Run on its own loop in a daemon thread; returns the port."""
        ready = threading.Event()
        failure: list[BaseException] = []

        def main() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self.link.start())
            except BaseException as exc:  # e.g. the port is in use: hand it to the caller
                failure.append(exc)
                ready.set()
                loop.close()
                return
            ready.set()
            loop.run_forever()
            loop.run_until_complete(self.link.aclose())
            loop.close()

        self._thread = threading.Thread(target=main, name="colearn-game-link", daemon=True)
        self._thread.start()
        ready.wait(timeout)
        if failure:
            raise failure[0]
        return self.port

    def close(self) -> None:
        if self._thread is not None and self.loop is not None:
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(5.0)
            self._thread = None

    def call(self, fn: Any, *args: Any) -> None:
        """Run `fn(*args)` on the link's loop (now, if this is it)."""
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is loop:
            fn(*args)
        else:
            try:
                loop.call_soon_threadsafe(fn, *args)
            except RuntimeError:  # the loop closed meanwhile
                pass

    # -- the slot ---------------------------------------------------------------------
    def claim(self, conn: Connection) -> bool:
        """A waiting connection said hello: it takes the slot if the slot is free."""
        if self.slot is not None and self.slot is not conn:
            return False
        self.waiting.discard(conn)
        self.slot = conn
        conn.greeted = True
        return True

    # -- one connection -----------------------------------------------------------------
    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._serving.add(task)
            task.add_done_callback(self._serving.discard)
        peer = str(writer.get_extra_info("peername"))
        if self.slot is not None or len(self.waiting) >= MAX_WAITING:
            reason = (
                ALREADY_CONNECTED
                if self.slot is not None
                else f"{MAX_WAITING} connections are already waiting to say hello"
            )
            self.link.inbound.turn_away(writer, peer, reason)
            return
        _keepalive(writer)
        conn = Connection(writer, peer, self.link.inbound.new_guard())
        self.waiting.add(conn)
        try:
            await self._read(reader, conn)
        except (ConnectionError, OSError, asyncio.CancelledError):
            pass
        finally:
            self.waiting.discard(conn)
            conn.close()
            was_slot = self.slot is conn
            if was_slot:
                self.slot = None
            self.link.inbound.closed(conn, was_slot)

    async def _read(self, reader: asyncio.StreamReader, conn: Connection) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.hello_timeout_s
        while not conn.closed:
            timeout = None if conn.greeted else max(0.0, deadline - loop.time())
            try:
                data = await asyncio.wait_for(reader.read(CHUNK), timeout)
            except TimeoutError:
                self.link.inbound.turn_away(
                    conn.writer, conn.peer, f"no hello within {self.hello_timeout_s:g} s"
                )
                return
            if not data:
                if conn.framer.tail().strip():
                    self.link.inbound.refuse(
                        conn, Violation("not_json", "truncated line at the end of the stream")
                    )
                return
            for item in conn.framer.feed(data):
                if isinstance(item, Violation):
                    self.link.inbound.refuse(conn, item)
                elif not conn.rate.allow(loop.time()):
                    self.link.inbound.refuse(
                        conn,
                        Violation("rate", "over the line rate; discarded unread"),
                    )
                else:
                    self.link.inbound.receive(conn, item)
                if conn.closed:
                    return
            if not conn.greeted and sum(conn.sampler.total.values()) >= MAX_WAITING_JUNK:
                self.link.inbound.turn_away(
                    conn.writer, conn.peer, f"{MAX_WAITING_JUNK} refused lines before hello"
                )
                return


def _keepalive(writer: asyncio.StreamWriter) -> None:
    sock = writer.get_extra_info("socket")
    if sock is None:
        return
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
        for name, value in (("TCP_KEEPIDLE", 10), ("TCP_KEEPINTVL", 5), ("TCP_KEEPCNT", 3)):
            if hasattr(socket, name):
                sock.setsockopt(socket.IPPROTO_TCP, getattr(socket, name), value)
    except OSError:
        pass
