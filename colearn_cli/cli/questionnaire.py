"""`colearn questionnaire`: the participant's post-set questionnaire, on the form or from a paper form."""

from __future__ import annotations

from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, ParticipantOption, fail, handle_errors


def register(app: typer.Typer) -> None:
    app.command("questionnaire")(questionnaire_command)


@handle_errors
def questionnaire_command(
    participant: ParticipantOption,
    set_no: Annotated[int, typer.Option("--set", help="The set the answers are about (1..sets).")],
    answers: Annotated[
        str | None,
        typer.Option(
            "--answers",
            help="A paper form's 15 answers, 1..7 in item order, comma-separated; no form is shown.",
        ),
    ] = None,
    replace: Annotated[
        bool,
        typer.Option(
            "--replace", help="Answer a set again; the old answers stay in the audit log."
        ),
    ] = False,
    layout: Annotated[
        str,
        typer.Option(
            "--layout", help="The form: item (one statement at a time) or page (all on one page)."
        ),
    ] = "item",
    db: DbOption = None,
) -> None:
    """Ask the 15-item fluency questionnaire about one set, and store raw and scored answers.

    Without --answers a form opens for the participant: 1..7 by key or mouse, arrows to go
    back and forward, nothing is saved until all 15 are answered and confirmed. With
    --answers the numbers from a paper form are checked (exactly 15 integers 1..7) and stored.
    Answering a set a second time needs --replace.

    Example:

        colearn questionnaire --participant P-7K3Q --set 2 --answers 6,6,5,6,5,4,5,5,6,3,4,2,4,2,6
    """
    from colearn_cli.core.questionnaire import AnswerError, QuestionnaireError
    from colearn_cli.store import Store
    from colearn_cli.store import questionnaire as qs
    from colearn_cli.tui.questionnaire import LAYOUTS

    if layout not in LAYOUTS:
        raise fail(f"--layout {layout!r}: allowed {', '.join(LAYOUTS)}")
    with Store(db) as store:
        try:
            q = qs.questionnaire_for(store, participant)
        except QuestionnaireError as exc:
            raise fail(str(exc)) from None
        if answers is not None:
            try:
                raw = q.parse_answers(answers)
                scores = qs.record_questionnaire(
                    store, participant, set_no, q, raw, replace=replace, source=qs.PAPER
                )
            except AnswerError as exc:
                raise fail(f"--answers: {exc}") from None
            _print_scores(q, participant, set_no, scores)
            return
        from colearn_cli.tui.questionnaire import QuestionnaireApp, questionnaire_screen

        # refuses before the participant fills in 15 items that could not be stored
        form = questionnaire_screen(store, participant, set_no, replace=replace, layout=layout)
        answered = QuestionnaireApp(screen=form).run()
        if answered is None:
            typer.echo(
                f"questionnaire for {participant}, set {set_no}: cancelled, nothing stored",
                err=True,
            )
            raise typer.Exit(1)
        _print_scores(q, participant, set_no, q.score(answered))


def _print_scores(q, participant: str, set_no: int, scores) -> None:  # noqa: ANN001 - core types
    typer.echo(f"stored questionnaire {q.version} for {participant}, set {set_no}")
    width = max(len(s.name) for s in q.subscales)
    for sub in q.subscales:
        typer.echo(f"  {sub.name:<{width}}  {scores.subscales[sub.key]:.2f}")
    typer.echo(f"  {'Overall':<{width}}  {scores.overall:.2f}")
