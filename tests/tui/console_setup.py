"""Shared set-up of the console tests: a tiny protocol, a seeded participant, a LiveRun."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path

from colearn_cli.live.runner import LiveRun, RunOptions, open_run
from tests.conftest import enrol_on

PID = "P-TE57"


def live_run(
    tmp_path: Path, *, human: str = "puller", speed: float | None = None, seed: int = 7
) -> LiveRun:
    db = enrol_on(tmp_path, PID, name="console", seed=seed)
    return open_run(RunOptions(PID, db=db, human=human, speed=speed))


async def until(pilot, cond: Callable[[], bool], timeout: float = 20.0) -> None:  # noqa: ANN001
    """Let the app run until cond() holds (fails the test after `timeout` s)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not cond():
        if loop.time() > end:
            raise AssertionError("timed out waiting for the console")
        await pilot.pause(0.02)
