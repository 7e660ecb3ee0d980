"""A study's analysis by condition: one row per participant and block, per-condition figures
(performance, fluency subscales, strategy shares, liability, the order effect) and the
within-subject statistics of analysis.stats in a summary (`colearn report --study NAME`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from colearn_cli.analysis.stats import MixedModelResult, Observation, WithinTests, within_tests
from colearn_cli.core.design import StudyDesign
from colearn_cli.core.metrics import measures
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.store import questionnaire as qs
from colearn_cli.store.assignments import blocks_of, study_participants

#: the block measures compared between conditions (name, label, unit)
MEASURES: tuple[tuple[str, str, str], ...] = (
    ("performance", "performance rate", "%"),
    ("overall_fluency", "perceived fluency (overall)", "1-7"),
    ("robot_liability", "robot-liable share of failures", "share"),
    ("s1", "S1 share of successes", "share"),
    ("s2", "S2 share of successes", "share"),
    ("s3", "S3 share of successes", "share"),
)


@dataclass(frozen=True)
class BlockRow:
    participant: str
    block: int
    condition: str
    position: int
    repetition: int
    values: dict[str, float | None]  # MEASURES, and every fluency subscale by its key


def block_rows(store: Store, design: StudyDesign, kind: str | None = "live") -> list[BlockRow]:
    """Every block of the study's participants with its measures (blocks not begun: none)."""
    rows = []
    for p in study_participants(store, design.name, kind):
        episodes = store.episodes_with_overrides(p.participant_id)
        scores = qs.questionnaire_scores(store, p.participant_id)
        for sb in blocks_of(store, p.participant_id):
            b = sb.block
            mine = [e for e in episodes if b.first_set <= e["set_index"] <= b.last_set]
            if not mine:
                continue
            m = measures(mine, p.participant_id, None)
            answered = [
                scores[(p.participant_id, s)] for s in b.sets if (p.participant_id, s) in scores
            ]
            fluency: dict[str, float | None] = {}
            for key in {k for a in answered for k in a}:
                vals = [a[key] for a in answered if key in a]
                fluency[key] = sum(vals) / len(vals)
            values: dict[str, float | None] = {
                "performance": m.performance_rate,
                "overall_fluency": fluency.pop("overall", None),
                "robot_liability": m.liability_shares.get("robot"),
                "s1": m.strategy_shares.get("S1"),
                "s2": m.strategy_shares.get("S2"),
                "s3": m.strategy_shares.get("S3"),
                **fluency,
            }
            rows.append(
                BlockRow(p.participant_id, b.index, b.condition, b.position, b.repetition, values)
            )
    return rows


def _value(r: BlockRow, key: str) -> float:
    v = r.values.get(key)
    return math.nan if v is None else float(v)


def values(
    rows: Sequence[BlockRow], key: str, condition: str | None = None, position: int | None = None
) -> list[float]:
    """The measure's values over the blocks (of one condition, at one position), None left out."""
    return [
        v
        for r in rows
        if (condition is None or r.condition == condition)
        and (position is None or r.position == position)
        for v in (_value(r, key),)
        if v == v
    ]


def observations(rows: Sequence[BlockRow], measure: str) -> list[Observation]:
    return [Observation(r.participant, r.condition, r.position, _value(r, measure)) for r in rows]


@dataclass
class ConditionReport:
    figures: list[Path]
    summary: Path
    participants: int
    tests: dict[str, WithinTests]
    table: Path  # study_blocks.csv


def condition_report(
    store: Store, design: StudyDesign, out: Path, *, kind: str | None = "live"
) -> ConditionReport:
    rows = block_rows(store, design, kind)
    if not rows:
        who = "simulated participants" if kind == "simulated" else "participants"
        raise UsageError(f"--study {design.name}: no {who} with a block run yet in {store.where}")
    out.mkdir(parents=True, exist_ok=True)
    names = design.condition_names
    subscales = sorted({k for r in rows for k in r.values} - {m for m, _, _ in MEASURES})
    tests = {}
    for m, _, _ in MEASURES:
        obs = [o for o in observations(rows, m) if o.value == o.value]
        if obs:
            tests[m] = within_tests(obs, [c for c in names if any(o.condition == c for o in obs)])
    figures = [
        _measure_figure(
            rows,
            names,
            "performance",
            "performance rate (%)",
            out / "conditions_performance.png",
            design.name,
        ),
        _fluency_figure(rows, names, subscales, out / "conditions_fluency.png", design.name),
        _shares_figure(rows, names, out / "conditions_strategies_liability.png", design.name),
        _order_figure(rows, names, out / "conditions_order.png", design.name),
    ]
    long_table = _write_long(rows, subscales, out / "study_blocks.csv")
    summary = out / "study_summary.md"
    summary.write_text(_summary(design, rows, tests, [*figures, long_table]), encoding="utf-8")
    return ConditionReport(figures, summary, len({r.participant for r in rows}), tests, long_table)


def _write_long(rows: Sequence[BlockRow], subscales: Sequence[str], path: Path) -> Path:
    """One row per participant and block with every measure: what R's lme4 or afex reads."""
    import csv

    keys = [m for m, _, _ in MEASURES] + list(subscales)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["participant", "block", "condition", "position", "repetition", *keys])
        for r in rows:
            w.writerow(
                [r.participant, r.block, r.condition, r.position, r.repetition]
                + ["" if r.values.get(k) is None else r.values[k] for k in keys]
            )
    return path


# -- figures ---------------------------------------------------------------------------
def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t interval (scipy's t quantile); 0 for one value."""
    from scipy import stats

    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, 0.0
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)


def _per_participant(rows: Sequence[BlockRow], measure: str) -> dict[str, dict[str, float]]:
    from colearn_cli.analysis.stats import participant_means

    return participant_means([o for o in observations(rows, measure) if o.value == o.value])


def _measure_figure(
    rows: Sequence[BlockRow], names: Sequence[str], measure: str, label: str, path: Path, title: str
) -> Path:
    """Each participant's line across the conditions (grey), the mean with its 95 % CI."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    per = _per_participant(rows, measure)
    x = list(range(len(names)))
    for means in per.values():
        pts = [(i, means[c]) for i, c in enumerate(names) if c in means]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color="0.75", linewidth=0.8, zorder=1)
    for i, c in enumerate(names):
        vals = [m[c] for m in per.values() if c in m]
        if vals:
            mean, half = _mean_ci(vals)
            ax.errorbar(
                [i], [mean], yerr=[half], fmt="o", color=f"C{i}", capsize=5, markersize=8, zorder=3
            )
            ax.text(i + 0.08, mean, f"{mean:.1f}", fontsize=8, va="center")
    ax.set_xticks(x, names)
    ax.set_ylabel(label)
    if measure == "performance":
        ax.set_ylim(-2, 102)
    ax.set_title(
        f"{title}: {label} by condition (mean, 95 % CI; grey: each participant)", fontsize=10
    )
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _fluency_figure(
    rows: Sequence[BlockRow], names: Sequence[str], subscales: Sequence[str], path: Path, title: str
) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    keys = ["overall_fluency", *subscales]
    width = 0.8 / max(1, len(names))
    drawn = False
    for i, c in enumerate(names):
        means, halves = [], []
        for k in keys:
            vals = values(rows, k, c)
            mean, half = _mean_ci(vals) if vals else (math.nan, 0.0)
            means.append(mean)
            halves.append(half)
            drawn = drawn or bool(vals)
        xs = [j + (i - (len(names) - 1) / 2) * width for j in range(len(keys))]
        ax.bar(xs, means, width, yerr=halves, capsize=2, label=c, color=f"C{i}")
    if not drawn:
        ax.text(
            0.5,
            0.5,
            "no questionnaire answers yet",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
    ax.set_xticks(
        range(len(keys)),
        [k.replace("_", " ").replace("perception of ", "") for k in keys],
        rotation=20,
        ha="right",
        fontsize=8,
    )
    ax.set_ylim(1, 7)
    ax.set_ylabel("score (1-7)")
    ax.set_title(f"{title}: perceived fluency by condition (mean, 95 % CI)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _shares_figure(rows: Sequence[BlockRow], names: Sequence[str], path: Path, title: str) -> Path:
    """Strategy shares of the successes and liability shares of the failures, pooled per condition."""
    plt = _plt()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2), dpi=110)
    x = range(len(names))
    for ax, parts, what in (
        (
            left,
            (("s1", "S1 drop-catch"), ("s2", "S2 pull"), ("s3", "S3 take")),
            "strategy share of successes",
        ),
        (right, (("robot_liability", "robot liable"),), "liability share of failures"),
    ):
        bottom = [0.0] * len(names)
        for k, (key, label) in enumerate(parts):
            means = []
            for c in names:
                vals = values(rows, key, c)
                means.append(sum(vals) / len(vals) if vals else 0.0)
            ax.bar(
                x,
                means,
                0.6,
                bottom=bottom,
                label=label,
                color=f"C{k}" if key != "robot_liability" else "0.35",
            )
            bottom = [b + m for b, m in zip(bottom, means)]
        if parts[0][0] == "robot_liability":
            ax.bar(
                x, [1 - b for b in bottom], 0.6, bottom=bottom, label="human liable", color="0.8"
            )
        ax.set_xticks(list(x), names)
        ax.set_ylim(0, 1)
        ax.set_title(what, fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.1), ncol=3)
    fig.suptitle(f"{title}: mean per block, by condition", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _order_figure(rows: Sequence[BlockRow], names: Sequence[str], path: Path, title: str) -> Path:
    """Performance by the block's position in the order: the order (learning) effect."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    positions = sorted({r.position for r in rows})
    for i, c in enumerate(names):
        pts = []
        for pos in positions:
            vals = values(rows, "performance", c, pos)
            if vals:
                pts.append((pos, sum(vals) / len(vals)))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=c, color=f"C{i}")
    all_means = []
    for pos in positions:
        vals = values(rows, "performance", position=pos)
        all_means.append(_mean_ci(vals) if vals else (math.nan, 0.0))
    ax.errorbar(
        positions,
        [m for m, _ in all_means],
        yerr=[h for _, h in all_means],
        color="black",
        linewidth=2,
        capsize=4,
        label="all conditions",
    )
    ax.set_xticks(positions)
    ax.set_xlabel("position in the participant's order")
    ax.set_ylabel("performance rate (%)")
    ax.set_ylim(-2, 102)
    ax.set_title(f"{title}: performance by order position", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


# -- summary ---------------------------------------------------------------------------
def _f(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None or x != x else format(x, fmt)


def _p(p: float) -> str:
    return "-" if p != p else ("< 0.001" if p < 0.001 else f"{p:.3f}")


def _summary(
    design: StudyDesign,
    rows: Sequence[BlockRow],
    tests: dict[str, WithinTests],
    figures: Sequence[Path],
) -> str:
    people = sorted({r.participant for r in rows})
    out = [
        f"# {design.name}: by condition",
        "",
        f"{len(people)} participants, {len(rows)} blocks; {design.design} design, "
        f"{design.order_scheme} orders. Paired differences are on participant means (b - a, "
        "95 % t interval); Friedman ranks every participant with all conditions; the mixed "
        "model is value ~ condition + position with a random intercept per participant "
        f"(REML), the first condition ({design.condition_names[0]}) as reference.",
        "",
        "Figures and the long table: " + ", ".join(f"[{p.name}]({p.name})" for p in figures),
    ]
    for key, label, unit in MEASURES:
        t = tests.get(key)
        if t is None:
            continue
        out += ["", f"## {label} ({unit})", "", "| condition | blocks | mean |", "|---|---|---|"]
        for c in design.condition_names:
            vals = values(rows, key, c)
            out.append(f"| {c} | {len(vals)} | {_f(sum(vals) / len(vals)) if vals else '-'} |")
        out += ["", "| b - a | n | mean | 95 % CI | t | p | d_z |", "|---|---|---|---|---|---|---|"]
        for d in t.pairs:
            out.append(
                f"| {d.b} - {d.a} | {d.n} | {_f(d.mean)} | [{_f(d.ci_low)}, {_f(d.ci_high)}] | "
                f"{_f(d.t)} | {_p(d.p)} | {_f(d.dz)} |"
            )
        if t.friedman is not None:
            f = t.friedman
            out += [
                "",
                f"Friedman: chi-squared {f.statistic:.3f}, df {f.k - 1}, p {_p(f.p)} (n = {f.n}).",
            ]
        if t.mixed is not None:
            out += mixed_lines(t.mixed)
    return "\n".join(out) + "\n"


def mixed_lines(mm: MixedModelResult) -> list[str]:
    """The mixed model's table and its variances, saying why a cell is empty."""
    out = ["", "| mixed model term | estimate | 95 % CI | p |", "|---|---|---|---|"]
    for term in mm.terms:
        out.append(
            f"| {term.name} | {_f(term.estimate)} | [{_f(term.ci_low)}, {_f(term.ci_high)}] | "
            f"{_p(term.p)} |"
        )
    notes = []
    if not mm.converged:
        notes.append("the fit did not converge: read with care")
    missing = [term.name for term in mm.terms if term.se != term.se]
    if missing:
        notes.append(
            f"no standard error for {', '.join(missing)}: the fit is singular (too few "
            "participants or observations for these terms); read the paired differences"
        )
    out.append(
        f"\nParticipant variance {_f(mm.participant_variance)}, residual "
        f"{_f(mm.residual_variance)}" + "".join(f" ({n})" for n in notes) + "."
    )
    return out
