"""Study material as TOML data (protocols, questionnaires, interviews, hardware profiles):
a shipped name or a path, read with one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any


def data_path(name_or_path: str | Path, folder: Path) -> Path:
    """`thesis` means folder/thesis.toml; anything that looks like a path is taken as one."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists() or len(p.parts) > 1:
        return p
    return folder / f"{name_or_path}.toml"


def read_toml(path: Path, folder: Path, error: type[Exception], what: str) -> dict[str, Any]:
    """The file's data, or `error` with one line: missing (naming the shipped ones), not
    TOML, not text, not readable."""
    if not path.exists():
        shipped = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise error(f"{path}: no such {what} file; shipped {what}s: {shipped}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
