"""One live run per participant: an exclusive lock file beside the database."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from colearn_cli.store import StoreError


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

    def held(self) -> bool:
        """Whether a process holds the lock now (a `colearn run` of this participant is alive).
        Creates nothing: no lock file means nobody holds it."""
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except FileNotFoundError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return True
        finally:
            os.close(fd)  # (closing drops a shared lock this took)
        return False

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
