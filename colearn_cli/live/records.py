"""The records a live run keeps beside its episodes: pauses, notes, liability overrides,
questionnaires and the interview, on the console's own connection (`LiveRun.ops`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from colearn_cli.core.episode import EpisodeResult
from colearn_cli.errors import UsageError

if TYPE_CHECKING:
    from colearn_cli.live.liverun import LiveRun


class RunRecords:
    """What the experimenter and the participant add to one LiveRun's record."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        self.pause_id: int | None = None  # the open row of `pauses`, if the set is paused
        self.pause_reason: str | None = None
        #: why a PAUSING run pauses once its episode is stored (None: the operator)
        self.pending_pause: str | None = None

    # -- pauses ---------------------------------------------------------------------------
    def open_pause(self, reason: str) -> None:
        """The set clock stops and a pause row opens (once: a second call changes nothing)."""
        if self.pause_id is not None:
            return
        run = self.run
        sc = run.study.set_clock
        if sc is not None:
            sc.pause()
        self.pause_id = run.ops.begin_pause(
            run.pid, run.study.set_index, reason, run.clock.wall(), run.clock.now()
        )
        self.pause_reason = reason

    def close_pause(self) -> None:
        if self.pause_id is not None:
            run = self.run
            run.ops.end_pause(self.pause_id, run.clock.wall(), run.clock.now())
            self.pause_id = None
            self.pause_reason = None

    # -- notes and overrides ----------------------------------------------------------------
    def add_note(self, text: str, wall: float | None = None, mono: float | None = None) -> None:
        text = text.strip()
        if not text:
            raise UsageError("an empty note is not stored")
        run = self.run
        run.ops.add_note(
            run.pid,
            text,
            set_index=run.study.set_index,
            episode=run.episode,
            wall=run.clock.wall() if wall is None else wall,
            mono=run.clock.now() if mono is None else mono,
        )

    def last_failure(self) -> dict[str, Any] | None:
        rows = list(
            self.run.ops.db.query(
                "SELECT e.episode, e.liability, o.override FROM episodes e LEFT JOIN liability_overrides o"
                " ON o.participant_id = e.participant_id AND o.episode = e.episode"
                " WHERE e.participant_id = ? AND e.outcome = 'failure' ORDER BY e.episode DESC LIMIT 1",
                [self.run.pid],
            )
        )
        return rows[0] if rows else None

    def override_liability(self, episode: int, override: str, reason: str | None = None) -> None:
        self.run.ops.override_liability(self.run.pid, episode, override, reason)

    # -- questionnaires and the interview ------------------------------------------------------
    def questionnaire_due(self, set_index: int) -> bool:
        """The set is finished and its questionnaire not yet answered."""
        from colearn_cli.store import questionnaire as qs

        ops, pid = self.run.ops, self.run.pid
        done = {s["set_index"]: s["status"] for s in ops.sets(pid)}
        return done.get(set_index) == "finished" and set_index not in qs.answered_sets(ops, pid)

    def interview_due(self) -> bool:
        from colearn_cli.store import questionnaire as qs

        return bool(self.run.protocol.interview) and not qs.interview_notes(
            self.run.ops, self.run.pid
        )

    def save_questionnaire(self, set_index: int, answers: tuple[int, ...]) -> Any:
        from colearn_cli.core.questionnaire import load_questionnaire
        from colearn_cli.store import questionnaire as qs

        q = load_questionnaire(self.run.protocol.questionnaire)
        return qs.record_questionnaire(self.run.ops, self.run.pid, set_index, q, answers)


def episode_row(episode: int, set_index: int, res: EpisodeResult) -> dict[str, Any]:
    """One episode as the console's log and the metrics read it."""
    return {
        "episode": episode,
        "set_index": set_index,
        "outcome": res.outcome,
        "score": res.score,
        "strategy": res.strategy,
        "liability": res.liability,
        "liability_override": None,
        "end_cause": res.end_cause,
        "steps": len(res.steps),
        "explored": sum(s.explored for s in res.steps),
        "epsilon_after": res.epsilon_after,
        "p_palm_up": res.preference.get("palm_up"),
        "p_palm_down": res.preference.get("palm_down"),
        "duration_s": res.duration_s,
        "human_strategy": res.human_strategy,
    }
