"""The one place that builds object graphs: the CLI, the console and the tests all use it."""

from __future__ import annotations

import functools
import importlib
import sys
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from colearn_cli.core.agent import QLearner, make_agent
from colearn_cli.core.humans import PROFILES, HumanModel, make_profile_human
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.world import World
from colearn_cli.errors import WiringError
from colearn_cli.store import Store
from colearn_cli.study import PER_EPISODE, PER_SET, Emit, Study, StudyControl, WorldClock

WORLDS = ("events", "pybullet", "ros")


@functools.cache  # package metadata is read from disk: once a process, not once a participant
def colearn_version() -> str:
    try:
        return version("colearn")
    except PackageNotFoundError:
        return "0+unknown"


@dataclass(frozen=True)
class Streams:
    """Separate seeded random streams, so that changing the human does not change the
    robot's exploration draws (ARCHITECTURE.md, seeded streams)."""

    agent: np.random.Generator
    world: np.random.Generator
    human: np.random.Generator


def streams(seed: int, participant_index: int = 0) -> Streams:
    a, w, h = np.random.SeedSequence([seed, participant_index]).spawn(3)
    return Streams(np.random.default_rng(a), np.random.default_rng(w), np.random.default_rng(h))


def load_human(spec: str) -> HumanModel:
    """A built-in profile name, or `module:Class` of a user's HumanModel (built without arguments)."""
    if spec in PROFILES:
        return make_profile_human(spec)
    if ":" in spec:
        module_name, _, cls_name = spec.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise WiringError(
                f"--human {spec}: cannot import module {module_name!r} ({exc})"
            ) from None
        cls = getattr(module, cls_name, None)
        if cls is None:
            raise WiringError(f"--human {spec}: module {module_name!r} has no {cls_name!r}")
        if not (isinstance(cls, type) and issubclass(cls, HumanModel)):
            raise WiringError(f"--human {spec}: {cls_name} is not a colearn HumanModel subclass")
        try:
            return cls()
        except TypeError as exc:
            raise WiringError(
                f"--human {spec}: {cls_name}() cannot be built without arguments ({exc})"
            ) from None
    raise WiringError(f"unknown human {spec!r}; allowed: {', '.join(PROFILES)}, or module:Class")


def make_world(
    name: str, protocol: Protocol, human: HumanModel, rngs: Streams, *, gui: bool = False
) -> World:
    """A simulated world with its human (events, pybullet); `ros` is built by the live runner."""
    if name == "events":
        from colearn_cli.worlds.events import EventWorld

        return EventWorld(protocol, human, rngs.world, rngs.human)
    if name == "pybullet":
        try:
            from colearn_cli.worlds.pybullet import make_pybullet_world
        except ImportError as exc:
            raise WiringError(f"--world pybullet is not available ({exc})") from None
        return make_pybullet_world(protocol, human, rngs.world, human_rng=rngs.human, gui=gui)
    if name == "ros":
        raise WiringError(
            "--world ros drives a real robot: use `colearn run`, not a simulated study"
        )
    raise WiringError(f"unknown world {name!r}; allowed: {', '.join(WORLDS)}")


def layout_name(agent: QLearner) -> str:
    if not agent.decomposed:
        return f"flat{agent.shape.size}"
    return f"phase{agent.shape.size}"


def simulated_participant(
    store: Store,
    protocol: Protocol,
    participant_id: str,
    human_spec: str,
    *,
    seed: int,
    index: int,
    world: str = "events",
    variant: dict | None = None,
    emit: Emit | None = None,
    commit: str = PER_SET,
    control: StudyControl | None = None,
    command: str | None = None,
) -> Study:
    """Enrol a simulated participant and build its Study (not yet run)."""
    rngs = streams(seed, index)
    human = load_human(human_spec)
    w = make_world(world, protocol, human, rngs)
    agent = make_agent(protocol, rngs.agent)
    store.add_participant(
        participant_id,
        protocol_name=protocol.name,
        protocol_values=protocol.as_dict(),
        layout=layout_name(agent),
        kind="simulated",
        human=human_spec,
        world=world,
        seed=seed,
        variant=variant,
    )
    clock = WorldClock(w)
    session = store.begin_session(
        participant_id,
        world=world,
        human=human_spec,
        command=command,
        wall=clock.wall(),
        mono=clock.now(),
        resumed=False,
        version=colearn_version(),
    )
    return Study(
        protocol=protocol,
        participant_id=participant_id,
        world=w,
        agent=agent,
        store=store,
        clock=clock,
        session_id=session,
        commit=commit,
        emit=emit,
        control=control,
    )


def command_line() -> str:
    return " ".join(["colearn", *sys.argv[1:]])


__all__ = [
    "PER_EPISODE",
    "PER_SET",
    "Streams",
    "WiringError",
    "load_human",
    "make_world",
    "simulated_participant",
    "streams",
]
