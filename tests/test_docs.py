"""The README and --help stay honest: the CI runs the README's test line, every command teaches."""

from __future__ import annotations

from pathlib import Path

from typer.main import get_command
from typer.testing import CliRunner

from colearn_cli.cli.main import app

ROOT = Path(__file__).resolve().parents[1]


def readme_command_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = text.split("```bash", 1)[1].split("```", 1)[0]
    return [l for l in block.strip().splitlines() if l.strip()]


def test_readme_starts_with_the_install_and_test_lines():
    lines = readme_command_lines()
    assert len(lines) == 2
    assert "colearn simulate" in lines[0]
    assert lines[1].endswith("pytest")


def test_ci_runs_the_readme_test_line_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert readme_command_lines()[1] in ci


def test_every_command_has_help_with_an_example():
    group = get_command(app)
    runner = CliRunner()
    missing = []

    def walk(cmd, path):
        subs = getattr(cmd, "commands", None)
        if subs:
            for name, sub in subs.items():
                walk(sub, path + [name])
            return
        res = runner.invoke(app, path + ["--help"])
        if res.exit_code != 0 or "Example" not in res.output:
            missing.append(" ".join(path))

    walk(group, [])
    assert not missing, f"commands without help or an Example: {missing}"
