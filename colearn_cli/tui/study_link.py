"""The console's link to the study thread: the runner's events in, the boundary wait, the end.

The Study runs in a thread worker (`run_study`); `listen` is the runner's listener, called in
that thread: it wraps each event as a tui/messages.py Message and posts it without waiting, so
the console never holds the study back. `measure` records how long an event took to reach the
screen (bench/console_latency.py reads the app's `latencies`).
"""

from __future__ import annotations

import time
from typing import Any

from textual.app import App

from colearn_cli.live.runner import LiveRun
from colearn_cli.tui import messages as m


class StudyLink:
    def __init__(self, app: App[Any], run: LiveRun, latencies: list[tuple[str, float]]) -> None:
        self.app, self.run, self.latencies = app, run, latencies
        run.listener = self.listen
        run.after_set = self.after_set

    def listen(self, kind: str, payload: dict[str, Any]) -> None:
        """Called in the study thread: wrap and post, never wait."""
        msg = m.to_message(kind, payload)
        if msg is not None:
            self.app.post_message(msg)

    def after_set(self, set_index: int, last: bool) -> None:
        """In the study thread: the boundary screens run in the console; wait until done."""
        self.run.between_done.wait()

    def run_study(self) -> None:
        """The thread worker's body."""
        try:
            self.run.run()
        except Exception as exc:  # shown on the console; the stored episodes are safe
            self.app.post_message(
                m.RunEnded(
                    mono=time.monotonic(), finished=False, error=f"{type(exc).__name__}: {exc}"
                )
            )

    def measure(self, what: str, emitted: float) -> None:
        """(what, seconds from the study thread's event to the first refresh showing it)."""
        if len(self.latencies) < 100_000:
            self.app.call_after_refresh(
                lambda: self.latencies.append((what, time.monotonic() - emitted))
            )
