"""The runner's game link over real loopback sockets: the task status it reports, the events it
logs, bad and stale messages it ignores, and a game that goes away mid-episode."""

from __future__ import annotations

import asyncio
import json
import threading
import time
from types import SimpleNamespace

import pytest

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.core.signals import BUTTON, DONE, RUNNING
from colearn_cli.core.world import WorldError
from colearn_cli.game.events import SAMPLE
from colearn_cli.game.link import (
    EVENT_COLUMNS,
    GAME_DISCONNECTED,
    GameClient,
    GameDisconnected,
    GameLink,
    episode_seed,
    parse_address,
)
from colearn_cli.game.protocol import MAX_LINE, Message, make, parse


class FakeMono:
    def __init__(self) -> None:
        self.t = 500.0

    def __call__(self) -> float:
        return self.t


async def until(predicate, timeout: float = 5.0) -> None:
    """Wait for the other end (real sockets) without a timed assertion."""
    for _ in range(int(timeout / 0.005)):
        if predicate():
            return
        await asyncio.sleep(0.005)
    raise AssertionError("condition not reached")


class RawGame:
    """A game end that writes whatever bytes a test wants."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer = reader, writer
        self.received: list[Message] = []

    @classmethod
    async def connect(cls, port: int, hello: bool = True) -> RawGame:
        game = cls(*await asyncio.open_connection("127.0.0.1", port))
        if hello:
            game.send("hello", role="game", mode="play")
        return game

    def send(self, type_: str, **body) -> None:
        self.write(make(type_, **body).encode())

    def write(self, raw: bytes) -> None:
        self.writer.write(raw)

    async def read(self) -> Message:
        msg = parse(await self.reader.readline())
        assert isinstance(msg, Message), msg
        self.received.append(msg)
        return msg

    async def close(self) -> None:
        self.writer.close()
        await self.writer.wait_closed()


@pytest.fixture
async def link():
    mono = FakeMono()
    link = GameLink(TaskSettings(hold_seconds=2.0), port=0, participant="P-TEST", mono=mono)
    link.mono = mono  # type: ignore[attr-defined]
    await link.start()
    yield link
    await link.aclose()


def types(events) -> list[str]:
    return [e["type"] for e in events]


async def test_a_whole_episode_goes_through_the_link(link):
    game = await RawGame.connect(link.port)
    hello = await game.read()
    assert hello.type == "hello" and hello["settings"]["hold_seconds"] == 2.0
    await until(lambda: link.connected)
    link.begin_episode(1, seed=42, set_number=1)
    start = await game.read()
    assert (start.type, start["episode"], start["seed"], start["set"]) == (
        "episode_start",
        1,
        42,
        1,
    )
    assert link.status().stage == BUTTON

    game.send("tracking_regained", episode=1, lost_for_s=0.3)
    game.send("button_held", episode=1)
    game.send("button_released", episode=1, complete=True, held_s=2.1)
    await until(lambda: link.status().stage == RUNNING)
    assert link.status().tracking

    game.send("tracking_lost", episode=1)
    await until(lambda: not link.status().tracking)
    link.mono.t += 0.6
    assert link.status().lost_for_s == pytest.approx(0.6)
    game.send("task_failed", episode=1, lost_for_s=1.05)
    await until(lambda: link.status().failed)

    link.end_episode(1, "failure", -10.0, seconds_left=14.2, reason="secondary_task")
    result = await game.read()
    assert (result.type, result["outcome"], result["score"]) == ("episode_result", "failure", -10.0)
    assert link.status().stage == DONE

    events = link.events_for(1)
    assert types(events) == [
        "episode_start",
        "tracking_regained",
        "button_held",
        "button_released",
        "tracking_lost",
        "task_failed",
        "episode_result",
    ]
    for i, event in enumerate(events):
        assert tuple(event) == EVENT_COLUMNS
        assert event["participant"] == "P-TEST" and event["episode"] == 1
        assert isinstance(event["t_monotonic"], float) and isinstance(event["t_wall"], float)
        if i:
            assert event["seq"] > events[i - 1]["seq"]
    payload = json.loads(events[3]["payload"])
    assert payload["from"] == "game" and payload["complete"] is True and "received_mono" in payload
    await game.close()


async def test_malformed_and_out_of_order_messages_are_logged_and_ignored(link):
    game = await RawGame.connect(link.port)
    await until(lambda: link.connected)
    link.begin_episode(3, seed=1)
    game.write(b"this is not json\n")
    game.write(b'{"v": 2, "type": "button_held", "t_mono": 1, "t_wall": 2, "episode": 3}\n')
    game.write(b"\xff\xfe\n")
    game.write(b"x" * (MAX_LINE + 10) + b"\n")
    game.send("button_released", episode=3, complete=True, held_s=3.0)  # never held
    game.send("button_held", episode=2)  # a stale episode
    game.send("episode_result", episode=3, outcome="success", score=30)  # the runner's to send
    game.send("button_held", episode=3)  # finally a good one
    await until(lambda: "button_held" in types(link.events))
    kinds = [json.loads(e["payload"]).get("kind") for e in link.events if e["type"] == "invalid"]
    assert kinds == ["not_json", "version", "not_utf8", "too_long"]
    assert types(link.events).count("out_of_order") == 3
    assert link.status().stage == BUTTON  # the bad release did not start the clock
    assert link.connected
    await game.close()


async def test_a_game_that_disconnects_mid_episode_aborts_it_and_may_reconnect(link):
    drops, joins = [], []
    link.on_disconnect(drops.append)
    link.on_connect(joins.append)
    game = await RawGame.connect(link.port)
    await until(lambda: link.connected)
    link.begin_episode(5, seed=1)
    game.send("button_held", episode=5)
    await until(lambda: "button_held" in types(link.events))
    assert link.abort_cause() is None
    await game.close()
    await until(lambda: not link.connected)
    assert link.abort_cause() == GAME_DISCONNECTED
    with pytest.raises(GameDisconnected) as caught:
        link.check()
    assert isinstance(caught.value, WorldError) and caught.value.cause == GAME_DISCONNECTED
    assert drops == [True]
    assert json.loads(link.events[-1]["payload"])["mid_episode"] is True
    assert link.events[-1]["type"] == "disconnected" and link.events[-1]["episode"] == 5

    link.end_episode(5, "aborted", 0.0, reason="game disconnected")
    assert link.abort_cause() is None
    again = await RawGame.connect(link.port)
    await until(lambda: link.connected)
    assert joins == ["play", "play"]
    link.begin_episode(6, seed=2)
    await again.read()  # hello
    assert (await again.read())["episode"] == 6
    assert link.abort_cause() is None
    await again.close()


async def test_an_episode_begun_with_no_game_waits_for_the_game_and_starts_on_it(link):
    drops = []
    link.on_disconnect(drops.append)
    link.begin_episode(4, seed=8)
    assert link.abort_cause() is None and drops == []  # nothing to abort: the episode waits
    assert link.status().stage == BUTTON
    assert "no_game" in types(link.events)
    game = await RawGame.connect(link.port)
    assert (await game.read()).type == "hello"
    late = await game.read()
    assert (late.type, late["episode"], late["seed"]) == ("episode_start", 4, 8)
    game.send("button_held", episode=4)
    game.send("button_released", episode=4, complete=True, held_s=2.5)
    await until(lambda: link.status().stage == RUNNING)
    await game.close()


async def test_a_second_game_is_turned_away(link):
    first = await RawGame.connect(link.port)
    await until(lambda: link.connected)
    second = await RawGame.connect(link.port, hello=False)
    bye = await second.read()
    assert bye.type == "bye" and "already connected" in bye["reason"]
    assert "rejected" in types(link.events) and link.connected
    await first.close()
    await second.close()


async def test_the_game_client_talks_to_the_link_and_reconnects(link):
    got: list[Message] = []
    states: list[str] = []
    client = GameClient(
        "127.0.0.1",
        link.port,
        on_message=got.append,
        on_link=lambda state, detail: states.append(state),
        retry_s=0.01,
    )
    task = asyncio.create_task(client.run())
    await until(lambda: link.connected and client.connected)
    assert client.settings["hold_seconds"] == 2.0
    link.begin_episode(1, seed=9)
    await until(lambda: any(m.type == "episode_start" for m in got))
    client.send("button_held", episode=1)
    client.send("button_released", episode=1, complete=True, held_s=2.0)
    await until(lambda: link.status().stage == RUNNING)
    link.end_episode(1, "success", 25.5, seconds_left=15.5)
    await until(lambda: any(m.type == "episode_result" for m in got))
    assert [m for m in got if m.type == "episode_result"][0]["score"] == 25.5
    # the runner goes away and comes back on the same port: the client reconnects
    port = link.port
    await link.aclose()
    await until(lambda: "disconnected" in states)
    link.port = port
    await link.start()
    await until(lambda: link.connected and client.connected)
    await client.aclose()
    task.cancel()


async def test_the_study_listener_begins_and_ends_the_games_episodes(link):
    game = await RawGame.connect(link.port)
    await until(lambda: link.connected)
    await game.read()  # hello
    link.study_listener("episode_begin", {"episode": 7, "set": 2})
    start = await game.read()
    assert start["seed"] == episode_seed("P-TEST", 7) and start["set"] == 2
    result = SimpleNamespace(outcome="success", score=22.0, seconds_left=12.0, end_cause="taken")
    link.study_listener("episode_end", {"result": result})
    end = await game.read()
    assert (end["episode"], end["outcome"], end["score"], end["seconds_left"]) == (
        7,
        "success",
        22.0,
        12.0,
    )
    aborted = SimpleNamespace(
        outcome="aborted", score=None, seconds_left=3.0, end_cause="aborted: operator"
    )
    link.study_listener("episode_begin", {"episode": 8, "set": 2})
    link.study_listener("episode_end", {"result": aborted})
    await game.read()
    assert (await game.read())["outcome"] == "aborted"
    await game.close()


def test_the_link_runs_in_its_own_thread_for_a_synchronous_runner():
    link = GameLink(TaskSettings(), port=0)
    port = link.start_in_thread()

    async def play() -> None:
        game = await RawGame.connect(port)
        await game.read()
        await asyncio.sleep(0.05)
        await game.close()

    try:
        import threading

        t = threading.Thread(target=lambda: asyncio.run(play()))
        t.start()
        assert link.wait_connected(5.0)
        t.join(5.0)
    finally:
        link.close()


def test_view_mode_games_get_the_simulated_status():
    async def main() -> None:
        link = GameLink(TaskSettings(), port=0)
        await link.start()
        game = cls = await RawGame.connect(link.port, hello=False)
        game.send("hello", role="game", mode="view")
        await until(lambda: link.connected)
        await game.read()
        from colearn_cli.core.signals import TaskStatus

        link.show_status(TaskStatus(RUNNING, False, 0.5, False), episode=2, time_left=11.0)
        msg = await game.read()
        assert (msg.type, msg["tracking"], msg["time_left"]) == ("task_status", False, 11.0)
        assert "task_status" not in types(link.events)  # frequent, not logged
        await cls.close()
        await link.aclose()

    asyncio.run(main())


@pytest.mark.parametrize(
    ("text", "address"),
    [
        ("127.0.0.1:8765", ("127.0.0.1", 8765)),
        ("8765", ("127.0.0.1", 8765)),
        ("[::1]:9000", ("::1", 9000)),
    ],
)
def test_addresses(text, address):
    assert parse_address(text) == address


@pytest.mark.parametrize("text", ["host:port", "127.0.0.1:0", "127.0.0.1:70000"])
def test_bad_addresses_say_what_is_allowed(text):
    with pytest.raises(ValueError, match="allowed"):
        parse_address(text)


async def test_a_stream_of_garbage_never_takes_the_link_down(link):
    import random

    rng = random.Random(4)
    game = await RawGame.connect(link.port)
    await until(lambda: link.connected)
    link.begin_episode(1, seed=1)
    for _ in range(300):
        n = rng.randrange(0, 200)
        junk = bytes(rng.randrange(256) for _ in range(n)).replace(b"\n", b" ")
        if rng.random() < 0.3:  # truncated or mangled real messages
            real = make("button_held", episode=1).encode()
            junk = real[: rng.randrange(len(real) - 1)]
        game.write(junk + b"\n")
    game.send("button_held", episode=1)
    await until(lambda: "button_held" in types(link.events))
    assert link.connected and link.status().stage == BUTTON
    # the first SAMPLE refused lines are logged in full, the rest counted in one row
    assert types(link.events).count("invalid") == SAMPLE
    await game.close()
    await until(lambda: "suppressed" in types(link.events))
    row = next(e for e in link.events if e["type"] == "suppressed")
    counts = json.loads(row["payload"])["counts"]
    assert sum(counts.values()) == 300 - SAMPLE


class _SlowEvent(threading.Event):
    """An Event whose set() lets other threads run for a while before returning."""

    def set(self) -> None:
        super().set()
        time.sleep(0.3)


def test_a_run_that_begins_as_soon_as_the_game_is_connected_files_connected_under_no_episode():
    # the flaky attach test: wait_connected() returned before "connected" was logged, so an
    # episode begun at once claimed that row (its stored events began with "connected")
    link = GameLink(TaskSettings(), port=0, participant="P-TEST")
    link.ep.connected = _SlowEvent()
    port = link.start_in_thread()

    async def play() -> None:
        game = await RawGame.connect(port)
        await game.read()
        await asyncio.sleep(1.0)
        await game.close()

    t = threading.Thread(target=lambda: asyncio.run(play()))
    t.start()
    try:
        assert link.wait_connected(5.0)
        link.begin_episode(1, seed=3)
        t.join(5.0)
        assert types(link.events_for(1))[0] == "episode_start"
        connected = next(e for e in link.events if e["type"] == "connected")
        assert connected["episode"] is None
    finally:
        link.close()
