"""The robot process: the ROS world's safety-critical loop, out of the study process's reach.

The study process (its console, its game link, its database writes) is one Python interpreter
with one GIL: a busy console once held the receive thread back for 96-213 ms, long enough for
colearn's own watchdog to trip on a stream that was never quiet. Here the rosbridge connection
(roslibpy and its Twisted thread), the receipt timestamps, the watchdog and its guard, the
set-point streamer, the robot lock and every hold live in a child process of their own (a
`RosWorld`); the study process talks to it with the small protocol below (client.py).

The protocol: two duplex pipes, each strictly one request then one reply.

- request: `(name, args)` with `name` one of `CALLS`, or "close" (the world is closed, the
  reply sent, and the process ends);
- reply: `("ok", value)` or `("error", exception)` (a WorldError keeps its cause).

The *main* pipe carries the study loop's calls (reset, start, look, ...); the *side* pipe the
calls that must get through while the study loop waits in one (the console's stop, the
experimenter's acknowledgement, the robot's state for the console line, close). Each pipe is
served by its own thread here, so a reset that waits for the experimenter never blocks the
acknowledgement it waits for. On the first message the child says `("ready", pid)` or
`("error", exception)` when the world could not be built (rosbridge did not answer).

The child ignores SIGINT (Ctrl-C in the terminal reaches the whole process group: the study
process decides) and closes its world on SIGTERM or when the study process goes away (its pipe
ends): a moving arm is held at its last commanded set-point, the robot lock released.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.world import RosWorld


def _look(w: RosWorld) -> Any:
    """One look of the study loop's advance(): the watchdog's cause if it stopped, else the signals."""
    w.stops.raise_if_tripped()
    return w.signals()


def _set_wait(w: RosWorld, value: bool) -> None:
    w.wait_for_acknowledge = bool(value)


#: every request the study process may send (besides "close"), by name
CALLS: dict[str, Callable[..., Any]] = {
    "preflight": RosWorld.preflight,
    "reset": RosWorld.reset,
    "start": RosWorld.start,
    "look": _look,
    "signals": RosWorld.signals,
    "use_protocol": RosWorld.use_protocol,
    "end_episode": RosWorld.end_episode,
    "stop": RosWorld.stop,
    "acknowledge": RosWorld.acknowledge,
    "operator_mark": RosWorld.operator_mark,
    "set_wait_for_acknowledge": _set_wait,
    "awaiting_experimenter": lambda w: w.awaiting_experimenter,
    "robot_state": lambda w: w.robot_state,
    "stop_log": lambda w: list(w.stop_log),
    "paused_ticks": lambda w: w.paused_ticks,
    "commands": lambda w: list(w.commands),
    "receipts": lambda w: list(w.arm.feed.receipts),
}


def portable(exc: BaseException) -> BaseException:
    """The exception as it can cross the pipe (one that does not pickle becomes a WorldError)."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return WorldError(f"{type(exc).__name__}: {exc}")
    return exc


def serve_pipe(world: RosWorld, conn: Connection) -> None:
    """Answer one pipe's requests until "close" or until the study process is gone."""
    while True:
        try:
            name, args = conn.recv()
        except (EOFError, OSError):
            return  # the study process is gone
        if name == "close":
            world.close()
            _reply(conn, ("ok", None))
            # the other pipe's thread may sit in recv() or in a call that the close ends: the
            # process ends here, its world closed (the study process sees its pipes end)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)
        call = CALLS.get(name)
        try:
            if call is None:
                raise WorldError(f"the robot process has no call {name!r}")
            reply: tuple[str, Any] = ("ok", call(world, *args))
        except Exception as exc:
            reply = ("error", portable(exc))
        if not _reply(conn, reply):
            return


def _reply(conn: Connection, reply: tuple[str, Any]) -> bool:
    try:
        conn.send(reply)
    except (OSError, EOFError):
        return False
    return True


def _terminate(signum: int, frame: Any) -> None:
    raise SystemExit(0)


def main(
    main_conn: Connection,
    side_conn: Connection,
    protocol: Any,
    hardware: HardwareProfile,
    wait_first_s: float | None,
) -> None:
    """The child's entry point (multiprocessing target)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        world = RosWorld(protocol, hardware, wait_first_s=wait_first_s)
    except Exception as exc:
        _reply(main_conn, ("error", portable(exc)))
        return
    try:
        _reply(main_conn, ("ready", os.getpid()))
        side = threading.Thread(
            target=serve_pipe, args=(world, side_conn), name="colearn-ros-side", daemon=True
        )
        side.start()
        serve_pipe(world, main_conn)
    finally:
        world.close()  # holds a moving arm where it is commanded, releases the robot lock
