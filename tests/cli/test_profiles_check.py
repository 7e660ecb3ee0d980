"""`colearn profiles check`: the built-in profiles meet their thesis teams' expectations (event
world, the seed count CI affords), bad input is one line, a plugin is checked against its own."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from colearn_cli.core.humans import PROFILES
from colearn_cli.sweeps.profiles import MEASURES, PAIR_MEASURES, load_expectations

#: the seed count CI runs (the whole check, all six profiles, in the event world)
CI_SEEDS = 20


def colearn(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "colearn_cli.cli.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_every_built_in_profile_meets_its_thesis_teams_expectations_in_the_event_world():
    # two workers: the same participants (seeded), about half the wall time on CI's two cores
    r = colearn(
        "profiles",
        "check",
        "--world",
        "events",
        "--seeds",
        str(CI_SEEDS),
        "--json",
        "--workers",
        "2",
    )
    doc = json.loads(r.stdout)
    failed = [
        f"{c['profile']}: {c['stat']} {c['measure']} {c['sets']} {c['op']} {c['value']} "
        f"(mean {c['mean']})"
        for c in doc["checks"]
        if not c["passed"]
    ]
    assert r.returncode == 0 and doc["passed"], failed
    assert {c["profile"] for c in doc["checks"]} == set(PROFILES)
    assert all(c["n"] == CI_SEEDS or c["measure"] == "robot_share" for c in doc["checks"])


def test_the_expectations_file_quotes_the_thesis_for_every_entry_and_covers_every_profile():
    ex = load_expectations()
    assert all(e.passage for e in ex.entries)
    assert all(e.measure in MEASURES or e.measure in PAIR_MEASURES for e in ex.entries)
    for name in PROFILES:
        own = [e for e in ex.entries if e.profile == name]
        assert len(own) >= 4, name
        assert ex.teams[name].startswith("team ")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--world", "ros"], "--world 'ros'; allowed: events, pybullet"),
        (["--seeds", "1"], "--seeds 1; allowed: 2 or more"),
        (["--profile", "nobody"], "unknown human 'nobody'"),
        (["--expect", "nothing_here"], "no such expectations file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, needle):
    r = colearn("profiles", "check", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("colearn: error: ") and needle in lines[0]


def test_a_plugin_is_checked_against_its_own_expectations_and_a_failure_exits_1(tmp_path):
    (tmp_path / "myhuman.py").write_text(
        textwrap.dedent(
            """
            from colearn_cli.core.human_profiles import LearningHuman
            from colearn_cli.core.humans import PROFILES

            class Catcher(LearningHuman):
                def __init__(self):
                    super().__init__(PROFILES["trainer"])

                def holds_on(self, rng, released, pulling):
                    return False  # fumbles everything it holds
            """
        )
    )
    good = tmp_path / "good.toml"
    good.write_text(
        textwrap.dedent(
            """
            [[expect]]
            profile = "myhuman:Catcher"
            measure = "share_S3"
            sets = [1, 2, 3, 4]
            stat = "max"
            op = "<="
            value = 0
            passage = "mine: never takes without permission"
            """
        )
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace('op = "<="\nvalue = 0', 'op = ">="\nvalue = 50'))
    # the plugin's own expectation holds in any protocol: the short one (4 x 60 s) is enough
    args = ["profiles", "check", "--profile", "myhuman:Catcher", "--seeds", "2"]
    args += ["--protocol", "quick"]
    env_cwd = tmp_path
    ok = subprocess.run(
        [sys.executable, "-m", "colearn_cli.cli.main", *args, "--expect", str(good)],
        capture_output=True,
        text=True,
        cwd=env_cwd,
        env={**__import__("os").environ, "PYTHONPATH": str(tmp_path)},
        timeout=300,
    )
    assert ok.returncode == 0, ok.stderr
    assert "1 of 1 expectations met" in ok.stdout
    no = subprocess.run(
        [sys.executable, "-m", "colearn_cli.cli.main", *args, "--expect", str(bad)],
        capture_output=True,
        text=True,
        cwd=env_cwd,
        env={**__import__("os").environ, "PYTHONPATH": str(tmp_path)},
        timeout=300,
    )
    assert no.returncode == 1
    assert no.stderr.strip() == "colearn: error: 1 expectation(s) not met"


def test_an_expectation_with_an_unknown_measure_is_refused_in_one_line(tmp_path):
    f = tmp_path / "x.toml"
    f.write_text(
        '[[expect]]\nprofile = "*"\nmeasure = "happiness"\nsets = [1]\nstat = "mean"\n'
        'op = ">="\nvalue = 1\npassage = "none"\n'
    )
    r = colearn("profiles", "check", "--expect", str(f), "--profile", "trainer")
    assert r.returncode == 2 and "unknown measure 'happiness'" in r.stderr
