"""The ``cnnav`` command line: thin typer commands that call library functions.

Every user error (bad config, arena, model file, argument) is a :class:`CnnavError`: it is
printed as one line per problem on stderr and the exit code is 2, without a traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

from cnnav.config import config_schema, load_config
from cnnav.errors import CnnavError


class _Group(TyperGroup):
    """Top-level group that reports :class:`CnnavError` as ``error: ...`` lines and exit 2."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except CnnavError as exc:
            for line in exc.problems:
                typer.echo(f"error: {line}", err=True)
            raise typer.Exit(exc.exit_code) from None


app = typer.Typer(
    cls=_Group,
    help="Turing-pattern perception and motor-map learning for robot navigation "
    "(Arena et al., Neural Networks 2009).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
config_app = typer.Typer(help="Validate, show and describe experiment configs.", no_args_is_help=True)
app.add_typer(config_app, name="config")

# Options shared by the commands ------------------------------------------------------------
ConfigOpt = Annotated[
    Path | None,
    typer.Option("--config", "-c", help="experiment config (YAML); default configs/default.yaml"),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="override one value, e.g. --set rdcnn.dt=0.005 (repeatable)"),
]
OutOpt = Annotated[
    Path | None, typer.Option("--out", help="run directory (must not exist or be empty)")
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="seed (overrides the config's)")]


def _config(path: Path | None, overrides: list[str] | None, seed: int | None = None):
    sets = list(overrides or [])
    if seed is not None:
        sets.append(f"seed={seed}")
    return load_config(path, sets)


# config ----------------------------------------------------------------------------------------
@config_app.command("validate")
def config_validate(
    file: Annotated[Path, typer.Argument(help="config file to check")],
    set_: SetOpt = None,
) -> None:
    """Check a config file; prints 'FILE: ok' or one line per problem (exit 2)."""
    load_config(file, set_)
    typer.echo(f"{file}: ok")


@config_app.command("show")
def config_show(
    file: Annotated[Path | None, typer.Argument(help="config file; default configs/default.yaml")] = None,
    set_: SetOpt = None,
) -> None:
    """Print the resolved config, with every default, as YAML."""
    typer.echo(load_config(file, set_).to_yaml(), nl=False)


@config_app.command("schema")
def config_schema_cmd() -> None:
    """Print the JSON Schema of config files (for editor completion)."""
    typer.echo(json.dumps(config_schema(), indent=2))


def main() -> None:
    """Console-script entry point."""
    app(prog_name="cnnav")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
