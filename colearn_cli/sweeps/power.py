"""Power by simulation: a study's whole design run many times with simulated participants drawn
from a mix of profiles, each replication analysed like the real study, so that for each
number of participants N the probability of detecting each condition difference is counted.

Replication r is one simulated cohort: its participant in slot i has its own seed, profile
draw and the order enrolment would give the i-th participant, so a cohort of N = 12 is the
first twelve of the cohort of N = 24 (common random numbers: the curve over N is smooth, and
larger N reuse the runs of smaller ones). Runs go through the sweep executor (a process pool
or Dask) and stream to the database (power_runs, several to a transaction, none kept in
memory; the analysis reads them back a replication at a time): a run with more replications
or larger N computes only what it does not have.
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from colearn_cli.core.design import StudyDesign
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.store.assignments import block_protocols
from colearn_cli.sweeps.cohort import Mix, layout_of, run_blocks
from colearn_cli.sweeps.executor import LOCAL, check_executor, execute, write_batched

#: the per-block measures a power run keeps (docs/designs.md)
MEASURES = ("performance", "robot_liability", "s1", "s2", "s3", "episodes")


@dataclass(frozen=True)
class PowerRun:
    """One simulated participant of one replication (picklable, for the workers)."""

    position: int
    design_key: str
    design: StudyDesign
    replication: int  # from 1
    slot: int  # from 1
    order: tuple[str, ...]
    profile: str
    seed: int
    world: str


@dataclass(frozen=True)
class PowerResult:
    position: int
    replication: int
    slot: int
    profile: str
    order: tuple[str, ...]
    blocks: tuple[dict[str, Any], ...]  # condition, position, block, and MEASURES
    seconds: float


def design_key(design: StudyDesign, mix: Mix, world: str) -> str:
    """A short hash of everything that makes the runs (the target N and the names do not)."""
    text = json.dumps(
        {
            "design": design.design,
            "conditions": [[c.name, c.protocol.as_dict()] for c in design.conditions],
            "blocks": [design.blocks.per_condition, design.blocks.sets, design.blocks.learner],
            "order": [design.order_scheme, design.seed, [list(o) for o in design.fixed_orders]],
            "mix": mix.as_dict(),
            "world": world,
        },
        sort_keys=True,
    )
    return hashlib.sha1(text.encode()).hexdigest()[:10]


def replication_seed(design: StudyDesign, replication: int) -> int:
    return design.seed * 1_000_003 + replication


def plan_power(
    design: StudyDesign, mix: Mix, ns: Sequence[int], replications: int, world: str = "events"
) -> list[PowerRun]:
    """Every participant of every replication up to the largest N."""
    if not ns or any(n < 2 for n in ns):
        raise UsageError(f"--n {','.join(map(str, ns))} is not allowed; allowed: numbers >= 2")
    if replications < 2:
        raise UsageError(f"--replications {replications} is not allowed; allowed: 2 or more")
    if world not in ("events", "pybullet"):
        raise UsageError(f"--world {world!r} is not allowed; allowed: events, pybullet")
    key = design_key(design, mix, world)
    runs: list[PowerRun] = []
    for r in range(1, replications + 1):
        seed = replication_seed(design, r)
        d = replace(design, seed=seed)  # a random order scheme draws anew each replication
        given: list[Any] = []
        for slot in range(1, max(ns) + 1):
            a = d.assign(given)
            given.append(a)
            runs.append(
                PowerRun(
                    len(runs), key, design, r, slot, a.order, mix.draw(seed, slot), seed, world
                )
            )
    return runs


_local = threading.local()


def compute_power_run(spec: PowerRun) -> PowerResult:
    """Simulate one participant through its blocks in a private in-memory store (worker side)."""
    t = time.perf_counter()
    store = getattr(_local, "store", None)
    if store is None:
        store = _local.store = Store(None, memory=True)
    pid = f"pw-{spec.replication}-{spec.slot}"
    planned = block_protocols(spec.design, spec.order)
    try:
        first = planned[0][1]
        store.add_participant(
            pid,
            protocol_name=first.name,
            protocol_values=first.as_dict(),
            layout=layout_of(spec.design),
            kind="simulated",
            human=spec.profile,
            world=spec.world,
            seed=spec.seed,
        )
        run_blocks(
            store,
            pid,
            planned,
            spec.profile,
            seed=spec.seed,
            index=spec.slot,
            world=spec.world,
            learner=spec.design.blocks.learner,
        )
        episodes = store.episodes(pid)
        blocks = tuple(
            {
                "condition": b.condition,
                "position": b.position,
                "block": b.index,
                **block_measures(
                    [e for e in episodes if b.first_set <= e["set_index"] <= b.last_set]
                ),
            }
            for b, _ in planned
        )
    finally:
        store.withdraw(pid)
        store.conn.execute("DELETE FROM audit_log")
    return PowerResult(
        spec.position,
        spec.replication,
        spec.slot,
        spec.profile,
        spec.order,
        blocks,
        time.perf_counter() - t,
    )


def block_measures(episodes: Sequence[dict[str, Any]]) -> dict[str, float | None]:
    """Performance (% of finished episodes that succeeded), the robot's share of the failures,
    the strategies' shares of the successes, and the number of finished episodes
    (core.metrics, as the report computes them)."""
    from colearn_cli.core.metrics import measures

    m = measures(episodes, "", None)
    return {
        "performance": m.performance_rate,
        "robot_liability": m.liability_shares.get("robot"),
        "s1": m.strategy_shares.get("S1"),
        "s2": m.strategy_shares.get("S2"),
        "s3": m.strategy_shares.get("S3"),
        "episodes": float(m.episodes),
    }


# -- the store ---------------------------------------------------------------------------
def stored_keys(store: Store, key: str) -> set[tuple[int, int]]:
    """(replication, slot) of every run the database has for this design key."""
    return {
        (rep, slot)
        for rep, slot in store.conn.execute(
            "SELECT replication, slot FROM power_runs WHERE design_key = ?", (key,)
        )
    }


def stored_runs(store: Store, key: str) -> dict[tuple[int, int], PowerResult]:
    """Every stored run of this design key (all in memory: for small designs and tests)."""
    return dict(StoredResults(store, key).items())


def _result(rep: int, slot: int, profile: str, order: str, blocks: str) -> PowerResult:
    return PowerResult(
        -1, rep, slot, profile, tuple(json.loads(order)), tuple(json.loads(blocks)), 0.0
    )


class StoredResults(Mapping[tuple[int, int], PowerResult]):
    """The stored runs of one design key as a read-only mapping (replication, slot) -> result,
    read from the database one replication at a time (the analysis walks them so), so that a
    curve over many thousands of runs holds one replication's results, not all of them.

    `wanted` limits it to the replications a plan holds and, per replication, its slots up to
    the largest one planned. It reads through the store's connection: use it while the store
    is open.
    """

    def __init__(self, store: Store, key: str, wanted: dict[int, int] | None = None) -> None:
        self.conn = store.conn
        self.key = key
        self.wanted = wanted
        self._rep: int | None = None
        self._cache: dict[int, PowerResult] = {}

    def _wants(self, rep: int, slot: int) -> bool:
        return self.wanted is None or slot <= self.wanted.get(rep, 0)

    def _replication(self, rep: int) -> dict[int, PowerResult]:
        if rep != self._rep:
            self._cache = {
                row[1]: _result(*row)
                for row in self.conn.execute(
                    "SELECT replication, slot, profile, order_json, blocks_json FROM power_runs"
                    " WHERE design_key = ? AND replication = ?",
                    (self.key, rep),
                )
                if self._wants(rep, row[1])
            }
            self._rep = rep
        return self._cache

    def __getitem__(self, k: tuple[int, int]) -> PowerResult:
        rep, slot = k
        return self._replication(rep)[slot]

    def __iter__(self) -> Iterator[tuple[int, int]]:
        rows = self.conn.execute(
            "SELECT replication, slot FROM power_runs WHERE design_key = ?"
            " ORDER BY replication, slot",
            (self.key,),
        ).fetchall()
        return iter([(r, s) for r, s in rows if self._wants(r, s)])

    def __len__(self) -> int:
        return sum(1 for _ in self)


def write_power_run(store: Store, key: str, study: str, res: PowerResult) -> None:
    with store.atomic():
        store.conn.execute(
            "INSERT OR REPLACE INTO power_runs (design_key, study, replication, slot, profile,"
            " order_json, blocks_json, seconds) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (
                key,
                study,
                res.replication,
                res.slot,
                res.profile,
                json.dumps(list(res.order)),
                json.dumps(list(res.blocks)),
                res.seconds,
            ),
        )


@dataclass
class PowerOutcome:
    planned: int
    reused: int
    ran: int
    seconds: float
    #: the plan's runs, read from the database as the analysis asks for them (store open)
    results: Mapping[tuple[int, int], PowerResult]


def run_power(
    store: Store,
    design: StudyDesign,
    plan: Sequence[PowerRun],
    *,
    workers: int = 1,
    executor: str = LOCAL,
    scheduler: str | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_run: Callable[[int], None] | None = None,
) -> PowerOutcome:
    """Compute the runs the database does not have yet. Results stream from the workers to
    the database (executor.write_batched: several runs a transaction, each whole or not at
    all) and are not kept: the outcome's `results` reads them back when asked."""
    check_executor(executor, scheduler, workers)
    if not plan:
        return PowerOutcome(0, 0, 0, 0.0, {})
    key = plan[0].design_key
    have = stored_keys(store, key)
    todo = [r for r in plan if (r.replication, r.slot) not in have]
    del have
    if on_start:
        on_start(len(plan), len(plan) - len(todo))
    t0 = time.perf_counter()
    n = 0
    results = execute(
        todo, compute_power_run, workers=workers, executor=executor, scheduler=scheduler
    )
    name = design.name
    for _ in write_batched(
        store, results, lambda st, res: write_power_run(st, key, name, res), on_run
    ):
        n += 1
    wanted: dict[int, int] = {}
    for r in plan:
        wanted[r.replication] = max(wanted.get(r.replication, 0), r.slot)
    return PowerOutcome(
        len(plan),
        len(plan) - len(todo),
        n,
        time.perf_counter() - t0,
        StoredResults(store, key, wanted),
    )


# -- the analysis ------------------------------------------------------------------------
@dataclass(frozen=True)
class PowerRow:
    """The detection probability of one comparison at one N."""

    n: int
    comparison: str  # "b - a", or "any difference (Friedman)"
    power: float
    mc_error: float  # Monte-Carlo standard error: sqrt(power (1 - power) / replications)
    replications: int
    mean_difference: float | None  # the mean paired difference over replications (b - a)


#: analyse(observations, conditions) -> an object with .pairs (each .a .b .mean .p) and .friedman
Analyse = Callable[[Sequence[Any], Sequence[str]], Any]


def power_curve(
    design: StudyDesign,
    results: Mapping[tuple[int, int], PowerResult],
    ns: Sequence[int],
    *,
    measure: str,
    alpha: float,
    analyse: Analyse,
    observation: Callable[[str, str, int, float], Any],
) -> list[PowerRow]:
    """For each N, the share of replications whose analysis detects each difference at alpha."""
    if measure not in MEASURES:
        raise UsageError(f"--measure {measure!r} is not allowed; allowed: {', '.join(MEASURES)}")
    if not 0 < alpha < 1:
        raise UsageError(f"--alpha {alpha} is not allowed; allowed: 0 < alpha < 1")
    reps = sorted({r for r, _ in results})
    names = design.condition_names
    rows: list[PowerRow] = []
    for n in ns:
        hits: dict[str, int] = {}
        diffs: dict[str, list[float]] = {}
        for r in reps:
            obs = []
            for slot in range(1, n + 1):
                res = results.get((r, slot))
                if res is None:
                    raise UsageError(f"replication {r} has no participant {slot}; run it first")
                for b in res.blocks:
                    v = b.get(measure)
                    obs.append(
                        observation(
                            f"{r}-{slot}",
                            b["condition"],
                            b["position"],
                            math.nan if v is None else float(v),
                        )
                    )
            tests = analyse(obs, names)
            for d in tests.pairs:
                label = f"{d.b} - {d.a}"
                hits[label] = hits.get(label, 0) + int(d.p == d.p and d.p < alpha)
                if d.mean == d.mean:
                    diffs.setdefault(label, []).append(d.mean)
            if len(names) >= 3:
                label = "any difference (Friedman)"
                f = tests.friedman
                hits[label] = hits.get(label, 0) + int(f is not None and f.p < alpha)
        for label, k in hits.items():
            p = k / len(reps)
            ds = diffs.get(label)
            rows.append(
                PowerRow(
                    n,
                    label,
                    p,
                    math.sqrt(p * (1 - p) / len(reps)),
                    len(reps),
                    sum(ds) / len(ds) if ds else None,
                )
            )
    return rows


def power_figure(
    rows: Sequence[PowerRow], path: Path, *, title: str, alpha: float, measure: str
) -> Path:
    """Power over N, one line per comparison, whiskers of 1.96 Monte-Carlo errors."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(r.comparison for r in rows))
    ns = sorted({r.n for r in rows})
    # comparisons side by side around each N, so that equal values do not hide each other
    step = 0.012 * (max(ns) - min(ns) or max(ns))
    fig, ax = plt.subplots(figsize=(10, 5), dpi=110)
    for i, label in enumerate(labels):
        mine = [r for r in rows if r.comparison == label]
        omnibus = label.startswith("any")
        dodge = (i - (len(labels) - 1) / 2) * step
        ax.errorbar(
            [r.n + dodge for r in mine],
            [r.power for r in mine],
            yerr=[  # 1.96 Monte-Carlo errors, cut at 0 and 1 where a probability ends
                [min(1.96 * r.mc_error, r.power) for r in mine],
                [min(1.96 * r.mc_error, 1 - r.power) for r in mine],
            ],
            label=label,
            marker="o",
            capsize=3,
            linestyle="--" if omnibus else "-",
            color="black" if omnibus else f"C{i}",
            linewidth=2.2 if omnibus else 1.4,
        )
    ax.axhline(0.8, color="grey", linewidth=0.8, linestyle=":")
    ax.axhline(alpha, color="firebrick", linewidth=0.8, linestyle=":")
    ax.text(ax.get_xlim()[0], 0.81, " 0.8", color="grey", fontsize=8, va="bottom")
    ax.text(
        ax.get_xlim()[0],
        alpha + 0.01,
        f" alpha {alpha:g}",
        color="firebrick",
        fontsize=8,
        va="bottom",
    )
    ax.set_ylim(-0.02, 1.02)
    ax.set_xticks(ns)
    ax.set_xlabel("participants (N)")
    ax.set_ylabel(f"probability of detecting the difference (p < {alpha:g})")
    reps = rows[0].replications if rows else 0
    ax.set_title(f"{title}: power by simulation, {measure}, {reps} replications", fontsize=10)
    ax.legend(
        fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="b - a", title_fontsize=8
    )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
