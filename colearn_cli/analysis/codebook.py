"""The export's codebook: every column of every CSV file with its unit and meaning (codebook.csv)."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True, slots=True)
class Column:
    unit: str  # "s", "points", "1" (a ratio), "%", "id", "index", "count", "code", "text", "flag", ...
    description: str
    free_text: bool = False  # written only with --include-free-text


#: schema_version: the study file's schema (db/migrations, `colearn doctor --db`) the export
#: was read from, the same on every row
CODEBOOK_COLUMNS = ("file", "column", "unit", "description", "free_text", "schema_version")

_WALL = "s since 1970-01-01 UTC (wall clock)"
_MONO = "s, monotonic clock of the machine that ran the study (differences only)"

#: columns that mean the same in every file
COMMON: dict[str, Column] = {
    "participant": Column("id", "pseudonymous participant ID (no names or contact data)"),
    "set": Column("index", "set number, 1..sets of the protocol"),
    "episode": Column("index", "episode number, from 1 per participant across sets"),
    "session": Column("id", "session number (one `colearn run` or simulated run); sessions.csv"),
    "questionnaire_version": Column(
        "code", "version of the questionnaire items the answers were given to"
    ),
}

#: file -> column -> Column, for what COMMON does not cover
FILES: dict[str, dict[str, Column]] = {
    "participants.csv": {
        "kind": Column("code", "live (a person) or simulated (a simulated human model)"),
        "condition": Column("code", "the experimental condition given at enrolment, if any"),
        "human": Column(
            "code",
            "simulated human profile or module:Class, keyboard (a person moving a simulated hand);"
            " empty for a person at the real robot; a live participant's as its last session ran",
        ),
        "world": Column(
            "code", "events, pybullet or ros; a live participant's as its last session ran"
        ),
        "protocol": Column(
            "code", "protocol name (protocols/NAME.toml); every value in protocol_values.csv"
        ),
        "seed": Column("integer", "seed of every random stream (simulated participants)"),
        "layout": Column("code", "Q-table layout: phase27, phase20 or flat112"),
        "status": Column("code", "enrolled, running or finished"),
        "sets_planned": Column("count", "sets in the participant's protocol"),
        "questionnaire": Column("code", "questionnaire asked after each set"),
        "created_wall": Column("s", f"enrolment time, {_WALL}"),
        "note": Column("text", "experimenter's note at enrolment", free_text=True),
    },
    "protocol_values.csv": {
        "key": Column(
            "code", "protocol key (protocols/*.toml, docs of core/protocol_schema.py SCHEMA)"
        ),
        "section": Column("code", "protocol section the key belongs to"),
        "value": Column("mixed", "the value the participant ran with (lists as JSON)"),
        "unit": Column("code", "unit of the value"),
        "source": Column("code", "thesis (from the thesis) or default (our choice)"),
    },
    "sessions.csv": {
        "started_wall": Column("s", f"session start, {_WALL}"),
        "started_mono": Column("s", f"session start, {_MONO}"),
        "ended_wall": Column("s", f"session end, {_WALL}; empty if it did not end cleanly"),
        "world": Column("code", "events, pybullet or ros"),
        "human": Column("code", "simulated human profile; empty for a person"),
        "command": Column("text", "the command line that started the session"),
        "colearn_version": Column("code", "colearn version that ran the session"),
        "resumed": Column("flag", "1 if the session resumed an interrupted one (--resume)"),
    },
    "sets.csv": {
        "status": Column("code", "running or finished"),
        "set_seconds": Column("s", "set length in the protocol"),
        "elapsed_s": Column("s", "set clock used (pauses excluded)"),
        "episodes": Column("count", "episodes begun in the set"),
        "started_wall": Column("s", f"set start, {_WALL}"),
        "ended_wall": Column("s", f"set end, {_WALL}"),
    },
    "blocks.csv": {
        "study": Column("code", "the study (studies/NAME.toml) the participant was enrolled in"),
        "design": Column("code", "within (every condition, in blocks) or between (one condition)"),
        "sequence": Column("index", "the participant's number in the study, from 1"),
        "order": Column("code", "the participant's conditions in order, joined by >"),
        "block": Column("index", "block number, 1.. in the participant's order"),
        "condition": Column("code", "the condition the block runs (a protocol variant)"),
        "position": Column("index", "where the block's condition came in the order (1 = first)"),
        "repetition": Column("index", "which block of this condition, 1..blocks per condition"),
        "first_set": Column("index", "the block's first set (sets are numbered across blocks)"),
        "last_set": Column("index", "the block's last set"),
        "protocol": Column("code", "the block's protocol (study:condition); values at enrolment"),
    },
    "set_measures.csv": {
        "episodes": Column("count", "episodes not aborted"),
        "successes": Column("count", "successful handovers"),
        "failures": Column("count", "failed handovers"),
        "aborted": Column("count", "episodes aborted by the experimenter (in no rate)"),
        "performance_rate": Column("%", "successes / episodes x 100 (docs/method.md section 7)"),
        "s1_share": Column(
            "1", "share of the successes with strategy S1 (robot lets go; docs/method.md section 4)"
        ),
        "s2_share": Column(
            "1", "share of the successes with strategy S2 (human pulls, robot lets go)"
        ),
        "s3_share": Column(
            "1", "share of the successes with strategy S3 (taken from a half-open hand)"
        ),
        "robot_liable_share": Column(
            "1", "share of the failures the robot was liable for (override if any)"
        ),
        "human_liable_share": Column(
            "1", "share of the failures the human was liable for (override if any)"
        ),
        "final_p_palm_up": Column(
            "points",
            "P_palm_up = Q(approach, palm_up, drop) - Q(approach, palm_up, serve) after the set's last episode",
        ),
        "final_p_palm_down": Column(
            "points",
            "P_palm_down = Q(approach, palm_down, drop) - Q(approach, palm_down, serve) after the set's last episode",
        ),
        "mean_score": Column("points", "mean shared score of the set's episodes"),
        "overall_perception": Column(
            "score 1..7",
            "questionnaire overall score for the set (mean of the six subscales); empty if not answered",
        ),
    },
    "episodes.csv": {
        "outcome": Column("code", "success, failure or aborted"),
        "score": Column(
            "points", "shared score both saw: 10 + seconds left on success, -10 on failure"
        ),
        "seconds_left": Column("s", "episode clock left at the end"),
        "strategy": Column(
            "code", "S1, S2 or S3 for a success (docs/method.md section 4); empty otherwise"
        ),
        "liability": Column(
            "code",
            "robot or human for a failure, as labelled automatically (docs/method.md section 4)",
        ),
        "liability_override": Column(
            "code", "robot or human if the experimenter overrode the label; else empty"
        ),
        "epsilon_before": Column("1", "exploration rate during the episode"),
        "epsilon_after": Column("1", "exploration rate after the episode's update"),
        "end_cause": Column(
            "code", "handed_over, dropped, timeout, secondary_task or aborted: cause"
        ),
        "duration_s": Column("s", "episode clock used"),
        "n_steps": Column("count", "robot decisions in the episode"),
        "explored_steps": Column("count", "decisions taken at random (exploration)"),
        "p_palm_up": Column(
            "points",
            "P_palm_up after the episode: Q(approach, palm_up, drop) - Q(approach, palm_up, serve); positive prefers drop",
        ),
        "p_palm_down": Column(
            "points",
            "P_palm_down after the episode: Q(approach, palm_down, drop) - Q(approach, palm_down, serve)",
        ),
        "human_strategy": Column("code", "what a simulated human tried; empty for a person"),
        "wall_start": Column("s", f"episode reset, {_WALL}"),
        "wall_end": Column("s", f"episode end, {_WALL}"),
        "mono_start": Column("s", f"episode reset, {_MONO}"),
        "mono_end": Column("s", f"episode end, {_MONO}"),
    },
    "steps.csv": {
        "step": Column("index", "decision number within the episode, from 1"),
        "phase": Column(
            "code", "start, approach or transfer (flat: flat) (docs/method.md section 3)"
        ),
        "state": Column("code", "the robot's state in that phase (docs/method.md section 3)"),
        "action": Column("code", "wait, go_to_human, drop, serve, open_partial or open_full"),
        "reward": Column("points", "step penalty, plus the terminal reward on the last step"),
        "next_phase": Column("code", "phase reached; final at the end"),
        "next_state": Column("code", "state reached; final at the end"),
        "done": Column("flag", "1 on the episode's last step"),
        "explored": Column("flag", "1 if the action was drawn at random (epsilon-greedy)"),
        "epsilon": Column("1", "exploration rate at the decision"),
        "delta": Column(
            "points", "temporal-difference error of the update (docs/method.md section 5)"
        ),
        "t_start": Column("s", "episode clock at the decision"),
        "t_end": Column("s", "episode clock when the action ended"),
    },
    "qvalues.csv": {
        "phase": Column("code", "start, approach or transfer (flat: flat)"),
        "state": Column("code", "state in that phase"),
        "action": Column("code", "action"),
        "q": Column("points", "Q-value after the episode"),
    },
    "epsilon.csv": {
        "epsilon_before": Column("1", "exploration rate during the episode"),
        "epsilon_after": Column(
            "1", "exploration rate after the episode (docs/method.md section 5)"
        ),
        "outcome": Column("code", "success, failure or aborted: what drove the update"),
    },
    "pauses.csv": {
        "reason": Column("code", "operator, emergency_stop, watchdog or game_disconnected"),
        "started_wall": Column("s", f"pause start, {_WALL}"),
        "started_mono": Column("s", f"pause start, {_MONO}"),
        "ended_wall": Column("s", f"pause end, {_WALL}; empty if never resumed"),
        "ended_mono": Column("s", f"pause end, {_MONO}"),
        "pause_s": Column("s", "pause length (monotonic clock)"),
    },
    "game_events.csv": {
        "seq": Column("index", "event number within the episode's game log"),
        "type": Column("code", "message or connection event type (docs/game.md)"),
        "t_monotonic": Column(
            "s",
            "when the event happened, by the sender's monotonic clock (the game's for its messages, the runner's for connection events; differences only); the runner's read time is payload.received_mono",
        ),
        "t_wall": Column("s", f"when the event happened, by the sender's wall clock, {_WALL}"),
        "payload": Column("json", "the message's content as JSON"),
    },
    "questionnaire_items.csv": {
        "item": Column("index", "item number 1..15 (docs/method.md section 6)"),
        "raw": Column("score 1..7", "as answered: 1 strongly disagree .. 7 strongly agree"),
        "scored": Column("score 1..7", "8 - raw for reversed items, else raw"),
        "reversed": Column("flag", "1 if the item is reverse-scored"),
        "subscales": Column("code", "subscale keys of the item, separated by ;"),
        "text": Column("text", "the item's statement as shown"),
        "source": Column("code", "form (on screen) or paper (entered with --answers)"),
        "answered_wall": Column("s", f"when the answers were stored, {_WALL}"),
        "answered_mono": Column("s", f"when the answers were stored, {_MONO}"),
    },
    "questionnaire_scores.csv": {
        "collaboration_fluency": Column("score 1..7", "mean of items 2, 3, 5"),
        "relative_contribution": Column("score 1..7", "mean of items 10 (R), 11, 12 (R), 13"),
        "trust_in_robot": Column("score 1..7", "mean of items 6, 8"),
        "positive_teammate_traits": Column("score 1..7", "mean of items 7, 8, 9"),
        "perception_of_improvement": Column("score 1..7", "mean of items 1, 3, 4"),
        "perception_of_shared_goal": Column("score 1..7", "mean of items 14 (R), 15"),
        "overall": Column("score 1..7", "overall perception: mean of the six subscale scores"),
    },
    "interviews.csv": {
        "question": Column("code", "Q1, Q2 or Q3 (docs/method.md section 6)"),
        "question_text": Column("text", "the question as asked"),
        "interview_version": Column("code", "version of the interview questions"),
        "source": Column("code", "screen (typed during the interview) or file (--from-file)"),
        "created_wall": Column("s", f"first note, {_WALL}"),
        "updated_wall": Column("s", f"last change, {_WALL}"),
        "text_chars": Column("count", "characters in the notes (0: nothing noted)"),
        "followup_chars": Column("count", "characters in the follow-up notes"),
        "text": Column("text", "the experimenter's notes on the answer", free_text=True),
        "followup": Column("text", "follow-up questions and answers", free_text=True),
    },
    "notes.csv": {
        "note": Column("id", "note number"),
        "at_wall": Column("s", f"when the note was taken, {_WALL}"),
        "at_mono": Column("s", f"when the note was taken, {_MONO}"),
        "text_chars": Column("count", "characters in the note"),
        "text": Column("text", "the experimenter's timestamped note", free_text=True),
    },
    "liability_overrides.csv": {
        "automatic": Column("code", "robot or human, as labelled automatically"),
        "override": Column("code", "robot or human, as the experimenter decided"),
        "at_wall": Column("s", f"when the label was overridden, {_WALL}"),
        "reason": Column("text", "the experimenter's reason", free_text=True),
    },
}


def describe(file: str, column: str) -> Column:
    """A column's entry; a column nobody described is a bug the export test catches."""
    if column in FILES.get(file, {}):
        return FILES[file][column]
    if column in COMMON:
        return COMMON[column]
    if file == "questionnaire_scores.csv":  # another questionnaire's subscale
        return Column("score", f"mean score of the subscale {column}")
    if file == "game_events.csv":
        return Column("", f"game event column {column} (docs/game.md)")
    raise KeyError(f"{file}: column {column!r} has no codebook entry")


def free_text_columns(file: str) -> set[str]:
    return {name for name, col in FILES.get(file, {}).items() if col.free_text}


def write_codebook(
    out: Path, headers: Mapping[str, Iterable[str]], schema_version: int | None = None
) -> int:
    """codebook.csv: one row per (file, column) actually written."""
    n = 0
    with (out / "codebook.csv").open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(CODEBOOK_COLUMNS)
        for file, columns in headers.items():
            for column in columns:
                entry = describe(file, column)
                writer.writerow(
                    [
                        file,
                        column,
                        entry.unit,
                        entry.description,
                        "yes" if entry.free_text else "no",
                        "" if schema_version is None else schema_version,
                    ]
                )
                n += 1
    return n
