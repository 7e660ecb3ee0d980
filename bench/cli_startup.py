"""Start-up CPU of `colearn --help` and `colearn participant list`, against `python -c pass`.

Each command runs in a fresh interpreter (as the console script does) several times; the
figure is the best child CPU time (user + system), which load on a shared machine inflates
least. Prints each command's CPU, the baseline's, and the difference (target: under 0.25 s).

The children run as an installed `colearn` runs: with Python's bytecode cache. An environment
with PYTHONDONTWRITEBYTECODE set (some sandboxes and containers set it) would make every run
compile the package's own modules from source again, some 30-40 ms of `--help` that no
user's second run pays; the bench drops it for its children, runs each command once to write
the cache, and says so. `--no-cache` keeps the environment as it is.

    python bench/cli_startup.py [--runs 5]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

TARGET_S = 0.25


def child_cpu(args: list[str], env: dict[str, str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(args, env=env, check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def best(args: list[str], env: dict[str, str], runs: int) -> float:
    return min(child_cpu(args, env) for _ in range(runs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="keep PYTHONDONTWRITEBYTECODE if the environment sets it (no bytecode cache)",
    )
    opts = parser.parse_args()
    runs = opts.runs
    py = sys.executable
    cli = [py, "-c", "from colearn_cli.cli.main import main; main()"]
    with tempfile.TemporaryDirectory() as tmp:
        db = str(Path(tmp) / "bench.db")
        env = {**os.environ, "COLEARN_DB": db, "COLUMNS": "80"}
        if not opts.no_cache and env.pop("PYTHONDONTWRITEBYTECODE", None) is not None:
            print("PYTHONDONTWRITEBYTECODE dropped for the children: bytecode cached, as installed")
        elif os.environ.get("PYTHONDONTWRITEBYTECODE"):
            print("PYTHONDONTWRITEBYTECODE set: every run compiles the package from source")
        subprocess.run(
            [*cli, "participant", "add", "P-BE7C"], env=env, check=True, capture_output=True
        )
        subprocess.run([*cli, "--help"], env=env, check=True, capture_output=True)  # the cache
        base = best([py, "-c", "pass"], env, runs)
        print(f"python -c pass           {base:6.3f} s CPU (baseline)")
        worst = 0.0
        for name, args in (
            ("colearn --help", [*cli, "--help"]),
            ("colearn participant list", [*cli, "participant", "list"]),
        ):
            cpu = best(args, env, runs)
            worst = max(worst, cpu - base)
            print(
                f"{name:<24} {cpu:6.3f} s CPU, {cpu - base:6.3f} s over the baseline, "
                f"ratio {cpu / base:5.1f}"
            )
    verdict = "meets" if worst < TARGET_S else "misses"
    print(
        f"worst start-up cost {worst:.3f} s over python itself: {verdict} the {TARGET_S} s target"
    )


if __name__ == "__main__":
    main()
