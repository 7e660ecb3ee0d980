"""A pseudo-terminal for a real `colearn game` process: its size, its input, its output drained."""

from __future__ import annotations

import fcntl
import os
import pty
import signal
import struct
import sys
import termios
import threading
import time
from pathlib import Path

import pytest

COLS, ROWS = 80, 24


class Terminal:
    """The game's terminal: a pty of COLS x ROWS whose output is drained in a thread."""

    def __init__(self, argv: list[str]) -> None:
        pid, fd = pty.fork()
        if pid == 0:  # the child: become the game
            os.environ["TERM"] = "xterm-256color"
            os.environ.pop("TEXTUAL", None)
            try:
                os.execv(argv[0], argv)
            finally:
                os._exit(127)
        self.pid, self.fd = pid, fd
        fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLS, 0, 0))
        self.output = bytearray()
        self._closing = threading.Lock()
        self._closed = False
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self) -> None:
        while True:
            try:
                chunk = os.read(self.fd, 65536)
            except OSError:
                return
            if not chunk:
                return
            self.output += chunk

    def write(self, data: str) -> None:
        os.write(self.fd, data.encode())

    def mouse_to(self, col: int, row: int) -> None:
        """An SGR mouse motion report with no button pressed (1-based cells)."""
        self.write(f"\x1b[<35;{col + 1};{row + 1}M")

    def close(self) -> None:
        with self._closing:
            if self._closed:
                return
            self._closed = True
            self._close()

    def _close(self) -> None:
        try:
            os.kill(self.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        for _ in range(200):
            done, _status = os.waitpid(self.pid, os.WNOHANG)
            if done:
                break
            time.sleep(0.01)
        else:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        os.close(self.fd)


def colearn_exe() -> str:
    exe = Path(sys.executable).with_name("colearn")
    if not exe.exists():
        pytest.skip("the colearn script is not installed beside this Python")
    return str(exe)
