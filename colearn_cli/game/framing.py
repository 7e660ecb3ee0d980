"""The link's line framing, as a server on a hostile network frames it (even on loopback).

`LineFramer` cuts a byte stream into lines of at most `MAX_LINE` bytes without ever holding
more than that: a line that grows past the limit is reported once as `too_long` and skipped
up to its newline, so the tail of an over-long line arriving in a later TCP segment is never
taken for a message of its own (resynchronisation only at a newline). `RateLimit` is a token
bucket: lines over the rate are discarded unparsed (and counted by the caller).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

from colearn_cli.game.protocol import MAX_LINE, Violation

#: lines a second a connection may send, and the burst it may send at once; a game sends a
#: few events a second (button, tracking), a flood is discarded beyond this
LINE_RATE: Final = 200.0
LINE_BURST: Final = 400.0
#: bytes read from the socket at a time
CHUNK: Final = 16 * 1024


@dataclass
class LineFramer:
    """Bytes in, complete lines (with their newline) or `too_long` Violations out."""

    limit: int = MAX_LINE
    _buf: bytearray = field(default_factory=bytearray)
    _skipping: bool = False  # inside an over-long line: drop everything up to its newline

    def feed(self, data: bytes) -> list[bytes | Violation]:
        out: list[bytes | Violation] = []
        start = 0
        while True:
            nl = data.find(b"\n", start)
            if nl < 0:
                break
            piece = data[start : nl + 1]
            start = nl + 1
            if self._skipping:
                self._skipping = False
                continue
            if len(self._buf) + len(piece) > self.limit + 1:
                self._buf.clear()
                out.append(_too_long(self.limit))
                continue
            self._buf += piece
            out.append(bytes(self._buf))
            self._buf.clear()
        rest = data[start:]
        if self._skipping:
            return out
        if len(self._buf) + len(rest) > self.limit:
            self._buf.clear()
            self._skipping = True
            out.append(_too_long(self.limit))
        else:
            self._buf += rest
        return out

    @property
    def pending(self) -> int:
        """Bytes held for a line not yet complete (never more than the limit)."""
        return len(self._buf)

    def tail(self) -> bytes:
        """What is left at the end of the stream (a line with no newline), then nothing."""
        rest, skipped = bytes(self._buf), self._skipping
        self._buf.clear()
        self._skipping = False
        return b"" if skipped else rest


def _too_long(limit: int) -> Violation:
    return Violation("too_long", f"a line over {limit} bytes; skipped up to its newline", raw="")


@dataclass
class RateLimit:
    """A token bucket of `rate` lines a second and `burst` at once, on the caller's clock."""

    rate: float = LINE_RATE
    burst: float = LINE_BURST
    _tokens: float | None = None
    _at: float = 0.0

    def allow(self, now: float) -> bool:
        if self._tokens is None:
            self._tokens, self._at = self.burst, now
        self._tokens = min(self.burst, self._tokens + max(0.0, now - self._at) * self.rate)
        self._at = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False
