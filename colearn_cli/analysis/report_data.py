"""One participant's data as the report's figures and summary read it, from the study file.

`load_participant` gathers the episodes (with the experimenter's liability overrides), the per-set
measures of core.metrics, the questionnaire scores, the interview notes and the coverage of the
state space (which states of each phase the robot saw, how often each variable was observed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from colearn_cli.analysis.export import layout_shape, protocol_of
from colearn_cli.core import metrics
from colearn_cli.core.metrics import Measures
from colearn_cli.core.spaces import VARIABLES
from colearn_cli.errors import UsageError
from colearn_cli.store import Store
from colearn_cli.store import questionnaire as qs

SHARED_GOAL = "perception_of_shared_goal"


@dataclass
class ParticipantData:
    """Everything the figures and the summary show for one participant."""

    pid: str
    kind: str
    human: str | None
    protocol: str
    sets: tuple[int, ...]  # 1..sets of the protocol
    set_seconds: float
    episodes: list[dict[str, Any]]  # with liability_override
    measures: dict[int, Measures]  # set -> measures
    perception: dict[int, dict[str, float]]  # set -> subscale key -> score, and 'overall'
    states_seen: dict[str, tuple[int, int]] = field(default_factory=dict)  # phase -> (visited, all)
    variables_seen: dict[str, float] = field(default_factory=dict)  # variable -> share of episodes
    #: variable -> episodes (not aborted) in which it was observed true; and those episodes
    variables_count: dict[str, int] = field(default_factory=dict)
    counted: int = 0  # episodes the coverage is over: every one not aborted
    aborted: int = 0  # episodes left out of the coverage and the shares
    interviewed: tuple[str, ...] = ()  # questions with notes

    @property
    def title(self) -> str:
        who = f"simulated {self.human}" if self.kind == "simulated" and self.human else self.kind
        return f"{self.pid} ({who})"


def load_participant(store: Store, pid: str) -> ParticipantData:
    row = store.participant(pid)
    if row is None:
        raise UsageError(f"--participant {pid}: no such participant in {store.where}")
    protocol = protocol_of(store, pid)
    n_sets = int(protocol.get("sets") or max((s["set_index"] for s in store.sets(pid)), default=0))
    episodes = store.episodes_with_overrides(pid)
    per_set = {m.set_index: m for m in metrics.per_set(episodes) if m.set_index is not None}
    perception = {s: scores for (_, s), scores in qs.questionnaire_scores(store, pid).items()}

    shape = layout_shape(row["layout"])
    visited: dict[str, set[str]] = {}
    seen: dict[str, set[int]] = {v: set() for v in VARIABLES}
    for phase, state, episode, *bits in store.conn.execute(
        f"SELECT phase, state, episode, {', '.join(VARIABLES)} FROM steps WHERE participant_id = ?",
        (pid,),
    ):
        visited.setdefault(phase, set()).add(state)
        for variable, bit in zip(VARIABLES, bits):
            if bit:
                seen[variable].add(episode)
    n_episodes = sum(1 for e in episodes if e["outcome"] != "aborted")
    # an aborted episode's steps are left out here as its episode is below the line: a share
    # over the episodes not aborted (the steps of an aborted one made palm_up 108 %)
    aborted = {e["episode"] for e in episodes if e["outcome"] == "aborted"}
    for v in VARIABLES:
        seen[v] -= aborted
    return ParticipantData(
        pid=pid,
        kind=row["kind"],
        human=row["human"],
        protocol=row["protocol_name"],
        sets=tuple(range(1, n_sets + 1)),
        set_seconds=float(protocol.get("set_seconds") or 0.0),
        episodes=episodes,
        measures=per_set,
        perception=perception,
        states_seen={
            p: (len(visited.get(p, set()) & set(shape.states[p])), len(shape.states[p]))
            for p in shape.phases
        },
        variables_seen={v: (len(seen[v]) / n_episodes if n_episodes else 0.0) for v in VARIABLES},
        variables_count={v: len(seen[v]) for v in VARIABLES},
        counted=n_episodes,
        aborted=len(aborted),
        interviewed=tuple(
            q for q, note in qs.interview_notes(store, pid).items() if note.text or note.followup
        ),
    )
