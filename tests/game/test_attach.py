"""The game wired into a live run: a simulated participant shown on a view-mode game, the
game's events stored with each episode, and a real participant's game that drops mid-episode."""

from __future__ import annotations

import asyncio
import json
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.errors import UsageError
from colearn_cli.game.attach import attach_game
from colearn_cli.game.link import GAME_DISCONNECTED, GameClient, GameLink
from colearn_cli.game.protocol import VIEW, Message
from colearn_cli.runner import RunOptions, open_run, run_headless
from colearn_cli.store import Store
from colearn_cli.store.game_events import game_events
from colearn_cli.study import StudyControl

TINY = """name = "tiny"
extends = "thesis"
[study]
sets = 1
set_seconds = 60.0
reset_seconds = 1.0
"""


@pytest.fixture
def db(tmp_path: Path) -> Path:
    proto = tmp_path / "tiny.toml"
    proto.write_text(TINY)
    path = tmp_path / "s.db"
    res = CliRunner().invoke(app, ["participant", "add", "P-GAME", "--protocol", str(proto), "--db", str(path)])
    assert res.exit_code == 0, res.output
    return path


class ViewingGame:
    """A view-mode game client on its own loop, collecting what the runner sends."""

    def __init__(self, port: int) -> None:
        self.got: list[Message] = []
        self.loop = asyncio.new_event_loop()
        self.client = GameClient("127.0.0.1", port, on_message=self.got.append, mode=VIEW, retry_s=0.02)
        self.thread = threading.Thread(target=self.loop.run_until_complete, args=(self.client.run(),), daemon=True)
        self.thread.start()

    def types(self) -> list[str]:
        return [m.type for m in list(self.got)]

    def close(self) -> None:
        fut = asyncio.run_coroutine_threadsafe(self.client.aclose(), self.loop)
        fut.result(5)
        self.thread.join(5)


def test_a_simulated_participant_plays_on_a_view_mode_game_and_its_events_are_stored(db: Path):
    run = open_run(RunOptions(participant="P-GAME", db=db, human="puller", speed=None, autostart=True))
    link = attach_game(run, port=0, view=True)
    game = ViewingGame(link.port)
    try:
        assert link.wait_connected(10)
        lines: list[str] = []
        run_headless(run, out=lines.append)
        committed = [l for l in lines if l.startswith("committed")]
        assert committed, lines
        # the game saw every episode begin, the simulated human's status, and each score
        starts = [m for m in game.got if m.type == "episode_start"]
        results = [m for m in game.got if m.type == "episode_result"]
        assert len(starts) == len(results) == len(committed)
        assert "task_status" in game.types()
        with Store(db) as store:
            episodes = {e["episode"]: e for e in store.episodes("P-GAME")}
            for m in results:
                assert m["score"] == pytest.approx(episodes[m["episode"]]["score"] or 0.0)
                stored = [e["type"] for e in game_events(store, "P-GAME", m["episode"])]
                assert stored[0] == "episode_start" and stored[-1] == "episode_result"
    finally:
        game.close()
        link.close()
        run.close()


def test_play_mode_needs_a_world_that_senses_a_real_participant(db: Path):
    run = open_run(RunOptions(participant="P-GAME", db=db, human="puller", speed=None, autostart=True))
    try:
        with pytest.raises(UsageError, match="--game-view"):
            attach_game(run, port=0)
    finally:
        run.close()


class StubRun:
    """The parts of a LiveRun that attach_game uses, recording the experimenter's controls."""

    def __init__(self, store: Store) -> None:
        self.world = SimpleNamespace(task_source=None, name="ros")
        self.protocol = SimpleNamespace(**TaskSettings().as_dict(), game_port=0)
        self.pid = "P-GAME"
        self.store = store
        self.opts = SimpleNamespace(world="ros")
        self.emitted: list[str] = []
        self.study = SimpleNamespace(emit=lambda kind, payload: self.emitted.append(kind), world=self.world)
        self.calls: list[tuple] = []
        self.control = StudyControl()

    def abort_episode(self, cause: str) -> bool:
        self.calls.append(("abort", cause))
        self.control.abort(cause)
        return True

    def pause(self) -> bool:
        self.calls.append(("pause",))
        return True

    def start(self) -> bool:
        self.calls.append(("start",))
        return True


async def _wait(predicate) -> None:
    for _ in range(1000):
        if predicate():
            return
        await asyncio.sleep(0.005)
    raise AssertionError("condition not reached")


def test_a_real_participants_game_dropping_mid_episode_aborts_and_pauses_then_resumes(db: Path):
    with Store(db) as store:
        run = StubRun(store)
        link = attach_game(run, port=0)
        assert run.world.task_source is link

        async def play() -> None:
            reader, writer = await asyncio.open_connection("127.0.0.1", link.port)
            writer.write(b'{"v":1,"type":"hello","t_mono":1,"t_wall":2,"role":"game"}\n')
            await _wait(lambda: link.connected)
            run.study.emit("episode_begin", {"episode": 1, "set": 1})
            await _wait(lambda: any(e["type"] == "episode_start" for e in link.events))
            writer.close()
            await _wait(lambda: ("pause",) in run.calls)
            # the study ends the aborted episode, as run_episode does after the abort
            aborted = SimpleNamespace(outcome="aborted", score=None, seconds_left=20.0,
                                      end_cause="aborted: game disconnected")
            run.study.emit("episode_end", {"result": aborted})
            # the world raised GameDisconnected first: our abort is withdrawn, not left for
            # the next episode
            assert run.control.abort_cause is None
            reader, writer = await asyncio.open_connection("127.0.0.1", link.port)
            writer.write(b'{"v":1,"type":"hello","t_mono":1,"t_wall":2,"role":"game"}\n')
            await _wait(lambda: ("start",) in run.calls)
            writer.close()
            await _wait(lambda: run.calls.count(("pause",)) == 2)

        try:
            asyncio.run(play())
        finally:
            link.close()
        # dropped mid-episode: abort and pause; back: resume; gone between episodes: pause only
        assert run.calls == [("abort", GAME_DISCONNECTED), ("pause",), ("start",), ("pause",)]
        assert run.emitted == ["episode_begin", "episode_end"]  # the run's own listener hears everything
        dropped = [e for e in link.events if e["type"] == "disconnected"][0]
        assert json.loads(dropped["payload"])["mid_episode"] is True


def test_an_episode_that_begins_with_no_game_connected_is_aborted_and_the_set_paused(db: Path):
    with Store(db) as store:
        run = StubRun(store)
        link = attach_game(run, port=0)
        try:
            run.study.emit("episode_begin", {"episode": 1, "set": 1})
        finally:
            link.close()
        assert run.calls == [("abort", GAME_DISCONNECTED), ("pause",)]
