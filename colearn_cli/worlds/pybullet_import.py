"""Import pybullet without its build banner.

pybullet's C module prints "pybullet build time: ..." (to standard error) when it is imported;
`colearn snapshot` and every PyBullet run would show it among their own lines. The banner is
written with C stdio, which Python's sys.stdout and sys.stderr never see: file descriptors 1
and 2 point at the null device during the import, and C's buffers are flushed before they are
put back (a buffered banner would otherwise still come out later).
"""

from __future__ import annotations

import ctypes
import os
import sys
from types import ModuleType


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask (not expected on Linux or macOS)
        pass


def import_pybullet() -> ModuleType:
    """The pybullet module, imported (once) with its banner sent to the null device."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no file descriptors 1 and 2 (a detached process): nothing to silence
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet

        _flush_c_stdio()
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)
    return pybullet


def pybullet_data_path() -> str:
    """The folder of pybullet_data's models (the KUKA arm, the plane)."""
    import pybullet_data

    return str(pybullet_data.getDataPath())
