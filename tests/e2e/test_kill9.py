"""kill -9 at random moments: the file stays sound, nothing reported is lost, --resume completes.

A child process runs `colearn run --headless` (a simulated puller, paced at 40x real time) and
prints one line per committed episode; the parent kills it with SIGKILL at a random moment,
checks the database, and starts it again with --resume, a few times, then lets it finish.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

from colearn_cli.store import Store
from tests.conftest import TINY

PID = "P-K9LL"
LINE = re.compile(r"^committed (\d+) set (\d+) (\w+)")


def _child(db: Path, resume: bool) -> subprocess.Popen:
    cmd = [
        sys.executable,
        "-m",
        "colearn_cli.cli.main",
        "run",
        "--db",
        str(db),
        "-p",
        PID,
        "--headless",
        "--human",
        "puller",
        "--speed",
        "40",
    ]
    if resume:
        cmd.append("--resume")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _reader(proc: subprocess.Popen, lines: list[str]) -> threading.Thread:
    def read() -> None:
        for line in proc.stdout:  # type: ignore[union-attr]
            lines.append(line.rstrip("\n"))

    t = threading.Thread(target=read, daemon=True)
    t.start()
    return t


def _check_sound(db: Path, reported: dict[int, str]) -> None:
    conn = sqlite3.connect(db)
    try:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        stored = dict(
            conn.execute("SELECT episode, outcome FROM episodes WHERE participant_id = ?", (PID,))
        )
    finally:
        conn.close()
    for ep, outcome in reported.items():
        assert stored.get(ep) == outcome, (
            f"reported episode {ep} ({outcome}) is not stored as such: {stored.get(ep)}"
        )
    with Store(db) as store:
        cp = store.checkpoint(PID)
        if cp is not None:
            # the agent as committed: the checkpoint's Q is the Q stored with the last learned episode
            learned = store.qtables(PID)
            if learned:
                assert cp["agent"]["q"] == learned[-1][1] or all(
                    abs(a - b) < 1e-9 for a, b in zip(cp["agent"]["q"], learned[-1][1])
                )
            assert (
                cp["episode"] == store.last_episode(PID)
                or store.conn.execute("SELECT COUNT(*) FROM live_episodes").fetchone()[0] <= 1
            )


def test_kill9_at_random_moments_then_resume_completes(tmp_path: Path) -> None:
    proto = tmp_path / "tiny.toml"
    proto.write_text(TINY)
    db = tmp_path / "k.db"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "colearn_cli.cli.main",
            "participant",
            "add",
            PID,
            "--protocol",
            str(proto),
            "--db",
            str(db),
        ],
        check=True,
        capture_output=True,
    )
    rng = random.Random(8)
    reported: dict[int, str] = {}
    kills = 0
    resumed_in_set = 0
    for round_ in range(4):
        lines: list[str] = []
        with Store(db) as store:
            cp = store.checkpoint(PID)
        proc = _child(db, resume=round_ > 0)
        reader = _reader(proc, lines)
        # a random moment: after 0..2 commits of this run, plus up to one episode's time (~0.3 s)
        wait_for, give_up = rng.randint(0, 2), time.monotonic() + 15
        while (
            sum(1 for l in list(lines) if LINE.match(l)) < wait_for
            and proc.poll() is None
            and time.monotonic() < give_up
        ):
            time.sleep(0.005)
        time.sleep(rng.uniform(0.0, 0.35))
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait(timeout=10)
        reader.join(timeout=5)
        committed = [LINE.match(l) for l in lines if LINE.match(l)]
        for mt in committed:
            reported[int(mt.group(1))] = mt.group(3)
        _check_sound(db, reported)
        if cp is not None and cp["set_elapsed_s"] < 30.0 and committed:
            # the same set, with the time that was left at the last commit (not a fresh set)
            assert int(committed[0].group(2)) == cp["set_index"]
            first = next(l for l in lines if LINE.match(l))
            left = float(first.rsplit("left ", 1)[1])
            assert left <= 30.0 - cp["set_elapsed_s"] + 1e-6
            resumed_in_set += 1
        if any(l == "finished" for l in lines):
            break
    assert kills >= 2
    assert resumed_in_set >= 1, "no kill landed in the middle of a set"
    # and now let it finish
    lines = []
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "colearn_cli.cli.main",
            "run",
            "--db",
            str(db),
            "-p",
            PID,
            "--headless",
            "--human",
            "puller",
            "--speed",
            "40",
            "--resume",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    if "has finished every set" not in done.stderr:
        assert done.returncode == 0, done.stderr
        lines = done.stdout.splitlines()
        assert lines[-1] == "finished"
    for line in lines:
        mt = LINE.match(line)
        if mt:
            reported[int(mt.group(1))] = mt.group(3)
    _check_sound(db, reported)
    with Store(db) as store:
        assert store.participant(PID)["status"] == "finished"
        episodes = store.episodes(PID)
        assert [e["episode"] for e in episodes] == list(range(1, len(episodes) + 1))
        assert all(s["status"] == "finished" for s in store.sets(PID)) and len(store.sets(PID)) == 2
        interrupted = [e for e in episodes if e["end_cause"].startswith("aborted: interrupted")]
        marks = store.conn.execute("SELECT COUNT(*) FROM live_episodes").fetchone()[0]
        audit = [
            json.loads(d)
            for (d,) in store.conn.execute(
                "SELECT detail_json FROM audit_log WHERE action = 'episode_interrupted'"
            )
        ]
    assert marks == 0
    assert len(interrupted) == len(audit) >= 1  # kills after a commit land in the next episode
    assert all(e["outcome"] == "aborted" for e in interrupted)
    # every reported episode kept its outcome; only interrupted ones are new aborts
    assert set(reported) <= {e["episode"] for e in episodes}
