"""`colearn game` refuses bad requests with one line and exit code 2."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ([], "give --connect HOST:PORT"),
        (["--connect", "127.0.0.1:notaport"], "the port is not a number"),
        (["--connect", "127.0.0.1:99999"], "out of range"),
        (["--practice", "--connect", "127.0.0.1:8765"], "--practice plays alone"),
        (["--view"], "--view watches"),
        (["--practice", "--protocol", "no-such-protocol"], "no such protocol file"),
    ],
)
def test_bad_game_requests_get_one_line_and_exit_2(args, says):
    res = CliRunner().invoke(app, ["game", *args])
    assert res.exit_code == 2, res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and says in lines[0], res.output


def test_a_hold_key_that_is_no_key_name_is_refused(tmp_path):
    proto = tmp_path / "p.toml"
    proto.write_text('name = "p"\nextends = "thesis"\n[task]\nhold_key = "Space Bar"\n')
    res = CliRunner().invoke(app, ["game", "--practice", "--protocol", str(proto)])
    assert res.exit_code == 2 and "hold_key" in res.output and "allowed" in res.output
