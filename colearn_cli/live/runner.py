"""`colearn run`: one live participant through the protocol's sets, crash safe and resumable.

`open_run(options)` checks everything that can be wrong before anything is written (unknown or
finished participant, set out of range, a participant busy in another run), builds the Study
through the wiring (world, human, agent, clock), and returns a `LiveRun`. `LiveRun.run()` runs
the sets in the calling thread (the console's worker thread, or the main thread headless); the
experimenter's actions (start/pause/resume, abort, emergency stop, notes, overrides, quit) are
methods that any thread may call and that never wait for the study loop.

Crash safety: the Study commits every episode with its steps and the agent state in one
transaction (PER_EPISODE; WAL, synchronous FULL). The runner marks the episode in progress in
`live_episodes` (0002_live.sql); after a kill, `--resume` records the marked episode as aborted
and continues the set with the time that was left at the last commit and the agent as committed.
"""

from __future__ import annotations

import fcntl
import json
import os
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from colearn_cli.core.agent import QLearner, make_agent
from colearn_cli.core.clock import Clock, RealClock, ScaledClock
from colearn_cli.core.episode import ABORTED, EpisodeResult
from colearn_cli.core.protocol import Protocol, load_protocol, protocol_from_dict
from colearn_cli.core.world import World, WorldError
from colearn_cli.errors import UsageError, check_number
from colearn_cli.store import EpisodeRow, Store, StoreError, default_db_path
from colearn_cli.study import PER_EPISODE, Study, StudyControl, WorldClock
from colearn_cli.wiring import (
    WORLDS,
    WiringError,
    colearn_version,
    command_line,
    load_human,
    make_world,
    streams,
)

KEYBOARD: Final = "keyboard"
INTERRUPTED: Final = "aborted: interrupted (the run stopped before the episode was committed)"

# what the run is doing, as the console shows it
WAITING: Final = "waiting"  # a set is ready; space starts it (the set clock is not running)
RUNNING: Final = "running"
PAUSING: Final = "pausing"  # pause asked during an episode: it pauses when the episode is stored
PAUSED: Final = "paused"
STOPPING: Final = "stopping"  # emergency stop asked; the episode is being aborted
STOPPED: Final = "stopped"  # after an emergency stop: robot stopped, set paused
WATCHDOG: Final = (
    "watchdog"  # the real robot's watchdog stopped it: set paused until the experimenter resumes
)
BETWEEN: Final = "between_sets"  # questionnaire / interview
QUITTING: Final = "quitting"
FINISHED: Final = "finished"
IDLE_STATES: Final = (WAITING, PAUSED, STOPPED, WATCHDOG, BETWEEN, FINISHED)
#: how an episode the real robot's watchdog cut off ends (core/episode.py: "aborted: " + WorldError cause)
WATCHDOG_CAUSE: Final = "aborted: watchdog:"

Listener = Callable[[str, dict[str, Any]], None]
AfterSet = Callable[[int, bool], None]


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


class ParticipantLock:
    """An exclusive lock file beside the database, one per participant: a second `colearn run`
    for the same participant fails at once. The OS drops the lock when the process dies, even
    by kill -9, so a crashed run never blocks its own resume."""

    def __init__(self, db: Path, pid: str) -> None:
        self.pid = pid
        self.path = db.with_name(f"{db.name}-{pid}.lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 64).decode(errors="replace").strip() or "another process"
                os.close(fd)
                raise StoreError(
                    f"participant {self.pid} is busy: another `colearn run` (process {holder}) holds {self.path}"
                ) from None
            # the holder before us removes the file when it lets go (release): lock the file
            # that is at the path now, not one that has just been unlinked
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd

    def release(self) -> None:
        """Let go and remove the file (it names the participant: nothing of a withdrawn
        participant, or of a refused run, stays beside the database)."""
        if self._fd is not None:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
            os.close(self._fd)
            self._fd = None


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


def _participant_seed(participant: dict[str, Any]) -> tuple[int, bool]:
    """The seed of the participant's random streams, drawn at the first run: (seed, fresh);
    a fresh one is stored once the run has been built."""
    if participant["seed"] is not None:
        return int(participant["seed"]), False
    return secrets.randbits(31), True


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
            except OSError as exc:
                raise UsageError(
                    f"the game link cannot listen on port {proto.game_port} ({exc.strerror or exc})"
                ) from None
        try:
            world = make_ros_world(proto, hw, task_source=link)
        except WorldError as exc:
            if link is not None:
                link.close()
            raise WiringError(f"--world ros: {exc}") from None
        world.game_link = link  # type: ignore[attr-defined]
        return world, None, proto, RealClock()
    if opts.game:
        raise UsageError(
            "--game is for --world ros; a simulated human plays its own secondary task"
        )
    spec = opts.human or KEYBOARD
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


def open_run(opts: RunOptions, listener: Listener | None = None) -> LiveRun:
    """Check the request, lock the participant, and build the run; raises one-line errors.
    A request refused here writes nothing: no lock file, no seed, no protocol change."""
    check_request(opts)
    path = default_db_path(opts.db)
    if not path.exists():
        raise StoreError(
            f"{path}: no such database; enrol a participant first with `colearn participant add`"
        )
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
        marker = _marker(store, pid)
        started = bool(sets) or checkpoint is not None or marker is not None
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
        seed, fresh_seed = _participant_seed(participant)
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
        )
    except BaseException:
        if ops is not None:
            ops.close()
        if store is not None:
            store.close()
        lock.release()
        raise


def _marker(store: Store, pid: str) -> dict[str, Any] | None:
    rows = list(store.db.query("SELECT * FROM live_episodes WHERE participant_id = ?", [pid]))
    return rows[0] if rows else None


def recover_interrupted(store: Store, pid: str, agent: QLearner) -> int | None:
    """Record the episode a killed run left in progress as aborted (one transaction);
    returns its number, or None if there was none (or it had been committed after all)."""
    marker = _marker(store, pid)
    if marker is None:
        return None
    episode = int(marker["episode"])
    with store.atomic():
        store.conn.execute("DELETE FROM live_episodes WHERE participant_id = ?", (pid,))
        if episode <= store.last_episode(pid):
            return None  # killed between the commit and clearing the mark
        running = marker["stage"] == "running"
        eps = float(marker["epsilon"])
        prefs = {"palm_up": agent.preference("palm_up"), "palm_down": agent.preference("palm_down")}
        res = EpisodeResult(
            ABORTED,
            None,
            None,
            0.0,
            max(0.0, marker["seen_mono"] - marker["started_mono"]) if running else 0.0,
            None,
            None,
            INTERRUPTED,
            (),
            eps,
            eps,
            0.0,
            0.0,
            0.0,
            None,
            prefs,
        )
        store.write_episodes(
            [
                EpisodeRow(
                    pid,
                    episode,
                    int(marker["set_index"]),
                    marker["session_id"],
                    res,
                    agent.q.tolist(),
                    float(marker["set_clock_start_s"]),
                    float(marker["started_wall"]),
                    float(marker["seen_wall"]),
                    float(marker["started_mono"]),
                    float(marker["seen_mono"]),
                )
            ]
        )
        store.audit(
            pid,
            "episode_interrupted",
            {"episode": episode, "set": int(marker["set_index"]), "stage": marker["stage"]},
        )
    return episode


class LiveRun:
    """A live study for one participant: the Study, its world, the experimenter's controls."""

    def __init__(
        self,
        opts: RunOptions,
        *,
        store: Store,
        ops: Store,
        lock: ParticipantLock,
        protocol: Protocol,
        world: World,
        human: Any,
        agent: QLearner,
        clock: Clock,
        listener: Listener | None = None,
    ) -> None:
        self.opts = opts
        self.pid = opts.participant
        self.store = store
        self.ops = ops
        self._file_lock = lock
        self.protocol = protocol
        self.world = world
        self.human = human
        self.agent = agent
        self.clock = clock
        self.listener = listener
        self.after_set: AfterSet | None = None
        self.control = StudyControl()
        self.control.running.clear()
        self._lock = threading.RLock()
        self.state = WAITING
        self.in_episode = False
        self.episode: int | None = None
        self.stage: str | None = None  # button | running | done
        self._ep_clock0: float | None = None
        self._ep_length = protocol.episode_seconds
        self._ep_frozen: float | None = None
        self._pause_id: int | None = None
        self._pause_reason: str | None = None
        self.between_done = threading.Event()
        self.recovered: int | None = None
        self.closed = False
        self._thread: threading.Thread | None = None
        self._done = threading.Event()  # run() has returned
        self.started_mono: float | None = None  # time.monotonic() of the last start / resume
        self.study = Study(
            protocol=protocol,
            participant_id=self.pid,
            world=world,
            agent=agent,
            store=store,
            clock=clock,
            session_id=None,
            commit=PER_EPISODE,
            emit=self._on_event,
            control=self.control,
            between_sets=self._between_sets,
        )
        self.start_set, self.start_elapsed = (
            self._start_point()
        )  # may refuse: before the session row
        self.session_id = store.begin_session(
            self.pid,
            world=opts.world,
            human=(opts.human or (KEYBOARD if opts.world != "ros" else None)),
            command=command_line(),
            wall=clock.wall(),
            mono=clock.now(),
            resumed=opts.resume,
            version=colearn_version(),
        )
        self.study.session_id = self.session_id
        self.game_link = getattr(world, "game_link", None)
        self._pause_cause: str | None = (
            None  # why a PAUSING run pauses (operator, game_disconnected)
        )
        self.refusal: str | None = None  # why the last start() was refused, for the console
        #: the watchdog's cause while the set waits for the experimenter (a real robot's stop)
        self.watchdog_cause: str | None = None
        self._stops_written = 0  # how many of the world's stop_log entries are in the audit log
        if hasattr(world, "wait_for_acknowledge"):
            # a stop between episodes must not leave the next reset waiting unseen inside the
            # world: it raises there, the episode is aborted, and the set pauses (below)
            world.wait_for_acknowledge = False  # type: ignore[attr-defined]
        if self.game_link is not None:
            self.game_link.on_disconnect(self._game_lost)
            self.game_link.on_connect(self._game_back)

    # -- where to begin -------------------------------------------------------------------
    def _start_point(self) -> tuple[int, float]:
        opts, study = self.opts, self.study
        start, elapsed = 1, 0.0
        if self.store.checkpoint(self.pid) is not None:
            start, elapsed = study.restore()  # agent (and a simulated world) exactly as committed
        self.recovered = recover_interrupted(self.store, self.pid, self.agent)
        study.episode_no = self.store.last_episode(self.pid)
        sets = {r["set_index"]: r for r in self.store.sets(self.pid)}
        if start > self.protocol.sets or sets.get(start, {}).get("status") == "finished":
            # a `--set N` run may have left an earlier set undone: resume with the first such
            undone = [
                i
                for i in range(1, self.protocol.sets + 1)
                if sets.get(i, {}).get("status") != "finished"
            ]
            if undone and undone[0] != start:
                start = undone[0]
                row = sets.get(start)
                elapsed = (
                    float(row["elapsed_s"])
                    if row is not None and row["status"] == "running"
                    else 0.0
                )
        if opts.set_index is not None:
            if opts.resume and opts.set_index != start:
                raise UsageError(
                    f"--set {opts.set_index} --resume: the run to resume is in set {start}; "
                    f"allowed: --set {start} or no --set"
                )
            if opts.set_index != start:
                start, elapsed = opts.set_index, 0.0
        return start, elapsed

    # -- running (the study thread) ----------------------------------------------------------
    def run(self) -> None:
        """Run the sets from the start point to the end (or until quit); in the calling thread."""
        self._thread = threading.current_thread()
        try:
            if self.start_set > self.protocol.sets:
                # killed after the last set, before its questionnaire or interview
                self._between_sets(self.protocol.sets)
                if self.state != QUITTING:
                    self.store.set_status(self.pid, "finished")
            else:
                if (
                    self.start_set > 1
                    and self.start_elapsed == 0
                    and self.questionnaire_due(self.start_set - 1)
                ):
                    self._between_sets(self.start_set - 1)  # the questionnaire a kill interrupted
                if self.opts.autostart:
                    if self.game_link is not None:
                        self._forward("waiting_for_game", {"port": self.game_link.port})
                        self.game_link.wait_connected()
                    self.start()
                self._run_sets()
        finally:
            with self._lock:
                finished = self.store.participant(self.pid)["status"] == "finished"
                self._close_pause()
                self.state = FINISHED if finished else self.state
            self._done.set()
            self._forward("run_end", {"finished": finished})

    def _run_sets(self) -> None:
        """From the start set to the last, skipping sets already finished (a `--set N` run
        may have done a later set first); finished only when every set is."""
        n = self.protocol.sets
        done = {s["set_index"] for s in self.store.sets(self.pid) if s["status"] == "finished"}
        for set_index in range(self.start_set, n + 1):
            if set_index in done and set_index != self.start_set:
                continue
            elapsed = self.start_elapsed if set_index == self.start_set else 0.0
            self.study.run(set_index, elapsed, last_set=set_index)
            if self.control.stop_after_episode:
                break
        done = {s["set_index"] for s in self.store.sets(self.pid) if s["status"] == "finished"}
        all_done = done >= set(range(1, n + 1))
        if all_done != (self.store.participant(self.pid)["status"] == "finished"):
            self.store.set_status(self.pid, "finished" if all_done else "running")

    def _on_event(self, kind: str, payload: dict[str, Any]) -> None:
        clock = self.clock
        extra: dict[str, Any] = {}
        if kind == "set_start":
            with self._lock:
                # the set clock runs only once the experimenter starts the set
                if not self.control.running.is_set():
                    sc = self.study.set_clock
                    sc.pause()
                    # the Study made the clock before writing the set row; that write is not set time
                    elapsed0 = self.start_elapsed if payload["set"] == self.start_set else 0.0
                    sc.deadline = sc.paused_at + sc.length_s - elapsed0
                    if self.state != QUITTING:
                        self.state = WAITING
                elif self.state != QUITTING:
                    self.state = RUNNING
        elif kind == "episode_begin":
            with self._lock:
                self.in_episode = True
                self.episode = payload["episode"]
                self.stage = "button"
                self._ep_clock0 = None
                self._ep_frozen = None
            self._mark("button")
        elif kind == "episode_start":
            with self._lock:
                self.stage = "running"
                self._ep_clock0 = clock.now()
                self._ep_length = payload["deadline"] - payload["t0"]
            self._mark("running")
        elif kind in ("decision", "step"):
            extra["q"] = self.agent.q.copy()
        elif kind == "episode_end":
            res: EpisodeResult = payload["result"]
            with self._lock:
                self.stage = "done"
                self._ep_frozen = res.duration_s
        elif kind == "committed":
            # the watchdog's stops go on record first, before anyone is told of the episode
            self._audit_stops(self.store, payload["episode"], payload["set"])
            extra["q"] = self.agent.q.copy()
            extra["row"] = episode_row(payload["episode"], payload["set"], payload["result"])
            with self._lock:
                self.in_episode = False
                set_clock = self.study.set_clock
                res = payload["result"]
                if (
                    self.state == RUNNING
                    and res.outcome == ABORTED
                    and "game disconnected" in res.end_cause
                    and set_clock is not None
                    and set_clock.left() > 0
                ):
                    # the participant's game went away: no more episodes until it is back
                    self.control.running.clear()
                    self.state, self._pause_cause = PAUSING, "game_disconnected"
                if (
                    res.outcome == ABORTED
                    and res.end_cause.startswith(WATCHDOG_CAUSE)
                    and self.state != QUITTING
                ):
                    self._watchdog_stopped(res.end_cause[len("aborted: ") :], set_clock)
                if (
                    self.state in (PAUSING, STOPPING)
                    and set_clock is not None
                    and set_clock.left() > 0
                ):
                    reason = (
                        (self._pause_cause or "operator")
                        if self.state == PAUSING
                        else "emergency_stop"
                    )
                    self._pause_cause = None
                    self._open_pause(reason)
                    self.state = PAUSED if self.state == PAUSING else STOPPED
        elif kind == "set_end":
            with self._lock:
                self._close_pause()
                if self.state != QUITTING:
                    self.state = BETWEEN
        if self.game_link is not None:
            self.game_link.study_listener(kind, payload)
        self._forward(kind, {**payload, **extra})
        if kind == "committed":
            # after the console has it: a kill before this line leaves a mark of a stored
            # episode, which the resume recognises and drops
            self.store.conn.execute(
                "DELETE FROM live_episodes WHERE participant_id = ?", (self.pid,)
            )
            if self.game_link is not None:
                from colearn_cli.game.attach import store_new_game_events

                store_new_game_events(self.store, self.game_link, self.pid)

    def _watchdog_stopped(self, cause: str, set_clock: Any) -> None:
        """The watchdog stopped the real robot and the episode was aborted (under self._lock):
        no more episodes until the experimenter resumes (start() acknowledges the stop to the
        world); the set clock pauses. Headless, nobody can resume: the run ends after this
        episode and `--resume` continues (a new world, the experimenter's decision)."""
        self.watchdog_cause = cause
        self.control.running.clear()
        if self.state == STOPPING:
            return  # the emergency stop came first: it pauses the set as emergency_stop
        self._pause_cause = None
        if set_clock is not None and set_clock.left() > 0:
            self._open_pause("watchdog")
        self.state = WATCHDOG
        if self.opts.autostart:
            self.control.stop_after_episode = True
            self.control.running.set()

    def _audit_stops(self, store: Store, episode: int | None, set_index: int | None) -> None:
        """The world's watchdog stops not yet recorded, into the audit log (with the episode
        that was stored when they were written, and their monotonic and wall times)."""
        log = getattr(self.world, "stop_log", None)
        if not log:
            return
        new = list(log[self._stops_written :])
        now_mono, now_wall = time.monotonic(), time.time()
        for trip in new:
            delay = trip.stop_delay_s
            store.audit(
                self.pid,
                "watchdog_stop",
                {
                    "episode": episode,
                    "set": set_index,
                    "cause": trip.cause,
                    "stream": trip.stream,
                    "detected_mono": trip.detected_at,
                    "last_fresh_mono": trip.last_fresh_at,
                    "stop_commanded_mono": trip.stop_commanded_at,
                    "stop_delay_ms": None if delay is None else round(delay * 1000, 3),
                    "detected_wall": now_wall - (now_mono - trip.detected_at),
                },
            )
        self._stops_written += len(new)

    def _forward(self, kind: str, payload: dict[str, Any]) -> None:
        if self.listener is not None:
            payload.setdefault("mono", time.monotonic())
            payload.setdefault("state", self.state)
            self.listener(kind, payload)

    def _mark(self, stage: str) -> None:
        """The episode in progress, so that a kill leaves a trace (cleared once committed)."""
        sc = self.study.set_clock
        wall, mono = self.clock.wall(), self.clock.now()
        self.store.conn.execute(
            "INSERT INTO live_episodes (participant_id, episode, set_index, session_id, stage, set_clock_start_s,"
            " epsilon, started_wall, started_mono, seen_wall, seen_mono) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
            " ON CONFLICT(participant_id) DO UPDATE SET stage = excluded.stage, seen_wall = excluded.seen_wall,"
            " seen_mono = excluded.seen_mono",
            (
                self.pid,
                self.episode,
                self.study.set_index,
                self.session_id,
                stage,
                sc.elapsed() if sc is not None else 0.0,
                self.agent.epsilon,
                wall,
                mono,
                wall,
                mono,
            ),
        )

    def _between_sets(self, set_index: int) -> None:
        """After each set: the questionnaire (and after the last, the interview), through
        `after_set`, which returns when they are done (or `between_done` is set)."""
        last = set_index >= self.protocol.sets
        with self._lock:
            if self.state != QUITTING:
                self.state = BETWEEN
                if not self.opts.autostart:
                    self.control.running.clear()
            self.between_done.clear()
        self._forward("between_sets", {"set": set_index, "last": last})
        if self.after_set is not None and self.state != QUITTING:
            self.after_set(set_index, last)
        with self._lock:
            if self.state == BETWEEN and not last:
                self.state = WAITING

    # -- the experimenter's controls (any thread) ------------------------------------------
    def start(self) -> bool:
        """Start a waiting set, resume a paused one, or cancel a pending pause."""
        with self._lock:
            if self.state == PAUSING:
                self.state = RUNNING
                self.control.running.set()
                return True
            if self.state not in (WAITING, PAUSED, STOPPED, WATCHDOG):
                return False
            if self.game_link is not None and not self.game_link.connected:
                self.refusal = (
                    f"the participant's game is not connected: colearn game --connect "
                    f"127.0.0.1:{self.game_link.port}"
                )
                return False
            self._acknowledge_watchdog()
            self._close_pause()
            if self.study.set_clock is not None:
                self.study.set_clock.resume()
            self.started_mono = time.monotonic()
            self.state = RUNNING
            self.control.running.set()
        self._forward("state", {})
        return True

    def _acknowledge_watchdog(self) -> None:
        """The experimenter resumes after a watchdog stop (the console showed it): the world may
        move the arm again at the next reset. Motion never restarts without this."""
        pending = getattr(self.world, "awaiting_experimenter", None)
        cause = pending or self.watchdog_cause
        if cause is None:
            return
        acknowledge = getattr(self.world, "acknowledge", None)
        if callable(acknowledge):
            acknowledge()
        self.watchdog_cause = None
        self.ops.audit(
            self.pid,
            "watchdog_acknowledged",
            {"cause": cause, "set": self.study.set_index, "episode": self.episode},
        )

    def mark_object(self, outcome: str) -> bool:
        """The experimenter's judgement of the object on the real robot (success: the person
        holds it; drop): overrides the world's inference for the episode in progress."""
        mark = getattr(self.world, "operator_mark", None)
        with self._lock:
            ok = callable(mark) and self.in_episode and self.stage == "running"
            episode = self.episode
        if not ok:
            return False
        mark(outcome)
        self.ops.audit(self.pid, "operator_mark", {"episode": episode, "mark": outcome})
        return True

    def robot_state(self) -> dict[str, Any] | None:
        """The real robot's state for the console (RosWorld.robot_state), else None."""
        try:
            state = getattr(self.world, "robot_state", None)
        except Exception:
            return None
        return dict(state) if isinstance(state, dict) else None

    def pending_watchdog(self) -> str | None:
        """The watchdog's cause while the robot is stopped and not yet acknowledged."""
        return getattr(self.world, "awaiting_experimenter", None) or self.watchdog_cause

    def pause(self) -> bool:
        """Pause after the episode in progress (at once if none is)."""
        with self._lock:
            if self.state != RUNNING:
                return False
            self.control.running.clear()
            if self.in_episode:
                self.state = PAUSING
            else:
                self._open_pause("operator")
                self.state = PAUSED
        self._forward("state", {})
        return True

    def _game_lost(self, mid_episode: bool) -> None:
        """The participant's game went away: the world aborts the episode (the link raises in
        it); the set pauses once that episode is stored."""
        with self._lock:
            if mid_episode and self.state == RUNNING:
                self.control.running.clear()
                self._pause_cause = "game_disconnected"
                self.state = PAUSING
        self._forward("state", {})

    def _game_back(self, mode: str) -> None:
        """The game connected again: a set the game's loss paused goes on by itself."""
        with self._lock:
            resume = self.state == PAUSED and self._pause_reason == "game_disconnected"
        if resume:
            self.start()

    def toggle(self) -> bool:
        """The space bar: start / pause / resume."""
        with self._lock:
            state = self.state
        return self.pause() if state == RUNNING else self.start()

    def abort_episode(self, cause: str = "operator") -> bool:
        """Abort the episode in progress: kept as aborted, not learned from."""
        with self._lock:
            if not self.in_episode:
                return False
            self.control.abort(cause)
            self._interrupt()
        return True

    def emergency_stop(self) -> None:
        """Robot to a safe stop now, the episode aborted, the set paused."""
        simulated = self.opts.world != "ros"
        with self._lock:
            self.control.running.clear()
            if self.in_episode:
                self.control.abort("emergency stop")
                self.state = STOPPING
            elif self.state not in (BETWEEN, FINISHED, QUITTING):
                if self._pause_id is None and self.state != WAITING:
                    self._open_pause("emergency_stop")
                self.state = STOPPED
            self._interrupt()
        if not simulated:
            self.world.stop()  # a real robot stops from here; a simulated one in its study thread
        self.ops.audit(
            self.pid, "emergency_stop", {"episode": self.episode, "set": self.study.set_index}
        )
        self._forward("state", {})

    def can_quit(self) -> bool:
        with self._lock:
            return self.state in IDLE_STATES and not self.in_episode

    def quit(self) -> bool:
        """End the run between episodes or after a stop; the participant can --resume later."""
        with self._lock:
            if not (self.state in IDLE_STATES and not self.in_episode):
                return False
            self._close_pause()
            self.state = QUITTING
            self.control.stop_after_episode = True
            self.control.running.set()
            self.between_done.set()
        return True

    def shutdown(self, cause: str = "console closed") -> None:
        """Let the study thread end now, whatever it is doing: the episode in progress is
        aborted (and stored as such), waits are released. For a console that is closing."""
        with self._lock:
            if self.state != FINISHED:
                self.state = QUITTING
            self.control.stop_after_episode = True
            if self.in_episode:
                self.control.abort(cause)
            self.control.running.set()
            self.between_done.set()
            self._interrupt()

    def add_note(self, text: str, wall: float | None = None, mono: float | None = None) -> None:
        text = text.strip()
        if not text:
            raise UsageError("an empty note is not stored")
        self.ops.add_note(
            self.pid,
            text,
            set_index=self.study.set_index,
            episode=self.episode,
            wall=self.clock.wall() if wall is None else wall,
            mono=self.clock.now() if mono is None else mono,
        )

    def last_failure(self) -> dict[str, Any] | None:
        rows = list(
            self.ops.db.query(
                "SELECT e.episode, e.liability, o.override FROM episodes e LEFT JOIN liability_overrides o"
                " ON o.participant_id = e.participant_id AND o.episode = e.episode"
                " WHERE e.participant_id = ? AND e.outcome = 'failure' ORDER BY e.episode DESC LIMIT 1",
                [self.pid],
            )
        )
        return rows[0] if rows else None

    def override_liability(self, episode: int, override: str, reason: str | None = None) -> None:
        self.ops.override_liability(self.pid, episode, override, reason)

    def questionnaire_due(self, set_index: int) -> bool:
        """The set is finished and its questionnaire not yet answered."""
        from colearn_cli.store import questionnaire as qs

        done = {s["set_index"]: s["status"] for s in self.ops.sets(self.pid)}
        return done.get(set_index) == "finished" and set_index not in qs.answered_sets(
            self.ops, self.pid
        )

    def interview_due(self) -> bool:
        from colearn_cli.store import questionnaire as qs

        return bool(self.protocol.interview) and not qs.interview_notes(self.ops, self.pid)

    def save_questionnaire(self, set_index: int, answers: tuple[int, ...]) -> Any:
        from colearn_cli.core.questionnaire import load_questionnaire
        from colearn_cli.store import questionnaire as qs

        q = load_questionnaire(self.protocol.questionnaire)
        return qs.record_questionnaire(self.ops, self.pid, set_index, q, answers)

    # -- what the console reads (any thread) -------------------------------------------------
    def set_left(self) -> float | None:
        sc = self.study.set_clock
        if sc is None:
            return self.protocol.set_seconds - self.start_elapsed
        return sc.left()

    def episode_clock(self) -> tuple[float, float]:
        """(seconds used, episode length) of the episode clock; 0 before the button is released."""
        with self._lock:
            if self._ep_frozen is not None:
                return min(self._ep_frozen, self._ep_length), self._ep_length
            if self._ep_clock0 is None:
                return 0.0, self._ep_length
            return min(self.clock.now() - self._ep_clock0, self._ep_length), self._ep_length

    # -- pauses ---------------------------------------------------------------------------
    def _open_pause(self, reason: str) -> None:
        if self._pause_id is not None:
            return
        sc = self.study.set_clock
        if sc is not None:
            sc.pause()
        self._pause_id = self.ops.begin_pause(
            self.pid, self.study.set_index, reason, self.clock.wall(), self.clock.now()
        )
        self._pause_reason = reason

    def _close_pause(self) -> None:
        if self._pause_id is not None:
            self.ops.end_pause(self._pause_id, self.clock.wall(), self.clock.now())
            self._pause_id = None
            self._pause_reason = None

    def _interrupt(self) -> None:
        interrupt = getattr(self.world, "interrupt", None)
        if interrupt is not None:
            interrupt.set()

    # -- the end --------------------------------------------------------------------------
    def close(self) -> None:
        if self.closed:
            return
        thread = self._thread
        if (
            thread is not None
            and thread is not threading.current_thread()
            and not self._done.is_set()
        ):
            # (a worker thread may belong to a pool and outlive the run: wait for the run, not the thread)
            self.shutdown("the run closed")
            self._done.wait(timeout=30)
        self.closed = True
        try:
            self._audit_stops(
                self.store, self.episode, self.study.set_index
            )  # a stop after the last commit
            self.store.end_session(self.session_id, self.clock.wall())
        finally:
            try:
                self.world.close()
                if self.game_link is not None:
                    self.game_link.close()
            finally:
                self.ops.close()
                self.store.close()
                self._file_lock.release()


def episode_row(episode: int, set_index: int, res: EpisodeResult) -> dict[str, Any]:
    """One episode as the console's log and the metrics read it."""
    return {
        "episode": episode,
        "set_index": set_index,
        "outcome": res.outcome,
        "score": res.score,
        "strategy": res.strategy,
        "liability": res.liability,
        "liability_override": None,
        "end_cause": res.end_cause,
        "steps": len(res.steps),
        "explored": sum(s.explored for s in res.steps),
        "epsilon_after": res.epsilon_after,
        "p_palm_up": res.preference.get("palm_up"),
        "p_palm_down": res.preference.get("palm_down"),
        "duration_s": res.duration_s,
        "human_strategy": res.human_strategy,
    }


def run_headless(run: LiveRun, out: Callable[[str], None] = print) -> None:
    """No console: start every set at once and print one line per stored episode (the kill -9
    harness reads these lines); questionnaires are left for `colearn questionnaire`."""

    def listen(kind: str, payload: dict[str, Any]) -> None:
        if kind == "committed":
            r = payload["row"]
            out(
                f"committed {r['episode']} set {r['set_index']} {r['outcome']}"
                + (f" score {r['score']:.1f}" if r["score"] is not None else "")
                + f" left {payload['left']:.1f}"
            )
        elif kind == "set_end":
            out(
                f"set_end {payload['set']} episodes {payload['episodes']} successes {payload['successes']}"
            )
        elif kind == "between_sets":
            out(
                f"questionnaire {payload['set']}: `colearn questionnaire --participant {run.pid} --set {payload['set']}`"
            )

    run.listener = listen
    if run.recovered is not None:
        out(f"recovered {run.recovered} aborted (interrupted)")
    run.run()
    finished = run.store.participant(run.pid)["status"] == "finished"
    if run.watchdog_cause is not None and not finished:
        # nobody at a console to resume: the run ends; --resume is the experimenter's decision
        out(
            f"watchdog stopped the robot: {run.watchdog_cause}; after checking, continue with "
            f"`colearn run --participant {run.pid} --resume`"
        )
    out("finished" if finished else "stopped")
