"""The game's end of the link: `GameClient` connects to the runner's `GameLink` and
reconnects when the link drops (the asteroid game, `colearn game --connect HOST:PORT`)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any

from colearn_cli.game import protocol as wire
from colearn_cli.game.protocol import GAME, MAX_LINE, PLAY, Message, OrderChecker, Violation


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
