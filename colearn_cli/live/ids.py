"""What a participant ID may look like, checked in full before any file is touched: an ID
names lock files beside the database, so a path, a newline or 10 KB must never get that far."""

from __future__ import annotations

import re
from typing import Final

from colearn_cli.errors import UsageError

#: a live participant's pseudonym (generated ones are P- plus 4 letters of participants.ALPHABET)
ID_PATTERN: Final = r"P-[A-Z0-9]{3,8}"
#: the IDs `colearn simulate` gives (sweeps/simulate.participant_id): sim-SEED-NNN-PROFILE
SIM_ID_PATTERN: Final = r"sim-[0-9]{1,20}-[0-9]{3,6}-[A-Za-z0-9_-]{1,64}"
_ID_RE: Final = re.compile(ID_PATTERN)
_SIM_ID_RE: Final = re.compile(SIM_ID_PATTERN)


def _shown(pid: str) -> str:
    return repr(pid) if len(pid) <= 40 else f"{pid[:40]!r}... ({len(pid)} characters)"


def check_participant_id(pid: str) -> str:
    """A new live participant's ID as given if it matches ID_PATTERN in full; else a
    UsageError naming the pattern."""
    if not _ID_RE.fullmatch(pid):
        raise UsageError(
            f"participant ID {_shown(pid)} is not allowed; allowed: {ID_PATTERN} (P-, then 3 to 8 "
            "capitals or digits, e.g. P-7K3Q); IDs are pseudonyms, never names"
        )
    return pid


def check_known_id(pid: str) -> str:
    """An ID a command may look up: a participant's (ID_PATTERN) or a simulated one's
    (SIM_ID_PATTERN), matched in full."""
    if _ID_RE.fullmatch(pid) or _SIM_ID_RE.fullmatch(pid):
        return pid
    raise UsageError(
        f"participant ID {_shown(pid)} is not allowed; allowed: {ID_PATTERN} (e.g. P-7K3Q) or a "
        f"simulated participant's {SIM_ID_PATTERN}"
    )
