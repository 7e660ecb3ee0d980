"""Crash bookkeeping of a live run: the mark of the episode in progress, and the resume.

The runner marks the episode in progress in `live_episodes` (0002_live.sql) and clears the
mark once the episode is committed. After a kill, `--resume` records the marked episode as
aborted (`recover_interrupted`) and continues the set with the time that was left at the last
commit and the agent as committed (`start_point`).
"""

from __future__ import annotations

from typing import Any, Final

from colearn_cli.core.agent import QLearner
from colearn_cli.core.episode import ABORTED, EpisodeResult
from colearn_cli.core.protocol import Protocol
from colearn_cli.errors import UsageError
from colearn_cli.live.options import KEYBOARD, RunOptions
from colearn_cli.store import EpisodeRow, Store, StoreError
from colearn_cli.study import Study

INTERRUPTED: Final = "aborted: interrupted (the run stopped before the episode was committed)"


def marker(store: Store, pid: str) -> dict[str, Any] | None:
    """The mark of the participant's episode in progress, if a run left one."""
    rows = list(store.db.query("SELECT * FROM live_episodes WHERE participant_id = ?", [pid]))
    return rows[0] if rows else None


def write_mark(
    store: Store,
    pid: str,
    *,
    episode: int | None,
    set_index: int | None,
    session_id: int,
    stage: str,
    set_clock_start_s: float,
    epsilon: float,
    wall: float,
    mono: float,
) -> None:
    """Mark the episode in progress, so that a kill leaves a trace (`clear_mark` once committed)."""
    store.conn.execute(
        "INSERT INTO live_episodes (participant_id, episode, set_index, session_id, stage, set_clock_start_s,"
        " epsilon, started_wall, started_mono, seen_wall, seen_mono) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
        " ON CONFLICT(participant_id) DO UPDATE SET stage = excluded.stage, seen_wall = excluded.seen_wall,"
        " seen_mono = excluded.seen_mono",
        (
            pid,
            episode,
            set_index,
            session_id,
            stage,
            set_clock_start_s,
            epsilon,
            wall,
            mono,
            wall,
            mono,
        ),
    )


def clear_mark(store: Store, pid: str) -> None:
    store.conn.execute("DELETE FROM live_episodes WHERE participant_id = ?", (pid,))


def recover_interrupted(store: Store, pid: str, agent: QLearner) -> int | None:
    """Record the episode a killed run left in progress as aborted (one transaction);
    returns its number, or None if there was none (or it had been committed after all)."""
    mark = marker(store, pid)
    if mark is None:
        return None
    episode = int(mark["episode"])
    with store.atomic():
        clear_mark(store, pid)
        if episode <= store.last_episode(pid):
            return None  # killed between the commit and clearing the mark
        running = mark["stage"] == "running"
        eps = float(mark["epsilon"])
        prefs = {"palm_up": agent.preference("palm_up"), "palm_down": agent.preference("palm_down")}
        res = EpisodeResult(
            ABORTED,
            None,
            None,
            0.0,
            max(0.0, mark["seen_mono"] - mark["started_mono"]) if running else 0.0,
            None,
            None,
            INTERRUPTED,
            (),
            eps,
            eps,
            0.0,
            0.0,
            0.0,
            None,
            prefs,
        )
        store.write_episodes(
            [
                EpisodeRow(
                    pid,
                    episode,
                    int(mark["set_index"]),
                    mark["session_id"],
                    res,
                    agent.q.tolist(),
                    float(mark["set_clock_start_s"]),
                    float(mark["started_wall"]),
                    float(mark["seen_wall"]),
                    float(mark["started_mono"]),
                    float(mark["seen_mono"]),
                )
            ]
        )
        store.audit(
            pid,
            "episode_interrupted",
            {"episode": episode, "set": int(mark["set_index"]), "stage": mark["stage"]},
        )
    return episode


def _who(opts: RunOptions) -> str:
    if opts.world == "ros":
        return "--world ros"
    return f"--world {opts.world} --human {opts.human or KEYBOARD}"


def start_point(
    store: Store, study: Study, protocol: Protocol, agent: QLearner, opts: RunOptions
) -> tuple[int, float, int | None]:
    """(set to begin in, seconds of it already used, the interrupted episode recovered or None).

    Restores the agent (and a simulated world) exactly as committed; may refuse a `--set` that
    is not the set to resume (before anything of the new session is written)."""
    pid = opts.participant
    start, elapsed = 1, 0.0
    if store.checkpoint(pid) is not None:
        # the agent (and a simulated world with its human) exactly as committed; a fresh human
        # (--fresh-human) starts with a fresh world and keeps only what the robot learned
        try:
            start, elapsed = study.restore(world_state=not opts.fresh_human)
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise StoreError(
                f"participant {pid}: the saved state of the run does not fit "
                f"{_who(opts)} ({type(exc).__name__}: {exc}); resume with the human it was saved "
                "with, or add --fresh-human to go on with a new one (the robot keeps what it learned)"
            ) from None
    recovered = recover_interrupted(store, pid, agent)
    study.episode_no = store.last_episode(pid)
    sets = {r["set_index"]: r for r in store.sets(pid)}
    if start > protocol.sets or sets.get(start, {}).get("status") == "finished":
        # a `--set N` run may have left an earlier set undone: resume with the first such
        undone = [
            i for i in range(1, protocol.sets + 1) if sets.get(i, {}).get("status") != "finished"
        ]
        if undone and undone[0] != start:
            start = undone[0]
            row = sets.get(start)
            elapsed = (
                float(row["elapsed_s"]) if row is not None and row["status"] == "running" else 0.0
            )
    if opts.set_index is not None:
        if opts.resume and opts.set_index != start:
            raise UsageError(
                f"--set {opts.set_index} --resume: the run to resume is in set {start}; "
                f"allowed: --set {start} or no --set"
            )
        if opts.set_index != start:
            start, elapsed = opts.set_index, 0.0
    return start, elapsed, recovered
