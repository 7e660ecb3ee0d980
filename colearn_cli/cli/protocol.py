"""`colearn protocol`: show and check study protocols."""

from __future__ import annotations

from typing import Annotated

import typer

from colearn_cli.cli.common import handle_errors

protocol_app = typer.Typer(
    help="Show and check study protocols (protocols/*.toml).", no_args_is_help=True
)


def register(app: typer.Typer) -> None:
    app.add_typer(protocol_app, name="protocol")


@protocol_app.command("show")
@handle_errors
def show(
    protocol: Annotated[
        str, typer.Argument(help="Protocol name (thesis, quick) or path to a TOML file.")
    ] = "thesis",
) -> None:
    """Print every value of a protocol with its unit, its source and what it means.

    Example:

        colearn protocol show quick
    """
    from rich.console import Console
    from rich.table import Table

    from colearn_cli.core.protocol import SCHEMA, load_protocol

    p = load_protocol(protocol)
    table = Table(title=f"protocol {p.name} ({p.path})")
    for col in ("section", "key", "value", "unit", "source", "meaning"):
        table.add_column(col)
    for key, spec in SCHEMA.items():
        table.add_row(
            spec.section,
            key,
            str(p.values[key]),
            spec.unit,
            p.sources.get(key, spec.source),
            spec.doc,
        )
    Console(width=None if Console().is_terminal else 160).print(table)


@protocol_app.command("check")
@handle_errors
def check(
    path: Annotated[str, typer.Argument(help="The protocol file to check.")],
) -> None:
    """Validate a protocol file: exit 0 and say so, or one line naming what is wrong and exit 2.

    Example:

        colearn protocol check protocols/my-study.toml
    """
    from colearn_cli.core.protocol import load_protocol

    p = load_protocol(path)
    typer.echo(
        f"{p.path}: ok ({p.name}: {p.sets} sets x {p.set_seconds:g} s, "
        f"{'decomposed' if p.decomposition else 'flat'} Q(lambda), epsilon rule {p.epsilon_rule})"
    )
