"""`colearn run --world ros --headless` with a profile whose command type rosbridge refuses.

Issue 16, finding 6, at the command line: the driver subscribes geometry_msgs/PoseStamped and
the profile says iiwa_msgs/CartesianPose. rosbridge refuses the advertise in its log only;
colearn's comparison with rosapi's types refuses the run.
Before this test the run went on: every reset raised the refusal, 302 episodes were stored as
aborted in a 3 s set, the participant was marked finished and the exit code was 0. Now the
run is refused before it writes anything: one line, a non-zero exit, the database as it was.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

from colearn_cli.core.protocol import load_protocol
from colearn_cli.live.participants import enrol
from colearn_cli.store import Store
from tests.worlds.rosbridge_server import Lab

PID = "P-RF5D"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _counts(db: Path) -> dict[str, int]:
    with Store(db) as store:
        return {t: store.db[t].count for t in store.db.table_names()}


def test_a_refused_command_type_ends_the_run_in_one_line_and_writes_nothing(
    tmp_path: Path,
) -> None:
    lab = Lab(world=False)
    try:
        wrong = {"arm.driver": "other", "arm.command_type": "iiwa_msgs/CartesianPose"}
        (tmp_path / "hw.toml").write_text(lab.hw.with_values(wrong).to_toml())
        (tmp_path / "p.toml").write_text(
            'name = "rf"\nextends = "thesis"\n[study]\nsets = 1\nset_seconds = 3.0\n'
            f"episode_seconds = 2.0\nreset_seconds = 0.5\n[task]\ngame_port = {_free_port()}\n"
        )
        db = tmp_path / "r.db"
        with Store(db) as store:
            enrol(store, load_protocol(tmp_path / "p.toml"), PID)
        before = _counts(db)
        colearn = Path(sys.executable).with_name("colearn")
        res = subprocess.run(
            [
                str(colearn),
                "run",
                "--participant",
                PID,
                "--world",
                "ros",
                "--hardware",
                str(tmp_path / "hw.toml"),
                "--headless",
                "--db",
                str(db),
            ],
            capture_output=True,
            text=True,
            timeout=60,
            env={**os.environ, "COLUMNS": "200"},
        )
        assert res.returncode != 0, res.stdout
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, res.stderr
        assert lines[0].startswith("colearn: error: ")
        assert "arm command" in lines[0] and "/iiwa/command/CartesianPose" in lines[0]
        assert "iiwa_msgs/CartesianPose" in lines[0]
        assert _counts(db) == before  # no session, set, episode or audit row
        with Store(db) as store:
            assert store.participant(PID)["status"] != "finished"
        assert not lab.server.messages(lab.hw["arm.command_topic"])  # nothing was commanded
    finally:
        lab.close()
