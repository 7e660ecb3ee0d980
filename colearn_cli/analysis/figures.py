"""The thesis' figures, one drawing function per figure onto a matplotlib Axes (`colearn report`).

- fig5_strategies.png: shares of S1/S2/S3 among the successes, per set (thesis Figure 5)
- fig6_performance_fluency.png: performance rate and perceived fluency per set (Figure 6)
- fig7_liability.png: relative liability of the failures, per set (Figure 7)
- fig8_preference.png: P_palm_up and P_palm_down after every episode, set boundaries (Figure 8, appendix B)
- episode_strip.png: a dot per episode, a row per set, coloured by strategy, greys by liability (appendix A)

`participant_figure` draws one participant on one Axes; `study_figure` one panel per participant
with a shared legend, like the thesis' six teams. matplotlib (Agg) is imported only when drawing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from colearn_cli.analysis.report_data import ParticipantData
from colearn_cli.core import metrics
from colearn_cli.store import questionnaire as qs

FIGURES = (
    "fig5_strategies.png",
    "fig6_performance_fluency.png",
    "fig7_liability.png",
    "fig8_preference.png",
    "episode_strip.png",
)

# One palette for every figure: strategies in colour, liability in greys (thesis appendix A).
STRATEGY_COLOURS = {"S1": "#1f77b4", "S2": "#ff7f0e", "S3": "#2ca02c"}
STRATEGY_LABELS = {
    "S1": "S1 robot lets go",
    "S2": "S2 human pulls",
    "S3": "S3 taken from half-open hand",
}
LIABILITY_COLOURS = {"robot": "#4d4d4d", "human": "#b3b3b3"}
PERFORMANCE_COLOUR = "#d62728"  # the thesis draws performance red and perception blue
PERCEPTION_COLOUR = "#1f4fb4"
P_COLOURS = {"palm_up": "#1f77b4", "palm_down": "#ff7f0e"}
DPI = 120


# --- drawing: one function per figure, onto an Axes, so one panel or a grid of teams --------


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _set_axis(ax: Any, d: ParticipantData) -> None:
    sets = list(d.sets)
    ax.set_xticks(sets)
    ax.set_xticklabels([str(s) for s in sets])
    ax.set_xlim(min(sets, default=1) - 0.6, max(sets, default=1) + 0.6)
    length = (
        f"{d.set_seconds / 60:g}-minute" if d.set_seconds >= 60 else f"{d.set_seconds:g}-second"
    )
    ax.set_xlabel(f"set ({length} session)" if d.set_seconds else "set")


def draw_performance_fluency(ax: Any, d: ParticipantData, legend: bool = True) -> None:
    """Figure 6: performance rate (left axis, %) and perceived fluency (right axis, 1..7) per set."""
    sets = list(d.sets)
    perf = [_nan(d.measures[s].performance_rate) if s in d.measures else math.nan for s in sets]
    fluency = [_nan(d.perception.get(s, {}).get(qs.OVERALL)) for s in sets]
    ax.plot(
        sets, perf, "o-", color=PERFORMANCE_COLOUR, lw=2, label="performance rate (% successes)"
    )
    ax.set_ylim(0, 105)
    ax.set_ylabel("performance rate (%)", color=PERFORMANCE_COLOUR)
    ax.tick_params(axis="y", colors=PERFORMANCE_COLOUR)
    _set_axis(ax, d)
    right = ax.twinx()
    answered = not all(math.isnan(f) for f in fluency)
    label = (
        "perceived fluency (questionnaire)" if answered else "perceived fluency (no answers yet)"
    )
    right.plot(sets, fluency, "s--", color=PERCEPTION_COLOUR, lw=2, label=label)
    right.set_ylim(1, 7.2)
    right.set_yticks(range(1, 8))
    right.set_ylabel("perceived fluency (1-7)", color=PERCEPTION_COLOUR)
    right.tick_params(axis="y", colors=PERCEPTION_COLOUR)
    ax.grid(axis="y", alpha=0.3)
    if legend:
        handles = ax.get_lines()[:1] + right.get_lines()[:1]
        ax.legend(
            handles, [h.get_label() for h in handles], loc="lower right", fontsize=8, framealpha=0.9
        )


def draw_strategies(ax: Any, d: ParticipantData, legend: bool = True) -> None:
    """Figure 5: shares of S1, S2, S3 among each set's successes (stacked, %), n above each bar."""
    sets = list(d.sets)
    bottom = [0.0] * len(sets)
    for name in metrics.STRATEGY_NAMES:
        shares = [
            100 * (d.measures[s].strategy_shares.get(name) or 0.0) if s in d.measures else 0.0
            for s in sets
        ]
        ax.bar(
            sets,
            shares,
            bottom=bottom,
            color=STRATEGY_COLOURS[name],
            label=STRATEGY_LABELS[name],
            width=0.6,
        )
        bottom = [b + v for b, v in zip(bottom, shares)]
    _count_labels(ax, d, sets, "successes", ("success", "successes"))
    ax.set_ylabel("share of successes (%)")
    _set_axis(ax, d)
    if legend:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, fontsize=8, frameon=False)


def _count_labels(
    ax: Any, d: ParticipantData, sets: list[int], field: str, word: tuple[str, str]
) -> None:
    """Above each set's 0-100 % bar, how many episodes it is a share of; room kept for them."""
    for s in sets:
        n = getattr(d.measures[s], field) if s in d.measures else 0
        ax.text(
            s,
            102,
            f"{n} {word[n != 1]}",  # (one, many): English plurals are not always +s
            ha="center",
            va="bottom",
            fontsize=8,
            color="black" if n else "0.5",
        )
    ax.set_ylim(0, 115)
    ax.set_yticks(range(0, 101, 25))


def draw_liability(ax: Any, d: ParticipantData, legend: bool = True) -> None:
    """Figure 7: robot-liable share from the bottom (left axis), human-liable from the top (right axis)."""
    sets = list(d.sets)
    robot = [
        100 * _zero(d.measures[s].liability_shares.get("robot")) if s in d.measures else 0.0
        for s in sets
    ]
    human = [
        100 * _zero(d.measures[s].liability_shares.get("human")) if s in d.measures else 0.0
        for s in sets
    ]
    ax.bar(sets, robot, color=LIABILITY_COLOURS["robot"], width=0.6, label="robot liable")
    ax.bar(
        sets, human, bottom=robot, color=LIABILITY_COLOURS["human"], width=0.6, label="human liable"
    )
    _count_labels(ax, d, sets, "failures", ("failure", "failures"))
    ax.set_ylabel("robot liable (%)")
    right = ax.twinx()  # the human's share reads downwards from the top, as in the thesis
    right.set_ylim(ax.get_ylim())
    right.set_yticks(list(range(0, 101, 25)))
    right.set_yticklabels([str(100 - t) for t in range(0, 101, 25)])
    right.set_ylabel("human liable (%)")
    _set_axis(ax, d)
    if legend:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=8, frameon=False)


def _no_data(ax: Any, text: str) -> None:
    ax.text(
        0.5,
        0.72,
        text,
        transform=ax.transAxes,
        ha="center",
        va="center",
        fontsize=9,
        color="0.3",
        bbox=dict(facecolor="white", edgecolor="0.7", boxstyle="round"),
    )


def _integer_ticks() -> Any:
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(integer=True)


def _zero(value: float | None) -> float:
    return 0.0 if value is None else float(value)


def draw_preference(ax: Any, d: ParticipantData, legend: bool = True) -> None:
    """Figure 8: P_s = Q(approach, s, drop) - Q(approach, s, serve) after every episode, set boundaries dashed."""
    series = metrics.preference_series(d.episodes)
    episodes = [e for e, *_ in series]
    ax.axhline(0, color="0.6", lw=1)
    for key, index, label in (
        ("palm_up", 2, "P_palm_up (human palm up)"),
        ("palm_down", 3, "P_palm_down (human palm down)"),
    ):
        ax.plot(
            episodes,
            [_nan(row[index]) for row in series],
            color=P_COLOURS[key],
            lw=1.6,
            label=label,
        )
    firsts: dict[int, int] = {}
    for episode, set_index, *_ in series:
        firsts.setdefault(set_index, episode)
    top = 1.0
    for set_index, first in sorted(firsts.items()):
        if set_index != min(firsts):
            ax.axvline(first - 0.5, color="0.3", ls="--", lw=0.9)
        ax.text(
            first,
            top,
            f" set {set_index}",
            transform=ax.get_xaxis_transform(),
            va="top",
            ha="left",
            fontsize=8,
            color="0.3",
        )
    ax.set_xlabel("episode")
    ax.xaxis.set_major_locator(_integer_ticks())
    ax.set_ylabel("P_s = Q(drop) - Q(serve)\n> 0 drop preferred, < 0 serve")
    if episodes:
        ax.set_xlim(min(episodes) - 0.5, max(episodes) + 0.5)
        lo, hi = ax.get_ylim()
        span = max(abs(lo), abs(hi), 1.0)
        ax.set_ylim(-span * 1.15, span * 1.25)
    ax.grid(alpha=0.25)
    if not episodes:
        ax.set_xticks([])
        _no_data(ax, "no episodes yet")
    elif all(r[2] is None and r[3] is None for r in series):
        _no_data(ax, "no P_s: a flat Q-table\nhas no approach phase")

    if legend:
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8, frameon=False
        )


def strip_category(row: dict[str, Any]) -> str:
    """What colours an episode's dot: its strategy, who was liable, or aborted."""
    if row["outcome"] == "success":
        return row.get("strategy") or "S?"
    if row["outcome"] == "failure":
        return metrics.effective_liability(row) or "unknown"
    return "aborted"


def draw_strip(ax: Any, d: ParticipantData, legend: bool = True) -> None:
    """Appendix A: one row per set (set 1 on top), one dot per episode in order."""
    style = {
        **{
            s: dict(color=STRATEGY_COLOURS[s], marker="o", label=f"success, {STRATEGY_LABELS[s]}")
            for s in STRATEGY_COLOURS
        },
        "robot": dict(color=LIABILITY_COLOURS["robot"], marker="o", label="failure, robot liable"),
        "human": dict(color=LIABILITY_COLOURS["human"], marker="o", label="failure, human liable"),
        "unknown": dict(color="#e6e6e6", marker="o", label="failure, liability unknown"),
        "S?": dict(color="#9467bd", marker="o", label="success, strategy unknown"),
        "aborted": dict(color="white", marker="X", label="aborted"),
    }
    points: dict[str, tuple[list[int], list[int]]] = {}
    longest = 1
    for s in d.sets:
        rows = [e for e in d.episodes if e["set_index"] == s]
        longest = max(longest, len(rows))
        for i, row in enumerate(rows, start=1):
            xs, ys = points.setdefault(strip_category(row), ([], []))
            xs.append(i)
            ys.append(s)
    for category, (xs, ys) in points.items():
        st = style[category]
        ax.scatter(
            xs,
            ys,
            s=70 if longest <= 40 else 30,
            c=st["color"],
            marker=st["marker"],
            edgecolors="black",
            linewidths=0.6,
            label=st["label"],
            zorder=3,
        )
    ax.set_yticks(list(d.sets))
    ax.set_yticklabels([f"set {s}" for s in d.sets])
    ax.set_ylim(max(d.sets, default=1) + 0.6, min(d.sets, default=1) - 0.6)
    ax.set_xlim(0.3, longest + 0.7)
    ax.xaxis.set_major_locator(_integer_ticks())
    ax.set_xlabel("episode within the set")
    if not d.episodes:
        ax.set_xticks([])
        _no_data(ax, "no episodes yet")
    ax.grid(axis="x", alpha=0.2)
    if legend:
        order = [
            k
            for k in ("S1", "S2", "S3", "S?", "robot", "human", "unknown", "aborted")
            if k in points
        ]
        handles, labels = ax.get_legend_handles_labels()
        by_label = dict(zip(labels, handles))
        wanted = [style[k]["label"] for k in order]
        ax.legend(
            [by_label[w] for w in wanted],
            wanted,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.2),
            ncol=4,
            fontsize=8,
            frameon=False,
        )


DRAW = {
    "fig5_strategies.png": (draw_strategies, "Strategies of the successful handovers per set"),
    "fig6_performance_fluency.png": (
        draw_performance_fluency,
        "Performance rate and perceived fluency per set",
    ),
    "fig7_liability.png": (draw_liability, "Relative liability of the failures per set"),
    "fig8_preference.png": (
        draw_preference,
        "Action preference in the approach phase, after every episode",
    ),
    "episode_strip.png": (
        draw_strip,
        "Every episode: strategy of successes, liability of failures",
    ),
}
SIZES = {"fig8_preference.png": (9.0, 4.2), "episode_strip.png": (9.0, 3.8)}


def _figure(size: tuple[float, float]) -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=size, dpi=DPI, layout="constrained")


def participant_figure(name: str, d: ParticipantData, path: Path) -> Path:
    draw, title = DRAW[name]
    fig = _figure(SIZES.get(name, (7.0, 4.2)))
    ax = fig.add_subplot()
    draw(ax, d)
    fig.suptitle(f"{title}\n{d.title}", fontsize=11)
    fig.savefig(path)
    return path


def _legend_rank(label: str) -> tuple[int, str]:
    """Legends list strategies S1..S3, then robot, then human, then the rest."""
    order = (
        "performance",
        "perceived",
        "P_palm_up",
        "P_palm_down",
        "S1",
        "S2",
        "S3",
        "strategy unknown",
        "robot",
        "human",
        "unknown",
        "aborted",
    )
    for rank, key in enumerate(order):
        if key in label:
            return rank, label
    return 99, label


def study_figure(name: str, data: Sequence[ParticipantData], path: Path) -> Path:
    """One panel per participant (the thesis' teams), one shared legend below."""
    draw, title = DRAW[name]
    n = len(data)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    wide = name in SIZES
    fig = _figure(((6.0 if wide else 4.6) * cols, (3.3 if wide else 3.2) * rows + 0.9))
    axes = fig.subplots(rows, cols, squeeze=False)
    for i, d in enumerate(data):
        ax = axes[i // cols][i % cols]
        draw(ax, d, legend=False)
        ax.set_title(d.title, fontsize=9)
    for j in range(n, rows * cols):
        axes[j // cols][j % cols].set_visible(False)
    # the shared legend: draw the first participant once more into an invisible axes for its handles
    handles: dict[str, Any] = {}
    for ax in fig.axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    if handles:
        labels = sorted(handles, key=_legend_rank)
        fig.legend(
            [handles[k] for k in labels],
            labels,
            loc="outside lower center",
            ncol=min(4, len(labels)),
            fontsize=8,
            frameon=False,
        )
    fig.suptitle(title, fontsize=12)
    fig.savefig(path)
    return path
