"""The test laboratory (rosbridge_server.Lab without a world) in a process of its own.

In the field the driver, the tracker and rosbridge are other processes than colearn's; a lab in
the test's own process shares its GIL, so a busy test (a console, a deliberate load) held the
lab back and looked like a quiet stream. `LabProcess` runs it apart; `lab.robot` and
`lab.server` are thin proxies: reading an attribute fetches its value, setting one sets it there,
calling a method calls it there (arguments and results must pickle).
"""

from __future__ import annotations

import multiprocessing as mp
import threading
from typing import Any

from colearn_cli.worlds.ros.client import start_method


def _resolve(root: Any, path: str) -> tuple[Any, str]:
    *parts, last = path.split(".")
    obj = root
    for p in parts:
        obj = getattr(obj, p)
    return obj, last


def _serve(conn: Any, updates: dict | None, lab_kw: dict) -> None:
    from tests.worlds.rosbridge_server import Lab

    try:
        lab = Lab(world=False, updates=updates, **lab_kw)
    except Exception as exc:  # a bridge that does not answer: said at once, not after a time-out
        conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
        return
    conn.send(("ok", lab.hw))
    try:
        while True:
            try:
                op, path, args, kw = conn.recv()
            except (EOFError, OSError):
                return
            if op == "close":
                conn.send(("ok", None))
                return
            try:
                obj, name = _resolve(lab, path)
                if op == "set":
                    setattr(obj, name, args[0])
                    value = None
                elif op == "call":
                    value = getattr(obj, name)(*args, **kw)
                else:  # get: a value, or say that it is a method
                    attr = getattr(obj, name)
                    value = _METHOD if callable(attr) else attr
                conn.send(("ok", value))
            except Exception as exc:
                conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        lab.close()


_METHOD = "<method>"


class _Remote:
    def __init__(self, lab: LabProcess, prefix: str) -> None:
        object.__setattr__(self, "_lab", lab)
        object.__setattr__(self, "_prefix", prefix)

    def __getattr__(self, name: str) -> Any:
        path = f"{self._prefix}.{name}"
        value = self._lab.request("get", path)
        if value == _METHOD:
            return lambda *a, **kw: self._lab.request("call", path, a, kw)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        self._lab.request("set", f"{self._prefix}.{name}", (value,))


class LabProcess:
    """rosbridge_server.Lab(world=False, updates, **lab_kw) in its own process; `hw` points at
    its bridge. `lab_kw`: as_client, bridge (a real rosbridge's (host, port)), namespace."""

    def __init__(self, updates: dict | None = None, **lab_kw: Any) -> None:
        ctx = mp.get_context(start_method())
        self._conn, child = ctx.Pipe()
        self._lock = threading.Lock()
        self._proc = ctx.Process(target=_serve, args=(child, updates, lab_kw), daemon=True)
        self._proc.start()
        child.close()
        if not self._conn.poll(30):
            self._proc.kill()
            raise RuntimeError("the test lab process did not start")
        kind, value = self._conn.recv()
        if kind == "error":
            self._proc.join(timeout=5)
            raise value
        self.hw = value
        self.robot = _Remote(self, "robot")
        self.server = _Remote(self, "server")

    def request(self, op: str, path: str, args: tuple = (), kw: dict | None = None) -> Any:
        with self._lock:
            self._conn.send((op, path, args, kw or {}))
            kind, value = self._conn.recv()
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        try:
            self.request("close", "")
        except (EOFError, OSError):
            pass
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.kill()
        self._conn.close()
