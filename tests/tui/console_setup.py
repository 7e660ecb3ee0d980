"""Shared set-up of the console tests: a tiny protocol, a seeded participant, a LiveRun."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path

from colearn_cli.live.runner import LiveRun, RunOptions, open_run
from tests.conftest import TINY, enrol_on

PID = "P-TE57"

#: TINY with a half-second button hold: a real-time test reaches the running episode 2.5 s sooner
QUICK_HOLD = TINY + "[task]\nhold_seconds = 0.5\n"


def live_run(
    tmp_path: Path,
    *,
    human: str = "puller",
    speed: float | None = None,
    seed: int = 7,
    protocol: str = TINY,
) -> LiveRun:
    db = enrol_on(tmp_path, PID, name="console", seed=seed, protocol=protocol)
    return open_run(RunOptions(PID, db=db, human=human, speed=speed))


async def until(pilot, cond: Callable[[], bool], timeout: float = 20.0) -> None:  # noqa: ANN001
    """Let the app run until cond() holds (fails the test after `timeout` s)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not cond():
        if loop.time() > end:
            raise AssertionError("timed out waiting for the console")
        await pilot.pause(0.02)
