"""The `colearn` command as a whole: usage errors are one line, help fits 80 columns, and the
libraries' log messages stay quiet unless --verbose."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from typer.main import get_command
from typer.testing import CliRunner

from colearn_cli.cli.main import app, reflow

runner = CliRunner()


def _one_line(res) -> str:  # noqa: ANN001
    assert res.exit_code == 2, res.output
    assert res.stdout == ""
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("colearn: error: ")
    return lines[0]


def test_a_bad_option_value_is_one_line_and_exit_2() -> None:
    line = _one_line(runner.invoke(app, ["run", "-p", "P-7K3Q", "--speed", "abc"]))
    assert "'--speed'" in line and "colearn run --help" in line


def test_an_unknown_option_or_command_is_one_line_and_exit_2() -> None:
    assert "--bogus" in _one_line(runner.invoke(app, ["run", "--bogus"]))
    assert "nosuch" in _one_line(runner.invoke(app, ["nosuch"]))
    assert "Missing option" in _one_line(runner.invoke(app, ["run"]))


def test_colearn_alone_prints_its_help() -> None:
    res = runner.invoke(app, [])
    assert res.exit_code == 0 and "Usage: colearn" in res.output


def test_help_paragraphs_are_reflowed_and_examples_kept() -> None:
    text = "First line\nof a paragraph.\n\nExample:\n\n    colearn run -p P-7K3Q\n    colearn run --resume"
    assert reflow(text) == (
        "First line of a paragraph.\n\nExample:\n\n    colearn run -p P-7K3Q\n    colearn run --resume"
    )


def test_every_help_fits_80_columns_without_ragged_lines() -> None:
    too_wide, ragged = [], []

    def walk(cmd, path):  # noqa: ANN001
        res = runner.invoke(app, [*path, "--help"], env={"COLUMNS": "80"}, terminal_width=80)
        assert res.exit_code == 0, path
        too_wide.extend(f"{' '.join(path)}: {l}" for l in res.output.splitlines() if len(l) > 80)
        for sub in getattr(cmd, "commands", {}).values():
            help_text = sub.help or ""
            for block in help_text.split("\n\n"):
                if "\n" in block and not block.startswith((" ", "\t")) and "\n " not in block:
                    ragged.append(f"{' '.join([*path, sub.name])}: {block[:40]!r}")
            walk(sub, [*path, sub.name])

    walk(get_command(app), [])
    assert not too_wide, "\n".join(too_wide)
    assert not ragged, "\n".join(ragged)


def _log_a_library_warning(*args: str) -> subprocess.CompletedProcess:
    code = (
        "import logging, sys\n"
        "from colearn_cli.cli.main import quiet_libraries\n"
        f"quiet_libraries({'--verbose' in args})\n"
        "logging.getLogger('twisted').warning('dropping connection to peer tcp:127.0.0.1:9090')\n"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)


def test_library_log_messages_are_quiet_unless_verbose() -> None:
    assert _log_a_library_warning().stderr == ""
    assert "dropping connection to peer" in _log_a_library_warning("--verbose").stderr


#: libraries a quick command has no use for (pydantic: what Typer builds its value adapters on)
HEAVY = ("sqlite_utils", "pandas", "numpy", "textual", "matplotlib", "pybullet", "pydantic")


def _probe(code: str) -> str:
    """`code`, then a line naming the HEAVY modules it loaded."""
    return f"import sys\n{code}\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"


def _imported_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", _probe(code)], capture_output=True, text=True, check=True
    )
    return set(out.stdout.split())


def test_the_cli_imports_only_what_a_command_uses() -> None:
    # building the app (what `colearn --help` does) touches no store, numpy or UI library
    assert _imported_after("import colearn_cli.cli.main") == set()


def _run_cli_then(args: list[str], db: str) -> str:
    # the command runs in-process as the console script does, then the probe lists what
    # loaded; what it printed goes to the probe's stderr
    return (
        "import os\n"
        f"os.environ['COLEARN_DB'] = {db!r}\n"
        "from colearn_cli.cli.main import main\n"
        f"sys.argv = ['colearn', *{args!r}]\n"
        "import contextlib\n"
        "with contextlib.redirect_stdout(sys.stderr):\n"
        "    try:\n        main()\n    except SystemExit:\n        pass\n"
    )


def _audit(args: list[str], db: str) -> tuple[set[str], str]:
    out = subprocess.run(
        [sys.executable, "-c", _probe(_run_cli_then(args, db))],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(out.stdout.split()), out.stderr


def test_help_and_participant_list_load_no_store_library_data_frame_or_ui(
    tmp_path: Path,
) -> None:
    db = str(tmp_path / "s.db")
    subprocess.run(
        [sys.executable, "-m", "colearn_cli.cli.main", "participant", "add", "P-7K3Q"],
        env={**os.environ, "COLEARN_DB": db},
        capture_output=True,
        check=True,
    )
    # printing the help (rich formats it) opens no store, numpy, UI or simulator
    imported, printed = _audit(["--help"], db)
    assert imported == set() and "participant" in printed
    # listing reads the file on plain sqlite3 (no sqlite-utils, so not the numpy it imports,
    # nor the data-frame library it would import for a type it maps), opens no console or
    # simulator, and builds no pydantic adapter for the options it was not given
    imported, printed = _audit(["participant", "list"], db)
    assert imported == set()
    assert printed.splitlines()[1].split()[:5] == ["P-7K3Q", "-", "enrolled", "0", "0"]


def test_the_store_still_imports_pandas_when_asked(tmp_path: Path) -> None:
    # masking pandas while sqlite-utils imports leaves it importable for the statistics
    code = "import colearn_cli.store\nimport pandas\nassert pandas.DataFrame({'a': [1]}).shape == (1, 1)"
    assert "pandas" in _imported_after(code)
