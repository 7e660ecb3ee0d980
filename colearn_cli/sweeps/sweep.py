"""Sweeps: simulated participants over protocol variants x human profiles x seeds, in parallel.

Each run is one simulated participant. Workers (separate processes, or a Dask cluster;
colearn_cli/sweeps/executor.py) compute a run into a private in-memory Store and return its
rows; the parent is the only writer of the database and writes each run whole, in plan order,
a batch of runs to a transaction, so a sweep is resumable (finished participants are skipped)
and two sweeps with the same grid write the same rows whatever the number of workers.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import threading
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import SCHEMA, Protocol
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.study import PER_SET
from colearn_cli.sweeps.executor import DASK as DASK
from colearn_cli.sweeps.executor import EXECUTORS as EXECUTORS
from colearn_cli.sweeps.executor import LOCAL, Progress, check_executor, execute, write_batched
from colearn_cli.sweeps.measures import MEASURES, run_measures
from colearn_cli.wiring import WORLDS, load_human, simulated_participant

BASE_LABEL = "base"

#: parents before children when a run's rows are copied into the database (others: 5)
_WRITE_ORDER = {"participants": 0, "sessions": 1, "sets": 2, "episodes": 3, "audit_log": 9}


# -- the grid ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One combination of --vary values: protocol overrides, in the order they were given."""

    overrides: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        if not self.overrides:
            return BASE_LABEL
        return ", ".join(f"{k}={_text(v)}" for k, v in self.overrides)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.overrides)


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v.is_integer():
        return f"{v:g}"
    return str(v)


def parse_vary(specs: Sequence[str], base: Protocol) -> tuple[dict[str, list[Any]], list[Variant]]:
    """`--vary KEY=V1,V2` (repeatable) -> the factors and their crossed variants.

    Every value is validated through Protocol.with_overrides, so a bad one is one line naming
    the option, the key and what is allowed.
    """
    factors: dict[str, list[Any]] = {}
    for spec in specs:
        raw_key, sep, raw_values = spec.partition("=")
        raw_key = raw_key.strip()
        if not sep or not raw_key:
            raise UsageError(f"--vary {spec!r} is not KEY=V1,V2,...; example: --vary lambda=0,0.8")
        origin = f"--vary {raw_key}"
        texts = [t.strip() for t in raw_values.split(",")]
        if not raw_values.strip() or any(not t for t in texts):
            raise UsageError(f"--vary {spec!r} has an empty value; example: --vary lambda=0,0.8")
        key = None
        values: list[Any] = []
        for t in texts:
            proto = base.with_overrides({raw_key: t}, origin=origin)
            key = next(k for k in SCHEMA if proto.sources.get(k) == origin)
            value = proto.values[key]
            if value in values:
                raise UsageError(f"{origin}: value {t!r} is given twice (as {_text(value)})")
            values.append(value)
        assert key is not None
        if key in factors:
            raise UsageError(
                f"--vary {key} is given twice; put all its values in one --vary {key}=..."
            )
        factors[key] = values
    variants = [
        Variant(tuple(zip(factors, combo))) for combo in itertools.product(*factors.values())
    ]
    for v in variants:  # relations between keys (epsilon_floor <= epsilon_cap, ...)
        base.with_overrides(v.as_dict(), origin=f"--vary variant {v.label}")
    return factors, variants


def parse_profiles(text: str) -> list[str]:
    profiles = [p.strip() for p in text.split(",") if p.strip()]
    if not profiles:
        raise UsageError(
            "--profiles names no profile; allowed: " + ", ".join(PROFILES) + ", or module:Class"
        )
    if len(set(profiles)) != len(profiles):
        raise UsageError(f"--profiles {text!r} names a profile twice")
    for p in profiles:
        load_human(p)  # one line if unknown
    return profiles


def profile_index(profile: str) -> int:
    """The participant index of a profile's random streams: stable whatever --profiles order,
    so the same profile and seed meet the same random draws in every variant."""
    names = list(PROFILES)
    if profile in names:
        return names.index(profile)
    return 100 + zlib.crc32(profile.encode()) % 100_000


def variant_key(protocol: Protocol, world: str) -> str:
    """A short hash of every protocol value and the world: equal keys, equal runs."""
    text = json.dumps({"protocol": protocol.as_dict(), "world": world}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def sweep_participant_id(key: str, profile: str, seed: int) -> str:
    safe = profile.replace(":", "-").replace(".", "-")
    return f"sw-{key}-{safe}-{seed}"


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to compute one run (picklable)."""

    participant_id: str
    protocol: Protocol
    variant: Variant
    variant_key: str
    profile: str
    seed: int
    index: int
    world: str
    command: str | None
    position: int


@dataclass(frozen=True)
class SweepPlan:
    name: str
    base: Protocol
    factors: dict[str, list[Any]]
    variants: list[Variant]
    profiles: list[str]
    seeds: list[int]
    world: str
    runs: list[RunSpec]
    reference: Variant | None  # the thesis configuration, when one of the variants is it


def thesis_reference(variants: Sequence[Variant]) -> Variant | None:
    """The variant whose varied keys all hold the thesis protocol's values, if there is one."""
    from colearn_cli.core.protocol import load_protocol

    thesis = load_protocol("thesis")
    for v in variants:
        if all(thesis.values[k] == val for k, val in v.overrides):
            return v
    return None


def plan_sweep(
    name: str,
    base: Protocol,
    vary: Sequence[str],
    profiles: Sequence[str],
    seeds: int,
    *,
    first_seed: int = 1,
    world: str = "events",
    command: str | None = None,
) -> SweepPlan:
    """The runs of a sweep, variant-major, then profile, then seed."""
    if not name or any(c.isspace() for c in name):
        raise UsageError(
            f"--name {name!r} is not allowed; allowed: a non-empty name without spaces"
        )
    if seeds < 1:
        raise UsageError(f"--seeds {seeds} is not allowed; allowed: 1 or more")
    if world not in WORLDS or world == "ros":
        raise UsageError(f"--world {world!r} is not allowed; allowed: events, pybullet")
    factors, variants = parse_vary(vary, base)
    seed_list = list(range(first_seed, first_seed + seeds))
    runs: list[RunSpec] = []
    for v in variants:
        proto = base.with_overrides(v.as_dict(), origin="--vary") if v.overrides else base
        key = variant_key(proto, world)
        for profile in profiles:
            for seed in seed_list:
                runs.append(
                    RunSpec(
                        sweep_participant_id(key, profile, seed),
                        proto,
                        v,
                        key,
                        profile,
                        seed,
                        profile_index(profile),
                        world,
                        command,
                        len(runs),
                    )
                )
    return SweepPlan(
        name,
        base,
        factors,
        variants,
        list(profiles),
        seed_list,
        world,
        runs,
        thesis_reference(variants),
    )


# -- one run in a worker ------------------------------------------------------------------
@dataclass(frozen=True)
class RunResult:
    """A computed run: its rows per table (columns, rows) and its measures."""

    participant_id: str
    position: int
    tables: dict[str, tuple[tuple[str, ...], list[tuple]]]
    measures: dict[str, float | None]
    seconds: float


_local = threading.local()


def _worker_store() -> Store:
    """One in-memory Store per worker thread, emptied after every run (migrations run once)."""
    store = getattr(_local, "store", None)
    if store is None:
        store = _local.store = Store(None, memory=True)
    return store


def compute_run(spec: RunSpec) -> RunResult:
    """Simulate one participant into a private in-memory Store and return its rows (worker side)."""
    t = time.perf_counter()
    store = _worker_store()
    pid = spec.participant_id
    try:
        study = simulated_participant(
            store,
            spec.protocol,
            pid,
            spec.profile,
            seed=spec.seed,
            index=spec.index,
            world=spec.world,
            variant=spec.variant.as_dict() or None,
            commit=PER_SET,
            command=spec.command,
        )
        try:
            study.run()
        finally:
            study.world.close()
        tables = _rows_of(store, pid)
        measures = run_measures(store.episodes(pid), spec.profile)
    finally:
        _clear(store)
    return RunResult(pid, spec.position, tables, measures, time.perf_counter() - t)


def _rows_of(store: Store, pid: str) -> dict[str, tuple[tuple[str, ...], list[tuple]]]:
    out = {}
    for table in [*store.participant_tables(), "audit_log"]:
        col = "id" if table == "participants" else "participant_id"
        cur = store.conn.execute(f"SELECT * FROM [{table}] WHERE [{col}] = ?", (pid,))
        rows = cur.fetchall()
        if rows:
            out[table] = (tuple(d[0] for d in cur.description), rows)
    return out


def _clear(store: Store) -> None:
    with store.atomic():
        for table in [*store.participant_tables(), "audit_log"]:
            store.conn.execute(f"DELETE FROM [{table}]")


# -- the single writer --------------------------------------------------------------------
def write_run(store: Store, result: RunResult) -> None:
    """Copy a computed run into the database in one transaction (a replaced run's old rows go)."""
    pid = result.participant_id
    old = store.participant(pid)
    if old is not None:
        if old["kind"] != "simulated":
            raise UsageError(
                f"participant {pid} in {store.where} is a live participant; not replacing it"
            )
        # withdraw deletes every row naming the participant, the sweeps' plan rows too: keep those
        plan_rows = store.conn.execute(
            "SELECT * FROM sweep_runs WHERE participant_id = ?", (pid,)
        ).fetchall()
        store.withdraw(
            pid, reason="replaced by a sweep run with the same variant, profile and seed"
        )
        with store.atomic():
            store.conn.executemany(
                f"INSERT INTO sweep_runs VALUES ({', '.join('?' * 8)})", plan_rows
            )
    conn = store.conn
    tables = sorted(result.tables.items(), key=lambda kv: _WRITE_ORDER.get(kv[0], 5))
    with store.atomic():
        sessions: dict[int, int] = {}
        for table, (cols, rows) in tables:
            renumbered = table != "participants" and "id" in cols
            keep = [i for i, c in enumerate(cols) if not (renumbered and c == "id")]
            names = [cols[i] for i in keep]
            sql = f"INSERT INTO [{table}] ({', '.join(f'[{n}]' for n in names)}) VALUES ({', '.join('?' * len(names))})"
            sid = cols.index("session_id") if "session_id" in cols else None
            if table == "sessions":
                for row in rows:
                    cur = conn.execute(sql, [row[i] for i in keep])
                    assert cur.lastrowid is not None
                    sessions[row[cols.index("id")]] = cur.lastrowid
                continue
            if sid is not None and sessions:
                rows = [(*r[:sid], sessions.get(r[sid], r[sid]), *r[sid + 1 :]) for r in rows]
            conn.executemany(sql, [[r[i] for i in keep] for r in rows] if renumbered else rows)
        write_measures(store, pid, result.measures)


def write_measures(store: Store, pid: str, measures: dict[str, float | None]) -> None:
    store.conn.executemany(
        "INSERT INTO run_measures (participant_id, measure, value) VALUES (?, ?, ?)"
        " ON CONFLICT(participant_id, measure) DO UPDATE SET value = excluded.value",
        [(pid, k, None if v is None else round(float(v), 12)) for k, v in measures.items()],
    )


def record_plan(store: Store, plan: SweepPlan, command: str | None) -> None:
    """The sweep's definition and its plan of runs, replacing an earlier definition of the name."""
    now = time.time()
    with store.atomic():
        store.conn.execute(
            "INSERT INTO sweeps (name, protocol_name, protocol_json, factors_json, profiles_json, seeds_json,"
            " world, reference_json, command, created_wall, updated_wall) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
            " ON CONFLICT(name) DO UPDATE SET protocol_name = excluded.protocol_name,"
            " protocol_json = excluded.protocol_json, factors_json = excluded.factors_json,"
            " profiles_json = excluded.profiles_json, seeds_json = excluded.seeds_json, world = excluded.world,"
            " reference_json = excluded.reference_json, command = excluded.command,"
            " updated_wall = excluded.updated_wall",
            (
                plan.name,
                plan.base.name,
                json.dumps(plan.base.as_dict(), sort_keys=True),
                json.dumps(plan.factors),
                json.dumps(plan.profiles),
                json.dumps(plan.seeds),
                plan.world,
                None if plan.reference is None else json.dumps(plan.reference.as_dict()),
                command,
                now,
                now,
            ),
        )
        store.conn.execute("DELETE FROM sweep_runs WHERE sweep = ?", (plan.name,))
        store.conn.executemany(
            "INSERT INTO sweep_runs (sweep, participant_id, variant_key, variant_label, variant_json, profile,"
            " seed, position) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (
                    plan.name,
                    r.participant_id,
                    r.variant_key,
                    r.variant.label,
                    json.dumps(r.variant.as_dict()),
                    r.profile,
                    r.seed,
                    r.position,
                )
                for r in plan.runs
            ],
        )


def finished_runs(store: Store, plan: SweepPlan) -> set[str]:
    """Planned participants already finished in the database (their measures filled in if missing)."""
    wanted = {r.participant_id: r for r in plan.runs}
    done = {
        row[0]
        for row in store.conn.execute(
            "SELECT id FROM participants WHERE status = 'finished' AND kind = 'simulated'"
        )
        if row[0] in wanted
    }
    with_measures = {
        row[0]
        for row in store.conn.execute(
            "SELECT participant_id FROM run_measures GROUP BY participant_id HAVING COUNT(*) >= ?",
            (len(MEASURES),),
        )
    }
    for pid in done - with_measures:
        with store.atomic():
            write_measures(store, pid, run_measures(store.episodes(pid), wanted[pid].profile))
    return done


# -- execution ------------------------------------------------------------------------------
@dataclass
class SweepOutcome:
    planned: int
    skipped: int
    ran: int
    seconds: float
    compute_seconds: float = 0.0
    runs_per_second: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        self.runs_per_second = self.ran / self.seconds if self.seconds > 0 else 0.0


def run_sweep(
    store: Store,
    plan: SweepPlan,
    *,
    workers: int = 1,
    executor: str = LOCAL,
    scheduler: str | None = None,
    command: str | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_run: Progress | None = None,
) -> SweepOutcome:
    """Record the plan, skip finished runs, compute the rest and write each as it arrives
    (committed in batches of about a second: a crash loses at most that, which a resume
    recomputes from the seeds)."""
    check_executor(executor, scheduler, workers)
    record_plan(store, plan, command)
    done = finished_runs(store, plan)
    todo = [r for r in plan.runs if r.participant_id not in done]
    if on_start:
        on_start(len(plan.runs), len(done))
    t0 = time.perf_counter()
    compute = 0.0
    results = execute(todo, compute_run, workers=workers, executor=executor, scheduler=scheduler)
    n = 0
    # in plan order: the same rows (row order, session ids) whatever the executor; a batch of
    # runs to a transaction, each run whole (a savepoint)
    for res in write_batched(store, results, write_run, on_run):
        compute += res.seconds
        n += 1
    return SweepOutcome(len(plan.runs), len(done), n, time.perf_counter() - t0, compute)
