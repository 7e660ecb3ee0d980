"""`colearn run --headless`: a live run without a console, one printed line per event."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from colearn_cli.live.liverun import LiveRun


def run_headless(run: LiveRun, out: Callable[[str], None] = print) -> None:
    """No console: start every set at once and print one line per stored episode (the kill -9
    harness reads these lines); questionnaires are left for `colearn questionnaire`."""

    def listen(kind: str, payload: dict[str, Any]) -> None:
        if kind == "committed":
            r = payload["row"]
            out(
                f"committed {r['episode']} set {r['set_index']} {r['outcome']}"
                + (f" score {r['score']:.1f}" if r["score"] is not None else "")
                + f" left {payload['left']:.1f}"
            )
        elif kind == "set_end":
            out(
                f"set_end {payload['set']} episodes {payload['episodes']} successes {payload['successes']}"
            )
        elif kind == "block_start":
            out(f"block {payload['block']}: {payload['condition']} from set {payload['set']}")
        elif kind == "between_sets" and run.questionnaire_due(payload["set"]):
            out(
                f"questionnaire {payload['set']}: `colearn questionnaire --participant {run.pid} --set {payload['set']}`"
            )

    run.listener = listen
    if run.recovered is not None:
        out(f"recovered {run.recovered} aborted (interrupted)")
    run.run()
    finished = run.finished()
    if run.watchdog_cause is not None and not finished:
        # nobody at a console to resume: the run ends; --resume is the experimenter's decision
        out(
            f"watchdog stopped the robot: {run.watchdog_cause}; after checking, continue with "
            f"`colearn run --participant {run.pid} --resume`"
        )
    out("finished" if finished else "stopped")
