"""The whole live path, every part a real process or socket: `colearn run --world ros --game`
against the test rosbridge and its kinematic lab, and `colearn game --connect` in a pty where
the test is the participant (it holds the space bar, then never finds the asteroid).

Every episode therefore ends as a secondary-task failure, human liable, score -10, and the
run stores them; the game shows each result.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from colearn_cli.store import Store
from tests.game.terminal import Terminal, colearn_exe
from tests.worlds.rosbridge_server import Lab

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")

PROTOCOL = """name = "ros-game"
extends = "thesis"
[study]
sets = 1
set_seconds = 6.0
reset_seconds = 1.0
episode_seconds = 6.0
[task]
hold_seconds = 0.3
track_grace_seconds = 0.3
game_port = {port}
"""


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_colearn_run_on_ros_with_a_real_game_process(tmp_path: Path):
    exe = colearn_exe()
    port = free_port()
    proto = tmp_path / "ros-game.toml"
    proto.write_text(PROTOCOL.format(port=port))
    db = tmp_path / "s.db"
    subprocess.run(
        [exe, "participant", "add", "P-ROSG", "--protocol", str(proto), "--db", str(db)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    lab = Lab(world=False)
    hw = tmp_path / "lab.toml"
    hw.write_text(lab.hw.to_toml())
    run = subprocess.Popen(
        [
            exe,
            "run",
            "-p",
            "P-ROSG",
            "--db",
            str(db),
            "--world",
            "ros",
            "--hardware",
            str(hw),
            "--game",
            "--headless",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    term = Terminal([exe, "game", "--connect", f"127.0.0.1:{port}", "--sound", "off"])
    stop = threading.Event()

    def participant() -> None:
        # keeps holding the button now and then (ignored while the clock runs); the pointer
        # stays where it is, so the asteroid is never found
        while not stop.is_set():
            end = time.monotonic() + 0.6
            while time.monotonic() < end and not stop.is_set():
                term.write(" ")
                time.sleep(0.05)
            stop.wait(0.8)

    person = threading.Thread(target=participant, daemon=True)
    person.start()
    try:
        out, err = run.communicate(timeout=120)
    finally:
        stop.set()
        person.join(5)
        if run.poll() is None:
            run.kill()
        term.close()
        lab.close()
    assert run.returncode == 0, err
    assert "committed" in out, out + err
    with Store(db) as store:
        episodes = store.episodes("P-ROSG")
    done = [e for e in episodes if e["outcome"] != "aborted"]
    assert done, episodes
    for e in done:
        assert (e["outcome"], e["end_cause"], e["liability"], e["score"]) == (
            "failure",
            "secondary_task",
            "human",
            -10,
        )
    assert b"Episode failed" in term.output
