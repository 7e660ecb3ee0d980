"""A study participant's blocks in a live run: at each set, the protocol of the set's block.

A participant enrolled with `participant add --study NAME` has blocks (store/assignments.py):
each runs one condition, a protocol variant, over its sets. Before each set the run takes the
block's protocol (the study loop's, the world's, the learner's rates); entering a block whose
learner starts fresh (`blocks.learner = "fresh"`) the robot starts without experience. A resume
inside a block keeps the learner the checkpoint restored; a resume at a block boundary enters
the next block as a run that never stopped would.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colearn_cli.core.agent import Hyper
from colearn_cli.core.design import FRESH
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import DetectRules
from colearn_cli.store.assignments import StoredBlock, assignment_of, blocks_of

if TYPE_CHECKING:
    from colearn_cli.live.liverun import LiveRun

#: protocol keys the run decides, not the condition (the ROS world's calibrated workspace)
RUN_KEYS = ("workspace_lo", "workspace_hi")


class BlockWalk:
    """Switches a LiveRun to the protocol of the block each set belongs to."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        self.blocks: list[StoredBlock] = blocks_of(run.store, run.pid)
        a = assignment_of(run.store, run.pid)
        self.learner = a["learner"] if a else FRESH
        self.questionnaire_after = a["questionnaire_after"] if a else "set"
        self.current: int | None = None  # the block the run is in

    def block_of(self, set_index: int) -> StoredBlock | None:
        for b in self.blocks:
            if b.block.first_set <= set_index <= b.block.last_set:
                return b
        return None

    def asks_questionnaire(self, set_index: int) -> bool:
        """Whether the questionnaire follows this set: after every set, or (a study's
        `blocks.questionnaire = true`) after a block's last set only."""
        b = self.block_of(set_index)
        if b is None or self.questionnaire_after != "block":
            return True
        return set_index == b.block.last_set

    def enter(self, set_index: int) -> StoredBlock | None:
        """Before `set_index` runs: the block's protocol (and learner)."""
        b = self.block_of(set_index)
        if b is None or b.block.index == self.current:
            return b
        run = self.run
        p = b.protocol.with_overrides(
            {k: run.protocol.values[k] for k in RUN_KEYS}, origin="the run"
        )
        p = Protocol(b.protocol.name, b.protocol.path, p.values, b.protocol.sources)
        # the learner has learned nothing in this block yet (an aborted or interrupted
        # episode learns nothing): a fresh block starts it over, also on a resume
        learned = run.store.conn.execute(
            "SELECT 1 FROM episodes WHERE participant_id = ? AND set_index BETWEEN ? AND ?"
            " AND outcome != 'aborted' LIMIT 1",
            (run.pid, b.block.first_set, b.block.last_set),
        ).fetchone()
        if not learned and b.block.index > 1 and self.learner == FRESH:
            run.agent.restart(Hyper.from_protocol(p))
        else:
            run.agent.hyper = Hyper.from_protocol(p)
        run.protocol = p
        run.study.protocol = p
        run.study.rules = DetectRules.from_protocol(p)
        run.world.use_protocol(p)
        self.current = b.block.index
        run.store.audit(
            run.pid,
            "block_entered",
            {"block": b.block.index, "condition": b.block.condition, "set": set_index},
        )
        run.forward(
            "block_start",
            {"block": b.block.index, "condition": b.block.condition, "set": set_index},
        )
        return b
