"""bench/calibrate_profiles.py judges the combination it searches, in this process and in
spawned workers alike."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from colearn_cli.core import humans
from colearn_cli.sweeps.profiles import load_expectations

BENCH = Path(__file__).resolve().parents[2] / "bench" / "calibrate_profiles.py"


def _bench():
    # the spawned workers import it by name, on the sys.path they are given
    if str(BENCH.parent) not in sys.path:
        sys.path.insert(0, str(BENCH.parent))
    return importlib.import_module("calibrate_profiles")


@pytest.mark.parametrize("pooled", [False, True], ids=["in-process", "spawned-workers"])
def test_the_combination_is_what_is_simulated_in_every_process(pooled):
    # A trainer who is never there (absent: chance 1 an episode, as practice 0.97 lowers it to
    # 0.97**n, still above every draw only at first): with `absent` 1.0 and practice 1.0 every
    # episode is a timeout, so every set's performance is 0 and the change is 0, worked out
    # without simulating. The shipped trainer's performance rises (thesis V, team A). The
    # PyBullet check of the search's finalists ran in spawned workers that imported the shipped
    # profiles afresh: they simulated the shipped trainer, not the combination.
    cal = _bench()
    verdicts = cal.evaluate(
        "trainer",
        {"absent": 1.0, "practice": 1.0},
        2,
        "events",
        load_expectations(),
        workers=2,
        pooled=pooled,
    )
    change = next(v for v in verdicts if v.expectation.text.startswith("change performance"))
    assert change.mean == 0.0 and not change.passed
    assert humans.PROFILES["trainer"].absent == 0.1  # the shipped profile is put back


@pytest.mark.parametrize(
    "args, line",
    [
        (
            ["--profile", "nobody"],
            "--profile nobody: no such profile; allowed: "
            "trainer, puller, taker, overloaded, switcher, explorer",
        ),
        (["--seeds", "1"], "--seeds 1: a 95 % interval needs at least 2 seeds"),
        (["--pybullet-seeds", "1"], "--pybullet-seeds 1: a 95 % interval needs at least 2 seeds"),
        (["--finalists", "0"], "--finalists 0: at least 1"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, line):
    run = subprocess.run([sys.executable, str(BENCH), *args], capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [f"calibrate_profiles: error: {line}"]
