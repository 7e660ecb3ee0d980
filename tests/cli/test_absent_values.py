"""Options left out reach a command exactly as Typer's own coercion gives them, without pydantic."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# a command with every kind of parameter the CLI uses, printing what it receives
APP = """
import atexit, json, sys
from pathlib import Path
from typing import Annotated, Optional
import typer
if sys.argv.pop(1) == "patched":
    from colearn_cli.cli import absent_values
    assert absent_values.install()
atexit.register(lambda: print("pydantic" in sys.modules))
app = typer.Typer()
@app.command()
def main(
    name: Annotated[Optional[str], typer.Argument()] = None,
    db: Annotated[Optional[Path], typer.Option("--db")] = None,
    speed: Annotated[Optional[float], typer.Option("--speed")] = None,
    seeds: Annotated[Optional[int], typer.Option("--seeds")] = None,
    vary: Annotated[Optional[list[str]], typer.Option("--vary")] = None,
    pair: Annotated[Optional[tuple[int, int]], typer.Option("--pair")] = None,
    must: Annotated[str, typer.Option("--must")] = ...,
    flag: Annotated[bool, typer.Option("--flag")] = False,
) -> None:
    got = dict(name=name, db=db, speed=speed, seeds=seeds, vary=vary, pair=pair, must=must, flag=flag)
    print(json.dumps({k: [type(v).__name__, str(v)] for k, v in got.items()}))
app()
"""


def _run(mode: str, *args: str) -> tuple[int, str, str]:
    res = subprocess.run(
        [sys.executable, "-c", APP, mode, *args], capture_output=True, text=True, timeout=60
    )
    return res.returncode, res.stdout, res.stderr


@pytest.mark.parametrize(
    "args",
    [
        ("--must", "x"),  # everything else left out
        ("P-7K3Q", "--must", "x", "--db", "a.db", "--speed", "2", "--vary", "a=1", "--vary", "b"),
        ("--must", "x", "--pair", "1", "2", "--seeds", "5", "--flag"),
        (),  # a required option left out: Typer's own usage error
        ("--must", "x", "--speed", "abc"),  # a bad value: Typer's own message
        ("--must", "x", "--pair", "1"),
    ],
)
def test_a_command_receives_what_typer_alone_gives_it(args: tuple[str, ...]) -> None:
    plain, patched = _run("plain", *args), _run("patched", *args)
    assert patched[0] == plain[0]
    assert patched[2] == plain[2]
    if plain[0] == 0:
        assert json.loads(patched[1].splitlines()[0]) == json.loads(plain[1].splitlines()[0])


def test_only_a_given_value_imports_pydantic() -> None:
    # every option left out (the required one too, refused by Typer as before)
    assert _run("plain", "--flag")[1].split() == ["True"]  # Typer alone builds adapters
    assert _run("patched", "--flag")[1].split() == ["False"]
    assert _run("patched", "--must", "x")[1].splitlines()[-1] == "True"  # Typer's coercion
