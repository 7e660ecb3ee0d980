"""Do the simulated teams behave like the thesis' teams? Expectations as data, checked over seeds.

An expectations file (protocols/profiles/thesis_teams.toml) lists `[[expect]]` entries: a
profile (or "*" for every profile checked), a per-set measure, the sets it is read in, how the
sets combine into one number per simulated participant (`stat`), a comparison and the thesis
passage it comes from. `check_profiles` simulates every profile with seeds 1..N in a world,
takes the mean over seeds with its 95 % t interval, and says pass or fail for each entry.
"""

from __future__ import annotations

import math
import os
import threading
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from colearn_cli.core.datafile import data_path, read_toml
from colearn_cli.core.protocol import PROTOCOL_DIR, Protocol
from colearn_cli.errors import UsageError

EXPECTATIONS_DIR: Final = PROTOCOL_DIR / "profiles"
DEFAULT_EXPECTATIONS: Final = "thesis_teams"
STATS: Final = ("min", "max", "mean", "change", "sum")
#: equality within float rounding counts for >= and <= (epsilon's floor is 0.2 exactly)
TOLERANCE: Final = 1e-9
OPS: dict[str, Callable[[float, float], bool]] = {
    ">=": lambda a, b: a >= b - TOLERANCE,
    "<=": lambda a, b: a <= b + TOLERANCE,
    ">": lambda a, b: a > b,
    "<": lambda a, b: a < b,
}
#: episodes of the initial epsilon decay (docs/method.md section 5: below 0.5 after seven)
INITIAL_DECAY: Final = 7

Rows = Sequence[Mapping[str, Any]]


def _shares(rows: Rows) -> dict[str, float] | None:
    succ = [r.get("strategy") for r in rows if r["outcome"] == "success"]
    if not succ:
        return None
    c = Counter(succ)
    return {s: 100.0 * c[s] / len(succ) for s in ("S1", "S2", "S3")}


def _share(strategy: str) -> Callable[[Rows], float | None]:
    def f(rows: Rows) -> float | None:
        sh = _shares(rows)
        return None if sh is None else sh[strategy]

    return f


def _done(rows: Rows) -> list[Mapping[str, Any]]:
    return [r for r in rows if r["outcome"] != "aborted"]


def _performance(rows: Rows) -> float | None:
    done = _done(rows)
    return 100.0 * sum(r["outcome"] == "success" for r in done) / len(done) if done else None


def _robot_share(rows: Rows) -> float | None:
    fail = [r for r in rows if r["outcome"] == "failure"]
    return 100.0 * sum(r.get("liability") == "robot" for r in fail) / len(fail) if fail else None


def _human_handover(rows: Rows) -> float:
    return float(
        sum(
            r["outcome"] == "failure"
            and r.get("liability") == "human"
            and r.get("end_cause") != "secondary_task"
            for r in rows
        )
    )


def _release_dropped(rows: Rows) -> float | None:
    """Of the robot's releases nobody held (the robot let go for the person to catch: S1 as the
    thesis means it), the share that fell: robot-liable drops over those and the catches."""
    drops = sum(
        r["outcome"] == "failure"
        and r.get("liability") == "robot"
        and r.get("end_cause") == "dropped"
        for r in rows
    )
    caught = sum(
        r["outcome"] == "success"
        and r.get("strategy") == "S1"
        and r.get("human_strategy") == "catch"
        for r in rows
    )
    return 100.0 * drops / (drops + caught) if drops + caught else None


def _epsilon(pick: Callable[..., float]) -> Callable[[Rows], float | None]:
    def f(rows: Rows) -> float | None:
        eps = [r["epsilon_after"] for r in rows if r["episode"] > INITIAL_DECAY]
        return pick(eps) if eps else None

    return f


def _top(rows: Rows) -> float | None:
    sh = _shares(rows)
    return None if sh is None else max(sh.values())


def _seen(rows: Rows) -> float:
    return float(len({r.get("strategy") for r in rows if r["outcome"] == "success"} - {None}))


def _last(key: str) -> Callable[[Rows], float | None]:
    def f(rows: Rows) -> float | None:
        return rows[-1].get(key) if rows else None

    return f


#: per-set measures: name -> (unit, meaning, function of one set's episode rows)
MEASURES: dict[str, tuple[str, str, Callable[[Rows], float | None]]] = {
    "episodes": ("count", "episodes in the set (not aborted)", lambda rows: len(_done(rows))),
    "performance": ("%", "successes / episodes", _performance),
    "share_S1": ("%", "S1 among the successes", _share("S1")),
    "share_S2": ("%", "S2 among the successes", _share("S2")),
    "share_S3": ("%", "S3 among the successes", _share("S3")),
    "top_share": ("%", "the most used strategy's share of the successes", _top),
    "strategies_seen": ("count", "strategies among the successes", _seen),
    "robot_share": ("%", "robot-liable failures among the failures", _robot_share),
    "human_handover_failures": (
        "count",
        "human-liable failures of the handover itself (not the secondary task)",
        _human_handover,
    ),
    "release_dropped": (
        "%",
        "of the robot's releases with nobody holding the object (S1 as meant: let go for a "
        "catch), the share that fell",
        _release_dropped,
    ),
    "p_palm_down": (
        "points",
        "P_palm_down = Q(palm_down, drop) - Q(palm_down, serve) at the end",
        _last("p_palm_down"),
    ),
    "p_palm_up": ("points", "P_palm_up at the end of the set", _last("p_palm_up")),
    "epsilon_min": ("1", "lowest epsilon after the initial decay", _epsilon(min)),
    "epsilon_max": ("1", "highest epsilon after the initial decay", _epsilon(max)),
}
#: measures between two sets: name -> (unit, meaning, function of (earlier, later) rows)
PAIR_MEASURES: dict[str, tuple[str, str, Callable[[Rows, Rows], float | None]]] = {
    "preferred_changed": (
        "0/1",
        "the most used strategy differs from the set before",
        lambda a, b: _changed(a, b),
    ),
}


def _changed(a: Rows, b: Rows) -> float | None:
    sa, sb = _shares(a), _shares(b)
    if sa is None or sb is None:
        return None
    return float(max(sa, key=sa.__getitem__) != max(sb, key=sb.__getitem__))


@dataclass(frozen=True)
class Expectation:
    profile: str  # a profile name, module:Class, or "*"
    measure: str
    sets: tuple[int, ...]
    stat: str
    op: str
    value: float
    passage: str
    why: str = ""

    @property
    def text(self) -> str:
        sets = ",".join(map(str, self.sets))
        return f"{self.stat} {self.measure} [sets {sets}] {self.op} {self.value:g}"

    def per_participant(self, by_set: Mapping[int, Rows]) -> float | None:
        """This expectation's number for one simulated participant (None: no data)."""
        if self.measure in PAIR_MEASURES:
            fn2 = PAIR_MEASURES[self.measure][2]
            vals = [fn2(by_set.get(s - 1, ()), by_set.get(s, ())) for s in self.sets]
        else:
            fn = MEASURES[self.measure][2]
            vals = [fn(by_set.get(s, ())) if by_set.get(s) else None for s in self.sets]
        if self.stat == "change":
            a, b = vals[0], vals[-1]
            return None if a is None or b is None else b - a
        got = [v for v in vals if v is not None]
        if not got:
            return None
        if self.stat == "min":
            return min(got)
        if self.stat == "max":
            return max(got)
        if self.stat == "sum":
            return sum(got)
        return sum(got) / len(got)


@dataclass(frozen=True)
class Expectations:
    path: Path
    entries: tuple[Expectation, ...]
    teams: dict[str, str] = field(default_factory=dict)  # profile -> what it stands for

    def for_profile(self, profile: str) -> list[Expectation]:
        return [e for e in self.entries if e.profile in ("*", profile)]


def _entry(raw: Mapping[str, Any], where: str) -> Expectation:
    if not isinstance(raw, Mapping):
        raise UsageError(
            f"{where}: not a table; allowed: [[expect]] with measure, sets, stat, op, value"
        )
    known = {"profile", "measure", "sets", "stat", "op", "value", "passage", "why"}
    extra = sorted(set(raw) - known)
    if extra:
        raise UsageError(f"{where}: unknown key {extra[0]!r}; allowed: {', '.join(sorted(known))}")
    for key in ("profile", "measure", "sets", "stat", "op", "value", "passage"):
        if key not in raw:
            raise UsageError(f"{where}: no {key!r}; every expectation needs {key}")
    measure = raw["measure"]
    if measure not in MEASURES and measure not in PAIR_MEASURES:
        allowed = ", ".join([*MEASURES, *PAIR_MEASURES])
        raise UsageError(f"{where}: unknown measure {measure!r}; allowed: {allowed}")
    sets = raw["sets"]
    if not (isinstance(sets, list) and sets and all(isinstance(s, int) and s >= 1 for s in sets)):
        raise UsageError(f"{where}: sets must be a list of set numbers (1, 2, ...), got {sets!r}")
    if raw["stat"] not in STATS:
        raise UsageError(f"{where}: unknown stat {raw['stat']!r}; allowed: {', '.join(STATS)}")
    if raw["op"] not in OPS:
        raise UsageError(f"{where}: unknown op {raw['op']!r}; allowed: {', '.join(OPS)}")
    value = raw["value"]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise UsageError(f"{where}: value must be a number, got {value!r}")
    return Expectation(
        str(raw["profile"]),
        measure,
        tuple(sets),
        raw["stat"],
        raw["op"],
        float(value),
        str(raw["passage"]),
        str(raw.get("why", "")),
    )


def load_expectations(name_or_path: str | Path = DEFAULT_EXPECTATIONS) -> Expectations:
    """Read and check an expectations file; one-line errors (UsageError)."""
    path = data_path(name_or_path, EXPECTATIONS_DIR)
    data = read_toml(path, EXPECTATIONS_DIR, UsageError, "expectations")
    raw = data.get("expect")
    if not isinstance(raw, list) or not raw:
        raise UsageError(f"{path}: no [[expect]] entries")
    entries = tuple(_entry(e, f"{path}: expect #{i + 1}") for i, e in enumerate(raw))
    teams = data.get("teams", {})
    if not isinstance(teams, Mapping):
        raise UsageError(f"{path}: [teams] must map a profile to what it stands for")
    return Expectations(path, entries, {str(k): str(v) for k, v in teams.items()})


# -- running ------------------------------------------------------------------------------
_local = threading.local()


def simulate_rows(
    protocol: Protocol, profile: str, seed: int, index: int, world: str
) -> list[dict]:
    """One simulated participant's episode rows (in a private in-memory store)."""
    from colearn_cli.store import Store
    from colearn_cli.study import PER_SET
    from colearn_cli.wiring import simulated_participant

    store = getattr(_local, "store", None)
    if store is None:
        store = _local.store = Store(None, memory=True)
    pid = f"check-{index}-{seed}"
    try:
        study = simulated_participant(
            store, protocol, pid, profile, seed=seed, index=index, world=world, commit=PER_SET
        )
        try:
            study.run()
        finally:
            study.world.close()
        return store.episodes(pid)
    finally:
        with store.atomic():
            for table in [*store.participant_tables(), "audit_log"]:
                store.conn.execute(f"DELETE FROM [{table}]")


def _job(args: tuple[Protocol, str, int, int, str]) -> list[dict]:
    return simulate_rows(*args)


def run_profiles(
    protocol: Protocol,
    profiles: Sequence[str],
    seeds: int,
    world: str,
    workers: int | None = None,
    on_done: Callable[[], None] | None = None,
) -> dict[str, list[list[dict]]]:
    """Episode rows of every profile x seed 1..seeds: profile -> one row list per seed."""
    from colearn_cli.sweeps.sweep import profile_index

    jobs = [
        (protocol, p, s, profile_index(p), world) for p in profiles for s in range(1, seeds + 1)
    ]
    workers = workers if workers is not None else (1 if world == "events" else os.cpu_count() or 1)
    results: list[list[dict]] = []
    if workers <= 1:
        for job in jobs:
            results.append(_job(job))
            if on_done:
                on_done()
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            for rows in pool.map(_job, jobs):
                results.append(rows)
                if on_done:
                    on_done()
    out: dict[str, list[list[dict]]] = {p: [] for p in profiles}
    for (_, p, _, _, _), rows in zip(jobs, results):
        out[p].append(rows)
    return out


# -- judging ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Verdict:
    profile: str
    expectation: Expectation
    mean: float | None
    ci: tuple[float, float] | None
    n: int  # participants with data
    passed: bool


def mean_ci(values: Sequence[float]) -> tuple[float, tuple[float, float] | None]:
    """The mean and its 95 % t interval (scipy.stats.t), None for fewer than two values."""
    n = len(values)
    m = sum(values) / n
    if n < 2:
        return m, None
    from scipy import stats

    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return m, (m - half, m + half)


def judge(profile: str, runs: Sequence[Rows], expectations: Sequence[Expectation]) -> list[Verdict]:
    by_sets = []
    for rows in runs:
        by_set: dict[int, list[Mapping[str, Any]]] = {}
        for r in rows:
            by_set.setdefault(int(r["set_index"]), []).append(r)
        by_sets.append(by_set)
    out = []
    for e in expectations:
        vals = [v for b in by_sets if (v := e.per_participant(b)) is not None]
        if not vals:
            out.append(Verdict(profile, e, None, None, 0, False))
            continue
        m, ci = mean_ci(vals)
        out.append(Verdict(profile, e, m, ci, len(vals), OPS[e.op](m, e.value)))
    return out
