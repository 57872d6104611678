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


# basins ------------------------------------------------------------------------------------------
@app.command("basins")
def basins_cmd(
    grid: Annotated[int, typer.Option("--grid", help="grid points per axis (N x N map)")] = 41,
    model: Annotated[
        Path | None,
        typer.Option("--model", help="model.json (or its run directory): learned sensing neurons"),
    ] = None,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
) -> None:
    """Fig. 3: basins of attraction of the patterns over C(1,4) x C(4,1) in [-1, 1]."""
    from cnnav.jobs.basins import run_basins

    cfg = _config(config, set_, seed)
    with _progress("basins") as bar:
        path, summary = run_basins(cfg, grid, model, out, progress=bar)
    typer.echo(f"{grid}x{grid} grid: {summary['distinct_patterns']} distinct patterns -> {path}")


# bench -------------------------------------------------------------------------------------------
@app.command("bench")
def bench_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="print JSON with stable keys")] = False,
    only: Annotated[
        list[str] | None, typer.Option("--only", help="run only benchmarks whose name contains this")
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Speed figures of this machine (after JIT warm-up), with the targets."""
    from cnnav.jobs.bench import bench_json, run_bench

    cfg = _config(config, set_)
    rows = run_bench(cfg, only, progress=None if as_json else _status)
    if as_json:
        typer.echo(json.dumps(bench_json(rows, cfg), indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="cnnav bench")
    for col in ("benchmark", "value", "unit", "target", "ok"):
        table.add_column(col, justify="right" if col in ("value",) else "left")
    for r in rows:
        mark = "" if r.ok is None else ("yes" if r.ok else "NO")
        table.add_row(r.label, f"{r.value:,.1f}", r.unit, r.target, mark)
    Console().print(table)


# progress helpers --------------------------------------------------------------------------------
def _status(name: str) -> None:
    typer.echo(f"running {name} ...", err=True)


class _progress:
    """A rich progress bar on stderr, called as ``bar(done, total)``; silent when not a TTY."""

    def __init__(self, label: str):
        self.label = label
        self._bar = None

    def __enter__(self):
        if sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import Progress

            self._bar = Progress(console=Console(stderr=True), transient=True)
            self._bar.start()
            self._task = self._bar.add_task(self.label, total=None)
        return self

    def __call__(self, done: int, total: int) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=done, total=total)

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.stop()
        return False


def main() -> None:
    """Console-script entry point."""
    app(prog_name="cnnav")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
