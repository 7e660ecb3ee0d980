"""The sweep report's figure of one measure: profiles along x, the variants side by side, the
mean with its 95 % CI, every run as a dot; for a time to an event, the Kaplan-Meier restricted
mean over every run (censored ones included) as a diamond, and the censored count."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

from colearn_cli.sweeps.measures import MEASURES
from colearn_cli.sweeps.report_data import Summary, SweepRuns, natural_range


def drawn_whisker(s: Summary) -> tuple[float, float, bool, bool] | None:
    """(low, high, low_clipped, high_clipped): the CI whisker a figure draws for a cell, clipped
    to the measure's natural range; None without an interval (no run, or one run)."""
    if s.ci_lo is None or s.ci_hi is None:
        return None
    low, high = natural_range(s.measure)
    lo = s.ci_lo if low is None else max(s.ci_lo, low)
    hi = s.ci_hi if high is None else min(s.ci_hi, high)
    return lo, hi, lo != s.ci_lo, hi != s.ci_hi


def _range_text(measure: str, unit: str) -> str:
    low, high = natural_range(measure)
    if high is None:
        return f"\u2265 {low:g}" if low is not None else ""
    lo_text = "-\u221e" if low is None else f"{low:g}"
    return f"[{lo_text}, {high:.3g}]" + (" %" if unit == "%" else "")


def figure(sweep: SweepRuns, summary: Sequence[Summary], measure: str, path: Path) -> Path:
    """One measure: profiles along x, the variants side by side in each, mean with its 95 % CI
    as an error bar and every run as a dot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    unit, req, doc = MEASURES[measure]
    nv, npf = len(sweep.variants), len(sweep.profiles)
    width = 0.8 / max(nv, 1)
    fig, ax = plt.subplots(
        figsize=(max(6.5, 1.5 + 0.55 * npf * max(1, nv)), 4.4 + 0.22 * ((nv + 1) // 2)), dpi=110
    )
    cmap = plt.get_cmap("tab10")
    cells = {(s.variant, s.profile): s for s in summary if s.measure == measure}
    clipped = no_ci = censored = 0
    km_points: list[tuple[float, float]] = []
    ends: dict[str, list[tuple[float, float]]] = {
        "_": [],
        "^": [],
        "v": [],
    }  # the whiskers' ends by marker
    for i, v in enumerate(sweep.variants):
        xs, means, whiskers = [], [], []
        for j, p in enumerate(sweep.profiles):
            x = j + (i - (nv - 1) / 2) * width
            s = cells.get((v, p))
            vals = [
                r["measures"][measure]
                for r in sweep.runs
                if r["variant"] == v
                and r["profile"] == p
                and r["measures"].get(measure) is not None
            ]
            if vals:
                jitter = [
                    x + width * 0.3 * (((k * 7919) % 11) / 10 - 0.5) for k in range(len(vals))
                ]
                ax.scatter(
                    jitter,
                    vals,
                    s=10,
                    color=cmap(i % 10),
                    edgecolors="black",
                    linewidths=0.4,
                    alpha=0.8,
                    zorder=2,
                )
            if s is not None and 0 < s.n < s.runs:  # the measure is defined in some runs only
                ax.text(
                    x + width * 0.3,
                    0.01,
                    f"n={s.n}/{s.runs}",
                    ha="center",
                    va="bottom",
                    fontsize=6,
                    rotation=90,
                    transform=ax.get_xaxis_transform(),
                )
            if s is not None and s.km_restricted_mean is not None:
                km_points.append((x, s.km_restricted_mean))
                censored += s.censored or 0
            if s is not None and s.mean is not None:
                xs.append(x)
                means.append(s.mean)
                whisker = drawn_whisker(s)
                if whisker is None:  # one run: no interval, so no whisker (not a zero-width one)
                    no_ci += 1
                    continue
                lo, hi, lo_clipped, hi_clipped = whisker
                whiskers.append((x, lo, hi))
                # a cap ends an interval; a triangle says it went on past the range and was cut
                ends[("v" if lo_clipped else "_")].append((x, lo))
                ends[("^" if hi_clipped else "_")].append((x, hi))
                clipped += lo_clipped or hi_clipped
        label = v + ("  (thesis)" if v == sweep.reference else "")
        ax.bar(xs, means, width=width * 0.9, color=cmap(i % 10), alpha=0.55, label=label, zorder=1)
        if whiskers:
            ax.vlines(
                [w[0] for w in whiskers],
                [w[1] for w in whiskers],
                [w[2] for w in whiskers],
                colors="black",
                lw=1,
                zorder=3,
            )
    if km_points:
        ax.plot(
            [p[0] for p in km_points],
            [p[1] for p in km_points],
            linestyle="none",
            marker="D",
            color="black",
            markerfacecolor="white",
            ms=5,
            zorder=4,
            label="Kaplan-Meier restricted mean (every run)",
        )
    for marker, points in ends.items():
        if points:
            ax.plot(
                [p[0] for p in points],
                [p[1] for p in points],
                linestyle="none",
                marker=marker,
                color="black",
                ms=6 if marker == "_" else 4,
                mew=1,
                zorder=3,
                label="_nolegend_",
                clip_on=False,
            )
    for j, p in enumerate(sweep.profiles):
        if not any(r["measures"].get(measure) is not None for r in sweep.runs if r["profile"] == p):
            ax.text(
                j,
                0.5,
                "not defined\nfor this profile",
                ha="center",
                va="center",
                fontsize=8,
                color="grey",
                transform=ax.get_xaxis_transform(),
            )
    ax.set_xlim(-0.5, npf - 0.5)
    ax.set_xticks(range(npf))
    ax.set_xticklabels(sweep.profiles)
    ax.set_xlabel("human profile")
    ax.set_ylabel(f"{measure} ({unit})")
    title = f"{measure}{'' if req == '-' else f' ({req})'}: {doc}"
    ax.set_title("\n".join(textwrap.wrap(title, 95)), fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(
        fontsize=7,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.14),
        ncol=2,
        frameon=False,
        title="variant: bar = mean, whisker = 95 % CI (t), dots = runs",
        title_fontsize=7,
    )
    chars = int(fig.get_figwidth() * 21)  # what fits a line at 6.5 pt
    notes = [
        line
        for note in figure_notes(measure, unit, clipped, no_ci, censored if km_points else None)
        for line in textwrap.wrap(note, chars)
    ]
    if notes:
        fig.text(0.01, 0.01, "\n".join(notes), fontsize=6.5, color="0.25", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.03 * len(notes), 1, 1))
    fig.savefig(path)
    plt.close(fig)
    return path


def figure_notes(
    measure: str, unit: str, clipped: int, no_ci: int, censored: int | None = None
) -> list[str]:
    """The footnote lines of a measure's figure."""
    notes = []
    if censored is not None:
        notes.append(
            f"Bars and dots: the runs that reached it only; {censored} run"
            f"{'s' if censored != 1 else ''} never did (censored at their length). \u25c7: the "
            "Kaplan-Meier restricted mean over every run (up to the cell's longest run); "
            "summary.csv has it with the median and the censored count."
        )
    if clipped:
        notes.append(
            f"\u25b2/\u25bc at a whisker's end: {clipped} whisker{'s' if clipped != 1 else ''} clipped to "
            f"the measure's range {_range_text(measure, unit)} (with few runs the t interval reaches "
            "past it); summary.csv keeps the interval unclipped."
        )
    if no_ci:
        notes.append(
            f"{no_ci} bar{'s' if no_ci != 1 else ''} without a whisker: one run, no interval."
        )
    return notes
