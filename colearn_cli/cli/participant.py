"""`colearn participant`: enrol, list, show and withdraw pseudonymous participants."""

from __future__ import annotations

import time
from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, ProtocolOption, handle_errors
from colearn_cli.live.ids import ID_PATTERN

PRIVACY = (
    "The database holds no names or contact data: only pseudonymous IDs (like P-7K3Q). "
    "Keep the key between people and IDs on paper, outside colearn."
)

participant_app = typer.Typer(
    name="participant",
    help=f"Enrol, list, show and withdraw participants.\n\n{PRIVACY}",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(participant_app, name="participant")


def _when(wall: float | None) -> str:
    return "-" if wall is None else time.strftime("%Y-%m-%d %H:%M", time.localtime(wall))


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.0f} %"


@participant_app.command("add")
@handle_errors
def add_command(
    participant_id: Annotated[
        str | None,
        typer.Argument(
            metavar="[ID]",
            help=f"Pseudonymous ID matching {ID_PATTERN} (e.g. P-7K3Q); generated when left out.",
            show_default=False,
        ),
    ] = None,
    condition: Annotated[
        str | None, typer.Option("--condition", help="The study condition or group label.")
    ] = None,
    note: Annotated[
        str | None,
        typer.Option("--note", help="One line for the experimenter (no names or contact data)."),
    ] = None,
    protocol: ProtocolOption = "thesis",
    study: Annotated[
        str | None,
        typer.Option(
            "--study",
            help="Enrol into a study (studies/NAME.toml or a path): assigns the next order or group.",
        ),
    ] = None,
    db: DbOption = None,
) -> None:
    """Enrol a live participant and print the ID.

    IDs are pseudonyms: P- and 3 to 8 capitals or digits. A generated ID uses letters that
    cannot be mistaken for one another (no 0/O, 1/I/L, 2/Z, 5/S, 8/B, U/V). The participant
    keeps the protocol's values from now on, even if the protocol file changes later.
    The database holds no names or contact data.

    Example:

        colearn participant add --condition shared-reward
        colearn participant add P-7K3Q --note "left-handed"
        colearn participant add --study personalities   # the next order of its Latin square
    """
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.live.participants import enrol
    from colearn_cli.store import Store

    if study is not None:
        _add_to_study(study, participant_id, condition, protocol, note, db)
        return
    from colearn_cli.live.ids import check_participant_id

    if participant_id is not None:
        check_participant_id(participant_id)  # before the file is touched
    proto = load_protocol(protocol)
    with Store(db) as store:
        pid = enrol(store, proto, participant_id, condition=condition, note=note)
    typer.echo(pid)


def _add_to_study(
    study: str, pid: str | None, condition: str | None, protocol: str, note: str | None, db
) -> None:
    from colearn_cli.core.design import load_study
    from colearn_cli.errors import UsageError
    from colearn_cli.live.participants import enrol_in_study
    from colearn_cli.store import Store

    if condition is not None or protocol != "thesis":
        raise UsageError(
            "--study assigns the conditions and their protocols; leave out --condition and --protocol"
        )
    design = load_study(study)
    with Store(db) as store:
        pid, a = enrol_in_study(store, design, pid, note=note)
    what = "group" if design.design == "between" else "order"
    number = "random" if a.order_index < 0 else str(a.order_index + 1)
    typer.echo(pid)
    typer.echo(
        f"study {design.name}, participant {a.sequence}, {what} {number}: {' > '.join(a.order)}",
        err=True,
    )


@participant_app.command("list")
@handle_errors
def list_command(
    all_kinds: Annotated[
        bool, typer.Option("--all", help="Include simulated participants.")
    ] = False,
    db: DbOption = None,
) -> None:
    """List the participants: ID, condition, status, sets finished, episodes.

    Status: enrolled, running (a `colearn run` holds the participant now), interrupted (its run
    stopped before the end: continue with --resume) or finished.

    Example:

        colearn participant list --db study.db
    """
    from colearn_cli.live.participants import summaries
    from colearn_cli.store import Store

    with Store(db, readonly=True) as store:
        rows = summaries(store, kind=None if all_kinds else "live")
        where = store.where
    if not rows:
        typer.echo(f"no participants in {where}", err=True)
        return
    table = [
        ("ID", "condition", "status", "sets", "episodes", "enrolled"),
        *(
            (
                r.id,
                r.condition or "-",
                r.status,
                str(r.sets_done),
                str(r.episodes),
                _when(r.created_wall),
            )
            for r in rows
        ),
    ]
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    right = (False, False, False, True, True, False)  # counts align on their last digit
    for row in table:
        cells = [cell.rjust(w) if r else cell.ljust(w) for cell, w, r in zip(row, widths, right)]
        typer.echo("  ".join(cells).rstrip())
    if any(r.status == "interrupted" for r in rows):
        typer.echo(
            "interrupted: the run stopped without finishing; continue with "
            "`colearn run --participant ID --resume`",
            err=True,
        )


@participant_app.command("show")
@handle_errors
def show_command(
    participant_id: Annotated[str, typer.Argument(metavar="ID", help="The participant's ID.")],
    db: DbOption = None,
) -> None:
    """Show one participant: protocol, sets with performance and liability, sessions, pauses, notes.

    Example:

        colearn participant show P-7K3Q
    """
    from colearn_cli.live.ids import check_known_id
    from colearn_cli.live.participants import details
    from colearn_cli.store import Store

    check_known_id(participant_id)
    with Store(db, readonly=True) as store:
        d = details(store, participant_id)
    p = d["participant"]
    typer.echo(
        f"participant {p['id']} ({p['kind']}), status {p['status']}, enrolled {_when(p['created_wall'])}"
    )
    typer.echo(
        f"  protocol {p['protocol_name']}, table layout {p['layout']}"
        + (f", condition {p['condition']}" if p["condition"] else "")
    )
    if p["note"]:
        typer.echo(f"  note: {p['note']}")
    if d["assignment"]:
        a = d["assignment"]
        number = "random" if a["order_index"] < 0 else a["order_index"] + 1
        typer.echo(
            f"  study {a['study']} ({a['design']}), participant {a['sequence']}, "
            f"order {number}: {' > '.join(a['order'])}"
        )
        for b in d["blocks"]:
            typer.echo(
                f"  block {b.index}: {b.condition} (position {b.position}), sets {b.first_set}-{b.last_set}"
            )
    for s in d["sets"]:
        m = s["measures"]
        liab = m.liability
        typer.echo(
            f"  set {s['set_index']}: {s['status']}, {s['elapsed_s']:.0f}/{s['set_seconds']:.0f} s, "
            f"{m.episodes} episodes ({m.aborted} aborted), performance {_pct(m.performance_rate)}, "
            f"liability robot {liab.get('robot', 0)} / human {liab.get('human', 0)}"
        )
    m = d["overall"]
    typer.echo(
        f"  all sets: {m.episodes} episodes, performance {_pct(m.performance_rate)}, "
        f"strategies S1 {m.strategies.get('S1', 0)} S2 {m.strategies.get('S2', 0)} S3 {m.strategies.get('S3', 0)}"
    )
    for s in d["sessions"]:
        typer.echo(
            f"  session {s['id']}: {_when(s['started_wall'])} world {s['world']} human {s['human'] or 'person'}"
            + (" (resumed)" if s["resumed"] else "")
        )
    for pz in d["pauses"]:
        length = (
            "open" if pz["ended_mono"] is None else f"{pz['ended_mono'] - pz['started_mono']:.1f} s"
        )
        typer.echo(f"  pause in set {pz['set_index']}: {pz['reason']}, {length}")
    for n in d["notes"]:
        typer.echo(
            f"  note {_when(n['at_wall'])} (set {n['set_index']}, episode {n['episode']}): {n['text']}"
        )
    for live in d["in_progress"]:
        typer.echo(
            f"  interrupted: episode {live['episode']} of set {live['set_index']} was in progress; "
            "`colearn run --resume` records it as aborted"
        )


@participant_app.command("withdraw")
@handle_errors
def withdraw_command(
    participant_id: Annotated[str, typer.Argument(metavar="ID", help="The participant's ID.")],
    reason: Annotated[
        str | None, typer.Option("--reason", help="Why (kept in the audit log).")
    ] = None,
    yes: Annotated[bool, typer.Option("--yes", "-y", help="Do not ask for confirmation.")] = False,
    db: DbOption = None,
) -> None:
    """Withdraw a participant: delete every row of theirs; the audit log keeps only the deletion.

    Example:

        colearn participant withdraw P-7K3Q --reason "asked to withdraw" --yes
    """
    from colearn_cli.live.ids import check_known_id
    from colearn_cli.live.participants import require, withdraw
    from colearn_cli.store import Store

    check_known_id(participant_id)
    with Store(db) as store:
        require(store, participant_id)
        if not yes and not typer.confirm(
            f"Delete every row of {participant_id} from {store.where}?", err=True
        ):
            typer.echo("nothing deleted", err=True)
            raise typer.Exit(1)
        counts = withdraw(store, participant_id, reason)
    total = sum(counts.values())
    typer.echo(
        f"withdrew {participant_id}: {total} rows deleted; the audit log keeps the deletion only"
    )
