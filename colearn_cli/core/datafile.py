"""Study material as TOML data (protocols, questionnaires, interviews, hardware profiles):
a shipped name or a path, read with one-line errors."""

from __future__ import annotations

import re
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


#: what a file's `name` may be: a short identifier (it is stored with what the file made)
NAME_PATTERN = r"[A-Za-z][A-Za-z0-9_.-]{0,39}"
_NAME_RE = re.compile(NAME_PATTERN)


def file_name(
    data: dict[str, Any], origin: str, error: type[Exception], what: str, example: str
) -> str:
    """The file's `name` (taken out of `data`): it must be there and be a short identifier,
    else `error` with one line saying what is allowed."""
    if "name" not in data:
        raise error(
            f'{origin}: no name; a {what} names itself (name = "{example}");'
            f" allowed: a short identifier ({NAME_PATTERN})"
        )
    name = data.pop("name")
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        shown = repr(name) if len(repr(name)) <= 40 else repr(name)[:40] + "..."
        raise error(
            f"{origin}: name = {shown} is not allowed; allowed: a short identifier "
            f'({NAME_PATTERN}, e.g. "{example}")'
        )
    return name
