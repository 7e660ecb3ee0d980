"""A study's design run with simulated participants: enrolled through the same assignment as
live ones, each walking its blocks in its order with one learning simulated human.

The human is the same person in every block (it keeps what it learned); the robot starts
fresh in each block or carries its learner over, as the study file says; the world's clock
runs on across blocks.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from colearn_cli.core.agent import QLearner, make_agent
from colearn_cli.core.design import CARRY, Block, StudyDesign
from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import Protocol
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.store.assignments import enrol_in_study
from colearn_cli.study import PER_SET, Emit, Study, WorldClock
from colearn_cli.wiring import (
    colearn_version,
    layout_name,
    load_human,
    make_world,
    streams,
)


@dataclass(frozen=True)
class Mix:
    """The simulated population: profile names (or module:Class) and their weights."""

    profiles: tuple[str, ...]
    weights: tuple[float, ...]

    def draw(self, seed: int, slot: int) -> str:
        """Participant `slot`'s profile, drawn from the weights with its own seeded stream."""
        if len(self.profiles) == 1:
            return self.profiles[0]
        rng = np.random.default_rng([seed, slot, 0x51])
        p = np.asarray(self.weights) / sum(self.weights)
        return self.profiles[int(rng.choice(len(self.profiles), p=p))]

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.profiles, self.weights))


EVEN_MIX = Mix(tuple(PROFILES), tuple(1.0 for _ in PROFILES))


def load_mix(path: str | Path) -> Mix:
    """A TOML file of profile weights: `[weights]` then `trainer = 2`, `puller = 1`, ..."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"--profiles {p}: no such file (a TOML file with a [weights] table)")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"--profiles {p}: not valid TOML ({exc})") from None
    weights = data.get("weights")
    if not isinstance(weights, dict) or not weights:
        raise UsageError(
            f"--profiles {p}: no [weights] table; example: [weights] trainer = 2, puller = 1"
        )
    unknown = set(data) - {"weights", "description"}
    if unknown:
        raise UsageError(
            f"--profiles {p}: unknown key {sorted(unknown)[0]!r}; allowed: weights, description"
        )
    names, values = [], []
    for name, w in weights.items():
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not w >= 0:
            raise UsageError(
                f"--profiles {p}: weights.{name} = {w!r} is not allowed; allowed: a number >= 0"
            )
        load_human(name)  # one line if unknown
        if w > 0:
            names.append(name)
            values.append(float(w))
    if not names:
        raise UsageError(f"--profiles {p}: every weight is 0; give at least one profile a weight")
    return Mix(tuple(names), tuple(values))


def run_blocks(
    store: Store,
    pid: str,
    blocks: Sequence[tuple[Block, Protocol]],
    human_spec: str,
    *,
    seed: int,
    index: int,
    world: str,
    learner: str,
    emit: Emit | None = None,
    command: str | None = None,
) -> None:
    """Walk a simulated participant's blocks in order, committing once per set."""
    rngs = streams(seed, index)
    human = load_human(human_spec)
    agent: QLearner | None = None
    prev_world = None
    session: int | None = None
    for block, proto in blocks:
        w = make_world(world, proto, human, rngs)
        if prev_world is not None:  # the same person, the clock running on
            w.load_state_dict(prev_world.state_dict())
            prev_world.close()
        new = make_agent(proto, rngs.agent)
        if learner == CARRY and agent is not None:
            new.load_state_dict(agent.state_dict())
        agent, prev_world = new, w
        clock = WorldClock(w)
        if session is None:
            session = store.begin_session(
                pid,
                world=world,
                human=human_spec,
                command=command,
                wall=clock.wall(),
                mono=clock.now(),
                resumed=False,
                version=colearn_version(),
            )
        study = Study(
            protocol=proto,
            participant_id=pid,
            world=w,
            agent=agent,
            store=store,
            clock=clock,
            session_id=session,
            commit=PER_SET,
            emit=emit,
        )
        study.run(start_set=block.first_set, last_set=block.last_set)
    if prev_world is not None:
        prev_world.close()


def cohort_id(design: StudyDesign, seed: int, slot: int) -> str:
    return f"sim-{design.name}-{seed}-{slot + 1:03d}"


def layout_of(design: StudyDesign) -> str:
    return layout_name(make_agent(design.conditions[0].protocol, np.random.default_rng(0)))


@dataclass(frozen=True)
class CohortRun:
    participant_id: str
    profile: str
    order: tuple[str, ...]


def simulate_cohort(
    store: Store,
    design: StudyDesign,
    *,
    participants: int | None = None,
    mix: Mix = EVEN_MIX,
    seed: int = 1,
    world: str = "events",
    command: str | None = None,
    on_participant: Callable[[CohortRun], None] | None = None,
) -> list[CohortRun]:
    """Enrol and run a simulated cohort of the study (the target number unless given).

    A cohort of the same study and seed is replaced whole: its participants are withdrawn
    first, so the orders are given again from the first and the rows are the same.
    """
    n = design.participants if participants is None else participants
    if n < 1:
        raise UsageError(f"--participants {n} is not allowed; allowed: 1 or more")
    if world not in ("events", "pybullet"):
        raise UsageError(f"--world {world!r} is not allowed; allowed: events, pybullet")
    prefix = f"sim-{design.name}-{seed}-"
    for p in store.participants():
        if p["id"].startswith(prefix) and p["kind"] == "simulated":
            store.withdraw(p["id"], reason="replaced by a new simulated cohort with the same seed")
    layout = layout_of(design)
    runs = []
    for slot in range(n):
        pid = cohort_id(design, seed, slot)
        if store.participant(pid) is not None:
            raise UsageError(
                f"participant {pid} in {store.where} is a live participant; not replacing it"
            )
        profile = mix.draw(seed, slot)
        assignment, planned = enrol_in_study(
            store,
            design,
            pid,
            layout=layout,
            kind="simulated",
            human=profile,
            world=world,
            seed=seed,
        )
        run_blocks(
            store,
            pid,
            planned,
            profile,
            seed=seed,
            index=slot,
            world=world,
            learner=design.blocks.learner,
            command=command,
        )
        run = CohortRun(pid, profile, assignment.order)
        runs.append(run)
        if on_participant:
            on_participant(run)
    return runs
