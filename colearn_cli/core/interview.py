"""The interview after the last set: its questions as data, and notes to and from a markdown file."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from colearn_cli.core.datafile import data_path, read_toml
from colearn_cli.core.protocol import PROTOCOL_DIR

INTERVIEW_DIR = PROTOCOL_DIR / "interviews"
THESIS_INTERVIEW = "thesis-3"


class InterviewError(ValueError):
    """An interview file or a notes file is wrong; one line naming the file, the place and what is allowed."""


@dataclass(frozen=True, slots=True)
class Question:
    id: str  # "Q1"
    text: str


@dataclass(frozen=True)
class Interview:
    name: str
    version: str
    title: str
    questions: tuple[Question, ...]

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(q.id for q in self.questions)

    def question(self, qid: str) -> Question:
        for q in self.questions:
            if q.id == qid:
                return q
        raise InterviewError(f"unknown interview question {qid!r}; allowed: {', '.join(self.ids)}")


@dataclass(frozen=True, slots=True)
class Note:
    """The experimenter's notes on one question: the answer and any follow-up."""

    question: str
    text: str = ""
    followup: str = ""


def load_interview(name_or_path: str | Path = THESIS_INTERVIEW) -> Interview:
    path = data_path(name_or_path, INTERVIEW_DIR)
    data = read_toml(path, INTERVIEW_DIR, InterviewError, "interview")
    return interview_from_dict(data, where=str(path))


def interview_from_dict(data: Mapping[str, Any], where: str = "<interview>") -> Interview:
    allowed = {"name", "version", "title", "questions"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise InterviewError(
            f"{where}: {unknown[0]}: unknown key; allowed: {', '.join(sorted(allowed))}"
        )
    for key in ("name", "version"):
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise InterviewError(f"{where}: {key}: must be a non-empty string")
    questions = data.get("questions")
    if not isinstance(questions, list) or not questions:
        raise InterviewError(f"{where}: questions: must be a non-empty list of {{id, text}} tables")
    out: list[Question] = []
    for i, q in enumerate(questions):
        if not isinstance(q, Mapping) or set(q) != {"id", "text"}:
            raise InterviewError(
                f"{where}: questions[{i}]: must be a table with exactly id and text"
            )
        if q["id"] != f"Q{i + 1}":
            raise InterviewError(f"{where}: questions[{i}].id: must be Q{i + 1}")
        if not isinstance(q["text"], str) or not q["text"].strip():
            raise InterviewError(f"{where}: questions[{i}].text: must be a non-empty string")
        out.append(Question(q["id"], q["text"]))
    return Interview(
        data["name"], data["version"], str(data.get("title") or data["name"]), tuple(out)
    )


_QUESTION = re.compile(r"^##\s+(Q\d+)\b(.*)$", re.IGNORECASE)
_FOLLOWUP = re.compile(r"^###\s+follow[- ]?ups?\b.*$", re.IGNORECASE)


def parse_notes_markdown(
    text: str, interview: Interview, where: str = "<notes>"
) -> dict[str, Note]:
    """Notes typed up in markdown: a `## Q1 ...` heading per question, `### Follow-up` for its follow-up.

    Text before the first question heading (a title, the participant ID) is ignored. A question
    may be missing; a question heading that the interview does not have, or one given twice, is refused.
    """
    notes: dict[str, dict[str, list[str]]] = {}
    current: str | None = None
    part = "text"
    for number, line in enumerate(text.splitlines(), start=1):
        q = _QUESTION.match(line.strip())
        if q:
            qid = q.group(1).upper()
            if qid not in interview.ids:
                raise InterviewError(
                    f"{where}:{number}: heading names question {qid}; allowed: {', '.join(interview.ids)}"
                )
            if qid in notes:
                raise InterviewError(f"{where}:{number}: question {qid} appears twice")
            notes[qid] = {"text": [], "followup": []}
            current, part = qid, "text"
            continue
        if _FOLLOWUP.match(line.strip()):
            if current is None:
                raise InterviewError(
                    f"{where}:{number}: a follow-up heading before any '## Q1' question heading"
                )
            part = "followup"
            continue
        if current is not None:
            notes[current][part].append(line)
    if not notes:
        raise InterviewError(
            f"{where}: no question headings; write '## Q1', '## Q2', ... before each question's notes"
        )
    return {
        qid: Note(qid, "\n".join(parts["text"]).strip(), "\n".join(parts["followup"]).strip())
        for qid, parts in notes.items()
    }


def format_notes_markdown(
    interview: Interview, notes: Mapping[str, Note], participant: str = ""
) -> str:
    """The inverse of parse_notes_markdown: one file per participant, every question present."""
    lines = [f"# {interview.title}" + (f": {participant}" if participant else ""), ""]
    for q in interview.questions:
        note = notes.get(q.id, Note(q.id))
        lines += [f"## {q.id} {q.text}", "", note.text, "", "### Follow-up", "", note.followup, ""]
    return "\n".join(lines)
