"""What `colearn run` was asked to do, as one frozen record."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Final

KEYBOARD: Final = "keyboard"


@dataclass(frozen=True)
class RunOptions:
    """What `colearn run` was asked to do."""

    participant: str
    db: str | os.PathLike | None = None
    protocol: str | None = None  # None: the values the participant was enrolled with
    world: str = "events"
    human: str | None = None  # keyboard | PROFILE | module:Class (simulated worlds); None: keyboard
    set_index: int | None = None
    resume: bool = False
    speed: float | None = 1.0  # real-time factor of a simulated world; None: as fast as it runs
    hardware: str | None = None  # --world ros
    gui: bool = False  # pybullet window
    game: bool = (
        False  # --world ros: the participant plays the asteroid game (colearn game --connect)
    )
    autostart: bool = False  # start each set at once (headless); else wait for start()
    game_view: bool = False  # a simulated participant shown on `colearn game --view`
    #: the participant's random streams (agent, world, human); only at the first run
    seed: int | None = None
    #: with resume: a new human (and world) instead of the one the stopped run had learned
    fresh_human: bool = False
    #: which of live/settings.py's SETTINGS were given; with resume, the others are taken from
    #: the run that stopped. None: every field as given (a library caller's RunOptions)
    given: frozenset[str] | None = None
