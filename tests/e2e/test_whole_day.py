"""The experimenter's whole day, as a new user lives it, in a real terminal (tmux).

`colearn participant add`, `colearn run --human puller --speed 10` in tmux, set 1, the
questionnaire answered by keys, set 2 killed with SIGKILL, `colearn run --resume` with no other
flag (the same human, the same speed, the learned Q-values on the screen and in the agent), the
resumed console checked at 100x30, 120x40 and 200x60 (nothing cut), the rest of set 2, its
questionnaire, the interview, quitting, `colearn export` and `colearn report`.

Every command is the `colearn` console script of the active environment, started as a person
would start it; the screens are read with `tmux capture-pane`. Two 40 s sets at speed 10 with a
1 s reset keep it to about half a minute with several episodes a set.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import pytest

from colearn_cli.core.spaces import ACTIONS
from colearn_cli.tui.panels.log import COLUMNS

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux (a real terminal)"),
]

PID = "P-DAY7"
PROTOCOL = """name = "day"
extends = "thesis"
[study]
sets = 2
set_seconds = 40.0
reset_seconds = 1.0
"""
ANSWERS = "556565655454645"  # the 15 items, one key each
SIZES = [(100, 30), (120, 40), (200, 60)]
COLEARN = shutil.which("colearn") or "colearn"


class Terminal:
    """One tmux server of this test's own (its own socket): a session per `colearn run`."""

    def __init__(self, tmp: Path) -> None:
        self.socket = f"colearn-day-{os.getpid()}"
        self.tmp = tmp

    def tmux(self, *args: str) -> str:
        res = subprocess.run(
            ["tmux", "-L", self.socket, *args], capture_output=True, text=True, check=True
        )
        return res.stdout

    def start(self, name: str, size: tuple[int, int], *argv: str, exec_: bool = True) -> None:
        """`colearn ARGV` in a new session: the pane's process itself (exec_), for a kill,
        or a shell that prints `colearn exited N` when it ends."""
        env = f"env -u COLUMNS -u LINES COLEARN_DB={self.tmp / 'day.db'} TERM=xterm-256color"
        cmd = f"{env} {COLEARN} {' '.join(argv)}"
        cmd = f"exec {cmd}" if exec_ else f"{cmd}; echo colearn exited $?"
        self.tmux("new-session", "-d", "-s", name, "-x", str(size[0]), "-y", str(size[1]), cmd)
        self.tmux("set-option", "-t", name, "remain-on-exit", "on")  # keep a traceback readable
        self.resize(name, size)  # a second session would get the server's default size

    def screen(self, name: str) -> list[str]:
        return self.tmux("capture-pane", "-p", "-t", name).splitlines()

    def text(self, name: str) -> str:
        return "\n".join(self.screen(name))

    def keys(self, name: str, *keys: str) -> None:
        self.tmux("send-keys", "-t", name, *keys)

    def pane(self, name: str, field: str) -> str:
        return self.tmux("display-message", "-p", "-t", name, f"#{{{field}}}").strip()

    def resize(self, name: str, size: tuple[int, int]) -> None:
        self.tmux("resize-window", "-t", name, "-x", str(size[0]), "-y", str(size[1]))

    def close(self) -> None:
        subprocess.run(["tmux", "-L", self.socket, "kill-server"], capture_output=True)


def until(
    what: str | Callable[[], str],
    ok: Callable[[], bool],
    term: Terminal,
    name: str,
    timeout: float = 30,
) -> None:
    deadline = time.monotonic() + timeout
    while not ok():
        if time.monotonic() > deadline:
            said = what() if callable(what) else what
            raise AssertionError(f"waited {timeout} s for {said}; the screen:\n{term.text(name)}")
        time.sleep(0.1)


def on_screen(term: Terminal, name: str, words: str, timeout: float = 30) -> None:
    until(repr(words), lambda: words in term.text(name), term, name, timeout)


def db_rows(db: Path, sql: str, *args: object) -> list[tuple]:
    conn = sqlite3.connect(db)
    try:
        return conn.execute(sql, args).fetchall()
    finally:
        conn.close()


def answer_the_questionnaire(term: Terminal, name: str, set_index: int) -> None:
    on_screen(term, name, f"participant {PID}, after set {set_index}")
    term.keys(name, *ANSWERS)
    on_screen(term, name, "15 of 15 answered")
    term.keys(name, "Enter")


def cut_at(lines: list[str], size: tuple[int, int]) -> list[str]:
    """What the console at this size does not show whole (nothing: an empty list)."""
    text = "\n".join(lines)
    problems = []
    # drawn for this size: its boxes span the width, the footer is on the last row
    if len(lines) != size[1] or max(map(len, lines)) != size[0] or "Quit" not in lines[-1]:
        return [f"the console is not drawn at {size[0]}x{size[1]}"]
    label = next((i for i, line in enumerate(lines) if "Set 2 of 2 · left" in line), None)
    if label is None or label + 4 >= len(lines):
        return [*problems, "no set clock"]
    digits = lines[label + 1 : label + 4]  # the set clock's three rows of big digits
    if not all(re.search(r"[╭╮╰╯╷╵╶╴┤├┘└┐┌─│┴┬┼]", row[2:21]) for row in digits):
        problems.append("the set clock's digits are not three rows")
    if not lines[label + 4].startswith("╰"):
        problems.append("the set clock's box does not close under its 3rd row")
    # every column of the three Q-tables
    problems += [f"Q column {a}" for a in ACTIONS if not re.search(rf"\b{a}\b", text)]
    header = next((line for line in lines if "outcome" in line and "liability" in line), "")
    problems += [  # every column of the episode log
        f"log column {c}" for c in COLUMNS if not re.search(rf"(?<!\w){re.escape(c)}(?!\w)", header)
    ]
    if "P = Q(drop) - Q(serve)" not in text and (size[1] >= 40 or "f: figures, P plot" not in text):
        problems.append("the P plot (or, under 40 rows, the way to it)")
    return problems


def whole_at(term: Terminal, name: str, size: tuple[int, int]) -> None:
    """The console, redrawn at this size, shows everything (a redraw after a resize takes a
    moment on a loaded machine: the last capture's problems are the failure)."""
    problems: list[str] = []

    def whole() -> bool:
        problems[:] = cut_at(term.screen(name), size)
        return not problems

    until(lambda: f"nothing cut at {size} (cut: {problems})", whole, term, name, timeout=15)


def q_on_screen(lines: list[str]) -> Counter[str]:
    """The Q-values the console shows, as printed (the three tables side by side)."""
    top = next(i for i, line in enumerate(lines) if "go_to_human" in line and "state" in line)
    values: Counter[str] = Counter()
    for line in lines[top + 1 :]:
        if line.startswith("╰"):
            break
        values.update(re.findall(r"(?<![\w.])-?\d+\.\d\d(?![\d])", line))
    return values


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_the_whole_day_in_a_real_terminal(tmp_path: Path) -> None:
    db = tmp_path / "day.db"
    (tmp_path / "day.toml").write_text(PROTOCOL)
    env = {**os.environ, "COLEARN_DB": str(db)}

    def colearn(*argv: str) -> subprocess.CompletedProcess[str]:
        res = subprocess.run([COLEARN, *argv], env=env, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        return res

    assert colearn("participant", "add", PID, "--protocol", str(tmp_path / "day.toml")).stdout == (
        f"{PID}\n"
    )
    term = Terminal(tmp_path)
    try:
        # -- the first session: set 1, its questionnaire, set 2 until the kill ---------------
        term.start("first", SIZES[0], "run", "-p", PID, "--human", "puller", "--speed", "10")
        on_screen(term, "first", "Set 1 of 2 is ready")
        assert "human puller" in term.screen("first")[0]
        term.keys("first", "Space")
        answer_the_questionnaire(term, "first", 1)
        on_screen(term, "first", "Set 2 of 2 is ready")
        set1 = db_rows(db, "SELECT COUNT(*) FROM episodes WHERE set_index = 1")[0][0]
        assert set1 >= 3, "short sets with a short reset hold several episodes"
        term.keys("first", "Space")
        until(
            "an episode of set 2",
            lambda: db_rows(db, "SELECT COUNT(*) FROM episodes WHERE set_index = 2")[0][0] >= 1,
            term,
            "first",
        )
        os.kill(int(term.pane("first", "pane_pid")), signal.SIGKILL)
        until("the killed run", lambda: term.pane("first", "pane_dead") == "1", term, "first")
        ((killed_at, cp_set, agent_json),) = db_rows(
            db,
            "SELECT episode, set_index, agent_json FROM checkpoints WHERE participant_id = ?",
            PID,
        )
        assert cp_set == 2
        checkpoint = json.loads(agent_json)
        assert any(abs(q) > 0.005 for q in checkpoint["q"]), "the robot had learned something"
        assert colearn("participant", "list").stdout.split("\n")[1].split()[:3] == [
            PID,
            "-",
            "interrupted",
        ]

        # -- the resumed session: nothing but --resume -----------------------------------------
        term.start("resumed", SIZES[0], "run", "-p", PID, "--resume", exec_=False)
        on_screen(term, "resumed", "Set 2 of 2 is ready")
        on_screen(term, "resumed", "Set 2 of 2 · left")
        lines = term.screen("resumed")
        assert "human puller" in lines[0], lines[0]  # the same simulated human, not the keyboard
        # the learned Q-values, as the checkpoint holds them, are the ones on the screen
        assert q_on_screen(lines) == Counter(f"{q:.2f}" for q in checkpoint["q"]), "\n".join(lines)
        for size in SIZES:
            term.resize("resumed", size)
            whole_at(term, "resumed", size)
        term.keys("resumed", "Space")
        answer_the_questionnaire(term, "resumed", 2)
        on_screen(term, "resumed", "Interview after the last set")
        term.keys("resumed", "-l", "wanted the robot to hand it over")
        term.keys("resumed", "C-d")
        on_screen(term, "resumed", "Every set is done and stored")
        term.keys("resumed", "q")
        on_screen(term, "resumed", "y: quit    n: stay")
        term.keys("resumed", "y")
        on_screen(term, "resumed", "colearn exited 0")
    finally:
        term.close()

    # -- what the day stored ---------------------------------------------------------------------
    sessions = db_rows(db, "SELECT human, world, resumed, settings_json FROM sessions ORDER BY id")
    assert [s[:3] for s in sessions] == [("puller", "events", 0), ("puller", "events", 1)]
    first, resumed = (json.loads(s[3]) for s in sessions)
    assert resumed == first and resumed["speed"] == 10.0  # same human, speed, seed, world
    assert db_rows(db, "SELECT status FROM participants") == [("finished",)]
    assert db_rows(db, "SELECT set_index, status FROM sets ORDER BY set_index") == [
        (1, "finished"),
        (2, "finished"),
    ]
    episodes = db_rows(
        db, "SELECT episode, set_index, outcome, n_steps FROM episodes ORDER BY episode"
    )
    assert [e[0] for e in episodes] == list(range(1, len(episodes) + 1))
    after = [e for e in episodes if e[0] > killed_at]
    assert after, "set 2 went on after the resume"
    assert all(e[1] == 2 for e in after)
    # the episode the kill interrupted is kept as aborted (never learned from), then play goes on
    assert after[0][2] == "aborted" and after[0][3] == 0
    learned = next(e[0] for e in after if e[3] > 0)
    answers = db_rows(
        db, "SELECT set_index, COUNT(*) FROM questionnaire_answers GROUP BY set_index"
    )
    assert answers == [(1, 15), (2, 15)]
    assert any("hand it over" in str(row) for row in db_rows(db, "SELECT * FROM interview_notes"))

    # -- export and report -------------------------------------------------------------------------
    colearn("export", "--out", str(tmp_path / "export"))
    exported = read_csv(tmp_path / "export" / "episodes.csv")
    assert len(exported) == len(episodes)
    # Q continues from the checkpoint: the first episode learned after the resume changes only
    # the entries it visited; every other entry keeps the value it had when the run was killed
    q = read_csv(tmp_path / "export" / "qvalues.csv")
    before = {
        (r["phase"], r["state"], r["action"]): float(r["q"])
        for r in q
        if int(r["episode"]) == killed_at
    }
    now = {
        (r["phase"], r["state"], r["action"]): float(r["q"])
        for r in q
        if int(r["episode"]) == learned
    }
    visited = {
        (r["phase"], r["state"], r["action"])
        for r in read_csv(tmp_path / "export" / "steps.csv")
        if int(r["episode"]) == learned
    }
    assert before and set(now) == set(before)
    held = {tuple(k): v for k, v in zip(checkpoint["entries"], checkpoint["q"])}
    assert before == pytest.approx(held, rel=1e-9, abs=1e-12)  # the CSV keeps 12 digits
    assert {k: v for k, v in now.items() if k not in visited} == {
        k: v for k, v in before.items() if k not in visited
    }
    assert any(before[k] != 0 for k in before if k not in visited)
    scores = read_csv(tmp_path / "export" / "questionnaire_scores.csv")
    assert {r["set"] for r in scores} == {"1", "2"}
    out = colearn("report", "--out", str(tmp_path / "report")).stdout
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert PID in summary and "summary.md" in out
    pngs = list((tmp_path / "report").rglob("*.png"))
    assert pngs and all(p.read_bytes()[:4] == b"\x89PNG" for p in pngs)
