"""Choose profile parameters by a seeded grid search against the thesis teams' expectations.

For each profile, a small grid over the parameters that shape its team's pattern (below);
every combination is simulated with seeds 1..S in the event world under the thesis protocol
and judged against protocols/profiles/thesis_teams.toml (as `colearn profiles check` does).
A combination scores the expectations it meets, then its smallest margin (in half-widths of
the 95 % interval). With --pybullet the best `--finalists` combinations of the event world are
simulated in the PyBullet world too (seeds 1..`--pybullet-seeds`, the workers given the
combination), and the winner is the best by the worse of its two worlds. It prints every
combination's score and what it chose; the chosen values are the defaults in
colearn_cli/core/humans.py.

    python bench/calibrate_profiles.py                      # every profile, events
    python bench/calibrate_profiles.py --profile trainer,explorer --pybullet
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from colearn_cli.core import humans  # noqa: E402
from colearn_cli.core.protocol import load_protocol  # noqa: E402
from colearn_cli.sweeps.profiles import judge, load_expectations  # noqa: E402

#: the searched parameters of each profile (each grid includes the shipped value)
GRIDS: dict[str, dict[str, tuple]] = {
    "trainer": {
        "learning_rate": (0.25, 0.4),
        "leaves_served": (0.5, 0.75, 1.0),
        "keeps_palm_down": (0.7, 0.85, 1.0),
    },
    "puller": {"learning_rate": (0.05, 0.1, 0.2), "patience_s": (2.0, 4.0)},
    "taker": {"learning_rate": (0.03, 0.05, 0.08), "patience_s": (6.0, 10.0)},
    "overloaded": {"lapse_rate": (0.35, 0.45), "late": (0.05, 0.1), "fumble": (0.2, 0.25)},
    "switcher": {"practice": (0.85, 0.88), "yank": (0.08, 0.12)},
    "explorer": {"temperature": (16.0, 25.0), "lapse_rate": (0.12, 0.2, 0.25, 0.3)},
}


def score(verdicts: list) -> tuple[int, float]:
    """Expectations met, then the smallest margin: how far the worst mean is on its side of
    its threshold, in half-widths of its 95 % interval (an expectation whose values do not vary,
    such as epsilon at its floor of 0.2, says nothing about the choice and is left out)."""
    met = sum(v.passed for v in verdicts)
    margins = []
    for v in verdicts:
        if v.mean is None:
            margins.append(-1e9)
            continue
        d = v.mean - v.expectation.value
        d = d if v.expectation.op in (">=", ">") else -d
        half = (v.ci[1] - v.ci[0]) / 2 if v.ci is not None else 0.0
        if half > 1e-12:
            margins.append(d / half)
    return met, min(margins, default=0.0)


def _apply(name: str, params: dict) -> humans.Profile:
    """Put the combination in place of the shipped profile; returns the shipped one."""
    base = humans.PROFILES[name]
    changes = dict(params)
    if "temperature" in changes and base.temperature == base.min_temperature:
        changes["min_temperature"] = changes["temperature"]  # a profile that does not settle
    humans.PROFILES[name] = dataclasses.replace(base, **changes)
    return base


def _one(job: tuple) -> list:
    """One participant in a worker that `_apply` gave the combination (spawned workers import
    the shipped profiles afresh: without it they simulated the shipped values, not the
    combination)."""
    from colearn_cli.sweeps.profiles import simulate_rows

    return simulate_rows(*job)


def evaluate(
    name: str, params: dict, seeds: int, world: str, expectations, workers=None, pooled=None
) -> list:
    """The combination's verdicts: the event world in this process, PyBullet (or `pooled`) in
    spawned workers, one participant each."""
    from colearn_cli.sweeps.sweep import profile_index

    protocol = load_protocol("thesis")
    jobs = [(protocol, name, s, profile_index(name), world) for s in range(1, seeds + 1)]
    if not (world != "events" if pooled is None else pooled):
        base = _apply(name, params)
        try:
            runs = [_one(job) for job in jobs]
        finally:
            humans.PROFILES[name] = base
    else:
        import multiprocessing
        import os
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(
            max_workers=workers or os.cpu_count() or 1,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_apply,
            initargs=(name, params),
        ) as pool:
            runs = list(pool.map(_one, jobs))
    return judge(name, runs, expectations.for_profile(name))


def _rank(entry: tuple) -> tuple:
    """(score, grid order, params): the most met first, then the largest margin, then grid
    order."""
    (met, margin), order, _ = entry
    return (-met, -margin, order)


def _line(name: str, params: dict, world: str, verdicts: list) -> str:
    s = score(verdicts)
    failed = [v.expectation.text for v in verdicts if not v.passed]
    return f"{name} {params} {world}: {s[0]}/{len(verdicts)} met, margin {s[1]:.2f} {failed}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default=",".join(GRIDS))
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--pybullet", action="store_true", help="judge the finalists in PyBullet too")
    ap.add_argument("--pybullet-seeds", type=int, default=20)
    ap.add_argument("--finalists", type=int, default=3)
    args = ap.parse_args()
    names = args.profile.split(",")
    unknown = [n for n in names if n not in GRIDS]
    problem = None
    if unknown:
        problem = f"--profile {', '.join(unknown)!s}: no such profile; allowed: {', '.join(GRIDS)}"
    elif args.seeds < 2 or args.pybullet_seeds < 2:
        which, n = (
            ("--seeds", args.seeds) if args.seeds < 2 else ("--pybullet-seeds", args.pybullet_seeds)
        )
        problem = f"{which} {n}: a 95 % interval needs at least 2 seeds"
    elif args.finalists < 1:
        problem = f"--finalists {args.finalists}: at least 1"
    if problem:
        print(f"calibrate_profiles: error: {problem}", file=sys.stderr)
        raise SystemExit(2)
    expectations = load_expectations()
    for name in names:
        grid = GRIDS[name]
        keys = list(grid)
        scored = []
        for values in itertools.product(*(grid[k] for k in keys)):
            params = dict(zip(keys, values))
            verdicts = evaluate(name, params, args.seeds, "events", expectations)
            print(_line(name, params, "events", verdicts), flush=True)
            scored.append((score(verdicts), len(scored), params))
        scored.sort(key=_rank)
        best = scored[0]
        if args.pybullet:
            finals = []
            for s_ev, order, params in scored[: args.finalists]:
                verdicts = evaluate(name, params, args.pybullet_seeds, "pybullet", expectations)
                print(_line(name, params, f"pybullet ({args.pybullet_seeds} seeds)", verdicts))
                s_pb = score(verdicts)
                worse = (min(s_ev[0], s_pb[0]), min(s_ev[1], s_pb[1]))
                finals.append((worse, order, params))
            finals.sort(key=_rank)
            best = finals[0]
            print(
                f"chosen for {name}: {best[2]} (by the worse world: {best[0][0]} met, margin "
                f"{best[0][1]:.2f})"
            )
        else:
            print(f"chosen for {name}: {best[2]} ({best[0][0]} expectations met in events)")


if __name__ == "__main__":
    main()
