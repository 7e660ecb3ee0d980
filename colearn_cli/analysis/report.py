"""The thesis' figures and a summary per participant, from the study file (`colearn report`).

Figures (PNG, matplotlib with the Agg backend, imported only when drawing):
- fig5_strategies.png: shares of S1/S2/S3 among the successes, per set (thesis Figure 5)
- fig6_performance_fluency.png: performance rate and perceived fluency per set (Figure 6)
- fig7_liability.png: relative liability of the failures, per set (Figure 7)
- fig8_preference.png: P_palm_up and P_palm_down after every episode, set boundaries (Figure 8, appendix B)
- episode_strip.png: a dot per episode, a row per set, coloured by strategy, greys by liability (appendix A)
Each participant gets a folder with the five; with several participants the study folder also
gets each figure with one panel per participant, like the thesis' six teams. summary.md holds
the per-set table and the indicators for the design requirements R1..R5.

The numbers come from core.metrics (per set, sign changes, learning pace) and the store; the
report only arranges and draws them: `report_data` loads a participant, `figures` draws, and
`indicators` writes the R1..R5 indicators and the summary. This module puts them in folders.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from colearn_cli.analysis.figures import (
    FIGURES,
    LIABILITY_COLOURS,
    P_COLOURS,
    PERCEPTION_COLOUR,
    PERFORMANCE_COLOUR,
    STRATEGY_COLOURS,
    STRATEGY_LABELS,
    draw_liability,
    draw_performance_fluency,
    draw_preference,
    draw_strategies,
    draw_strip,
    participant_figure,
    strip_category,
    study_figure,
)
from colearn_cli.analysis.indicators import (
    CONVERGED_SHARE,
    Indicators,
    dominant_strategy,
    indicators,
    summary_section,
)
from colearn_cli.analysis.report_data import SHARED_GOAL, ParticipantData, load_participant
from colearn_cli.errors import UsageError
from colearn_cli.store import Store

__all__ = [
    "CONVERGED_SHARE",
    "FIGURES",
    "LIABILITY_COLOURS",
    "MAX_PANELS",
    "PERCEPTION_COLOUR",
    "PERFORMANCE_COLOUR",
    "P_COLOURS",
    "SHARED_GOAL",
    "STRATEGY_COLOURS",
    "STRATEGY_LABELS",
    "SUMMARY",
    "Indicators",
    "ParticipantData",
    "ReportResult",
    "dominant_strategy",
    "draw_liability",
    "draw_performance_fluency",
    "draw_preference",
    "draw_strategies",
    "draw_strip",
    "indicators",
    "load_participant",
    "make_report",
    "participant_figure",
    "strip_category",
    "study_figure",
    "summary_section",
]

SUMMARY = "summary.md"
#: study figures get one panel per participant up to this many (the thesis had six teams)
MAX_PANELS = 12


# --- the whole report ----------------------------------------------------------------------


@dataclass(frozen=True)
class ReportResult:
    figures: list[Path]
    summary: Path
    participants: list[str]


def make_report(store: Store, out: Path, participants: Sequence[str] | None = None) -> ReportResult:
    """Figures per participant (out/<participant>/) and, for several, per study (out/); summary.md."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    with store.snapshot():  # every figure and the summary from one state of the file
        pids = (
            list(participants)
            if participants is not None
            else [p["id"] for p in store.participants()]
        )
        if not pids:
            raise UsageError(
                f"no participants in {store.where}; run `colearn simulate` or `colearn run` first"
            )
        data = [load_participant(store, pid) for pid in pids]
    out.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    sections = []
    for d in data:
        folder = out / _safe(d.pid)
        folder.mkdir(exist_ok=True)
        mine = [participant_figure(name, d, folder / name) for name in FIGURES]
        figures += mine
        sections.append(summary_section(d, [str(p.relative_to(out)) for p in mine]))
    panels = 1 < len(data) <= MAX_PANELS
    if panels:
        figures += [study_figure(name, data, out / name) for name in FIGURES]
    summary = out / SUMMARY
    head = [
        "# colearn report",
        "",
        f"{len(data)} participant(s) from `{store.where}`. Per-set table: performance = successes / episodes; "
        "S1-S3 = shares of the successes; robot/human liable = shares of the failures (the experimenter's "
        "override where there is one); P_s = Q(approach, s, drop) - Q(approach, s, serve) after the set's "
        "last episode (positive: drop preferred); fluency = the questionnaire's overall score.",
        "",
    ]
    if len(data) > 1:
        head += [_pace_line(data), ""]
    if panels:
        head += [
            "Study figures (one panel per participant): "
            + ", ".join(f"[{n}]({n})" for n in FIGURES),
            "",
        ]
    elif len(data) > MAX_PANELS:
        head += [
            f"No study figures: more than {MAX_PANELS} participants would not fit one panel each "
            "(each participant's figures are in their folder).",
            "",
        ]
    summary.write_text("\n".join(head + sections), encoding="utf-8")
    return ReportResult(figures=figures, summary=summary, participants=pids)


def _safe(pid: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in pid)


def _pace_line(data: Sequence[ParticipantData]) -> str:
    """R2's learning pace over the participants, every one counted: one who never reached the
    criterion is censored at their episodes (Kaplan-Meier), not left out."""
    from colearn_cli.core import metrics
    from colearn_cli.core.survival import censored_times

    times, reached = [], []
    for d in data:
        outcomes = [e["outcome"] for e in d.episodes if e["outcome"] != "aborted"]
        n = metrics.episodes_to_criterion(outcomes)
        times.append(float(n if n is not None else len(outcomes)))
        reached.append(n is not None)
    return (
        "Learning pace (R2, episodes until 80% success over 10) over the participants: "
        + censored_times(times, reached).text()
        + "."
    )
