"""`colearn interview`: the experimenter's notes on the interview after the last set."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from colearn_cli.cli.common import DbOption, ParticipantOption, fail, handle_errors


def register(app: typer.Typer) -> None:
    app.command("interview")(interview_command)


@handle_errors
def interview_command(
    participant: ParticipantOption,
    from_file: Annotated[
        Path | None,
        typer.Option(
            "--from-file",
            help="Import notes typed up in markdown: '## Q1', '## Q2', ... and '### Follow-up'.",
        ),
    ] = None,
    show: Annotated[
        bool, typer.Option("--show", help="Print the stored notes as markdown and exit.")
    ] = False,
    early: Annotated[
        bool,
        typer.Option(
            "--early",
            help="Take notes before the participant's last set is finished (e.g. a participant who stops early).",
        ),
    ] = False,
    db: DbOption = None,
) -> None:
    """Take notes on the three interview questions; they are saved as you type.

    The interview comes after the last set: before that it is refused unless --early is given.

    Without options the interview screen opens with any notes stored so far, one notes field
    and one follow-up field per question (ctrl+d when done). --from-file imports a markdown
    file instead (the format --show prints), replacing the notes of the questions it names;
    what it replaces is kept in the audit log.

    Example:

        colearn interview --participant P-7K3Q --from-file P-7K3Q-interview.md
    """
    from colearn_cli.core.interview import (
        InterviewError,
        format_notes_markdown,
        load_interview,
        parse_notes_markdown,
    )
    from colearn_cli.store import Store, StoreError
    from colearn_cli.store import questionnaire as qs

    interview = load_interview()
    with Store(db) as store:
        if store.participant(participant) is None:
            raise StoreError(f"unknown participant {participant} in {store.where}")
        if show:
            typer.echo(
                format_notes_markdown(
                    interview, qs.interview_notes(store, participant), participant
                )
            )
            return
        if not early:
            _check_last_set_finished(store, participant)
        if from_file is not None:
            try:
                text = from_file.read_text(encoding="utf-8")
            except OSError as exc:
                raise fail(
                    f"--from-file {from_file}: cannot read ({exc.strerror or exc})"
                ) from None
            except UnicodeDecodeError:
                raise fail(f"--from-file {from_file}: not UTF-8 text") from None
            try:
                notes = parse_notes_markdown(text, interview, where=str(from_file))
            except InterviewError as exc:
                raise fail(str(exc)) from None
            n = qs.import_interview_notes(store, participant, interview, notes)
            typer.echo(
                f"stored interview notes for {participant}: {n} question(s) from {from_file}"
            )
            return
        from colearn_cli.tui.interview import InterviewApp, interview_screen

        InterviewApp(screen=interview_screen(store, participant)).run()
        typer.echo(f"interview notes for {participant} saved in {store.where}")


def _check_last_set_finished(store: Any, participant: str) -> None:
    """The interview follows the last set (docs/method.md section 1): refuse it before."""
    import json

    from colearn_cli.errors import UsageError

    row = store.participant(participant)
    sets = int(json.loads(row["protocol_json"])["sets"])
    done = {s["set_index"] for s in store.sets(participant) if s["status"] == "finished"}
    if sets not in done:
        raise UsageError(
            f"{participant} has finished {len(done)} of {sets} sets; the interview comes after "
            f"set {sets} (add --early to take notes now)"
        )
