"""Fixtures shared across the test tree: a participant on a tiny protocol, enrolled in-process
(`enrolled`) or with `colearn participant add` (`added`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

#: two 30-second sets of the thesis' method, with a short reset (many episodes a set)
TINY = """name = "tiny"
extends = "thesis"
[study]
sets = 2
set_seconds = 30.0
reset_seconds = 1.0
"""

Enrol = Callable[..., Path]


def enrol_on(
    folder: Path, pid: str, *, name: str = "s", protocol: str = TINY, seed: int | None = None
) -> Path:
    """folder/NAME.db with `pid` enrolled on `protocol` (TOML text, written as
    folder/NAME.toml), its seed fixed when given."""
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.live.participants import enrol
    from colearn_cli.store import Store

    proto = folder / f"{name}.toml"
    proto.write_text(protocol)
    db = folder / f"{name}.db"
    with Store(db) as store:
        enrol(store, load_protocol(proto), pid)
        if seed is not None:
            store.conn.execute("UPDATE participants SET seed = ? WHERE id = ?", (seed, pid))
    return db


@pytest.fixture
def enrolled(tmp_path: Path) -> Enrol:
    """enrolled(pid, *, name="s", protocol=TINY, seed=None) -> the database of a new
    participant enrolled on `protocol` (TOML text), with its seed fixed when given."""

    def make(pid: str, *, name: str = "s", protocol: str = TINY, seed: int | None = None) -> Path:
        return enrol_on(tmp_path, pid, name=name, protocol=protocol, seed=seed)

    return make


@pytest.fixture
def added(tmp_path: Path) -> Enrol:
    """added(*pids, name="s", protocol=TINY) -> the database after `colearn participant add
    PID --protocol NAME.toml` for each ID (the command, as a person types it)."""
    from typer.testing import CliRunner

    from colearn_cli.cli.main import app

    def make(*pids: str, name: str = "s", protocol: str = TINY) -> Path:
        proto = tmp_path / f"{name}.toml"
        proto.write_text(protocol)
        db = tmp_path / f"{name}.db"
        for pid in pids:
            args = ["participant", "add", pid, "--protocol", str(proto), "--db", str(db)]
            res = CliRunner().invoke(app, args)
            assert res.exit_code == 0, res.output
        return db

    return make
