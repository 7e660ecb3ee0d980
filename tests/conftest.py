"""Fixtures shared across the test tree: an enrolled participant on a tiny protocol."""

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


@pytest.fixture
def enrolled(tmp_path: Path) -> Enrol:
    """enrolled(pid, *, name="s", protocol=TINY, seed=None) -> the database of a new
    participant enrolled on `protocol` (TOML text), with its seed fixed when given."""
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.live.participants import enrol
    from colearn_cli.store import Store

    def make(pid: str, *, name: str = "s", protocol: str = TINY, seed: int | None = None) -> Path:
        proto = tmp_path / f"{name}.toml"
        proto.write_text(protocol)
        db = tmp_path / f"{name}.db"
        with Store(db) as store:
            enrol(store, load_protocol(proto), pid)
            if seed is not None:
                store.conn.execute("UPDATE participants SET seed = ? WHERE id = ?", (seed, pid))
        return db

    return make
