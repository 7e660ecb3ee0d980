"""What a game says, as the link takes it (on the link's loop, called by server.py).

A line is parsed (protocol.parse), its values range-checked (guard.ValueGuard), its place
in the conversation checked (protocol.OrderChecker); only then is it logged as the game's
message and applied to the episode. What fails is logged while the connection's sample
lasts (`invalid`, `refused`, `out_of_order`) and counted after (`suppressed`), and never
acted on. A valid hello claims the one slot (server.LinkServer.claim)."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

from colearn_cli.game import protocol as wire
from colearn_cli.game.events import SUPPRESSED
from colearn_cli.game.guard import ValueGuard
from colearn_cli.game.protocol import GAME, PLAY, RUNNER, Message, Violation
from colearn_cli.game.server import ALREADY_CONNECTED, Connection

if TYPE_CHECKING:
    from colearn_cli.game.link import GameLink

INVALID = "invalid"  # a line that is not a valid message (the payload says why)
OUT_OF_ORDER = "out_of_order"  # a valid message that makes no sense now; ignored
REFUSED = "refused"  # a valid message with a value that cannot be true; ignored
REJECTED = "rejected"  # a connection turned away (a game is connected, no hello, junk)
CONNECTED = "connected"
DISCONNECTED = "disconnected"
GAME_DISCONNECTED = "game disconnected"


def log_event(
    link: GameLink,
    msg_or_type: Message | str,
    source: str,
    *,
    sent: bool = True,
    t_mono: float | None = None,
    t_wall: float | None = None,
    episode: int | None = None,
    **extra: Any,
) -> dict[str, Any] | None:
    """One row of the link's log; a row without an episode belongs to the one in progress
    as it is logged (under the episode's lock)."""
    if isinstance(msg_or_type, Message):
        msg = msg_or_type
        type_, episode = msg.type, msg.episode
        t_mono, t_wall = msg.t_mono, msg.t_wall
        payload = {"from": source, **msg.body, **extra}
        if not sent:
            payload["delivered"] = False
    else:
        type_ = msg_or_type
        payload = {"from": source, **extra}
    if source == GAME:
        payload["received_mono"] = round(link.mono(), 6)
    with link.ep.lock:  # the episode a row belongs to is the one in progress as it happens
        if episode is None and link.ep.in_episode:
            episode = link.ep.episode
        return link.log.add(
            type_,
            episode,
            link.mono() if t_mono is None else t_mono,
            link.wall() if t_wall is None else t_wall,
            payload,
            essential=source != GAME and type_ not in (INVALID, OUT_OF_ORDER, REFUSED),
        )


class Inbound:
    def __init__(self, link: GameLink) -> None:
        self.link = link
        self.ep = link.ep

    def new_guard(self) -> ValueGuard:
        link = self.link
        return ValueGuard(link.settings, mono=link.peer_mono, wall=link.peer_wall)

    def turn_away(self, writer: asyncio.StreamWriter, peer: str, reason: str) -> None:
        link = self.link
        link.log_event(REJECTED, "link", peer=peer, reason=reason)
        try:
            writer.write(wire.make(wire.BYE, link.mono(), link.wall(), reason=reason).encode())
            writer.close()
        except Exception:
            pass

    def refuse(self, conn: Connection, v: Violation, type_: str = INVALID) -> None:
        """A refused line: logged in full while the connection's sample lasts, else counted."""
        if conn.sampler.keep(v.kind):
            self.link.log_event(type_, "link", kind=v.kind, detail=v.detail, raw=v.raw)

    def receive(self, conn: Connection, line: bytes) -> None:
        msg = wire.parse(line)
        if isinstance(msg, Violation):
            self.refuse(conn, msg)
            return
        with self.ep.lock:
            began = self.ep.began if self.ep.in_episode else None
        problem = conn.guard.check(msg, began)
        if problem is not None:
            self.refuse(conn, problem, REFUSED)
            return
        order_problem = conn.order.received(msg)
        if order_problem is not None:
            if conn.sampler.keep(OUT_OF_ORDER):
                self.link.log_event(
                    OUT_OF_ORDER,
                    "link",
                    message=msg.type,
                    detail=order_problem.detail,
                    t_mono=msg.t_mono,
                    t_wall=msg.t_wall,
                    episode_field=msg.episode,
                )
            return
        if msg.type == wire.HELLO:
            self._greet(conn, msg)
            return
        self.link.log_event(msg, GAME)
        if msg.type == wire.BYE:
            conn.close()
            return
        with self.ep.lock:
            self.ep.apply(msg)

    def _greet(self, conn: Connection, msg: Message) -> None:
        link, ep = self.link, self.ep
        if not link.server.claim(conn):
            self.turn_away(conn.writer, conn.peer, ALREADY_CONNECTED)
            conn.close()
            return
        conn.mode = msg.get("mode", PLAY)
        link.log_event(msg, GAME)
        conn.write(
            wire.make(
                wire.HELLO,
                link.mono(),
                link.wall(),
                role=RUNNER,
                name="colearn run",
                settings=link.settings.as_dict(),
                participant=link.participant,
            )
        )
        with ep.lock:
            link.log_event(CONNECTED, "link", mode=conn.mode, name=msg.get("name", ""))
            # an episode that began before this game connected (and never lost a game):
            # it starts on this game now, still in its button stage
            if ep.waits_for_a_game() and ep.start_msg is not None:
                link.log_event(ep.start_msg, RUNNER)
                conn.write(ep.start_msg)
                ep.began = link.peer_mono()
            ep.connected.set()  # only now: every row of the greeting is logged
        link.connect_callbacks(conn.mode)

    def suppressed(self, conn: Connection, episode: int | None = None) -> None:
        """The counts of the refused lines not logged in full, as one row; a fresh sample."""
        counts = conn.sampler.flush()
        conn.sampler.logged = 0
        if counts:
            self.link.log_event(SUPPRESSED, "link", episode=episode, counts=counts, peer=conn.peer)

    def closed(self, conn: Connection, was_slot: bool) -> None:
        """A connection ended."""
        self.suppressed(conn)
        if not was_slot:
            return
        ep = self.ep
        with ep.lock:
            was_connected = ep.connected.is_set()
            ep.connected.clear()
            begun, waiting = ep.lose_game()
        if was_connected or begun:
            self.link.log_event(
                DISCONNECTED, "link", mid_episode=begun, waiting=waiting, cause=GAME_DISCONNECTED
            )
            self.link.disconnect_callbacks(begun)
