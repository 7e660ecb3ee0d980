"""Finding 12 of the reliability audit: a protocol file must say what it is."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.core.protocol import ProtocolError, load_protocol

runner = CliRunner()


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty"),
        ("# only a comment\n", "empty"),
        ('name = 5\nextends = "thesis"\n', "short identifier"),
        ('name = "' + "x" * 10_000 + '"\nextends = "thesis"\n', "short identifier"),
        ('name = "two words"\nextends = "thesis"\n', "short identifier"),
        ('name = "a\\nb"\nextends = "thesis"\n', "short identifier"),
    ],
    ids=["empty", "comment", "number", "10 KB", "spaces", "newline"],
)
def test_a_lax_protocol_file_is_refused_in_one_line_and_enrols_nobody(
    tmp_path: Path, text: str, fragment: str
) -> None:
    proto = tmp_path / "p.toml"
    proto.write_text(text)
    with pytest.raises(ProtocolError, match=fragment):
        load_protocol(proto)
    db = tmp_path / "s.db"
    res = runner.invoke(
        app, ["participant", "add", "P-ABCD", "--protocol", str(proto), "--db", str(db)]
    )
    assert res.exit_code == 2 and res.stderr.startswith("colearn: error: ")
    assert len(res.stderr.strip().splitlines()) == 1 and len(res.stderr) < 400
    assert not db.exists()
