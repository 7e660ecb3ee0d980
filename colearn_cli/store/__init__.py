"""The SQLite store: the only writer of the study file."""

from colearn_cli.store._sqlite_utils import import_sqlite_utils

import_sqlite_utils()  # before store.py and schema.py import it: keeps pandas out


from colearn_cli.store.store import (  # noqa: E402
    DEFAULT_DB,
    ENV_DB,
    EpisodeRow,
    Store,
    StoreError,
    StoreUnavailable,
    default_db_path,
)

__all__ = [
    "DEFAULT_DB",
    "ENV_DB",
    "EpisodeRow",
    "Store",
    "StoreError",
    "StoreUnavailable",
    "default_db_path",
]
