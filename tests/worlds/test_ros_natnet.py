"""NatNet: frame-of-data packets built to the protocol, parsed, and received over loopback UDP."""

from __future__ import annotations

import math
import socket
import struct
import threading
import time

import pytest

from colearn_cli.worlds import natnet
from colearn_cli.worlds.natnet import NatNetError, NatNetReceiver, parse_packet


def _section(count: int, body: bytes, sized: bool) -> bytes:
    return struct.pack("<i", count) + (struct.pack("<i", len(body)) if sized else b"") + body


def build_frame(
    frame: int,
    bodies: list[tuple[int, tuple[float, float, float], tuple[float, float, float, float], bool]],
    version: tuple[int, int] = (3, 1),
    marker_sets: dict[str, list[tuple[float, float, float]]] | None = None,
    unlabeled: list[tuple[float, float, float]] | None = None,
) -> bytes:
    """A NAT_FRAMEOFDATA datagram as Motive sends it, up to and including the rigid bodies,
    followed by an empty skeleton section and a frame suffix (which the parser does not read)."""
    major, minor = version
    sized = version >= (4, 1)
    marker_sets = marker_sets if marker_sets is not None else {"glove": [(0.1, 0.2, 0.3)] * 3}
    unlabeled = unlabeled or []
    out = struct.pack("<i", frame)
    sets = b""
    for name, markers in marker_sets.items():
        sets += name.encode() + b"\0" + struct.pack("<i", len(markers))
        sets += b"".join(struct.pack("<fff", *m) for m in markers)
    out += _section(len(marker_sets), sets, sized)
    out += _section(len(unlabeled), b"".join(struct.pack("<fff", *m) for m in unlabeled), sized)
    rbs = b""
    for rb_id, pos, rot, valid in bodies:
        rbs += struct.pack("<i", rb_id) + struct.pack("<fff", *pos) + struct.pack("<ffff", *rot)
        if major < 3:
            markers = [(0.0, 0.0, 0.0)] * 3
            rbs += struct.pack("<i", len(markers)) + b"".join(
                struct.pack("<fff", *m) for m in markers
            )
            rbs += struct.pack("<3i", 1, 2, 3) + struct.pack("<3f", 0.01, 0.01, 0.01)
        rbs += struct.pack("<f", 0.0004)
        if (major, minor) >= (2, 6):
            rbs += struct.pack("<h", 0x01 if valid else 0x00)
    out += _section(len(bodies), rbs, sized)
    out += _section(0, b"", sized)  # skeletons
    out += (
        struct.pack("<ii", 0, 0) + struct.pack("<d", frame / 120.0) + struct.pack("<h", 0)
    )  # suffix (short form)
    return struct.pack("<HH", natnet.NAT_FRAMEOFDATA, len(out)) + out


GLOVE = (7, (0.5, 1.1, 0.2), (0.0, 0.0, 0.0, 1.0), True)
OTHER = (3, (1.0, 1.0, 1.0), (0.0, 0.7071068, 0.0, 0.7071068), True)


@pytest.mark.parametrize("version", [(2, 9), (3, 0), (3, 1), (4, 0), (4, 1)])
def test_the_glove_rigid_body_is_read_from_every_supported_version(version):
    frame = parse_packet(build_frame(42, [OTHER, GLOVE], version), version)
    assert frame.number == 42
    glove = frame.body(7)
    assert glove is not None and glove.valid
    assert glove.position == pytest.approx((0.5, 1.1, 0.2), abs=1e-6)
    assert glove.orientation == pytest.approx((0.0, 0.0, 0.0, 1.0))
    assert frame.body(3).orientation == pytest.approx(OTHER[2], abs=1e-6)


def test_an_untracked_rigid_body_is_kept_as_invalid():
    frame = parse_packet(
        build_frame(1, [(7, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), False)]), (3, 1)
    )
    assert frame.body(7).valid is False


def test_nan_coordinates_are_passed_on_for_the_watchdog_to_see():
    frame = parse_packet(
        build_frame(1, [(7, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), True)]), (3, 1)
    )
    assert math.isnan(frame.body(7).position[0])  # not mistaken for an occlusion


def test_marker_sets_and_unlabeled_markers_are_skipped():
    pkt = build_frame(
        5, [GLOVE], (3, 1), marker_sets={"a": [(1, 2, 3)] * 5, "bb": []}, unlabeled=[(0, 0, 0)] * 4
    )
    assert parse_packet(pkt, (3, 1)).body(7).position == pytest.approx(GLOVE[1], abs=1e-6)


def test_a_truncated_packet_is_an_error_not_a_pose():
    pkt = build_frame(5, [GLOVE], (3, 1))
    short = pkt[:30]
    short = struct.pack("<HH", natnet.NAT_FRAMEOFDATA, len(short) - 4) + short[4:]
    with pytest.raises(NatNetError, match="truncated"):
        parse_packet(short, (3, 1))


def test_other_messages_are_not_frames():
    assert parse_packet(struct.pack("<HH", natnet.NAT_SERVERINFO, 0), (3, 1)) is None


def test_the_wrong_version_is_noticed():
    pkt = build_frame(5, [GLOVE], (4, 1))
    with pytest.raises(NatNetError):
        parse_packet(pkt, (3, 1))


def test_frames_arrive_over_loopback_udp_and_unicast_asks_to_connect():
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    server.settimeout(5)
    samples: list[natnet.Sample] = []
    got = threading.Event()

    def on_sample(s: natnet.Sample) -> None:
        samples.append(s)
        if len(samples) >= 3:
            got.set()

    rx = NatNetReceiver(
        7,
        (3, 1),
        on_sample,
        local="127.0.0.1",
        data_port=0,
        multicast="",
        server="127.0.0.1",
        command_port=server.getsockname()[1],
    )
    try:
        hello, client = server.recvfrom(64)
        assert struct.unpack("<HH", hello[:4])[0] == natnet.NAT_CONNECT
        assert client == rx.address
        for i in range(3):
            server.sendto(build_frame(100 + i, [GLOVE]), rx.address)
        server.sendto(b"\x07\x00\xff\xff", rx.address)  # garbage: counted, not delivered
        assert got.wait(5)
        deadline = time.monotonic() + 5
        while rx.errors == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert [s.frame for s in samples[:3]] == [100, 101, 102]
        assert samples[0].body is not None and samples[0].body.valid
        assert rx.errors == 1
    finally:
        rx.close()
        server.close()


def test_the_ros_world_reads_the_glove_from_natnet():
    """The whole path: NatNet over loopback -> calibration transform -> Signals, and the
    watchdog trips when Motive keeps streaming frames without the glove."""
    from colearn_cli.core.signals import detect
    from colearn_cli.worlds.base import WorldError
    from colearn_cli.worlds.ros import RosWorld
    from tests.worlds.rosbridge_server import Lab

    lab = Lab(world=False)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stop = threading.Event()
    state = {"valid": True, "frame": 0, "rot": (0.0, 0.0, 0.0, 1.0)}
    try:
        hw = lab.hw.with_values(
            {
                "glove.source": "natnet",
                "glove.natnet_multicast": "",
                "glove.natnet_local": "127.0.0.1",
                "glove.natnet_data_port": 0,
                "glove.natnet_server": "127.0.0.1",
                "glove.natnet_command_port": 9,
                "glove.rigid_body_id": 7,
            }
        )
        lab.world = RosWorld(lab.protocol, hw)
        address = lab.world._natnet.address

        def stream() -> None:
            while not stop.is_set():
                state["frame"] += 1
                body = (7, (0.6, 0.0, 0.8), state["rot"], state["valid"])
                sender.sendto(build_frame(state["frame"], [body]), address)
                time.sleep(0.01)

        threading.Thread(target=stream, daemon=True).start()
        sig = lab.world.reset()
        assert sig.hand_position == pytest.approx((0.6, 0.0, 0.8), abs=1e-6)
        det = detect(sig, lab.world.rules)
        # the palm axis (0, 0, -1) in the glove's frame, unrotated: the palm faces down
        assert det.hand_in_ws and not det.palm_up
        state["rot"] = (1.0, 0.0, 0.0, 0.0)  # turned over about x: the palm faces up
        sig = lab.world.advance(
            lambda s: s.palm_normal is not None and s.palm_normal[2] > 0.9, timeout=5
        )
        assert detect(sig, lab.world.rules).palm_up
        state["valid"] = False
        with pytest.raises(WorldError, match="tracking invalid"):
            lab.world.advance(lambda s: False, timeout=5)
    finally:
        stop.set()
        lab.close()
        sender.close()
