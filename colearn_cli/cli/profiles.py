"""`colearn profiles check`: do the simulated teams behave like the thesis' teams?"""

from __future__ import annotations

import json
from typing import Annotated

import typer

from colearn_cli.cli.common import ProtocolOption, fail, handle_errors

profiles_app = typer.Typer(
    help="The simulated human profiles and the thesis teams they stand for.",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(profiles_app, name="profiles")


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"


@profiles_app.command("check")
@handle_errors
def check(
    world: Annotated[
        str, typer.Option("--world", help="events (fast, no physics) or pybullet (physics).")
    ] = "events",
    seeds: Annotated[int, typer.Option("--seeds", help="Seeds 1..N per profile.")] = 10,
    profile: Annotated[
        str | None,
        typer.Option(
            "--profile",
            help="Profile(s), comma-separated, or module:Class (default: every built-in one).",
            show_default=False,
        ),
    ] = None,
    expect: Annotated[
        str,
        typer.Option(
            "--expect", help="Expectations file (name in protocols/profiles/, or a path)."
        ),
    ] = "thesis_teams",
    protocol: ProtocolOption = "thesis",
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            help="Worker processes (default: 1 for events, one per CPU for pybullet).",
            show_default=False,
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document on stdout.")] = False,
) -> None:
    """Simulate every profile with seeds 1..N and check it against its thesis team's
    expectations: the mean over seeds with a 95 % interval, pass or fail. Exit 1 if any fails.

    Example:

        colearn profiles check --world events --seeds 10
        colearn profiles check --profile mymodule:MyHuman --expect my_expectations.toml
    """
    from colearn_cli.core.humans import PROFILES
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.errors import UsageError
    from colearn_cli.sweeps.profiles import judge, load_expectations, run_profiles
    from colearn_cli.wiring import load_human

    if world not in ("events", "pybullet"):
        raise UsageError(f"--world {world!r}; allowed: events, pybullet")
    if seeds < 2:
        raise UsageError(f"--seeds {seeds}; allowed: 2 or more (a 95 % interval needs two)")
    if workers is not None and workers < 1:
        raise UsageError(f"--workers {workers}; allowed: 1 or more")
    names = [p.strip() for p in (profile or ",".join(PROFILES)).split(",") if p.strip()]
    if not names:
        raise UsageError("--profile names no profile; allowed: " + ", ".join(PROFILES))
    for name in names:
        load_human(name)  # one line if unknown
    expectations = load_expectations(expect)
    missing = [n for n in names if not expectations.for_profile(n)]
    if missing:
        raise UsageError(f"{expectations.path}: no expectation for profile {missing[0]!r}")
    p = load_protocol(protocol)
    runs = run_profiles(p, names, seeds, world, workers)
    verdicts = [v for n in names for v in judge(n, runs[n], expectations.for_profile(n))]
    failed = sum(not v.passed for v in verdicts)
    if as_json:
        doc = {
            "world": world,
            "seeds": seeds,
            "protocol": p.name,
            "expectations": str(expectations.path),
            "passed": failed == 0,
            "checks": [
                {
                    "profile": v.profile,
                    "team": expectations.teams.get(v.profile),
                    "measure": v.expectation.measure,
                    "sets": list(v.expectation.sets),
                    "stat": v.expectation.stat,
                    "op": v.expectation.op,
                    "value": v.expectation.value,
                    "mean": v.mean,
                    "ci95": list(v.ci) if v.ci else None,
                    "n": v.n,
                    "passed": v.passed,
                    "passage": v.expectation.passage,
                }
                for v in verdicts
            ],
        }
        typer.echo(json.dumps(doc, indent=2))
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(
            title=f"colearn profiles check --world {world} --seeds {seeds} ({p.name} protocol)"
        )
        for col in ("profile", "team", "expectation", "mean", "95 % CI", "n", ""):
            table.add_column(col)
        for v in verdicts:
            ci = f"{_fmt(v.ci[0])} .. {_fmt(v.ci[1])}" if v.ci else "-"
            table.add_row(
                v.profile,
                expectations.teams.get(v.profile, ""),
                v.expectation.text,
                _fmt(v.mean),
                ci,
                str(v.n),
                "pass" if v.passed else "FAIL",
            )
        Console(width=None if Console().is_terminal else 120).print(table)
        typer.echo(f"{len(verdicts) - failed} of {len(verdicts)} expectations met")
    if failed:
        if not as_json:
            raise fail(f"{failed} expectation(s) not met", code=1)
        raise typer.Exit(1)
