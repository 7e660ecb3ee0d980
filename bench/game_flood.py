"""A flood on the game link (issue 13, finding 5): memory and stored rows before and after.

A game connects to a GameLink on loopback, an episode begins, and the game sends N junk
lines (valid JSON of an unknown type, as fast as the socket takes them), then a 70 KB line
with no newline whose tail, in the next segment, is a valid message. The link's events are
stored as the runner stores them after an episode (store_new_game_events) into a fresh
SQLite file. Printed: the process's resident memory, the events the link holds and the rows
and size of the file before and after, with the bounds the link holds (events.SAMPLE,
events.MAX_PENDING_EVENTS, framing.LINE_RATE, protocol.MAX_LINE). Before issue 13 the same
200,000 lines took a runner from 119 to 212 MB and stored 200,096 rows (37 MB).

Usage: python bench/game_flood.py [--lines 200000]
"""

from __future__ import annotations

import argparse
import asyncio
import tempfile
import time
from pathlib import Path

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.game.attach import store_new_game_events
from colearn_cli.game.events import HISTORY, MAX_PENDING_EVENTS, SAMPLE
from colearn_cli.game.framing import LINE_BURST, LINE_RATE
from colearn_cli.game.link import GameLink
from colearn_cli.game.protocol import MAX_LINE, make
from colearn_cli.store import Store

PID = "P-FLOD"


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def rows(db: Path) -> int:
    with Store(db) as store:
        return int(store.conn.execute("SELECT COUNT(*) FROM game_events").fetchone()[0])


async def flood(port: int, lines: int) -> None:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    writer.write(make("hello", role="game", mode="play").encode())
    await reader.readline()  # the runner's hello
    await reader.readline()  # the episode's start
    junk = b'{"v":1,"type":"junk","t_mono":1,"t_wall":1}\n'
    for _ in range(lines // 1000):
        writer.write(junk * 1000)
        await writer.drain()
    writer.write(b"x" * (70 * 1024))
    await writer.drain()
    await asyncio.sleep(0.05)
    writer.write(make("button_held", episode=1).encode())  # the over-long line's tail
    await writer.drain()
    await asyncio.sleep(0.5)
    writer.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=200_000)
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="colearn-flood-"))
    db = folder / "flood.db"
    with Store(db) as store:
        store.add_participant(PID, protocol_name="thesis", protocol_values={}, layout="phase27")
    link = GameLink(TaskSettings(), port=0, participant=PID)
    port = link.start_in_thread()
    link.begin_episode(1, seed=1)
    mem0, held0, rows0, size0 = rss_mb(), link.log.held, rows(db), db.stat().st_size
    t0 = time.perf_counter()
    asyncio.run(flood(port, args.lines))
    deadline = time.monotonic() + 30
    while link.connected and time.monotonic() < deadline:
        time.sleep(0.05)
    seconds = time.perf_counter() - t0
    link.end_episode(1, "aborted", 0.0)
    held1, mem1 = link.log.held, rss_mb()
    with Store(db) as store:
        store_new_game_events(store, link, PID)
    rows1, size1 = rows(db), db.stat().st_size
    link.close()
    accepted = [e for e in link.events if e["type"] == "button_held"]
    print(f"flood: {args.lines} junk lines + a 70 KB line in {seconds:.1f} s")
    print(f"memory (RSS):       {mem0:7.1f} MB -> {mem1:7.1f} MB  ({mem1 - mem0:+.1f} MB)")
    print(f"link events held:   {held0:7d}    -> {held1:7d}")
    print(f"game_events rows:   {rows0:7d}    -> {rows1:7d}")
    print(f"database file:      {size0 / 1024:7.0f} KB -> {size1 / 1024:7.0f} KB")
    print(f"tail of the 70 KB line taken as a message: {'yes' if accepted else 'no'}")
    print(
        f"bounds: {SAMPLE} refused lines logged in full per episode (the rest counted in one"
        f" row), {MAX_PENDING_EVENTS} undrained and {HISTORY} drained events held, lines of"
        f" at most {MAX_LINE} bytes, {LINE_RATE:g} lines/s (burst {LINE_BURST:g})"
    )


if __name__ == "__main__":
    main()
