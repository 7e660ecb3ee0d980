"""A headless simulated study: simulated participants with learning humans, in simulated time."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import Protocol
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.study import PER_SET
from colearn_cli.wiring import command_line, load_human, simulated_participant


@dataclass(frozen=True)
class SimulatedRun:
    participant_id: str
    profile: str
    index: int


def participant_id(seed: int, index: int, profile: str) -> str:
    """Simulated IDs say what they are: sim-<seed>-<nnn>-<profile>."""
    safe = profile.replace(":", "-").replace(".", "-")
    return f"sim-{seed}-{index + 1:03d}-{safe}"


def plan(profiles: Sequence[str], participants: int | None) -> list[tuple[int, str]]:
    """Participants cycle through the profiles: N participants, profile i mod len."""
    if not profiles:
        raise UsageError("--profile names no profile; allowed: " + ", ".join(PROFILES))
    for p in profiles:
        load_human(p)  # fails early with one line if unknown
    n = len(profiles) if participants is None else participants
    if n < 1:
        raise UsageError(f"--participants {n} is not allowed; allowed: 1 or more")
    return [(i, profiles[i % len(profiles)]) for i in range(n)]


def simulate(
    store: Store,
    protocol: Protocol,
    profiles: Sequence[str],
    *,
    participants: int | None = None,
    seed: int = 1,
    world: str = "events",
    on_episode: Callable[[int], None] | None = None,
    variant: dict | None = None,
) -> list[SimulatedRun]:
    """Run every simulated participant to the end of the protocol; returns what ran.

    Simulated participants of the same ID (same seed, index and profile) are replaced: their
    seed re-creates them exactly. Each participant is written in one transaction (its sets
    nest inside as savepoints): a crash leaves the participants before it whole and nothing
    of the one in progress, and running the same command again re-creates it. One commit per
    participant instead of about three per set is most of the difference between a file and
    an in-memory store; `colearn simulate` opens the file with synchronous NORMAL, so that a
    commit does not wait for the disk either (the seed re-creates what a power cut loses).
    """
    runs = []
    for index, profile in plan(profiles, participants):
        pid = participant_id(seed, index, profile)
        existing = store.participant(pid)
        if existing is not None and existing["kind"] != "simulated":
            raise UsageError(
                f"participant {pid} in {store.where} is a live participant; not replacing it"
            )
        with store.atomic():
            _simulate_one(store, protocol, pid, profile, index, seed, world, on_episode, variant)
        runs.append(SimulatedRun(pid, profile, index))
    return runs


def _simulate_one(
    store: Store,
    protocol: Protocol,
    pid: str,
    profile: str,
    index: int,
    seed: int,
    world: str,
    on_episode: Callable[[int], None] | None,
    variant: dict | None,
) -> None:
    if store.participant(pid) is not None:
        store.withdraw(pid, reason="replaced by a new simulation with the same seed")
    emit = None
    if on_episode is not None:

        def emit(kind: str, payload: dict, _cb=on_episode) -> None:
            if kind == "episode_done" or kind == "committed":
                _cb(1)

    study = simulated_participant(
        store,
        protocol,
        pid,
        profile,
        seed=seed,
        index=index,
        world=world,
        emit=emit,
        commit=PER_SET,
        variant=variant,
        command=command_line(),
    )
    try:
        study.run()
    finally:
        study.world.close()
