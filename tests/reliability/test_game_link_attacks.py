"""Findings 3-5 of the reliability audit: the game link as a server on a hostile network.

An idle client never holds the slot, a flood is bounded in memory and in logged rows, an
over-long line is skipped up to its newline even when its tail arrives in a later segment,
and a value that cannot be true (+-1e308) is logged as refused and never acted on. The
message grammar is fuzzed with hypothesis against the link's receive path."""

from __future__ import annotations

import asyncio
import json
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.core.signals import BUTTON, RUNNING
from colearn_cli.game.events import SAMPLE
from colearn_cli.game.framing import LineFramer
from colearn_cli.game.link import GameLink
from colearn_cli.game.protocol import MAX_LINE, Message, make, parse
from colearn_cli.game.server import Connection


async def until(predicate, timeout: float = 10.0) -> None:
    for _ in range(int(timeout / 0.005)):
        if predicate():
            return
        await asyncio.sleep(0.005)
    raise AssertionError("condition not reached")


def types(link: GameLink) -> list[str]:
    return [e["type"] for e in link.events]


def payloads(link: GameLink, type_: str) -> list[dict]:
    return [json.loads(e["payload"]) for e in link.events if e["type"] == type_]


class Game:
    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer = reader, writer

    @classmethod
    async def connect(cls, port: int, hello: bool = True) -> Game:
        game = cls(*await asyncio.open_connection("127.0.0.1", port))
        if hello:
            game.send("hello", role="game", mode="play")
        return game

    def send(self, type_: str, **body) -> None:
        self.writer.write(make(type_, **body).encode())

    async def read(self) -> Message:
        msg = parse(await self.reader.readline())
        assert isinstance(msg, Message), msg
        return msg

    async def close(self) -> None:
        self.writer.close()
        try:
            await self.writer.wait_closed()
        except ConnectionError:
            pass


@pytest.fixture
async def link():
    link = GameLink(TaskSettings(hold_seconds=2.0), port=0, participant="P-HOST")
    link.server.hello_timeout_s = 0.3
    await link.start()
    yield link
    await link.aclose()


async def test_an_idle_client_never_holds_the_slot(link):
    idle = await Game.connect(link.port, hello=False)  # connects, never says a word
    await asyncio.sleep(0.05)
    game = await Game.connect(link.port)
    assert (await game.read()).type == "hello"
    await until(lambda: link.connected)
    # the silent one is turned away at its hello deadline; the game keeps the slot
    bye = await idle.read()
    assert bye.type == "bye" and "no hello" in bye["reason"]
    assert any("no hello" in p["reason"] for p in payloads(link, "rejected"))
    assert link.connected
    await idle.close()
    await game.close()


async def test_junk_before_hello_is_turned_away(link):
    junk = await Game.connect(link.port, hello=False)
    junk.writer.write(b"GET / HTTP/1.1\r\n" * 20)
    bye = await junk.read()
    assert bye.type == "bye" and "before hello" in bye["reason"]
    game = await Game.connect(link.port)
    await until(lambda: link.connected)
    await junk.close()
    await game.close()


async def test_a_flood_of_junk_is_bounded_in_memory_and_in_rows(link):
    game = await Game.connect(link.port)
    await until(lambda: link.connected)
    link.begin_episode(1, seed=1)
    assert (await game.read()).type == "hello"
    lines = 30_000
    game.writer.write(b'{"v":1,"type":"nonsense","t_mono":1,"t_wall":1}\n' * lines)
    await game.writer.drain()
    slot = link.server.slot
    assert slot is not None
    await until(lambda: sum(slot.sampler.total.values()) == lines)
    assert slot.framer.pending <= MAX_LINE
    link.end_episode(1, "aborted", 0.0)
    # SAMPLE refused lines in full and one row of counts, not 30,000 rows
    assert types(link).count("invalid") == SAMPLE
    counts = payloads(link, "suppressed")[0]["counts"]
    assert sum(counts.values()) + SAMPLE == lines
    assert "rate" in counts  # the flood went over the line rate: discarded unparsed
    assert link.log.held < 100
    await game.close()


async def test_the_tail_of_an_over_long_line_in_a_later_segment_is_not_a_message(link):
    game = await Game.connect(link.port)
    await until(lambda: link.connected)
    link.begin_episode(1, seed=1)
    game.writer.write(b"x" * (70 * 1024))  # 70 KB and no newline
    await game.writer.drain()
    await until(lambda: "invalid" in types(link))
    game.send("button_held", episode=1)  # the rest of that line: skipped
    await asyncio.sleep(0.1)
    assert "button_held" not in types(link)
    game.send("button_held", episode=1)  # the next line is read again
    await until(lambda: "button_held" in types(link))
    assert payloads(link, "invalid")[0]["kind"] == "too_long"
    await game.close()


def test_the_framer_never_holds_more_than_a_line():
    framer = LineFramer()
    out = []
    for _ in range(40):
        out += framer.feed(b"y" * 4096)
        assert framer.pending <= MAX_LINE
    out += framer.feed(b'tail\n{"a":1}\n')
    assert [o.kind for o in out if not isinstance(o, bytes)] == ["too_long"]
    assert [o for o in out if isinstance(o, bytes)] == [b'{"a":1}\n']


async def test_values_that_cannot_be_true_are_refused_and_never_acted_on(link):
    game = await Game.connect(link.port)
    await until(lambda: link.connected)
    link.begin_episode(1, seed=1)
    game.send("button_held", episode=1)
    game.send("button_released", episode=1, complete=True, held_s=-1e308)
    game.send("button_released", episode=1, complete=True, held_s=1e308)
    game.send("button_released", episode=1, complete=True, held_s=0.5)  # the hold is 2 s
    await until(lambda: types(link).count("refused") == 3)
    assert link.status().stage == BUTTON  # the episode clock did not start
    now = time.monotonic()
    game.send("button_released", episode=1, complete=True, held_s=2.1, t_mono=1e308)
    game.send("button_released", episode=1, complete=True, held_s=2.1, t_mono=now - 3600)
    await until(lambda: types(link).count("refused") == 5)
    assert link.status().stage == BUTTON
    game.send("button_released", episode=1, complete=True, held_s=2.1)
    await until(lambda: link.status().stage == RUNNING)
    game.send("tracking_regained", episode=1, lost_for_s=0.2)
    game.send("tracking_lost", episode=1)
    game.send("task_failed", episode=1, lost_for_s=1e308)
    game.send("task_failed", episode=1, lost_for_s=-1.0)
    await until(lambda: types(link).count("refused") == 7)
    assert not link.status().failed  # not failed as human-liable on a value that cannot be
    kinds = {p["kind"] for p in payloads(link, "refused")}
    assert kinds == {"out_of_range"}
    for e in link.events:
        assert abs(e["t_monotonic"]) < 1e12 and abs(e["t_wall"]) < 1e12  # no 1e308 stored
    await game.close()


# -- fuzzing the grammar at the link's receive path (no sockets: fast) -----------------
class _Writer:
    transport = None

    def __init__(self) -> None:
        self.out: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.out.append(data)

    def is_closing(self) -> bool:
        return False

    def close(self) -> None:
        pass


_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([-1e308, 1e308, 0.0, -0.0, 2.0, 2.1, 5e-324]),
)
_values = st.one_of(_numbers, st.booleans(), st.none(), st.text(max_size=20))
_types = st.sampled_from(
    [
        "hello",
        "button_held",
        "button_released",
        "tracking_lost",
        "tracking_regained",
        "task_failed",
        "bye",
        "episode_result",
        "task_status",
        "nope",
    ]
)


MONO, WALL = "@mono", "@wall"  # filled in with the clocks when the line is sent


@st.composite
def _messages(draw) -> tuple[dict, float | None]:
    msg = {
        "v": draw(st.sampled_from([1, 1, 1, 2, "1", True])),
        "type": draw(_types),
        "t_mono": draw(st.one_of(st.just(MONO), _numbers)),
        "t_wall": draw(st.one_of(st.just(WALL), _numbers)),
        "episode": draw(st.one_of(st.just(1), st.integers(-3, 3), _values)),
    }
    for field in ("complete", "held_s", "lost_for_s", "role", "mode"):
        if draw(st.booleans()):
            msg[field] = draw(
                st.one_of(_values, st.sampled_from(["game", "play", "view", "runner"]))
            )
    cut = draw(st.one_of(st.none(), st.floats(0.0, 1.0)))
    return msg, cut


def _line(msg: dict, cut: float | None) -> bytes:
    clocks = {MONO: time.monotonic(), WALL: time.time()}
    filled = {k: clocks.get(v, v) if isinstance(v, str) else v for k, v in msg.items()}
    text = json.dumps(filled, allow_nan=True)
    if cut is not None:
        text = text[: int(cut * len(text))]
    return text.encode() + b"\n"


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_messages(), min_size=1, max_size=30))
def test_no_sequence_of_messages_puts_an_impossible_value_into_the_status(lines):
    link = GameLink(TaskSettings(hold_seconds=2.0, episode_seconds=20.0), port=0)
    conn = Connection(_Writer(), "fuzz", link.inbound.new_guard())  # type: ignore[arg-type]
    link.server.waiting.add(conn)
    link.inbound.receive(conn, make("hello", role="game", mode="play").encode())
    link.begin_episode(1, seed=1)
    for msg, cut in lines:
        link.inbound.receive(conn, _line(msg, cut))
        status = link.status()
        assert math.isfinite(status.lost_for_s) and 0.0 <= status.lost_for_s <= 20.1
        assert status.stage in ("button", "running", "done")
    for e in link.events:
        assert math.isfinite(e["t_monotonic"]) and abs(e["t_monotonic"] - time.monotonic()) < 60
        assert math.isfinite(e["t_wall"]) and abs(e["t_wall"] - time.time()) < 600
    assert link.log.held <= 40 + 2 * len(lines)
