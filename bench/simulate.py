"""Episodes per second of a simulated study through the whole path, file store vs in-memory.

The whole path: study.py loop, event-level world, a learning human, the store writing to a
SQLite file (WAL, synchronous FULL, one transaction per set). The baseline is the same run
with an in-memory store, in the same process, interleaved so machine noise hits both alike.
Targets (issue 2): >= 1,000 episodes/s for the whole path, and file/memory cost ratio <= 2.

    python bench/simulate.py [--participants 6] [--rounds 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.protocol import load_protocol
from colearn_cli.store import Store
from colearn_cli.sweeps.simulate import simulate


def run(store: Store, participants: int, seed: int) -> tuple[int, float]:
    proto = load_protocol("thesis")
    t = time.perf_counter()
    simulate(store, proto, list(PROFILES), participants=participants, seed=seed)
    dt = time.perf_counter() - t
    n = store.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    return n, dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--participants", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    file_rates, mem_rates = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            with Store(memory=True) as mem:
                n, dt = run(mem, args.participants, seed=r)
                mem_rates.append(n / dt)
            with Store(Path(tmp) / f"bench{r}.db") as f:
                n, dt = run(f, args.participants, seed=r)
                file_rates.append(n / dt)
    best_file, best_mem = max(file_rates), max(mem_rates)
    print(
        f"whole path, SQLite file : {best_file:8.0f} episodes/s  (best of {args.rounds}; target >= 1000)"
    )
    print(f"same run, in-memory     : {best_mem:8.0f} episodes/s")
    print(f"ratio memory/file       : {best_mem / best_file:8.2f}  (the store's cost; target <= 2)")


if __name__ == "__main__":
    main()
