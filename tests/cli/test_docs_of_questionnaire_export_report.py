"""The docs of the questionnaire, export and report stay honest: every column documented, every command with an example."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.analysis.codebook import FILES
from colearn_cli.cli.main import app
from colearn_cli.core.questionnaire import load_questionnaire

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_every_codebook_column_is_in_docs_export() -> None:
    text = (DOCS / "export.md").read_text(encoding="utf-8")
    for file, columns in FILES.items():
        assert f"### {file}" in text, file
        section = text.split(f"### {file}", 1)[1].split("### ", 1)[0]
        for column in columns:
            assert f"| `{column}` |" in section, (file, column)


def test_docs_questionnaire_lists_every_item() -> None:
    text = (DOCS / "questionnaire.md").read_text(encoding="utf-8")
    for item in load_questionnaire().items:
        assert f"| {item.id} | {item.text} |" in text


@pytest.mark.parametrize("command", ["questionnaire", "interview", "export", "report"])
def test_every_command_has_help_with_an_example(command: str) -> None:
    result = CliRunner().invoke(app, [command, "--help"])
    assert result.exit_code == 0 and "Example:" in result.output
