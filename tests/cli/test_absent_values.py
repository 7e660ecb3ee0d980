"""Options left out reach a command exactly as Typer's own coercion gives them, without pydantic."""

from __future__ import annotations

import json
import subprocess
import sys

# the argument lists to try, the first with every option left out (the flag is no value)
CASES = [
    ["--flag"],
    ["--must", "x"],
    ["P-7K3Q", "--must", "x", "--db", "a.db", "--speed", "2", "--vary", "a=1", "--vary", "b"],
    ["--must", "x", "--pair", "1", "2", "--seeds", "5", "--flag"],
    ["--must", "x", "--speed", "abc"],  # a bad value: Typer's own message
    ["--must", "x", "--pair", "1"],
]

# a command with every kind of parameter the CLI uses, run on each case in one process: what it
# receives (or Typer's refusal), and whether pydantic was loaded after the first case
APP = """
import json, sys
from pathlib import Path
from typing import Annotated, Optional
import typer
from typer.testing import CliRunner
if sys.argv[1] == "patched":
    from colearn_cli.cli import absent_values
    assert absent_values.install()
app = typer.Typer()
@app.command()
def main(
    name: Annotated[Optional[str], typer.Argument()] = None,
    db: Annotated[Optional[Path], typer.Option("--db")] = None,
    speed: Annotated[Optional[float], typer.Option("--speed")] = None,
    seeds: Annotated[Optional[int], typer.Option("--seeds")] = None,
    vary: Annotated[Optional[list[str]], typer.Option("--vary")] = None,
    pair: Annotated[Optional[tuple[int, int]], typer.Option("--pair")] = None,
    must: Annotated[Optional[str], typer.Option("--must")] = None,
    flag: Annotated[bool, typer.Option("--flag")] = False,
) -> None:
    got = dict(name=name, db=db, speed=speed, seeds=seeds, vary=vary, pair=pair, must=must, flag=flag)
    print(json.dumps({k: [type(v).__name__, str(v)] for k, v in got.items()}))
need = typer.Typer()
@need.command()
def needs(must: Annotated[str, typer.Option("--must")]) -> None:
    print(must)
out = []
for args in json.loads(sys.argv[2]):
    res = CliRunner().invoke(app, args)
    out.append([res.exit_code, res.stdout, res.stderr])
    if len(out) == 1:
        pydantic_after_defaults = "pydantic" in sys.modules
res = CliRunner().invoke(need, [])  # a required option left out: Typer's usage error
out.append([res.exit_code, res.stdout, res.stderr])
print(json.dumps({"results": out, "pydantic_after_defaults": pydantic_after_defaults,
                  "pydantic_at_end": "pydantic" in sys.modules}))
"""


def _run(mode: str) -> dict:
    res = subprocess.run(
        [sys.executable, "-c", APP, mode, json.dumps(CASES)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return json.loads(res.stdout.splitlines()[-1])


def test_a_command_receives_what_typer_alone_gives_it_and_only_a_value_loads_pydantic() -> None:
    plain, patched = _run("plain"), _run("patched")
    # the same values, the same refusals (exit code and message), case by case
    for args, got, want in zip([*CASES, "required"], patched["results"], plain["results"]):
        assert got == want, args
    assert [r[0] for r in plain["results"]] == [0, 0, 0, 0, 2, 2, 2]
    assert "Missing option '--must'" in plain["results"][-1][2]
    # Typer alone builds a pydantic adapter for every option left out; patched, none is built
    # until an option is given a value
    assert plain["pydantic_after_defaults"] is True
    assert patched["pydantic_after_defaults"] is False
    assert patched["pydantic_at_end"] is True  # given values: Typer's own coercion
