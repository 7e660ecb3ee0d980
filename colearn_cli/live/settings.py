"""How a live run ran (world, human, speed, hardware, game flags, seed), and `--resume`'s rule:
the run that stopped continues exactly as it ran.

Every session stores its settings (`sessions.settings_json`, 0009_session_settings.sql). A
resumed run takes each setting it was not given from the last session; a different `--human`
or `--world` is refused unless the experimenter asks for a fresh human (`--fresh-human`: the
robot keeps what it learned, the world and the simulated human start anew).
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any, Final

from colearn_cli.errors import UsageError
from colearn_cli.live.options import KEYBOARD, RunOptions
from colearn_cli.store import Store

#: the RunOptions fields a session records and a resume reuses
SETTINGS: Final = ("world", "human", "speed", "hardware", "game", "game_view", "gui")
#: how `colearn run` spells each (for the one-line refusals)
FLAGS: Final = {
    "world": "--world",
    "human": "--human",
    "speed": "--speed",
    "hardware": "--hardware",
    "game": "--game",
    "game_view": "--game-view",
    "gui": "--gui",
}


def human_of(opts: RunOptions) -> str | None:
    """Who plays the human: the spec, keyboard by default; None for the real robot's person."""
    if opts.world == "ros":
        return None
    return opts.human or KEYBOARD


def settings_of(opts: RunOptions, seed: int) -> dict[str, Any]:
    """What a session stores about how it ran."""
    out: dict[str, Any] = {k: getattr(opts, k) for k in SETTINGS}
    out["human"] = human_of(opts)
    out["seed"] = seed
    return out


def last_settings(store: Store, pid: str) -> dict[str, Any] | None:
    """The settings of the participant's last session (the run that stopped), if any.

    A session from before the settings were stored gives its world and human only."""
    rows = list(
        store.db.query(
            "SELECT * FROM sessions WHERE participant_id = ? ORDER BY id DESC LIMIT 1", [pid]
        )
    )
    if not rows:
        return None
    row = rows[0]
    if row.get("settings_json"):
        return json.loads(row["settings_json"])
    return {"world": row["world"], "human": row["human"]}


def _show(key: str, value: Any) -> str:
    if key == "speed":
        return "0 (as fast as possible)" if value is None else f"{value:g}"
    return str(value)


def resumed_options(opts: RunOptions, last: dict[str, Any] | None) -> RunOptions:
    """The options of a `--resume`: every setting not given as in the run that stopped.

    Refuses (one line) a given --human or --world that differs from the run to resume, unless
    `opts.fresh_human`."""
    if not opts.resume or last is None:
        return opts
    given = set(SETTINGS) if opts.given is None else set(opts.given)
    changes: dict[str, Any] = {}
    for key in SETTINGS:
        if key in last and key not in given:
            changes[key] = last[key]
    resolved = dataclasses.replace(opts, **changes)
    if not opts.fresh_human:
        for key in ("world", "human"):
            if key not in given or key not in last:
                continue
            now = resolved.world if key == "world" else human_of(resolved)
            if now != last[key]:
                flag = FLAGS[key]
                raise UsageError(
                    f"{flag} {now}: the run of {opts.participant} to resume ran with {flag} "
                    f"{last[key]}; leave {flag} out to continue it as it ran, or add --fresh-human "
                    f"to go on with a new human (the robot keeps what it learned)"
                )
    return resolved


def describe(opts: RunOptions) -> str:
    """The settings of a run in one line (`colearn run` prints it on a resume)."""
    parts = [f"world {opts.world}"]
    human = human_of(opts)
    if human is not None:
        parts.append(f"human {human}")
    if opts.world != "ros":
        parts.append(f"speed {_show('speed', opts.speed)}")
    if opts.hardware:
        parts.append(f"hardware {opts.hardware}")
    parts += [flag for flag, on in (("game", opts.game), ("game view", opts.game_view)) if on]
    return ", ".join(parts)
