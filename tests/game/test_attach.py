"""A simulated participant shown on a view-mode game during a live run, the game's events
stored with each episode."""

from __future__ import annotations

import asyncio
import threading
from pathlib import Path

import pytest

from colearn_cli.game.attach import attach_game_view
from colearn_cli.game.link import GameClient
from colearn_cli.game.protocol import VIEW, Message
from colearn_cli.live.runner import RunOptions, open_run, run_headless
from colearn_cli.store import Store
from colearn_cli.store.game_events import game_events

TINY = """name = "tiny"
extends = "thesis"
[study]
sets = 1
set_seconds = 60.0
reset_seconds = 1.0
"""


@pytest.fixture
def db(added) -> Path:  # noqa: ANN001
    return added("P-GAME", protocol=TINY)


class ViewingGame:
    """A view-mode game client on its own loop, collecting what the runner sends."""

    def __init__(self, port: int) -> None:
        self.got: list[Message] = []
        self.loop = asyncio.new_event_loop()
        self.client = GameClient(
            "127.0.0.1", port, on_message=self.got.append, mode=VIEW, retry_s=0.02
        )
        self.thread = threading.Thread(
            target=self.loop.run_until_complete, args=(self.client.run(),), daemon=True
        )
        self.thread.start()

    def types(self) -> list[str]:
        return [m.type for m in list(self.got)]

    def close(self) -> None:
        fut = asyncio.run_coroutine_threadsafe(self.client.aclose(), self.loop)
        fut.result(5)
        self.thread.join(5)


def test_a_simulated_participant_plays_on_a_view_mode_game_and_its_events_are_stored(db: Path):
    run = open_run(
        RunOptions(participant="P-GAME", db=db, human="puller", speed=None, autostart=True)
    )
    link = attach_game_view(run, port=0)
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


def test_game_view_port_in_use_is_one_clear_error(db: Path):
    import socket

    from colearn_cli.errors import EnvironmentFailure

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        run = open_run(
            RunOptions(participant="P-GAME", db=db, human="puller", speed=None, autostart=True)
        )
        try:
            with pytest.raises(EnvironmentFailure, match=f"cannot listen on 127.0.0.1:{port}"):
                attach_game_view(run, port=port)
        finally:
            run.close()
