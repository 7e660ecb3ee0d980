"""`colearn run`: one live participant through the protocol's sets, crash safe and resumable.

`open_run(options)` checks everything that can be wrong before anything is written (unknown or
finished participant, set out of range, a participant busy in another run), builds the Study
through the wiring (world, human, agent, clock), and returns a `LiveRun` (liverun.py), whose
parts are the state table (states.py), the stops (safety.py), the game coupling
(game_coupling.py), the records (records.py) and the crash bookkeeping (recovery.py).

Crash safety: the Study commits every episode with its steps and the agent state in one
transaction (PER_EPISODE; WAL, synchronous FULL). The runner marks the episode in progress in
`live_episodes` (0002_live.sql); after a kill, `--resume` records the marked episode as aborted
and continues the set with the time that was left at the last commit and the agent as committed.
"""

from __future__ import annotations

import json
import secrets
from typing import Any, Final

from colearn_cli.core.agent import make_agent
from colearn_cli.core.clock import Clock, RealClock, ScaledClock
from colearn_cli.core.humans import HumanModel
from colearn_cli.core.protocol import Protocol, load_protocol, protocol_from_dict
from colearn_cli.core.world import World, WorldError
from colearn_cli.errors import EnvironmentFailure, UsageError, check_number
from colearn_cli.live.headless import run_headless
from colearn_cli.live.liverun import AfterSet, Listener, LiveRun
from colearn_cli.live.lock import ParticipantLock
from colearn_cli.live.options import KEYBOARD, RunOptions
from colearn_cli.live.records import episode_row
from colearn_cli.live.recovery import INTERRUPTED, marker, recover_interrupted
from colearn_cli.live.safety import WATCHDOG_CAUSE
from colearn_cli.live.settings import human_of, last_settings, resumed_options, settings_of
from colearn_cli.live.states import (
    BETWEEN,
    FINISHED,
    IDLE_STATES,
    PAUSED,
    PAUSING,
    QUITTING,
    RUNNING,
    STOPPED,
    STOPPING,
    WAITING,
    WATCHDOG,
)
from colearn_cli.store import Store, StoreError, StoreUnavailable, default_db_path
from colearn_cli.store.schema import write_problem
from colearn_cli.study import WorldClock
from colearn_cli.wiring import WORLDS, WiringError, load_human, make_world, streams

__all__ = [
    "BETWEEN",
    "FINISHED",
    "IDLE_STATES",
    "INTERRUPTED",
    "KEYBOARD",
    "PAUSED",
    "PAUSING",
    "QUITTING",
    "RUNNING",
    "STOPPED",
    "STOPPING",
    "WAITING",
    "WATCHDOG",
    "WATCHDOG_CAUSE",
    "AfterSet",
    "Listener",
    "LiveRun",
    "ParticipantLock",
    "RunOptions",
    "episode_row",
    "open_run",
    "recover_interrupted",
    "run_headless",
]


def _protocol_for(
    store: Store, participant: dict[str, Any], name: str | None
) -> tuple[Protocol, bool]:
    """The values the participant was enrolled with; --protocol may change them only before
    the first set has begun. (protocol, changed): a change is stored by `_store_protocol`
    once every other check has passed."""
    stored = protocol_from_dict(
        json.loads(participant["protocol_json"]), name=participant["protocol_name"]
    )
    if name is None:
        return stored, False
    proto = load_protocol(name)
    if proto.as_dict() == stored.as_dict():
        return stored, False
    pid = participant["id"]
    if store.sets(pid):
        raise UsageError(
            f"--protocol {name}: participant {pid} has begun with protocol {participant['protocol_name']}; "
            "its values cannot change now (leave --protocol out)"
        )
    return proto, True


def _store_protocol(store: Store, participant: dict[str, Any], proto: Protocol) -> None:
    pid = participant["id"]
    store.conn.execute(
        "UPDATE participants SET protocol_name = ?, protocol_json = ? WHERE id = ?",
        (proto.name, json.dumps(proto.as_dict(), sort_keys=True), pid),
    )
    store.audit(pid, "protocol_changed", {"from": participant["protocol_name"], "to": proto.name})


def _participant_seed(participant: dict[str, Any], asked: int | None) -> tuple[int, bool]:
    """The seed of the participant's random streams, fixed at the first run (`--seed`, else
    drawn): (seed, fresh); a fresh one is stored once the run has been built."""
    stored = participant["seed"]
    if stored is not None:
        if asked is not None and asked != int(stored):
            raise UsageError(
                f"--seed {asked}: the random streams of {participant['id']} were seeded with "
                f"{stored} at the first run and stay so; leave --seed out"
            )
        return int(stored), False
    return (secrets.randbits(31) if asked is None else asked), True


def _clock(speed: float | None, world: World) -> Clock:
    if speed is None:
        return WorldClock(world)
    if speed == 1.0:
        return RealClock()
    return ScaledClock(speed)


def _build_world(
    opts: RunOptions, protocol: Protocol, seed: int
) -> tuple[World, Any, Protocol, Clock]:
    """(world, human model or None, protocol as run, clock)."""
    from colearn_cli.worlds.paced import PacedWorld

    check_request(opts)
    if opts.world == "ros":
        if opts.human is not None:
            raise UsageError("--human is for simulated worlds; --world ros senses the real person")
        if not opts.hardware:
            raise UsageError("--world ros needs --hardware NAME_OR_PATH (see protocols/hardware/)")
        from colearn_cli.worlds.hardware import HardwareError, load_hardware
        from colearn_cli.worlds.ros import make_ros_world, protocol_overrides

        try:
            hw = load_hardware(opts.hardware)
        except HardwareError as exc:
            raise WiringError(f"--hardware: {exc}") from None
        proto = protocol.with_overrides(protocol_overrides(hw), origin=f"hardware {opts.hardware}")
        link = None
        if opts.game:
            from colearn_cli.game.link import GameLink

            link = GameLink(
                proto.as_dict(), port=int(proto.game_port), participant=opts.participant
            )
            try:
                link.start_in_thread()
            except OSError as exc:  # the port is another program's: the machine, not the command
                raise EnvironmentFailure(
                    f"the game link cannot listen on port {proto.game_port} ({exc.strerror or exc})"
                ) from None
        world = None
        try:
            world = make_ros_world(proto, hw, task_source=link)
            # before anything is written: a robot another colearn holds, a topic of another
            # type in ROS, or one rosbridge refused ends the request here, in one line
            world.preflight()  # type: ignore[attr-defined]
        except WorldError as exc:
            if world is not None:
                world.close()
            if link is not None:
                link.close()
            # the lab does not answer as the profile says (the bridge, a driver): the machine
            # is not ready, as `colearn doctor` says with the same exit code
            raise EnvironmentFailure(f"--world ros: {exc}") from None
        world.game_link = link  # type: ignore[attr-defined]
        return world, None, proto, RealClock()
    if opts.game:
        raise UsageError(
            "--game is for --world ros; a simulated human plays its own secondary task"
        )
    spec = opts.human or KEYBOARD
    human: HumanModel
    if spec == KEYBOARD:
        from colearn_cli.live.keyboard_human import KeyboardHuman

        if opts.speed is None:
            raise UsageError("--human keyboard needs a real-time world; leave --speed at 1")
        human = KeyboardHuman(tick_s=max(protocol.human_tick_s, 0.02))
    else:
        human = load_human(spec)
    rngs = streams(seed, 0)
    inner = make_world(opts.world, protocol, human, rngs, gui=opts.gui)
    if opts.speed is None:
        return inner, human, protocol, _clock(None, inner)
    clock = _clock(opts.speed, inner)
    return PacedWorld(inner, clock, opts.speed), human, protocol, clock


#: the fastest a paced simulated world may run (--speed); 0 in the CLI is "as fast as possible"
MAX_SPEED: Final = 1000.0
#: the largest seed the study file can hold (SQLite's INTEGER is 64-bit signed)
MAX_SEED: Final = 2**63 - 1


def check_request(opts: RunOptions) -> None:
    """What can be checked of the request alone, before any file is touched (UsageError)."""
    from colearn_cli.live.ids import check_known_id

    check_known_id(opts.participant)
    if opts.world not in WORLDS:
        raise UsageError(f"--world {opts.world!r} is not allowed; allowed: {', '.join(WORLDS)}")
    if opts.speed is not None:
        check_number(
            "--speed",
            opts.speed,
            1e-3,
            MAX_SPEED,
            allowed=f"0 (as fast as possible) or a number from 0.001 to {MAX_SPEED:g}",
        )
    if opts.set_index is not None and opts.set_index < 1:
        raise UsageError(f"--set {opts.set_index} is out of range; allowed: 1 or more")
    if opts.seed is not None:
        check_number(
            "--seed", opts.seed, 0, MAX_SEED, allowed=f"a whole number from 0 to {MAX_SEED}"
        )


def open_run(opts: RunOptions, listener: Listener | None = None) -> LiveRun:
    """Check the request, lock the participant, and build the run; raises one-line errors.
    A request refused here writes nothing: no lock file, no seed, no protocol change."""
    check_request(opts)
    path = default_db_path(opts.db)
    if not path.exists():
        raise StoreError(
            f"{path}: no such database; enrol a participant first with `colearn participant add`"
        )
    problem = write_problem(path)  # before the lock file beside the database is made
    if problem:
        raise StoreUnavailable(problem)
    lock = ParticipantLock(path, opts.participant)
    lock.acquire()
    store = ops = None
    try:
        store = Store(path)
        participant = store.participant(opts.participant)
        if participant is None:
            raise StoreError(
                f"unknown participant {opts.participant} in {store.where}; see `colearn participant list`"
            )
        pid = participant["id"]
        if participant["status"] == "finished":
            raise StoreError(f"participant {pid} has finished every set; nothing to run")
        protocol, protocol_changed = _protocol_for(store, participant, opts.protocol)
        n = protocol.sets
        if opts.set_index is not None and not 1 <= opts.set_index <= n:
            raise UsageError(f"--set {opts.set_index} is out of range; allowed: 1..{n}")
        sets = {s["set_index"]: s for s in store.sets(pid)}
        checkpoint = store.checkpoint(pid)
        mark = marker(store, pid)
        started = bool(sets) or checkpoint is not None or mark is not None
        if opts.set_index is not None and sets.get(opts.set_index, {}).get("status") == "finished":
            raise UsageError(
                f"--set {opts.set_index}: set {opts.set_index} of {pid} is finished; "
                f"allowed: a set not yet finished"
            )
        if started and not opts.resume and opts.set_index is None:
            raise UsageError(
                f"participant {pid} has begun (sets so far: {len(sets)}); continue with --resume, "
                "or start a given set with --set N"
            )
        if opts.resume:
            # the run that stopped goes on as it ran: its world, human, speed, hardware, game
            opts = resumed_options(opts, last_settings(store, pid))
            check_request(opts)
        if opts.autostart and human_of(opts) == KEYBOARD:
            raise UsageError(
                "--headless needs a simulated human (--human PROFILE); the keyboard needs the console"
            )
        seed, fresh_seed = _participant_seed(participant, opts.seed)
        world, human, run_protocol, clock = _build_world(opts, protocol, seed)
        agent = make_agent(run_protocol, streams(seed, 0).agent)
        # everything checked and built: only now does the request write
        with store.atomic():
            if protocol_changed:
                _store_protocol(store, participant, protocol)
            if fresh_seed:
                store.conn.execute("UPDATE participants SET seed = ? WHERE id = ?", (seed, pid))
        ops = Store(
            path
        )  # the console's writes (notes, overrides, pauses, answers) on their own connection
        return LiveRun(
            opts,
            store=store,
            ops=ops,
            lock=lock,
            protocol=run_protocol,
            world=world,
            human=human,
            agent=agent,
            clock=clock,
            listener=listener,
            settings=settings_of(opts, seed),
        )
    except BaseException:
        if ops is not None:
            ops.close()
        if store is not None:
            store.close()
        lock.release()
        raise
