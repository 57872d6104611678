"""The ``cnnav`` command line: thin typer commands that call library functions.

Every user error (bad config, arena, model file, argument) is a :class:`CnnavError`: it is
printed as one line per problem on stderr and the exit code is 2, without a traceback.
"""

from __future__ import annotations

import contextlib
import enum
import inspect
import math
import os
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperArgument, TyperGroup, TyperOption

from cnnav import __version__
from cnnav.config import (
    config_schema,
    config_source,
    is_bundled_name,
    load_config,
)
from cnnav.errors import CnnavError
from cnnav.quantities import counted
from cnnav.runs import strict_json
from cnnav.signals import received, signum_of, stop_signals

try:  # typer >= 0.2x carries its own copy of click
    from typer._click import Context as _Context
    from typer._click.exceptions import UsageError
except ImportError:  # pragma: no cover - typer on the click package
    from click import Context as _Context
    from click.exceptions import UsageError

#: the help options of every command
HELP_OPTIONS = ["-h", "--help"]


class _Flag(TyperOption):
    """A flag: shown in the help without a ``<bool>`` placeholder (it takes no value)."""

    def display_type_rich(self, ctx):
        return None if self.is_flag else super().display_type_rich(ctx)


class _Argument(TyperArgument):
    """An argument shown as ``FILE`` (``[FILE]`` when optional), not ``{file}``."""

    def _usage_display_name(self) -> str:
        name = self.display_name_raw if self.required else f"[{self.display_name_raw}]"
        return name + ("..." if self.nargs != 1 else "")


def _conventional(cmd) -> None:
    """``cmd``'s help, and its subcommands', as peers show it: flags without a placeholder,
    arguments in capitals, help texts as plain text (``[deg]``, ``cnnav[rl]`` are not rich
    markup) wrapped to the terminal; the help options are made here, once, with
    :data:`HELP_OPTIONS`."""
    from rich.markup import escape

    help_option = getattr(cmd, "get_help_option", None)
    if help_option is not None:
        help_option(_Context(cmd, help_option_names=HELP_OPTIONS))
    if cmd.help:  # paragraphs of plain text (rich mode keeps a docstring's line breaks)
        paragraphs = inspect.cleandoc(cmd.help).split("\n\n")
        cmd.help = escape("\n\n".join(" ".join(p.split()) for p in paragraphs))
    for param in [*cmd.params, getattr(cmd, "_help_option", None)]:
        if getattr(param, "help", None):
            param.help = escape(param.help)
        _conventional_param(param)
    for sub in getattr(cmd, "commands", {}).values():
        _conventional(sub)


def _conventional_param(param) -> None:
    if type(param) is TyperOption and param.is_flag:
        param.__class__ = _Flag
    elif type(param) is TyperArgument:
        param.__class__ = _Argument
        param.metavar = param.metavar or param.name.upper()


@contextlib.contextmanager
def _user_errors():
    """A :class:`CnnavError` as its ``error:`` lines, a click usage error (a bad choice, a
    number out of range, an unknown option) as one such line; exit 2, no traceback. Ctrl-C
    or SIGTERM that reaches here (a command that was not saving anything, or a second
    signal): one line, exit 128 + the signal (130, 143)."""
    try:
        yield
    except KeyboardInterrupt as exc:
        raise _interrupted(signum_of(exc)) from None
    except CnnavError as exc:
        for line in exc.problems:
            typer.echo(f"error: {line}", err=True)
        raise typer.Exit(exc.exit_code) from None
    except UsageError as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # prints the help
            raise
        msg = " ".join(exc.format_message().replace("Value error, ", "").split())
        where = f" (see {exc.ctx.command_path} -h)" if exc.ctx is not None else ""
        typer.echo(f"error: {msg}{where}", err=True)
        raise typer.Exit(2) from None


class _Group(TyperGroup):
    """Top-level group that reports user errors as ``error: ...`` lines and exit 2
    (:func:`_user_errors`), and gives every command's help the conventions of
    :func:`_conventional`."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _conventional(self)

    def get_params(self, ctx):
        for param in self.params:  # typer adds the completion options after __init__
            _conventional_param(param)
        return super().get_params(ctx)

    def make_context(self, *args, **kwargs):
        with _user_errors():
            return super().make_context(*args, **kwargs)

    def invoke(self, ctx):
        """The command, with SIGINT and SIGTERM as Ctrl-C (:func:`cnnav.signals.stop_signals`,
        already there when it runs as the ``cnnav`` command: :mod:`cnnav.__main__`)."""
        with _user_errors(), stop_signals():
            return super().invoke(ctx)


def _interrupted(signum: int) -> typer.Exit:
    """A command stopped by ``signum``: say so, exit 128 + it."""
    typer.echo(f"interrupted ({signal.Signals(signum).name})", err=True)
    return typer.Exit(128 + signum)


def _exit_if_interrupted(interrupted: bool, got: dict | None = None) -> None:
    """A command that stopped early on a signal and saved what it had (its summary is
    printed): exit 128 + the signal (SIGINT: 130, SIGTERM: 143); ``got``: where a robot's
    run recorded it (:func:`_robot_signals`)."""
    if interrupted:
        raise typer.Exit(128 + ((got or {}).get("signal") or received() or signal.SIGINT))


app = typer.Typer(
    cls=_Group,
    help="Turing-pattern perception and motor-map learning for robot navigation "
    "(Arena et al., Neural Networks 2009).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": HELP_OPTIONS},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"cnnav {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True,
                           help="print the version and exit")
    ] = False,
) -> None:
    """Turing-pattern perception and motor-map learning for robot navigation (Arena et al.,
    Neural Networks 2009)."""


config_app = typer.Typer(help="Validate, show and describe experiment configs.", no_args_is_help=True)
app.add_typer(config_app, name="config")


# Choices ---------------------------------------------------------------------------------------
class Policy(enum.StrEnum):
    """``cnnav test --policy`` (cnnav.model.policies.POLICIES)."""

    learned = "learned"
    learned_task = "learned-task"
    fixed = "fixed"
    random = "random"
    ceiling = "ceiling"
    oracle = "oracle"


class RobotKind(enum.StrEnum):
    """``--robot`` (cnnav.connect.ROBOT_KINDS)."""

    sim = "sim"
    p3at = "p3at"
    mobilesim = "mobilesim"


class Scenario(enum.StrEnum):
    """``cnnav test --scenario`` (cnnav.jobs.test.SCENARIOS)."""

    sequence = "sequence"
    moving_target = "moving-target"


class Executor(enum.StrEnum):
    """``--executor`` (cnnav.jobs.executor.EXECUTORS)."""

    local = "local"
    inline = "inline"
    ray = "ray"


def _finite(value: float | None) -> float | None:
    """Callback of float options: NaN and infinities are no numbers for them."""
    if value is not None and not math.isfinite(value):
        raise typer.BadParameter(f"{value} is not a finite number")
    return value


def _finite_in(lo: float, hi: float):
    """Callback of a float option: a finite number in [lo, hi] (click's range check says
    'should be <= 100' of a NaN: it is checked first here)."""
    def check(value: float | None) -> float | None:
        if _finite(value) is not None and not lo <= value <= hi:
            raise typer.BadParameter(f"must be in {lo:g}..{hi:g} (got {value:g})")
        return value

    return check


def _path(value: str) -> Path:
    """Parser of path options: a path, not empty (``Path('')`` would be the working
    directory: ``--out ''`` wrote a run into it)."""
    if not value.strip():
        raise typer.BadParameter("an empty path (it would mean the working directory)")
    return Path(value)


#: what a path option takes: a path, not empty (:func:`_path`), shown as typer shows a path's
PATH = {"parser": _path, "metavar": "<path>"}


def _address(value: str | None) -> str | None:
    """Callback of ``--port`` and ``--host``: not empty (``--host ''`` silently meant
    127.0.0.1:8101)."""
    if value is not None and not value.strip():
        raise typer.BadParameter("empty; give the device (--port) or HOST[:PORT] (--host)")
    return value


def _baud(value: int) -> int:
    """Callback of ``--baud``: a rate the P3-AT speaks."""
    from cnnav.config import BAUD_RATES

    if value not in BAUD_RATES:
        raise typer.BadParameter(f"{value} is not a P3-AT serial rate (one of "
                                 f"{', '.join(map(str, BAUD_RATES))})")
    return value


def _config_keys(model, prefix: str = "") -> list[str]:
    """Every ``key.path=`` of the config, and ``key.path=CHOICE`` for choices and booleans."""
    import typing

    from pydantic import BaseModel

    out = []
    for name, field in model.model_fields.items():
        key = prefix + name
        tp = field.annotation
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            out += _config_keys(tp, key + ".")
            continue
        args = typing.get_args(tp)
        if typing.get_origin(tp) is typing.Literal:
            out += [f"{key}={a}" for a in args]
        elif tp is bool:
            out += [f"{key}=true", f"{key}=false"]
        else:
            out.append(f"{key}=")
    return out


def _complete_set(incomplete: str) -> list[str]:
    """Shell completion of ``--set``: the config's keys, with the choices of each choice
    (``rdcnn.integrator=etd2``, ``rdcnn.integrator=euler``, ...)."""
    from cnnav.config import ExperimentConfig

    return [k for k in _config_keys(ExperimentConfig) if k.startswith(incomplete)]


def _complete_sequence(incomplete: str) -> list[str]:
    """Shell completion of ``--sequence``: the default config's sequence names and arena."""
    try:
        names = list(load_config().test.sequences)
    except CnnavError:
        names = []
    return [n for n in (*names, "arena") if n.startswith(incomplete)]


# Options shared by the commands ------------------------------------------------------------
ConfigOpt = Annotated[
    Path | None,
    typer.Option("--config", "-c", **PATH,
                 help="experiment config (YAML); default configs/default.yaml"),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", metavar="KEY.PATH=VALUE", autocompletion=_complete_set,
                 help="override one value, e.g. --set rdcnn.dt=0.005 (repeatable)"),
]
OutOpt = Annotated[
    Path | None, typer.Option("--out", **PATH,
                              help="run directory (must not exist or be empty)")
]
SeedOpt = Annotated[
    int | None, typer.Option("--seed", min=0, help="seed (overrides the config's)")
]
RobotOpt = Annotated[
    RobotKind, typer.Option("--robot", help="sim (pymunk), p3at (serial) or mobilesim (TCP)")
]
PortOpt = Annotated[str | None, typer.Option("--port", callback=_address,
                                             help="P3-AT serial port, e.g. /dev/ttyUSB0")]
BaudOpt = Annotated[int, typer.Option("--baud", callback=_baud, help="P3-AT serial baud rate")]
HostOpt = Annotated[
    str | None, typer.Option("--host", callback=_address,
                             help="MobileSim HOST[:PORT], e.g. 127.0.0.1:8101")
]


def _robot(kind: RobotKind, port: str | None, baud: int, host: str | None):
    from cnnav.connect import RobotSpec

    return RobotSpec(kind=str(kind), port=port, baud=baud, host=host)


@contextlib.contextmanager
def _robot_signals(bot):
    """On a robot: SIGINT and SIGTERM stop the run as a Ctrl-C does, and the yielded dict's
    ``signal`` tells which came (the robot, :mod:`cnnav.p3at.exits`, is stopped first); on
    the simulator nothing changes."""
    if bot.simulated:
        yield {"signal": None}
        return
    from cnnav.jobs.executor import stop_signals

    with stop_signals() as got:
        yield got


def _config(path: Path | None, overrides: list[str] | None, seed: int | None = None,
            runnable: bool = False):
    """The config of ``--config``, ``--set`` and ``--seed``; ``runnable``: also checked as
    ``config validate`` checks it (its arenas, its sequences' targets), for a command that
    uses all of it (compare)."""
    sets = list(overrides or [])
    if seed is not None:
        sets.append(f"seed={seed}")
    config = load_config(path, sets)
    if runnable:
        from cnnav.robot import placement  # pymunk: only for a run

        placement.check_runnable(config, config_source(path),
                                 overridden=[item.split("=", 1)[0].strip()
                                             for item in sets])
    return config


# config ----------------------------------------------------------------------------------------
@config_app.command("validate")
def config_validate(
    file: Annotated[Path, typer.Argument(help="config file to check")],
    set_: SetOpt = None,
) -> None:
    """Check a config file as a run does (its values, its arenas and their targets); prints
    'FILE: ok' or one line per problem (exit 2)."""
    _config(file, set_, runnable=True)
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
    typer.echo(strict_json(config_schema(), indent=2))


QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")]


# basins ------------------------------------------------------------------------------------------
@app.command("basins")
def basins_cmd(
    grid: Annotated[int, typer.Option("--grid", help="grid points per axis (N x N map)")] = 41,
    model: Annotated[
        Path | None,
        typer.Option("--model", **PATH,
                     help="model.json (or its run directory): learned sensing neurons"),
    ] = None,
    fig3b: Annotated[
        bool,
        typer.Option("--fig3b", help="learn with only the L and R obstacle distances as inputs "
                     "(sensing.inputs=two_obstacle, learning.max_actions long), then map the "
                     "basins before and after learning (paper Fig. 3(b))"),
    ] = False,
    seed: SeedOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Fig. 3: basins of attraction of the patterns over C(1,4) x C(4,1) in [-1, 1]."""
    from cnnav.jobs.basins import run_basins, run_fig3b

    cfg = _config(config, set_, seed)
    if fig3b:
        if model is not None:
            raise CnnavError("--fig3b: not with --model (it learns its own two-input model; "
                             "`cnnav basins --model RUN/learn` maps that one again)")
        with _LearnProgress(cfg.learning.max_actions, quiet) as bar:
            path, s = run_fig3b(cfg, grid, out, learn_progress=bar)
        typer.echo(f"Fig. 3: {s['patterns_before']} patterns before learning, "
                   f"{s['patterns_after']} after (paper {s['paper_before']} -> "
                   f"{s['paper_after']}) -> {path}")
        _exit_if_interrupted(s["learning"]["stop_reason"] == "interrupted")
        return
    with _progress("basins") as bar:
        path, summary = run_basins(cfg, grid, model, out, progress=bar)
    typer.echo(f"{grid}x{grid} grid: {counted(summary['distinct_patterns'], 'distinct pattern')}"
               f" -> {path}")


# learn -------------------------------------------------------------------------------------------


@app.command("learn")
def learn_cmd(
    config: ConfigOpt = None,
    set_: SetOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = None,
    resume: Annotated[
        Path | None,
        typer.Option("--resume", **PATH,
                     help="continue a saved learn run (its config, model, state)"),
    ] = None,
    no_log: Annotated[bool, typer.Option("--no-log", help="do not write log.mcap")] = False,
    quiet: QuietOpt = False,
    robot: RobotOpt = RobotKind.sim,
    port: PortOpt = None,
    baud: BaudOpt = 9600,
    host: HostOpt = None,
) -> None:
    """Learning phase (simulated robot by default): model.json, learning curves, log.mcap."""
    from cnnav.jobs.learn import run_learn

    if resume is not None and config is not None:
        raise CnnavError("--resume uses the run's own config.yaml; drop --config (use --set)")
    sets = list(set_ or []) + ([f"seed={seed}"] if seed is not None else [])
    cfg = None if resume is not None else _config(config, sets)
    total = cfg.learning.max_actions if cfg else None
    bot = _robot(robot, port, baud, host)
    with _LearnProgress(total, quiet) as bar, _robot_signals(bot) as got:
        path, summary = run_learn(cfg, out, resume=resume, resume_overrides=sets, progress=bar,
                                  log=not no_log, robot=bot)
    status = "interrupted, saved" if summary.stop_reason == "interrupted" else "done"
    typer.echo(
        f"learn {status}: {counted(summary.actions, 'action')} ({summary.stop_reason}), "
        f"{counted(summary.targets_found, 'target')}, "
        f"{counted(summary.collisions, 'collision')} "
        f"({counted(summary.contact_actions, 'action')} in contact), "
        f"{counted(summary.patterns, 'pattern')}, {summary.actions_per_s:.0f} actions/s -> {path}"
    )
    if summary.diagnostics is not None:
        typer.echo(summary.diagnostics.digest())
    _exit_if_interrupted(summary.stop_reason == "interrupted", got)


class _LearnProgress:
    """Rich progress on stderr: actions, targets found, patterns, mean sigma, rate, ETA."""

    EVERY = 50

    def __init__(self, total: int | None, quiet: bool):
        self.total = total
        self.quiet = quiet or not sys.stderr.isatty()
        self._bar = None
        self._sigma = 0.0

    def __enter__(self):
        if not self.quiet:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("learn"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn(
                    "targets {task.fields[targets]}  patterns {task.fields[patterns]}  "
                    "mean sigma {task.fields[sigma]:.2e}  {task.fields[rate]:.0f} act/s"
                ),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._bar.start()
            self._task = self._bar.add_task(
                "learn", total=self.total, targets=0, patterns=0, sigma=1.0, rate=0.0
            )
            self._t0 = __import__("time").perf_counter()
            self._n = 0
        return self

    def __call__(self, rec, result) -> None:
        if self._bar is None:
            return
        self._n += 1
        self._sigma += (rec.decision.sigma - self._sigma) * 0.01
        if self._n % self.EVERY == 0:
            dt = __import__("time").perf_counter() - self._t0
            self._bar.update(
                self._task,
                completed=self._n,
                targets=len(result.targets_found),
                patterns=rec.n_patterns,
                sigma=self._sigma,
                rate=self._n / dt if dt > 0 else 0.0,
            )

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.stop()
        return False


# test --------------------------------------------------------------------------------------------
@app.command("test")
def test_cmd(
    sequence: Annotated[
        str | None,
        typer.Option("--sequence", metavar="NAME|arena|1,3,5", autocompletion=_complete_sequence,
                     help="a sequence of the config (P0-P3), 'arena' (the arena's own) or "
                     "target numbers 1,3,5; default P0, or the arena's own with --arena"),
    ] = None,
    policy: Annotated[Policy, typer.Option("--policy", help="the policy")] = Policy.learned,
    model: Annotated[
        Path | None,
        typer.Option("--model", **PATH,
                     help="learn run or its model.json (default: the newest complete learn "
                     "run); with --policy ceiling or oracle, a ceiling table (default "
                     "ceiling.table)"),
    ] = None,
    arena: Annotated[
        str | None,
        typer.Option("--arena", help="a bundled arena's name or an arena file (default: config's)"),
    ] = None,
    heading: Annotated[
        float | None, typer.Option("--heading", callback=_finite, help="start heading [deg]")
    ] = None,
    scenario: Annotated[
        Scenario, typer.Option("--scenario", help="a target sequence, or the moving target "
                               "(Fig. 10)")
    ] = Scenario.sequence,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = None,
    no_log: Annotated[bool, typer.Option("--no-log", help="do not write log.mcap")] = False,
    robot: RobotOpt = RobotKind.sim,
    port: PortOpt = None,
    baud: BaudOpt = 9600,
    host: HostOpt = None,
) -> None:
    """Test phase: drive a target sequence with a policy; result.json, trajectory, patterns."""
    from cnnav.jobs.test import build_test_spec, run_test

    cfg = _config(config, set_, seed)
    spec = build_test_spec(cfg, policy=str(policy), sequence=sequence, model=model,
                           arena_path=arena, heading=heading, scenario=str(scenario))
    bot = _robot(robot, port, baud, host)
    with _robot_signals(bot) as got:
        path, r = run_test(cfg, spec, out, log=not no_log, robot=bot)
    status = "finished" if r.finished else f"UNFINISHED ({r.stop_reason})"
    seq = ",".join(str(i) for i in r.spec.sequence)
    typer.echo(f"test {r.spec.policy} {r.spec.sequence_name} ({seq}): "
               f"{counted(r.actions, 'action')}, {counted(r.collisions, 'collision')} "
               f"({counted(r.contact_actions, 'action')} in contact), {status} -> {path}")
    if r.link is not None:
        link = r.link
        typer.echo(f"link: {link['s_per_action']:.2f} s per action, "
                   f"{link['outside_tolerance']} outside tolerance, {link['blocked']} blocked; "
                   f"largest errors {link['largest_heading_error_deg']:.1f} deg, "
                   f"{link['largest_distance_error_mm']:.0f} mm")
    _exit_if_interrupted(r.stop_reason == "interrupted", got)


# compare -----------------------------------------------------------------------------------------
JobsOpt = Annotated[
    int | None, typer.Option("--jobs", "-j", help="worker processes (default: the cores)")
]
ExecutorOpt = Annotated[
    Executor, typer.Option("--executor", help="local (a process pool), inline (this process) "
                           "or ray (pip install 'cnnav[ray]')")
]
AddressOpt = Annotated[
    str | None, typer.Option("--address", help="with --executor ray: an existing Ray cluster, "
                             "e.g. ray://head:10001 or auto (default: a local Ray)")
]


@app.command("compare")
def compare_cmd(
    model: Annotated[
        Path | None, typer.Option("--model", **PATH,
                                  help="use this model for every seed (no learning)")
    ] = None,
    seeds: Annotated[
        int, typer.Option("--seeds", help="independent seeds (learning runs)")
    ] = 5,
    jobs: JobsOpt = None,
    executor: ExecutorOpt = Executor.local,
    address: AddressOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = None,
    logs: Annotated[bool, typer.Option("--logs", help="write log.mcap of every learning run")] = False,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="write the PNGs (--no-figures: "
                           "tables only, about 2 s sooner)")
    ] = True,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="no progress bar, no tables: print only the run "
                           "directory (the tables are in its files)")
    ] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="print the summary (summary.json, with the run "
                           "directory) as JSON instead of the tables")
    ] = False,
    robot: RobotOpt = RobotKind.sim,
    port: PortOpt = None,
    baud: BaudOpt = 9600,
    host: HostOpt = None,
    baselines: Annotated[
        list[str] | None,
        typer.Option("--baselines", help="add baseline columns, trained per seed: sac, ppo "
                     "(the task reward), sac-drf, ppo-drf (DRF), sac-weights, ppo-weights "
                     "(the reflex weights as the action), sac-pose (an upper bound), "
                     "learned-task (the motor map on the task reward); the deep-RL ones need "
                     "pip install 'cnnav[rl]'; repeatable or comma-separated "
                     "(docs/baselines.md)"),
    ] = None,
    baseline_steps: Annotated[
        int | None,
        typer.Option("--baseline-steps", help="the baseline's training budget, in actions "
                     "(default baseline.steps, else learning.max_actions)"),
    ] = None,
    oracle: Annotated[
        bool, typer.Option("--oracle", help="search a ceiling table in each heading table's "
                           "own arena first (minutes) and add its column there: the upper "
                           "bound of the family in that arena")
    ] = False,
) -> None:
    """The paper's evaluation (Tables 2-4, and Table 5) over several seeds, with 95 % CIs.

    Per seed: learn (unless --model), then random / fixed / learned on P0-P3 and fixed /
    learned from ten headings in the second arena (Table 4) and in the third (Table 5:
    generalisation, test.third_arena); --baselines sac,ppo,learned-task adds those learners,
    trained per seed."""
    from cnnav.jobs.compare import run_compare

    names = tuple(n.strip() for v in baselines or [] for n in v.split(",") if n.strip())
    cfg = _config(config, set_, seed, runnable=True)
    bot = _robot(robot, port, baud, host)
    with _progress("compare", quiet=quiet or as_json) as bar:
        path, summary = run_compare(cfg, model=model, seeds=seeds, jobs=jobs, out=out, log=logs,
                                    progress=bar, robot=bot, executor=str(executor),
                                    address=address, figures=figures, baselines=names,
                                    baseline_steps=baseline_steps, oracle=oracle)
    if as_json:
        interrupted = summary.interrupted.name if summary.interrupted else None
        typer.echo(strict_json({"run_dir": str(path), "interrupted": interrupted}
                               | summary.to_json(), indent=2))
    elif quiet:
        typer.echo(path)
    else:
        _print_tables(summary.tables, len(summary.seeds))
        for name, runs in summary.baselines.items():
            walls = ", ".join(f"seed {s}: {r['training_wall_s']:.0f} s"
                              for s, r in sorted(runs.items()))
            typer.echo(f"{name} training wall time: {walls}")
        state = "interrupted, partial results" if summary.interrupted else "done"
        seeds_text = ", ".join(map(str, summary.seeds)) or "none"
        typer.echo(f"compare {state}: {counted(summary.episodes, 'episode')} over "
                   f"{'seed' if len(summary.seeds) == 1 else 'seeds'} {seeds_text} -> {path}")
    if summary.interrupted:
        raise typer.Exit(128 + summary.interrupted)


@app.command("ceiling")
def ceiling_cmd(
    protocol: Annotated[
        str, typer.Option("--protocol", help="sequences (Table 2's: P0-P3 from H in the "
                          "arena) or headings (Table 4's: the arena's sequence from every "
                          "heading)")
    ] = "sequences",
    arena: Annotated[
        str | None, typer.Option("--arena", help="arena to search in (default: the learning "
                                 "arena; with --protocol headings test.second_arena)")
    ] = None,
    jobs: JobsOpt = None,
    executor: ExecutorOpt = Executor.local,
    address: AddressOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="write search.png")] = True,
    quiet: QuietOpt = False,
) -> None:
    """Search a ceiling table by CMA-ES: weights per context of the stimuli, no RD-CNN.

    Scores each candidate on the validation seeds (ceiling.seed, default 100) and writes
    ceiling.json, which `cnnav test --policy ceiling --model` and `--set ceiling.table=`
    take; ceiling.md and search.png show the table and the search."""
    from cnnav.jobs.ceiling import run_ceiling

    cfg = _config(config, set_)
    with _progress("ceiling", quiet=quiet, counts=True) as bar:
        path, result = run_ceiling(cfg, kind=protocol, arena=arena, out=out, jobs=jobs,
                                   executor=str(executor), address=address, figures=figures,
                                   progress=bar)
    if result.interrupted:
        typer.echo(f"ceiling interrupted: the best table so far (mean actions "
                   f"{result.select_score:.1f} on the search seeds) -> {path / 'ceiling.json'}")
        raise typer.Exit(128 + result.interrupted)
    seeds = result.table.search["select_seeds"]
    typer.echo(f"ceiling done: mean actions {result.select_score:.1f} (fixed "
               f"{result.fixed_score:.1f}) on seeds {seeds[0]}-{seeds[-1]}, "
               f"{result.evaluations} evaluations -> {path / 'ceiling.json'}")


def _print_tables(tables, n_seeds: int) -> None:
    """``tables``: :class:`~cnnav.jobs.report.Tables`."""
    from rich.table import Table

    console = _console()
    from cnnav.jobs.report import HEADING_TABLES, TABLE4_METRICS, paper_text

    titles = {"table2": "Table 2: actions to retrieve all targets",
              "table3": "Table 3: collisions (contact events; actions in contact beside)"}
    from cnnav.jobs.report import columns, heading_columns

    for key, title in titles.items():
        t = Table(title=f"{title} (ours: mean ± 95 % CI over {counted(n_seeds, 'seed')}; "
                  "paper beside)")
        t.add_column("seq")
        pols = columns(getattr(tables, key))
        for p in pols:
            t.add_column(p, justify="right")
            t.add_column("impr. %", justify="right")
            t.add_column("paper", justify="right", style="dim")
        if key == "table3":
            t.add_column("in contact R / F / L", justify="right")
        for seq, row in getattr(tables, key).items():
            cells = [seq]
            for p in pols:
                c = row.ours.get(p)
                if c is None:
                    cells += ["–", "–", "–"]
                    continue
                unf = f" [{c.unfinished} unf.]" if c.unfinished else ""
                cells.append(c.text(unfinished=False) + unf)
                cells.append(f"{c.improvement:.1f}")
                ref = row.paper
                cells.append(f"{ref[p]} ({row.paper_improvement[p]:.1f}%)"
                             if ref and p in ref else "–")
            if key == "table3":
                ca = row.contact_actions or {}
                cells.append(" / ".join(f"{ca[p].mean:.1f}" if p in ca else "–"
                                        for p in pols))
            t.add_row(*cells)
        console.print(t)
    labels = {key: label for key, _, label in TABLE4_METRICS}
    for table in HEADING_TABLES:
        rows = getattr(tables, table.name)
        if rows is None:
            continue
        t = Table(title=f"{table.title} (mean ± std)")
        pols = heading_columns(rows)
        for col in ("", *pols, "paper fixed", "paper learned"):
            t.add_column(col, justify="right")
        for key, row in rows.items():
            cells = [labels[key]]
            for p in pols:
                c = row.ours.get(p)
                cells.append("–" if c is None else c.text(unfinished=False)
                             + (f" [{c.unfinished} unf.]" if c.unfinished else ""))
            cells += [paper_text(row, p) for p in ("fixed", "learned")]
            t.add_row(*cells)
        console.print(t)


# baseline ----------------------------------------------------------------------------------------
baseline_app = typer.Typer(help="Deep-RL baselines on the Gymnasium environment "
                           "(pip install 'cnnav[rl]').", no_args_is_help=True)
app.add_typer(baseline_app, name="baseline")


@baseline_app.command("train")
def baseline_train_cmd(
    name: Annotated[str, typer.Argument(help="the baseline: sac, ppo (the task reward), "
                                        "sac-drf, ppo-drf, sac-weights, ppo-weights, "
                                        "sac-pose (docs/baselines.md)")],
    steps: Annotated[
        int | None,
        typer.Option("--steps", help="training budget, in actions (default baseline.steps, else "
                     "learning.max_actions: the motor map's)"),
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Train a deep-RL baseline in the learning arena, one seeded run: model.zip,
    curves.json, curves.png, summary.json (the training wall time and where it went, every
    hyperparameter)."""
    from cnnav.evaluation import SB3_BASELINES
    from cnnav.jobs.baseline import run_baseline_train
    from cnnav.rl.baseline import check_baselines

    check_baselines([name], SB3_BASELINES, "baseline")
    cfg = _config(config, set_, seed)
    with _progress(f"{name} training", quiet=quiet) as bar:
        path, s = run_baseline_train(
            cfg, name, steps, out, progress=lambda n, total: bar(n, total, "actions"))
    typer.echo(f"{name} trained: {counted(s['actions'], 'action')}, "
               f"{counted(s['episodes'], 'episode')}, {counted(s['targets_found'], 'target')}, "
               f"{counted(s['collisions'], 'contact event')} while "
               f"training, {s['training_wall_s']:.1f} s -> {path}")


# sweep -------------------------------------------------------------------------------------------
@app.command("sweep")
def sweep_cmd(
    file: Annotated[
        Path | None, typer.Argument(help="sweep file (YAML: config, set, grid, baseline, "
                                    "seeds, metric), e.g. configs/sweeps/example.yaml")
    ] = None,
    grid: Annotated[
        list[str] | None, typer.Option("--grid", help="KEY.PATH=V1,V2,... (repeatable; the "
                                       "cells are the product; the first is the baseline)")
    ] = None,
    seeds: Annotated[int | None, typer.Option("--seeds", help="seeds per cell (default 5)")] = None,
    metric: Annotated[
        str | None, typer.Option("--metric", help="sort key of the cross-cell table (default "
                                 "table4_learned_steps)")
    ] = None,
    resume: Annotated[
        Path | None, typer.Option("--resume", **PATH,
                                  help="continue this sweep run (its own plan; other "
                                  "arguments must give the same plan)")
    ] = None,
    jobs: JobsOpt = None,
    executor: ExecutorOpt = Executor.local,
    address: AddressOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="draw the cross-cell figure "
                           "(--no-figures: tables only)")
    ] = True,
    quiet: QuietOpt = False,
) -> None:
    """A grid of config overrides x seeds: per (cell, seed) learn, then Tables 2-4; a
    cross-cell table of the key metrics with 95 % CIs, sorted by --metric."""
    from cnnav.jobs.sweep import (
        DEFAULT_METRIC,
        build_plan,
        parse_grid_option,
        plan_from_file,
        run_sweep,
    )

    if file is not None and grid:
        raise CnnavError("sweep: give a sweep file or --grid options, not both")
    if resume is not None and out is not None:
        raise CnnavError("--out: not with --resume (a sweep resumes in its own directory)")
    plan = None
    if file is not None:
        plan = plan_from_file(file, config=config, sets=set_ or [], seeds=seeds, metric=metric)
    elif grid:
        plan = build_plan([parse_grid_option(g) for g in grid], config=config, sets=set_ or [],
                          seeds=5 if seeds is None else seeds, metric=metric or DEFAULT_METRIC)
    elif resume is None:
        raise CnnavError("sweep: give a sweep file, --grid KEY=V1,V2 or --resume RUN")
    elif seeds is not None or metric is not None or set_ or config is not None:
        raise CnnavError("--resume RUN alone continues the run's own plan; with --seeds, "
                         "--metric, --set or --config give the whole plan (FILE or --grid) "
                         "so it can be checked against the run's")
    with _progress("sweep", quiet=quiet, counts=True) as bar:
        path, summary = run_sweep(plan, out=out, resume=resume, jobs=jobs, executor=str(executor),
                                  address=address, progress=bar, figures=figures)
    typer.echo((path / "sweep.md").read_text(), nl=False)
    state = "interrupted, partial results" if summary.interrupted else "done"
    typer.echo(f"sweep {state}: {summary.tasks_done}/{summary.tasks_total} tasks -> {path}")
    if summary.interrupted:
        raise typer.Exit(128 + summary.interrupted)


@app.command("generalise")
def generalise_cmd(
    family: Annotated[str, typer.Option("--family", help="the generated arenas: validation "
                                        "(seeds 1000-1019) or test (2000-2049, reported "
                                        "once)")] = "validation",
    seeds: Annotated[int, typer.Option("--seeds", help="learning runs (config seed, +1, ...)")] = 5,
    arenas: Annotated[
        int | None, typer.Option("--arenas", help="only the family's first N arenas")
    ] = None,
    resume: Annotated[
        Path | None, typer.Option("--resume", help="continue this generalise run (its own "
                                  "plan)")
    ] = None,
    jobs: JobsOpt = None,
    executor: ExecutorOpt = Executor.local,
    address: AddressOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    out: OutOpt = None,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="draw lf.png and arenas.png")
    ] = True,
    quiet: QuietOpt = False,
) -> None:
    """Table 4's protocol over a family of generated arenas (Table 6): random, fixed,
    learned (learned once per seed in the learning arena) and the ceiling, from every
    heading in every arena; the share of arenas where learned beats fixed beyond the CI and
    the median L/F."""
    from cnnav.jobs.generalise import run_generalise

    if resume is not None and (out is not None or config is not None or set_):
        raise CnnavError("--resume RUN continues the run's own plan: drop --out, --config "
                         "and --set")
    cfg = None if resume is not None else _config(config, set_)
    with _progress("generalise", quiet=quiet, counts=True) as bar:
        path, summary = run_generalise(cfg, family=family, seeds=seeds, arenas=arenas, out=out,
                                       resume=resume, jobs=jobs, executor=str(executor),
                                       address=address, progress=bar, figures=figures)
    typer.echo((path / "table6.md").read_text(), nl=False)
    state = "interrupted, partial results" if summary.interrupted else "done"
    typer.echo(f"generalise {state}: {summary.tasks_done}/{summary.tasks_total} tasks -> {path}")
    if summary.interrupted:
        raise typer.Exit(128 + summary.interrupted)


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
    from cnnav.bench import BENCHES, bench_json, run_bench

    names = [b.__name__.removeprefix("bench_") for b in BENCHES]
    for o in only or []:
        if not any(o in n for n in names):
            raise CnnavError(f"--only {o}: no benchmark's name contains it (the benchmarks: "
                             f"{', '.join(names)})")
    cfg = _config(config, set_)
    rows = run_bench(cfg, only, progress=None if as_json else _status)
    if as_json:
        typer.echo(strict_json(bench_json(rows, cfg), indent=2))
        return
    from rich.table import Table

    table = Table(title="cnnav bench")
    for col in ("benchmark", "value", "unit", "target", "ok"):
        table.add_column(col, justify="right" if col in ("value",) else "left")
    for r in rows:
        mark = "" if r.ok is None else ("yes" if r.ok else "NO")
        table.add_row(r.label, f"{r.value:,.1f}", r.unit, r.target, mark)
    _console().print(table)


# output helpers ----------------------------------------------------------------------------------
def _console():
    """A rich console on stdout: the terminal's width on a terminal; piped or redirected, wide
    enough that no table is wrapped or cut (rich's default there is 80 columns)."""
    from rich.console import Console

    return Console() if sys.stdout.isatty() else Console(width=100_000)


def _status(name: str) -> None:
    typer.echo(f"running {name} ...", err=True)


class _progress:
    """A rich progress bar on stderr, called as ``bar(done, total[, what])``; silent when not a
    TTY or with ``quiet``."""

    def __init__(self, label: str, quiet: bool = False, counts: bool = False):
        self.label = label
        self.quiet = quiet
        self.counts = counts
        self._bar = None

    def __enter__(self):
        if sys.stderr.isatty() and not self.quiet:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TaskProgressColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            done = MofNCompleteColumn() if self.counts else TaskProgressColumn()
            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), done,
                                 TimeElapsedColumn(), TimeRemainingColumn(),
                                 console=Console(stderr=True), transient=True)
            self._bar.start()
            self._task = self._bar.add_task(self.label, total=None)
        return self

    def __call__(self, done: int, total: int, what: str | None = None) -> None:
        if self._bar is not None:
            desc = f"{self.label}: {what}" if what else self.label
            self._bar.update(self._task, completed=done, total=total, description=desc)

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.stop()
        return False


# arena -----------------------------------------------------------------------------------------
arena_app = typer.Typer(
    help="Check and draw arenas (bundled ones by name, or files).", no_args_is_help=True
)
app.add_typer(arena_app, name="arena")
ArenaArg = Annotated[
    str, typer.Argument(help="a bundled arena's name (three_rooms, second_arena, third_arena, "
                        "moving_target) or an arena file (YAML)")
]


@arena_app.command("validate")
def arena_validate(file: ArenaArg) -> None:
    """Check an arena (a bundled one by name, or a file); prints 'ARENA: ok' or one line per
    problem (exit 2)."""
    from cnnav.robot.placement import load_placed_arena

    load_placed_arena(file)
    typer.echo(f"{file}: ok")


@arena_app.command("show")
def arena_show(
    file: ArenaArg,
    out: Annotated[
        Path | None, typer.Option("--out", **PATH,
                                  help="PNG to write (a new file, unless --force); default: a "
                                  "fresh run directory")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="with --out: replace the file if it exists")
    ] = False,
    config: ConfigOpt = None,
    set_: SetOpt = None,
    start: Annotated[str | None, typer.Option("--start", help="start pose name")] = None,
) -> None:
    """Draw an arena with the robot at a start pose and its sonar rays; prints the PNG path."""
    from cnnav.draw.arena import save_arena_png
    from cnnav.robot.placement import load_placed_arena
    from cnnav.runs import Run

    arena_value = file if is_bundled_name(file) else str(Path(file).resolve())
    cfg = _config(config, set_).model_copy(update={"arena": arena_value})
    arena = load_placed_arena(file, cfg.robot.body)
    arena.start_pose(start)  # an unknown start pose: before anything is drawn
    if out is not None:
        _check_new_file(out, force)
        try:
            typer.echo(save_arena_png(cfg, arena, out, start))
        except OSError as exc:
            raise CnnavError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
        return
    with Run.create(cfg, "arena-show") as run:
        typer.echo(save_arena_png(cfg, arena, run.path / "arena.png", start))


def _check_new_file(out: Path, force: bool) -> None:
    """``--out FILE`` must be a file that can be made: not a directory, not under a file, not an
    existing file (unless ``force``), in a folder this process may write in."""
    if out.is_dir():
        raise CnnavError(f"--out {out}: is a directory; give the file to write, e.g. "
                         f"{out / 'arena.png'}")
    if out.exists() and not force:
        raise CnnavError(f"--out {out}: exists; cnnav never overwrites a file (choose another "
                         "name, or --force to replace it)")
    parent = next(p for p in out.absolute().parents if p.exists())
    if not parent.is_dir():
        raise CnnavError(f"--out {out}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        why = ("a read-only filesystem" if os.statvfs(parent).f_flag & os.ST_RDONLY
               else "permission denied")
        raise CnnavError(f"--out {out}: cannot write in {parent} ({why})")


@arena_app.command("generate")
def arena_generate(
    out: Annotated[Path, typer.Option("--out", help="the arena file to write (.yaml); with "
                                      "--family, a new directory for all of them")],
    seed: Annotated[int | None, typer.Option("--seed", help="the arena's seed (families: "
                                             "validation 1000-1019, test 2000-2049)")] = None,
    family: Annotated[str | None, typer.Option("--family", help="every arena of a family: "
                                               "validation or test")] = None,
    kind: Annotated[str | None, typer.Option("--kind", help="rooms, clutter or mixed "
                                             "(default: drawn from the seed)")] = None,
    tries: Annotated[int, typer.Option("--tries", help="draws before giving up")] = 200,
    force: Annotated[bool, typer.Option("--force", help="replace an existing --out file")] = False,
) -> None:
    """Generate a seeded arena (or a family's) at the paper's scale: 5-9 m sides, rooms with
    doorways >= 1 m and/or pillars and crates, 3-6 targets, every target reachable from the
    start by the robot's body (checked before it is written)."""
    from cnnav.generator import generate
    from cnnav.jobs.generalise import write_family
    from cnnav.runs import atomic_write_text

    if (seed is None) == (family is None):
        raise CnnavError("arena generate: give --seed N or --family NAME (not both)")
    if family is not None:
        paths = write_family(family, out, kind, tries)
        typer.echo(f"{len(paths)} arenas -> {out}")
        return
    if out.suffix not in (".yaml", ".yml"):
        raise CnnavError(f"--out {out}: an arena file needs a .yaml suffix")
    _check_new_file(out, force)
    g = generate(seed, kind, tries)
    try:
        atomic_write_text(out, g.yaml())
    except OSError as exc:
        raise CnnavError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    typer.echo(f"{out} ({g.kind}, {len(g.arena.targets)} targets, {g.draws} "
               f"draw{'s' if g.draws > 1 else ''})")


@arena_app.command("export-map")
def arena_export_map(
    file: ArenaArg,
    out: Annotated[Path, typer.Option("--out", **PATH, help="the .map file to write")],
    start: Annotated[str | None, typer.Option("--start", help="start pose name (home)")] = None,
    force: Annotated[bool, typer.Option("--force", help="replace an existing --out file")] = False,
) -> None:
    """Write the arena as a MobileSim / ARIA .map (walls and obstacles as lines in mm, the start
    pose as the robot's home), for ``MobileSim -m FILE`` and ``cnnav test --robot mobilesim``."""
    from cnnav.p3at.mapfile import map_text
    from cnnav.robot.placement import load_placed_arena
    from cnnav.runs import atomic_write_text

    _check_new_file(out, force)
    arena = load_placed_arena(file)
    text = map_text(arena, arena.start_pose(start))
    try:
        atomic_write_text(out, text)
    except OSError as exc:
        raise CnnavError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    typer.echo(out)


# log ---------------------------------------------------------------------------------------------
log_app = typer.Typer(help="Inspect MCAP logs (the log.mcap of runs).", no_args_is_help=True)
app.add_typer(log_app, name="log")


@log_app.command("info")
def log_info_cmd(
    file: Annotated[Path, typer.Argument(help="MCAP file (complete, or cut by a killed run)")],
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
) -> None:
    """Channels with message counts, simulated time range, attachments and metadata."""
    from cnnav.recording.inspect import log_info

    info = log_info(file)
    if as_json:
        typer.echo(strict_json(info, indent=2))
        return
    from rich.table import Table

    state = ("complete, every chunk read" if info["complete"]
             else f"DAMAGED: {info['stopped_at']}" if info["damaged"]
             else f"TRUNCATED, read up to: {info['stopped_at']}")
    span = "no messages"
    if info["start_s"] is not None:
        span = f"simulated time {info['start_s']:.3f} .. {info['end_s']:.3f} s"
    table = Table(title=str(file))
    for col in ("topic", "schema", "encoding", "messages"):
        table.add_column(col, justify="right" if col == "messages" else "left")
    for ch in info["channels"]:
        table.add_row(ch["topic"], ch["schema"], ch["encoding"], str(ch["messages"]))
    console = _console()
    console.print(table)
    console.print(f"{counted(info['messages'], 'message')}, {span} ({state})")
    for a in info["attachments"]:
        console.print(f"attachment {a['name']} ({a['media_type']}, {a['bytes']} bytes)")
    for name, values in info["metadata"].items():
        console.print(f"metadata {name}: " + ", ".join(f"{k}={v}" for k, v in values.items()))


# robot / emulate (the P3-AT link) -------------------------------------------------------------
robot_app = typer.Typer(
    help="The real robot: a Pioneer P3-AT over serial, or MobileSim over TCP.",
    no_args_is_help=True,
)
app.add_typer(robot_app, name="robot")


@robot_app.command("check")
def robot_check_cmd(
    port: Annotated[
        str | None, typer.Option("--port", callback=_address,
                                 help="the P3-AT's serial port, e.g. /dev/ttyUSB0")
    ] = None,
    baud: Annotated[int, typer.Option("--baud", callback=_baud, help="serial baud rate")] = 9600,
    host: Annotated[
        str | None, typer.Option("--host", callback=_address,
                                 help="MobileSim at HOST[:PORT], e.g. 127.0.0.1:8101")
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Connect, print name, battery, motor and sonar state and ranges, disconnect safely.

    Prints the robot's name, class and subclass, the battery voltage, whether the motors and
    the sonars are on and the range of every sonar, then sends STOP, ENABLE 0, CLOSE.
    """
    from cnnav.p3at import check_lines

    for line in check_lines(_config(config, set_), port=port, baud=baud, host=host):
        typer.echo(line)


@app.command("emulate")
def emulate_cmd(
    tcp: Annotated[
        int | None, typer.Option("--tcp", min=0, max=65535,
                                 help="serve MobileSim-style on 127.0.0.1:PORT (0: any)")
    ] = None,
    pty: Annotated[
        bool, typer.Option("--pty", help="serve robot-style on a new pseudo-terminal")
    ] = False,
    profile: Annotated[
        str | None,
        typer.Option(
            "--profile",
            help="mobilesim (AMRISim's P3-AT as measured: 43 deg/s at most, its accelerations "
            "and 0.1-0.2 s command lag, stops 10 mm short of walls, one ray per sonar, a robot "
            "per client, warn-only watchdog; default with --tcp) | arcos (a P3-AT's firmware: "
            "2 s watchdog stop, bumpers, no SIM_* commands; default with --pty)",
        ),
    ] = None,
    speed: Annotated[
        float, typer.Option("--speed", callback=_finite_in(0.05, 100),
                            help="simulated time per wall time (0.05..100)")
    ] = 1.0,
    start: Annotated[str | None, typer.Option("--start", help="arena start pose name")] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """An emulated P3-AT (ARCOS protocol) in the simulated arena, until Ctrl-C."""
    from cnnav.p3at.emulator import run_emulator
    from cnnav.robot.placement import load_placed_arena

    cfg = _config(config, set_)
    arena = load_placed_arena(cfg.arena, cfg.robot.body)
    pose = arena.start_pose(start)
    run_emulator(cfg, arena, tcp=tcp, pty=pty, profile=profile, speed=speed, start_pose=pose,
                 echo=typer.echo)


def main() -> None:
    """The command line (the ``cnnav`` command is :func:`cnnav.__main__.main`, which calls
    this with the stop signals taken first)."""
    app(prog_name="cnnav")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
