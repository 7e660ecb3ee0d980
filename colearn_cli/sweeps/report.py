"""`colearn sweep report`: per variant and profile, the mean and t-based 95 % CI of each
measure, a figure per measure (variants side by side), and effect sizes (Hedges' g) against
the thesis configuration."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.sweeps.censoring import bound_flag, censored_cell
from colearn_cli.sweeps.measures import MEASURES
from colearn_cli.sweeps.report_data import (  # noqa: F401  (the report's public names)
    NATURAL_RANGE,
    Summary,
    SweepRuns,
    natural_range,
)

LEVEL = 0.95


# -- statistics (scipy.stats) -------------------------------------------------------------
def t_quantile(p: float, df: float) -> float:
    """The p-quantile of Student's t with df degrees of freedom (scipy.stats.t)."""
    from scipy import stats

    if not 0.0 < p < 1.0 or df <= 0:
        raise ValueError(f"t_quantile needs 0 < p < 1 and df > 0, not p={p}, df={df}")
    return float(stats.t.ppf(p, df))


def mean_ci(
    values: Sequence[float], level: float = LEVEL
) -> tuple[float | None, float | None, float | None, float | None]:
    """(mean, sd, lo, hi): the t-based confidence interval of the mean; None where undefined."""
    n = len(values)
    if n == 0:
        return None, None, None, None
    mean = sum(values) / n
    if n == 1:
        return mean, None, None, None
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n)
    return mean, sd, mean - half, mean + half


@dataclass(frozen=True)
class Effect:
    variant: str
    profile: str
    measure: str
    n_reference: int
    n: int
    mean_reference: float | None
    mean: float | None
    cohens_d: float | None
    hedges_g: float | None
    g_lo: float | None  # approximate 95 % interval (normal, Hedges & Olkin variance)
    g_hi: float | None
    # runs of the same seed meet the same random draws in every variant: paired by seed
    n_pairs: int = 0
    mean_difference: float | None = None  # variant - reference, over the seeds both have
    diff_lo: float | None = None  # 95 % t interval of the mean difference (scipy ttest_rel)
    diff_hi: float | None = None
    p_paired: float | None = None
    dz: float | None = None  # paired effect size: mean difference / SD of the differences


def hedges_g(
    a: Sequence[float], b: Sequence[float]
) -> tuple[float | None, float | None, float | None, float | None]:
    """(d, g, lo, hi) of b against a: Cohen's d with the pooled SD, Hedges' small-sample
    correction J = 1 - 3 / (4 (n_a + n_b) - 9), and an approximate 95 % interval."""
    na, nb = len(a), len(b)
    if na < 2 or nb < 2:
        return None, None, None, None
    ma, mb = sum(a) / na, sum(b) / nb
    va = sum((x - ma) ** 2 for x in a) / (na - 1)
    vb = sum((x - mb) ** 2 for x in b) / (nb - 1)
    pooled = math.sqrt(((na - 1) * va + (nb - 1) * vb) / (na + nb - 2))
    if pooled == 0:
        return (0.0, 0.0, 0.0, 0.0) if ma == mb else (None, None, None, None)
    d = (mb - ma) / pooled
    g = d * (1.0 - 3.0 / (4.0 * (na + nb) - 9.0))
    se = math.sqrt((na + nb) / (na * nb) + g * g / (2.0 * (na + nb)))
    z = 1.959963984540054
    return d, g, g - z * se, g + z * se


def paired_effect(
    a: dict[int, float], b: dict[int, float]
) -> tuple[int, float | None, float | None, float | None, float | None, float | None]:
    """(pairs, mean difference b - a, CI low, CI high, p, d_z) over the seeds both have
    (scipy.stats.ttest_rel)."""
    from scipy import stats

    seeds = sorted(set(a) & set(b))
    n = len(seeds)
    if n < 2:
        return n, None, None, None, None, None
    diffs = [b[s] - a[s] for s in seeds]
    mean = sum(diffs) / n
    sd = math.sqrt(sum((d - mean) ** 2 for d in diffs) / (n - 1))
    if sd == 0:
        return n, mean, mean, mean, (1.0 if mean == 0 else 0.0), (0.0 if mean == 0 else None)
    res = stats.ttest_rel([b[s] for s in seeds], [a[s] for s in seeds])
    ci = res.confidence_interval(confidence_level=LEVEL)
    return n, mean, float(ci.low), float(ci.high), float(res.pvalue), mean / sd


# -- the sweep as stored ----------------------------------------------------------------------
def sweep_names(store: Store) -> list[str]:
    return [
        r[0] for r in store.conn.execute("SELECT name FROM sweeps ORDER BY updated_wall DESC, name")
    ]


def load_sweep(store: Store, name: str | None = None, reference: str | None = None) -> SweepRuns:
    names = sweep_names(store)
    if not names:
        raise UsageError(f"{store.where} holds no sweep; run `colearn sweep` first")
    if name is None:
        name = names[0]
    elif name not in names:
        raise UsageError(
            f"--name {name!r}: no such sweep in {store.where}; sweeps there: {', '.join(names)}"
        )
    sweep = store.conn.execute(
        "SELECT reference_json FROM sweeps WHERE name = ?", (name,)
    ).fetchone()
    plan = list(
        store.db.query("SELECT * FROM sweep_runs WHERE sweep = ? ORDER BY position", [name])
    )
    variants = list(dict.fromkeys(r["variant_label"] for r in plan))
    profiles = list(dict.fromkeys(r["profile"] for r in plan))
    ref_label = None
    if reference is not None:
        wanted = _canon(reference)
        matches = [v for v in variants if _canon(v) == wanted]
        if not matches:
            raise UsageError(
                f"--reference {reference!r} is not a variant of sweep {name}; variants: {'; '.join(variants)}"
            )
        ref_label = matches[0]
    elif sweep[0] is not None:
        ref = json.loads(sweep[0])
        for r in plan:
            if json.loads(r["variant_json"]) == ref:
                ref_label = r["variant_label"]
                break
    measures: dict[str, dict[str, float | None]] = {}
    for pid, measure, value in store.conn.execute(
        "SELECT m.participant_id, m.measure, m.value FROM run_measures m JOIN sweep_runs r"
        " ON r.participant_id = m.participant_id AND r.sweep = ? JOIN participants p ON p.id = m.participant_id"
        " AND p.status = 'finished'",
        (name,),
    ):
        measures.setdefault(pid, {})[measure] = value
    runs = [
        {
            "participant_id": r["participant_id"],
            "variant": r["variant_label"],
            "profile": r["profile"],
            "seed": r["seed"],
            "measures": measures[r["participant_id"]],
        }
        for r in plan
        if r["participant_id"] in measures
    ]
    return SweepRuns(name, variants, profiles, ref_label, len(plan), runs)


def _canon(label: str) -> str:
    return ",".join(sorted(part.strip().replace(" ", "") for part in label.split(",")))


def summarize(sweep: SweepRuns) -> list[Summary]:
    out = []
    for v in sweep.variants:
        for p in sweep.profiles:
            cell = [r for r in sweep.runs if r["variant"] == v and r["profile"] == p]
            for m in MEASURES:
                vals = [r["measures"][m] for r in cell if r["measures"].get(m) is not None]
                mean, sd, lo, hi = mean_ci(vals)
                km = censored_cell(m, cell)
                km = km if km is not None and km.runs else None
                out.append(
                    Summary(
                        v,
                        p,
                        m,
                        len(vals),
                        len(cell),
                        mean,
                        sd,
                        lo,
                        hi,
                        km_median=km.median if km else None,
                        km_restricted_mean=km.restricted_mean if km else None,
                        km_tau=km.tau if km else None,
                        censored=km.censored if km else None,
                        bound=bound_flag(mean, *natural_range(m)),
                    )
                )
    return out


def effects(sweep: SweepRuns) -> list[Effect]:
    if sweep.reference is None:
        return []
    out = []
    for v in sweep.variants:
        if v == sweep.reference:
            continue
        for p in sweep.profiles:
            ref = [r for r in sweep.runs if r["variant"] == sweep.reference and r["profile"] == p]
            cell = [r for r in sweep.runs if r["variant"] == v and r["profile"] == p]
            for m in MEASURES:
                a = [r["measures"][m] for r in ref if r["measures"].get(m) is not None]
                b = [r["measures"][m] for r in cell if r["measures"].get(m) is not None]
                d, g, lo, hi = hedges_g(a, b)
                pairs = paired_effect(
                    {r["seed"]: r["measures"][m] for r in ref if r["measures"].get(m) is not None},
                    {r["seed"]: r["measures"][m] for r in cell if r["measures"].get(m) is not None},
                )
                out.append(
                    Effect(
                        v,
                        p,
                        m,
                        len(a),
                        len(b),
                        sum(a) / len(a) if a else None,
                        sum(b) / len(b) if b else None,
                        d,
                        g,
                        lo,
                        hi,
                        *pairs,
                    )
                )
    return out


# -- files --------------------------------------------------------------------------------------
def write_csv(path: Path, rows: Sequence[Any], header: Sequence[str] | None = None) -> Path:
    dicts = [asdict(r) if hasattr(r, "__dataclass_fields__") else r for r in rows]
    fields = list(header or (dicts[0].keys() if dicts else []))
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for d in dicts:
            w.writerow({k: ("" if d.get(k) is None else d.get(k)) for k in fields})
    return path


def run_table(sweep: SweepRuns) -> list[dict[str, Any]]:
    return [
        {
            "participant_id": r["participant_id"],
            "variant": r["variant"],
            "profile": r["profile"],
            "seed": r["seed"],
            **{m: r["measures"].get(m) for m in MEASURES},
        }
        for r in sweep.runs
    ]


@dataclass(frozen=True)
class ReportFiles:
    runs_csv: Path
    summary_csv: Path
    effects_csv: Path
    figures: list[Path]


def write_report(
    sweep: SweepRuns, out_dir: Path, figures: bool = True
) -> tuple[list[Summary], list[Effect], ReportFiles]:
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out {out_dir} is a file; allowed: a folder (created if missing)")
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(sweep)
    eff = effects(sweep)
    runs_csv = write_csv(
        out_dir / "runs.csv",
        run_table(sweep),
        ["participant_id", "variant", "profile", "seed", *MEASURES],
    )
    summary_csv = write_csv(out_dir / "summary.csv", summary, list(Summary.__dataclass_fields__))
    effects_csv = write_csv(out_dir / "effects.csv", eff, list(Effect.__dataclass_fields__))
    paths = []
    if figures and sweep.runs:
        from colearn_cli.sweeps.report_figure import figure

        for m in MEASURES:
            if m == "episodes":
                continue
            paths.append(figure(sweep, summary, m, out_dir / f"{m}.png"))
    return summary, eff, ReportFiles(runs_csv, summary_csv, effects_csv, paths)
