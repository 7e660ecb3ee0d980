"""OptiTrack NatNet: parse rigid bodies out of frame-of-data packets, and receive them over UDP.

Pure struct-based parsing of the NatNet wire format (message NAT_FRAMEOFDATA = 7): the frame
number, the marker sets and unlabeled markers (skipped), then the rigid bodies with their
position, orientation (x, y, z, w), mean marker error and the tracking-valid flag (params bit
0x01, NatNet >= 2.6). NatNet 4.1 puts a byte count after each section's count; it is used to
skip what colearn does not read. Only the prefix up to the rigid bodies is parsed: nothing
after it is needed for the glove. A frame whose rigid body is not tracked is kept with
`valid = False` so that the world can tell "occluded" from "silent".
"""

from __future__ import annotations

import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_FRAMEOFDATA = 7
NAT_KEEPALIVE = 10

_HEADER = struct.Struct("<HH")
_INT = struct.Struct("<i")
_VEC3 = struct.Struct("<fff")
_QUAT = struct.Struct("<ffff")
_FLOAT = struct.Struct("<f")
_SHORT = struct.Struct("<h")


class NatNetError(ValueError):
    """A packet that does not parse as the configured NatNet version."""


@dataclass(frozen=True, slots=True)
class RigidBody:
    """One rigid body of one frame, in the tracker's frame (metres, quaternion x, y, z, w)."""

    id: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    valid: bool
    error: float = 0.0


@dataclass(frozen=True, slots=True)
class Frame:
    """The parsed prefix of one NAT_FRAMEOFDATA packet."""

    number: int
    rigid_bodies: tuple[RigidBody, ...]

    def body(self, rigid_body_id: int) -> RigidBody | None:
        for rb in self.rigid_bodies:
            if rb.id == rigid_body_id:
                return rb
        return None


def parse_version(text: str) -> tuple[int, int]:
    """`"3.1"` -> (3, 1)."""
    try:
        major, minor = (int(x) for x in text.split(".")[:2])
    except ValueError:
        raise NatNetError(f"NatNet version {text!r} is not MAJOR.MINOR") from None
    return major, minor


class _Reader:
    def __init__(self, data: bytes | memoryview) -> None:
        self.data = memoryview(data)
        self.pos = 0

    def take(self, st: struct.Struct) -> tuple:
        end = self.pos + st.size
        if end > len(self.data):
            raise NatNetError(f"packet truncated at byte {self.pos} (needed {st.size} more)")
        out = st.unpack_from(self.data, self.pos)
        self.pos = end
        return out

    def int32(self) -> int:
        return self.take(_INT)[0]

    def count(self, what: str, limit: int = 100_000) -> int:
        n = self.int32()
        if n < 0 or n > limit:
            raise NatNetError(f"implausible {what} count {n} at byte {self.pos - 4}")
        return n

    def skip(self, n: int) -> None:
        if n < 0 or self.pos + n > len(self.data):
            raise NatNetError(f"packet truncated at byte {self.pos} (skipping {n})")
        self.pos += n

    def cstring(self) -> bytes:
        raw = bytes(self.data[self.pos :])
        end = raw.find(b"\0")
        if end < 0:
            raise NatNetError(f"unterminated name at byte {self.pos}")
        self.pos += end + 1
        return raw[:end]


def parse_frame(payload: bytes | memoryview, version: tuple[int, int]) -> Frame:
    """Parse the body of a NAT_FRAMEOFDATA message (after the 4-byte header) up to its rigid bodies."""
    major, minor = version
    sized = (major, minor) >= (
        4,
        1,
    )  # NatNet 4.1: every section's count is followed by its byte size
    r = _Reader(payload)
    number = r.int32()
    # marker sets: name, n markers x 3 floats
    n_sets = r.count("marker set")
    if sized:
        size = r.int32()
        r.skip(size)
    else:
        for _ in range(n_sets):
            r.cstring()
            r.skip(12 * r.count("marker"))
    # unlabeled ("other") markers
    n_other = r.count("unlabeled marker")
    if sized:
        r.skip(r.int32())
    else:
        r.skip(12 * n_other)
    # rigid bodies
    n_bodies = r.count("rigid body", 10_000)
    if sized:
        r.int32()  # byte size; the bodies are parsed, not skipped
    bodies = []
    for _ in range(n_bodies):
        rb_id = r.int32()
        pos = r.take(_VEC3)
        rot = r.take(_QUAT)
        if major < 3:
            n_markers = r.count("rigid body marker")
            r.skip(12 * n_markers)  # positions
            if major >= 2:
                r.skip(4 * n_markers)  # ids
                r.skip(4 * n_markers)  # sizes
        error = r.take(_FLOAT)[0] if major >= 2 else 0.0
        valid = True
        if (major, minor) >= (2, 6):
            valid = bool(r.take(_SHORT)[0] & 0x01)
        # NaN is passed on as it came: the watchdog must see it (it stops at once), not take it
        # for an occlusion
        bodies.append(
            RigidBody(
                id=rb_id,
                position=(float(pos[0]), float(pos[1]), float(pos[2])),
                orientation=(float(rot[0]), float(rot[1]), float(rot[2]), float(rot[3])),
                valid=valid,
                error=float(error),
            )
        )
    return Frame(number=number, rigid_bodies=tuple(bodies))


def parse_packet(packet: bytes, version: tuple[int, int]) -> Frame | None:
    """A whole UDP datagram: the frame if it is NAT_FRAMEOFDATA, None for other messages."""
    if len(packet) < _HEADER.size:
        raise NatNetError(f"packet of {len(packet)} bytes is shorter than the NatNet header")
    message_id, size = _HEADER.unpack_from(packet, 0)
    if message_id != NAT_FRAMEOFDATA:
        return None
    body = memoryview(packet)[_HEADER.size :]
    if size > len(body):
        raise NatNetError(f"header says {size} bytes, datagram has {len(body)}")
    return parse_frame(body[:size], version)


def connect_packet() -> bytes:
    """NAT_CONNECT (unicast clients ask Motive to stream to them)."""
    return _HEADER.pack(NAT_CONNECT, 0)


def keepalive_packet() -> bytes:
    return _HEADER.pack(NAT_KEEPALIVE, 0)


@dataclass(frozen=True, slots=True)
class Sample:
    """One received rigid-body pose with its arrival time (monotonic)."""

    received: float
    frame: int
    body: RigidBody | None  # None: the frame did not contain the glove's rigid body


class NatNetReceiver:
    """Receives NatNet frames on UDP (multicast group or unicast) in a thread.

    `on_sample(sample)` is called for every frame (also frames without the rigid body, so the
    watchdog sees a live but blind tracker as what it is). Unicast: a NAT_CONNECT goes to the
    server's command port, then a keep-alive every second, from the data socket so that Motive
    answers to it.
    """

    def __init__(
        self,
        rigid_body_id: int,
        version: tuple[int, int],
        on_sample: Callable[[Sample], None],
        *,
        local: str = "0.0.0.0",
        data_port: int = 1511,
        multicast: str = "",
        server: str = "127.0.0.1",
        command_port: int = 1510,
    ) -> None:
        self.rigid_body_id = rigid_body_id
        self.version = version
        self.on_sample = on_sample
        self.errors = 0
        self.last_error = ""
        self._server = (server, command_port)
        self._multicast = multicast
        self._stop = threading.Event()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if multicast:
            # on Linux a socket bound to a unicast address receives no multicast: bind to any,
            # and name the interface (`local`) in the membership instead
            sock.bind(("", data_port))
            mreq = socket.inet_aton(multicast) + socket.inet_aton(local)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        else:
            sock.bind((local, data_port))
        sock.settimeout(0.05)
        self.sock = sock
        self.address = sock.getsockname()
        self._thread = threading.Thread(target=self._run, name="natnet-receiver", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        last_keepalive = 0.0
        while not self._stop.is_set():
            if not self._multicast and time.monotonic() - last_keepalive > 1.0:
                try:
                    self.sock.sendto(
                        connect_packet() if last_keepalive == 0.0 else keepalive_packet(),
                        self._server,
                    )
                except OSError:
                    pass
                last_keepalive = time.monotonic()
            try:
                packet, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            received = time.monotonic()
            try:
                frame = parse_packet(packet, self.version)
            except NatNetError as exc:
                self.errors += 1
                self.last_error = str(exc)
                continue
            if frame is not None:
                self.on_sample(Sample(received, frame.number, frame.body(self.rigid_body_id)))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.sock.close()
