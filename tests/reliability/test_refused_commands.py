"""Findings 2, 9 and 11 of the reliability audit: a refused command says so in one line and
writes nothing at all: the database's bytes and the folder's listing are the same after it."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app

runner = CliRunner()
PID = "P-ABCD"


def _folder(path: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(path.iterdir())}


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("refused")
    db = folder / "study.db"
    res = runner.invoke(app, ["participant", "add", PID, "--protocol", "quick", "--db", str(db)])
    assert res.exit_code == 0, res.output
    return folder


REFUSED = {
    "speed inf": ["run", "-p", PID, "--human", "puller", "--headless", "--speed", "inf"],
    "speed nan": ["run", "-p", PID, "--human", "puller", "--headless", "--speed", "nan"],
    "speed -1": ["run", "-p", PID, "--human", "puller", "--headless", "--speed", "-1"],
    "speed 1e400": ["run", "-p", PID, "--human", "puller", "--headless", "--speed", "1e400"],
    "set 0": ["run", "-p", PID, "--human", "puller", "--headless", "--set", "0"],
    "set 99": ["run", "-p", PID, "--human", "puller", "--headless", "--set", "99"],
    "world": ["run", "-p", PID, "--human", "puller", "--headless", "--world", "mars"],
    "unknown human": ["run", "-p", PID, "--human", "nobody", "--headless"],
    "id newline": ["run", "-p", PID + "\n", "--human", "puller", "--headless"],
    "id slash": ["run", "-p", "P-AB/CD", "--human", "puller", "--headless"],
    "id parent": ["run", "-p", "../x", "--human", "puller", "--headless"],
    "id 10 KB": ["run", "-p", "P-" + "A" * 10_000, "--human", "puller", "--headless"],
    "id sql": ["run", "-p", "x'; DROP TABLE episodes;--", "--human", "puller", "--headless"],
    "unknown id": ["run", "-p", "P-NOPE", "--human", "puller", "--headless"],
    "seed -1": ["simulate", "--seed", "-1", "-q"],
    "seed 2**70": ["simulate", "--seed", str(2**70), "-q"],
    "participants 0": ["simulate", "--participants", "0", "-q"],
}


@pytest.mark.parametrize("args", list(REFUSED.values()), ids=list(REFUSED))
def test_a_refused_command_says_one_line_and_writes_nothing(
    study: Path, args: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(study)
    monkeypatch.setenv("COLEARN_DB", str(study / "study.db"))
    before = _folder(study)
    res = runner.invoke(app, args)
    assert res.exit_code in (1, 2), res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("colearn: error: "), res.stderr
    assert _folder(study) == before
