"""A real `colearn run --game-view` process and a real `colearn game --view` process exchange
episodes over loopback, and the run stores the game's events with them.

`colearn run` gets its --game-view option from its owner (issue 8, see docs/game.md
"Wiring into colearn run"); until it exists this test is skipped.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from colearn_cli.store import Store
from colearn_cli.store.game_events import game_events
from tests.game.terminal import Terminal, colearn_exe

TINY = """name = "tiny"
extends = "thesis"
[study]
sets = 1
set_seconds = 16.0
reset_seconds = 1.0
[task]
game_port = {port}
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_has_game_options() -> bool:
    exe = Path(sys.executable).with_name("colearn")
    if not exe.exists():
        return False
    out = subprocess.run(
        [str(exe), "run", "--help"], capture_output=True, text=True, timeout=60
    ).stdout
    return "--game-view" in out


pytestmark = [
    pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal"),
    pytest.mark.skipif(not run_has_game_options(), reason="colearn run has no --game-view yet"),
]


def test_colearn_run_and_colearn_game_exchange_episodes(tmp_path: Path):
    exe = colearn_exe()
    port = free_port()
    proto = tmp_path / "tiny.toml"
    proto.write_text(TINY.format(port=port))
    db = tmp_path / "s.db"
    subprocess.run(
        [exe, "participant", "add", "P-LOOP", "--protocol", str(proto), "--db", str(db)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    term = Terminal([exe, "game", "--connect", f"127.0.0.1:{port}", "--view", "--sound", "off"])
    try:
        time.sleep(0.5)
        run = subprocess.run(
            [
                exe,
                "run",
                "-p",
                "P-LOOP",
                "--db",
                str(db),
                "--headless",
                "--human",
                "puller",
                "--speed",
                "4",
                "--game-view",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert run.returncode == 0, run.stderr
    finally:
        term.close()
    with Store(db) as store:
        episodes = store.episodes("P-LOOP")
        assert episodes
        events = game_events(store, "P-LOOP")
        kinds = [e["type"] for e in events]
        assert "connected" in kinds and "episode_start" in kinds and "episode_result" in kinds
        first = episodes[0]["episode"]
        assert [e["type"] for e in game_events(store, "P-LOOP", first)][-1] == "episode_result"
