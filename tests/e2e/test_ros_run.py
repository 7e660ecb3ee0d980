"""`colearn run --world ros` end to end: the live runner drives the test lab through roslibpy.

A participant is enrolled on a short protocol; the run (headless) resets the real-robot world,
lets the learner act on the arm over rosbridge, and stores every episode. The person at the
test lab holds a palm up in the workspace, so released objects are caught.
"""

from __future__ import annotations

from typer.testing import CliRunner

from colearn_cli.cli.main import app
from tests.worlds.rosbridge_server import Lab


def test_a_live_run_on_the_ros_world_stores_its_episodes(tmp_path):
    protocol = tmp_path / "short.toml"
    protocol.write_text(
        'name = "short"\nextends = "quick"\n[study]\nsets = 1\nset_seconds = 2.5\nepisode_seconds = 2.0\n'
    )
    db = tmp_path / "study.db"
    lab = Lab(world=False)
    try:
        lab.robot.set_glove_base((0.6, 0.0, 0.7), palm_up=True)
        hardware = tmp_path / "lab.toml"
        hardware.write_text(lab.hw.to_toml())
        runner = CliRunner()
        res = runner.invoke(
            app, ["participant", "add", "P-7K3Q", "--protocol", str(protocol), "--db", str(db)]
        )
        assert res.exit_code == 0, res.output
        res = runner.invoke(
            app,
            [
                "run",
                "--participant",
                "P-7K3Q",
                "--world",
                "ros",
                "--hardware",
                str(hardware),
                "--headless",
                "--db",
                str(db),
            ],
        )
        assert res.exit_code == 0, res.output
        assert "committed 1 set 1" in res.output
        assert "set_end 1" in res.output
    finally:
        lab.close()

    import sqlite3

    with sqlite3.connect(db) as conn:
        rows = conn.execute("SELECT outcome FROM episodes").fetchall()
    assert rows and all(outcome in ("success", "failure", "aborted") for (outcome,) in rows)
