"""The ROS world as the study process sees it: the client of the robot process (process.py).

`RosWorldClient` is the World the study loop and the console drive for `--world ros`. The
robot's safety-critical loop (rosbridge, receipt times, watchdog, set-points, holds) runs in a
child process, so that nothing the study process does (a busy console, a slow database write)
can hold it back. Here stay what belongs to the study: the secondary task's source (the game
link), the looks of `advance()` (a look asks the child for its signals, or its watchdog's
cause), and the experimenter's calls, which go over a second pipe so that they get through
while the study loop waits in a reset.

If the child dies, that is a watchdog stop: nothing commands the arm any more (the child held
its socket; rosbridge drops the publisher, the driver keeps its last set-point), the next look
raises `WorldError("watchdog: the robot process ... died ...")`, `awaiting_experimenter` says so,
and no reset can move the arm again (a new run, `--resume`, is the experimenter's decision).
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import signal
import threading
import time
from multiprocessing.connection import wait as wait_for
from typing import Any

from colearn_cli.core.signals import DetectRules, Signals, Workspace
from colearn_cli.worlds.base import Until, World, WorldError
from colearn_cli.worlds.hardware import HardwareProfile, load_hardware
from colearn_cli.worlds.ros.task import ImmediateTask, TaskSource
from colearn_cli.worlds.ros.world import RosWorld
from colearn_cli.worlds.watchdog import Trip

#: the stream name of a robot process that died, in stop_log
PROCESS = "robot process"
#: how long the child may take to start (an interpreter, colearn's imports) beyond the connect timeout
START_S = 20.0
#: how long a call on the side pipe (stop, acknowledge, state) may take before the child is hung
SIDE_TIMEOUT_S = 5.0


def start_method() -> str:
    """forkserver where there is one (a clean server forks each child: quick, and no thread of
    the study process is ever forked), else spawn. Never fork: the study process has threads."""
    return "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"


def how_it_ended(code: int | None) -> str:
    """A process's exit code in words: still running, killed by SIGKILL, exit code 1."""
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class RosWorldClient(World):
    """The real handover setup, its robot loop in a process of its own. See docs/ros.md."""

    name = "ros"

    def __init__(
        self,
        protocol: Any,
        hardware: HardwareProfile,
        *,
        task_source: TaskSource | None = None,
        wait_first_s: float | None = None,
    ) -> None:
        from colearn_cli.worlds.ros.process import main  # noqa: PLC0415 - the child's side

        self.protocol = protocol
        self.hw = hw = hardware
        self.task_source = task_source if task_source is not None else ImmediateTask()
        ws = Workspace(tuple(hw["calibration.workspace_lo"]), tuple(hw["calibration.workspace_hi"]))
        self.rules = DetectRules(workspace=ws, displacement_m=float(protocol.displacement_m))
        self.sensor_period = 1.0 / float(hw["watchdog.sensor_rate_hz"])
        self._dead: str | None = None  # why the robot process is gone (a watchdog stop)
        self._dead_acknowledged = False
        self._closing = False
        self._wait_for_acknowledge = True
        self._stops: list[Trip] = []  # the child's stop_log as last read, then its death
        self._main_lock, self._side_lock = threading.Lock(), threading.Lock()
        #: the child's exit status is read once from the forkserver's socket: two threads reading
        #: it at once (a join here, a join there) left one with EOF, and the death was recorded as
        #: "exit code 255" instead of "killed by SIGKILL"; every join, poll and is_alive holds this
        self._reap_lock = threading.RLock()
        method = start_method()
        ctx: Any = mp.get_context(method)
        if method == "forkserver":
            ctx.set_forkserver_preload(["colearn_cli.worlds.ros.process"])
        self._main, child_main = ctx.Pipe()
        self._side, child_side = ctx.Pipe()
        self._proc = ctx.Process(
            target=main,
            args=(child_main, child_side, protocol, hw, wait_first_s),
            name="colearn-ros",
            daemon=True,
        )
        self._proc.start()
        child_main.close()
        child_side.close()
        wait = float(hw["bridge.connect_timeout_s"]) + START_S
        try:
            if not self._main.poll(wait):
                raise WorldError(f"the robot process did not start within {wait:g} s")
            kind, value = self._main.recv()
        except (EOFError, OSError):
            kind, value = "error", WorldError(f"the robot process failed to start ({self._how()})")
        except WorldError as exc:
            kind, value = "error", exc
        if kind != "ready":
            self._shut()
            raise value
        self.pid = int(value)
        threading.Thread(target=self._watch, name="colearn-ros-watch", daemon=True).start()

    # ------------------------------------------------------------ the child's life
    def _join(self, timeout: float) -> None:
        with self._reap_lock:
            self._proc.join(timeout=timeout)

    def _alive(self) -> bool:
        with self._reap_lock:
            return self._proc.is_alive()

    def _how(self) -> str:
        with self._reap_lock:
            return how_it_ended(self._proc.exitcode)

    def _watch(self) -> None:
        wait_for([self._proc.sentinel])
        if not self._closing:
            self._died()

    def _died(self) -> str:
        """The robot process is gone: a watchdog stop, once, with its own line."""
        with self._reap_lock:
            return self._record_death()

    def _record_death(self) -> str:
        if self._dead is None:
            self._join(1.0)
            now = time.monotonic()
            self._dead = (
                f"the robot process (pid {self._proc.pid}) died ({self._how()}): nothing commands "
                "the arm any more and its driver keeps the last set-point; start the run again "
                "(--resume) once the robot is checked"
            )
            self._stops.append(Trip(self._dead, PROCESS, now, None, None))
        return self._dead

    def _call(self, side: bool, name: str, *args: Any) -> Any:
        if self._dead is not None:
            raise WorldError(f"watchdog: {self._dead}")
        if self._closing:
            raise WorldError("the ROS world is closed")
        conn, lock = (self._side, self._side_lock) if side else (self._main, self._main_lock)
        with lock:
            try:
                conn.send((name, args))
                if side and not conn.poll(SIDE_TIMEOUT_S):
                    # a child that cannot answer cannot stop the arm either: it is ended
                    self._proc.kill()
                    raise EOFError
                kind, value = conn.recv()
            except (EOFError, OSError):
                if self._closing:
                    raise WorldError("the ROS world was closed") from None
                raise WorldError(f"watchdog: {self._died()}") from None
        if kind == "error":
            raise value
        return value

    def receipts(self) -> list[tuple[str, float]]:
        """(stream, monotonic time) of the latest messages as the robot process received them."""
        return self._call(True, "receipts")  # type: ignore[no-any-return]

    # ------------------------------------------------------------ the experimenter's side
    @property
    def stop_log(self) -> list[Trip]:
        if self._dead is None:
            try:
                self._stops = list(self._call(True, "stop_log"))
            except WorldError:
                pass
        return list(self._stops)

    @property
    def paused_ticks(self) -> int:
        return int(self._call(True, "paused_ticks"))

    @property
    def commands(self) -> list[tuple[float, str, dict]]:
        return list(self._call(True, "commands"))

    @property
    def wait_for_acknowledge(self) -> bool:
        return self._wait_for_acknowledge

    @wait_for_acknowledge.setter
    def wait_for_acknowledge(self, value: bool) -> None:
        self._wait_for_acknowledge = bool(value)
        self._call(True, "set_wait_for_acknowledge", bool(value))

    @property
    def robot_state(self) -> dict[str, str | None]:
        return dict(self._call(True, "robot_state"))

    @property
    def awaiting_experimenter(self) -> str | None:
        if self._dead is not None:
            return None if self._dead_acknowledged else self._dead
        return self._call(True, "awaiting_experimenter")  # type: ignore[no-any-return]

    def acknowledge(self) -> None:
        if self._dead is not None:
            self._dead_acknowledged = True  # seen; still nothing can move (reset says so)
            return
        self._call(True, "acknowledge")

    def stop(self) -> None:
        if self._dead is None:
            try:
                self._call(True, "stop")
            except WorldError:
                pass  # died meanwhile: nothing commands the arm

    def operator_mark(self, outcome: str) -> None:
        self._call(True, "operator_mark", outcome)

    # ------------------------------------------------------------ the World interface
    def now(self) -> float:
        return time.monotonic()  # the child's clock: CLOCK_MONOTONIC is the machine's

    def _with_task(self, sig: Signals) -> Signals:
        return dataclasses.replace(sig, task=self.task_source.status())

    def preflight(self) -> None:
        """RosWorld.preflight in the robot process: the lock, the types, rosbridge's refusals."""
        self._call(False, "preflight")

    def reset(self) -> Signals:
        if self._dead is not None:
            self._dead_acknowledged = False  # the stop stands: said again, waited on again
        sig = self._call(False, "reset")
        # the secondary task's button stage begins once the robot is home with the object
        reset_task = getattr(self.task_source, "reset", None)
        if callable(reset_task):
            reset_task()
        return self._with_task(sig)

    def start(self, action: str) -> None:
        self._call(False, "start", action)

    def advance(self, until: Until, timeout: float) -> Signals:
        deadline = time.monotonic() + max(0.0, timeout)
        check_task = getattr(self.task_source, "check", None)  # raises if the game went away
        while True:
            sig = self._call(False, "look")  # raises the watchdog's cause after a stop
            if callable(check_task):
                check_task()
            sig = self._with_task(sig)
            if until(sig) or time.monotonic() >= deadline:
                return sig
            time.sleep(min(self.sensor_period, max(0.0, deadline - time.monotonic())))

    def signals(self) -> Signals:
        return self._with_task(self._call(False, "signals"))

    def use_protocol(self, protocol: Any) -> None:
        self.protocol = protocol
        self._call(False, "use_protocol", protocol)

    def end_episode(self, score: float) -> None:
        return None

    def close(self) -> None:
        if self._closing:
            return
        self._closing = True
        if self._dead is None and self._alive():
            try:
                with self._side_lock:
                    self._side.send(("close", ()))
                    if self._side.poll(SIDE_TIMEOUT_S):
                        self._side.recv()
            except (EOFError, OSError):
                pass
        self._shut()

    def _shut(self) -> None:
        self._closing = True
        self._join(3.0)  # after "close" (or a failed start) the child ends by itself
        for conn in (self._main, self._side):
            conn.close()
        if self._alive():
            self._proc.terminate()  # SIGTERM: the child closes its world (holds) and exits
            self._join(2.0)
        if self._alive():
            self._proc.kill()
            self._join(1.0)


def make_ros_world(
    protocol: Any,
    hardware: str | HardwareProfile,
    task_source: TaskSource | None = None,
    *,
    in_process: bool = False,
    **kw: Any,
) -> World:
    """The factory the wiring calls for `--world ros --hardware NAME_OR_PATH`: the robot's loop
    in a process of its own (client.py), unless `in_process` or a test's own bridge, clock or
    NatNet receiver (which cannot cross a process) asks for this process."""
    profile = hardware if isinstance(hardware, HardwareProfile) else load_hardware(hardware)
    if in_process or set(kw) - {"wait_first_s"}:
        return RosWorld(protocol, profile, task_source=task_source, **kw)
    return RosWorldClient(protocol, profile, task_source=task_source, **kw)
