"""The event world's queue bookkeeping agrees with its heap at every question asked of it."""

from __future__ import annotations

import numpy as np

from colearn_cli.core.agent import Hyper, PhaseQLearner
from colearn_cli.core.episode import run_episode
from colearn_cli.core.humans import PROFILES, make_profile_human
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import DetectRules
from colearn_cli.worlds.events import EventWorld

P = load_protocol("thesis")


class CheckedWorld(EventWorld):
    """_pending answered from the bookkeeping, checked against a scan of the heap."""

    asked = 0

    def _pending(self, key: str) -> bool:
        gen = self._gen.get(key)
        scanned = gen is not None and any(k == key and g == gen for *_, k, g in self._heap)
        assert super()._pending(key) == scanned, key
        CheckedWorld.asked += 1
        return scanned


def test_pending_events_are_those_in_the_heap_of_their_latest_generation():
    for k, profile in enumerate(PROFILES):
        world = CheckedWorld(
            P, make_profile_human(profile), np.random.default_rng(k), np.random.default_rng(k + 9)
        )
        agent = PhaseQLearner(Hyper(), np.random.default_rng(k + 20))
        for _ in range(25):
            run_episode(world, agent, P, DetectRules.from_protocol(P))
        world.stop()
        assert not world._queued  # a stop empties the queue and its bookkeeping
    assert CheckedWorld.asked > 100
