"""Import sqlite-utils without the data-frame library it does not need here.

sqlite-utils imports pandas at import time whenever pandas is installed (statsmodels brings
it in), only to map ``pandas.Timestamp`` to a TEXT column. The store never writes pandas
values, and that import alone costs about a quarter of a second of start-up for every command
that opens the database. Importing sqlite-utils while pandas is masked leaves that one mapping
out; pandas itself still imports normally afterwards (the statistics use it).
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType


def import_sqlite_utils() -> ModuleType:
    """sqlite_utils, imported (once) without importing pandas."""
    if "sqlite_utils" in sys.modules or "pandas" in sys.modules:
        return importlib.import_module("sqlite_utils")
    sys.modules["pandas"] = None  # type: ignore[assignment]  # makes `import pandas` fail
    try:
        return importlib.import_module("sqlite_utils")
    finally:
        if sys.modules.get("pandas", ModuleType("x")) is None:
            del sys.modules["pandas"]
