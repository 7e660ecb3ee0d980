"""`colearn run --world ros` through the runner, against the test rosbridge and kinematic lab."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.live.participants import enrol
from colearn_cli.live.runner import RunOptions, open_run, run_headless
from colearn_cli.store import Store
from tests.worlds.rosbridge_server import Lab

PID = "P-R057"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def lab_files(tmp_path: Path):
    lab = Lab(world=False)
    (tmp_path / "hw.toml").write_text(lab.hw.to_toml())
    (tmp_path / "p.toml").write_text(
        'name = "rt"\nextends = "thesis"\n[study]\nsets = 1\nset_seconds = 2.0\nepisode_seconds = 3.0\n'
        f"reset_seconds = 0.5\n[task]\ngame_port = {_free_port()}\n"
    )
    with Store(tmp_path / "r.db") as store:
        enrol(store, load_protocol(tmp_path / "p.toml"), PID)
    yield tmp_path
    lab.close()


def test_a_headless_run_on_the_real_robot_world_stores_its_episodes(lab_files: Path) -> None:
    run = open_run(
        RunOptions(
            PID,
            db=lab_files / "r.db",
            world="ros",
            hardware=str(lab_files / "hw.toml"),
            autostart=True,
        )
    )
    lines: list[str] = []
    try:
        run_headless(run, out=lines.append)
    finally:
        run.close()
    assert lines[-1] == "finished"
    with Store(lab_files / "r.db") as store:
        episodes = store.episodes(PID)
        sessions = list(store.db.query("SELECT world, human FROM sessions"))
    assert episodes and sessions == [{"world": "ros", "human": None}]


def test_with_the_game_a_set_does_not_start_before_the_game_connects(lab_files: Path) -> None:
    run = open_run(
        RunOptions(
            PID, db=lab_files / "r.db", world="ros", hardware=str(lab_files / "hw.toml"), game=True
        )
    )
    try:
        assert run.game_link is not None and not run.game_link.connected
        assert not run.start()
        assert "colearn game --connect" in (run.refusal or "")
    finally:
        run.close()


def test_the_keyboard_or_a_profile_is_refused_on_the_real_robot(lab_files: Path) -> None:
    from colearn_cli.errors import UsageError

    with pytest.raises(UsageError, match="--human is for simulated worlds"):
        open_run(
            RunOptions(
                PID,
                db=lab_files / "r.db",
                world="ros",
                hardware=str(lab_files / "hw.toml"),
                human="puller",
            )
        )
