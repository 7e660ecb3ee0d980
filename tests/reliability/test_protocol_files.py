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
        ('extends = "thesis"\n[study]\nsets = 2\n', "no name"),
        ('name = ""\nextends = "thesis"\n', "short identifier"),
        ('name = 5\nextends = "thesis"\n', "short identifier"),
        ('name = "' + "x" * 10_000 + '"\nextends = "thesis"\n', "short identifier"),
        ('name = "two words"\nextends = "thesis"\n', "short identifier"),
        ('name = "a\\nb"\nextends = "thesis"\n', "short identifier"),
    ],
    ids=["empty", "comment", "unnamed", "empty name", "number", "10 KB", "spaces", "newline"],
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


def test_every_shipped_protocol_study_and_hardware_profile_names_itself() -> None:
    import tomllib

    from colearn_cli.core.datafile import NAME_PATTERN
    from colearn_cli.core.design import STUDY_DIR
    from colearn_cli.core.protocol import PROTOCOL_DIR
    from colearn_cli.worlds.hardware import HARDWARE_DIR

    files = [
        *PROTOCOL_DIR.glob("*.toml"),
        *STUDY_DIR.glob("*.toml"),
        *HARDWARE_DIR.glob("*.toml"),
    ]
    assert len(files) >= 6
    import re

    for f in files:
        name = tomllib.loads(f.read_text())["name"]
        assert re.fullmatch(NAME_PATTERN, name), f


def test_a_study_or_hardware_file_without_a_name_is_refused(tmp_path: Path) -> None:
    from colearn_cli.core.design import StudyError, load_study
    from colearn_cli.worlds.hardware import HardwareError, load_hardware

    study = tmp_path / "s.toml"
    study.write_text('design = "within"\nparticipants = 2\n[conditions.a]\nextends = "quick"\n')
    with pytest.raises(StudyError, match=r"s.toml: no name; a study names itself"):
        load_study(study)
    hw = tmp_path / "lab.toml"
    hw.write_text("[bridge]\nport = 9090\n")
    with pytest.raises(HardwareError, match=r"lab.toml: no name; a hardware profile names"):
        load_hardware(hw)
    hw.write_text("name = 7\n[bridge]\nport = 9090\n")
    with pytest.raises(HardwareError, match="name = 7 is not allowed; allowed: a short identifier"):
        load_hardware(hw)
    res = runner.invoke(app, ["study", "status", str(study), "--db", str(tmp_path / "x.db")])
    assert res.exit_code == 2 and res.stderr.startswith("colearn: error: ")
    assert "no name" in res.stderr and len(res.stderr.strip().splitlines()) == 1
