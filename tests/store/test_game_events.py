"""The game's events in the study file: stored with the episode, exported, withdrawn."""

from __future__ import annotations

import csv
import json

from colearn_cli.analysis.export import export
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.store.game_events import game_events, write_game_events


def event(seq: int, type_: str, episode: int | None = 1, **payload) -> dict:
    return {
        "participant": "P-GAME",
        "episode": episode,
        "seq": seq,
        "type": type_,
        "t_monotonic": 100.0 + seq,
        "t_wall": 1.7e9 + seq,
        "payload": json.dumps({"from": "game", **payload}),
    }


def store_with_participant(tmp_path) -> Store:
    store = Store(tmp_path / "study.db")
    proto = load_protocol("quick")
    store.add_participant(
        "P-GAME", protocol_name="quick", protocol_values=proto.as_dict(), layout="phase27"
    )
    return store


def test_game_events_are_stored_and_read_back_per_episode(tmp_path):
    with store_with_participant(tmp_path) as store:
        with store.atomic():
            n = write_game_events(
                store,
                [
                    event(1, "connected", None),
                    event(2, "episode_start"),
                    event(3, "button_held"),
                    event(4, "episode_start", 2),
                ],
            )
        assert n == 4
        rows = game_events(store, "P-GAME", episode=1)
        assert [r["type"] for r in rows] == ["episode_start", "button_held"]
        assert rows[0]["t_monotonic"] == 102.0 and rows[0]["t_wall"] == 1.7e9 + 2
        assert len(game_events(store, "P-GAME")) == 4


def test_game_events_are_exported_as_game_events_csv(tmp_path):
    with store_with_participant(tmp_path) as store:
        write_game_events(
            store, [event(1, "button_held", complete=None), event(2, "tracking_lost")]
        )
        export(store, tmp_path / "out")
    with (tmp_path / "out" / "game_events.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["type"] for r in rows] == ["button_held", "tracking_lost"]
    assert set(rows[0]) >= {
        "participant",
        "episode",
        "seq",
        "type",
        "t_monotonic",
        "t_wall",
        "payload",
    }


def test_withdrawing_a_participant_deletes_their_game_events(tmp_path):
    with store_with_participant(tmp_path) as store:
        write_game_events(store, [event(1, "button_held")])
        store.withdraw("P-GAME")
        assert game_events(store, "P-GAME") == []
