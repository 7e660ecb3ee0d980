"""The core is plain Python: it imports no UI, database or simulator (checked in a subprocess)."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import colearn_cli.core

FORBIDDEN = (
    "typer",
    "textual",
    "sqlite_utils",
    "sqlite3",
    "pybullet",
    "roslibpy",
    "matplotlib",
    "rich",
    "colearn_cli.store",
    "colearn_cli.tui",
    "colearn_cli.cli",
    "colearn_cli.worlds",
)


def test_core_modules_import_nothing_forbidden():
    modules = [m.name for m in pkgutil.iter_modules(colearn_cli.core.__path__, "colearn_cli.core.")]
    assert "colearn_cli.core.agent" in modules and "colearn_cli.core.episode" in modules
    code = (
        "import sys\n"
        f"for m in {modules!r}: __import__(m)\n"
        f"bad = sorted(n for n in sys.modules for f in {FORBIDDEN!r} if n == f or n.startswith(f + '.'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"the core pulled in: {out.stdout.strip()}"


def test_import_linter_contract_is_kept():
    """The same boundary as a static contract (pyproject.toml [tool.importlinter])."""
    import shutil
    from pathlib import Path

    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([exe], capture_output=True, text=True, cwd=root)
    assert out.returncode == 0, out.stdout + out.stderr
    assert (
        " 0 broken" in out.stdout
        and "Layers: each imports only the layers below it (no circles) KEPT" in out.stdout
    )
