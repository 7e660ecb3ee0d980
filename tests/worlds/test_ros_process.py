"""Finding 4 of issue 16: the robot's receive path out of the study process's reach.

With the console running, colearn's receipts of glove and arm messages had gaps of 96-213 ms and
its own watchdog tripped on streams that were never quiet: the receive thread, the watchdog and
the set-point streamer shared one GIL with the console. `colearn run --world ros` now runs them
in a robot process (worlds/ros/process.py) and the study process is its client (client.py).

The load here is a thread in the test's process that holds the GIL in long C calls (one
`sum(range(N))` holds it for a quarter of a second or more), as a console at its worst does. The lab
(rosbridge, driver, tracker) runs in a process of its own, as in the field.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time

import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.ros import RosWorld, make_ros_world
from colearn_cli.worlds.ros.client import PROCESS, RosWorldClient
from colearn_cli.worlds.watchdog import HAND, ROBOT, TRACKING
from tests.worlds.lab_process import LabProcess

HOG_N = 10_000_000  # one sum(range(HOG_N)) holds the GIL 0.25-0.4 s (more on a busy machine)


class Hog:
    """A thread of this process that holds the GIL, call after call, while the block lasts."""

    def __enter__(self) -> Hog:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        # the load is the GIL, not the CPU: at the lowest priority (Linux gives each thread its
        # own nice value) the hog still holds this process's GIL for a quarter of a second per
        # call, but on a 2-core machine it no longer takes a core from the robot and lab
        # processes (at load 4 the robot process saw a 120 ms gap from the scheduler alone)
        with contextlib.suppress(OSError, AttributeError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
        while not self._stop.is_set():
            sum(range(HOG_N))

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


@pytest.fixture(scope="module")
def lab():
    lab = LabProcess()
    yield lab
    lab.close()


@pytest.fixture
def protocol():
    return load_protocol("thesis")


STREAMS = (TRACKING, ROBOT, HAND)


def worst_gap(receipts: list[tuple[str, float]], since: float, until: float) -> float:
    """The longest time without a receipt on any stream between `since` and `until` (a
    stream that brought nothing has gone the whole time without)."""
    worst = 0.0
    for stream in STREAMS:
        ts = [since] + [t for s, t in receipts if s == stream and since <= t <= until] + [until]
        worst = max([worst] + [b - a for a, b in zip(ts, ts[1:])])
    return worst


def hogged_receipts(world, receipts) -> float:
    world.reset()
    world.start("go_to_human")
    since = time.monotonic()
    with Hog():
        time.sleep(1.2)
    return worst_gap(receipts(), since, time.monotonic() - 0.05)


def test_a_busy_study_process_does_not_starve_the_robot_process(lab, protocol):
    """The same load blinds a world in the study process for longer than the pause limit (so
    the load is real), while the robot process keeps receiving every stream on time, its
    watchdog quiet; a stream that does go quiet under the load still stops within the limit."""
    quiet, pause = lab.hw["watchdog.quiet_limit_s"], lab.hw["watchdog.pause_after_s"]
    inside = RosWorld(protocol, lab.hw)
    try:
        # blind for longer than the pause limit (the set-points would stop); one call of the
        # load is 0.25 s on an idle machine, so it need not reach the quiet limit here
        assert hogged_receipts(inside, lambda: list(inside.arm.feed.receipts)) > pause
    finally:
        inside.close()

    w = RosWorldClient(protocol, lab.hw)
    try:
        gap = hogged_receipts(w, w.receipts)
        assert gap < pause, f"a receipt gap of {gap * 1000:.0f} ms in the robot process"
        assert w.stop_log == [] and w.awaiting_experimenter is None
        w.advance(lambda s: s.motion_done, 3.0)  # no watchdog cause to raise

        with Hog():
            lab.robot.glove_mode = "silent"
            with pytest.raises(WorldError) as info:
                w.advance(lambda s: False, 3.0)
        assert info.value.cause.startswith("watchdog: tracking: quiet for")
        trip = w.stop_log[-1]
        assert trip.stream == "tracking" and trip.last_fresh_at is not None
        limit = quiet + lab.hw["watchdog.stop_within_s"]
        assert trip.stop_commanded_at - trip.last_fresh_at <= limit
    finally:
        lab.robot.glove_mode = "ok"
        w.close()
    assert not w._proc.is_alive()


def test_a_dead_robot_process_is_a_watchdog_stop_that_nothing_moves_after(lab, protocol):
    w = make_ros_world(protocol, lab.hw)  # the field's factory: the robot loop in its own process
    try:
        assert isinstance(w, RosWorldClient) and w.pid != os.getpid()
        w.reset()
        w.start("go_to_human")
        os.kill(w.pid, signal.SIGKILL)
        w._join(5)
        commanded = len(lab.robot.accepted)
        with pytest.raises(WorldError) as info:
            w.advance(lambda s: False, 2.0)
        cause = info.value.cause
        assert cause.startswith("watchdog: the robot process") and "SIGKILL" in cause
        assert "\n" not in cause and "last set-point" in cause
        assert w.awaiting_experimenter == cause.removeprefix("watchdog: ")
        assert w.stop_log[-1].stream == PROCESS
        w.stop()  # the console's stop: nothing to command through, and no error
        w.acknowledge()
        assert w.awaiting_experimenter is None
        with pytest.raises(WorldError, match="robot process"):
            w.reset()  # acknowledged or not, nothing moves again in this run
        assert w.awaiting_experimenter is not None
        time.sleep(0.2)
        assert len(lab.robot.accepted) == commanded
    finally:
        w.close()


STUDY = """
import os, pickle, signal, sys, time
from colearn_cli.core.protocol import load_protocol
from colearn_cli.worlds.ros.client import RosWorldClient

if __name__ == "__main__":
    hw = pickle.loads(bytes.fromhex(sys.stdin.readline().strip()))
    # a slow motion (a fifth of the speed): still under way when the study process dies
    w = RosWorldClient(load_protocol("thesis").with_overrides({"motion_speed": 0.2}), hw)
    w.reset()
    print(w.pid, flush=True)
    w.start("go_to_human")
    time.sleep(0.1)
    os.kill(os.getpid(), signal.SIGKILL)  # the study process dies mid-motion
"""


def test_when_the_study_process_dies_the_robot_process_holds_and_ends(lab, tmp_path):
    """A study process killed mid-motion (no close): the robot process sees its pipes end,
    closes its world and exits; nothing moves on."""
    import pickle
    import subprocess
    import sys

    script = tmp_path / "study.py"
    script.write_text(STUDY)
    study = subprocess.Popen(
        [sys.executable, str(script)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert study.stdin is not None and study.stdout is not None
    study.stdin.write(pickle.dumps(lab.hw).hex() + "\n")
    study.stdin.flush()
    robot_pid = int(study.stdout.readline())
    assert study.wait(30) == -signal.SIGKILL
    deadline = time.monotonic() + 5
    while _alive(robot_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(robot_pid), "the robot process outlived its study process by 5 s"
    topic = lab.hw["arm.command_topic"]
    time.sleep(0.3)  # the bridge reads what was written before the close a moment later
    sent = [m for _, m in lab.server.messages(topic)]
    assert sent  # it was moving
    time.sleep(0.3)
    # nothing after the robot process ended: the driver keeps the last set-point it received
    assert [m for _, m in lab.server.messages(topic)] == sent


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_the_robot_process_death_is_told_the_same_by_every_thread(lab, protocol, monkeypatch):
    """The exit status is read once from the forkserver's socket; threads that read it at once
    (the watch thread's join, the close's, a caller's) left one with EOF, and the record said
    "exit code 255" for a SIGKILL (seen in CI). The read is slowed here so that the threads
    would meet in it."""
    from multiprocessing import forkserver

    read = forkserver.read_signed

    def slow_read(fd):  # noqa: ANN001, ANN202
        time.sleep(0.05)
        return read(fd)

    monkeypatch.setattr(forkserver, "read_signed", slow_read)
    w = make_ros_world(protocol, lab.hw)
    try:
        told: list[str] = []

        def waits_for_the_end() -> None:
            w._join(5)
            told.append(w._how())

        threads = [threading.Thread(target=waits_for_the_end) for _ in range(8)]
        for t in threads:
            t.start()  # all of them waiting when the child dies, as the watch thread is
        time.sleep(0.2)
        os.kill(w.pid, signal.SIGKILL)
        for t in threads:
            t.join(5)
        assert told == ["killed by SIGKILL"] * 8
        assert "killed by SIGKILL" in w._died()
    finally:
        w.close()


def test_the_hold_close_commands_is_written_before_the_robot_process_ends(lab, protocol):
    """close() in the middle of a motion holds the arm at its last set-point and the hand where
    it is; the robot process ends right after. roslibpy only queues a write for its reactor
    thread, and the process used to end before the reactor wrote the holds and the websocket's
    close: the bridge never got them. The hand's hold, written after the arm's, marks them: no
    other hand command goes out during go_to_human."""
    w = RosWorldClient(protocol.with_overrides({"motion_speed": 0.2}), lab.hw)
    hand = lab.hw["hand.command_topic"]
    try:
        w.reset()
        w.start("go_to_human")
        w.advance(lambda s: False, 0.2)
        before = len(lab.server.messages(hand))
    finally:
        w.close()
    assert not w._proc.is_alive()
    deadline = time.monotonic() + 2.0  # what was written is read by the bridge soon after
    while len(lab.server.messages(hand)) == before and time.monotonic() < deadline:
        time.sleep(0.02)
    held = lab.server.messages(hand)[before:]
    assert len(held) == 1, "the holds close() commanded never reached the bridge"
    (_, msg), closure = held[0], lab.robot.closure
    assert msg["points"][-1]["positions"] == pytest.approx([closure], abs=0.02)
