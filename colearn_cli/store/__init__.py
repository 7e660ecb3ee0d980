"""The SQLite store: the only writer of the study file."""

from colearn_cli.store.store import (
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
