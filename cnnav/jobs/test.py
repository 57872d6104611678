"""``cnnav test``: one test episode (paper §4.3): drive a target sequence from the start with a
policy, count actions and collisions; an action cap marks the run unfinished.

:func:`run_episode` is the library function (also used by ``cnnav compare``);
:func:`run_test` wraps it into a run directory with ``result.json``, ``log.mcap``,
``trajectory.png`` (Fig. 8 style) and ``patterns.png`` (Fig. 11); the moving-target scenario
adds ``distance.png`` (Fig. 10).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.connect import RobotSpec, make_robot
from cnnav.errors import CnnavError, ConfigError, located
from cnnav.jobs.sidecar import open_log
from cnnav.model.controller import Controller
from cnnav.model.policies import POLICIES, make_policy
from cnnav.modelfile import (  # noqa: F401 - check_finished_run: compare's name for it
    CeilingFile,
    ModelFile,
    check_finished_run,
    load_ceiling,
    load_model,
    resolve_model_path,
)
from cnnav.phases import Phase
from cnnav.recording.trajectory import TrajectoryRecorder
from cnnav.robot.interface import Pose, Robot
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import Run, atomic_write_json, read_manifest

SCENARIOS = ("sequence", "moving-target")


@dataclass(frozen=True)
class EpisodeSpec:
    """One test episode. ``heading_deg`` overrides the start heading; ``seed`` its generator."""

    policy: str
    sequence_name: str
    sequence: tuple[int, ...]
    arena: str
    seed: int
    heading_deg: float | None = None
    model: str | None = None
    max_actions: int = 2000
    scenario: str = "sequence"

    @classmethod
    def from_json(cls, d: dict) -> EpisodeSpec:
        return cls(policy=d["policy"], sequence_name=d["sequence_name"],
                   sequence=tuple(d["sequence"]), arena=d["arena"], seed=d["seed"],
                   heading_deg=d["heading_deg"], model=d["model"], max_actions=d["max_actions"],
                   scenario=d["scenario"])


@dataclass(frozen=True)
class EpisodeResult:
    """What one test episode did. ``error``: the error that ended it early (a lost robot
    link; not written). ``caught`` / ``caught_at``: the moving-target scenario's (written
    only for it). ``unseen_patterns``: patterns the model had not learned (None without a
    model). ``collisions``: contact events (actions in which a contact began, the paper's
    count); ``contact_actions``: actions in contact (docs/collisions.md)."""

    spec: EpisodeSpec
    arena_name: str
    actions: int
    collisions: int
    contact_actions: int
    finished: bool
    stop_reason: str
    targets_found: tuple[int, ...]
    found_at: tuple[int, ...]
    patterns_used: int
    unseen_patterns: int | None
    path_length_m: float
    wall_s: float
    error: str | None = None
    caught: bool | None = None
    caught_at: int | None = None
    #: how a robot's link drove the actions (``P3atRobot.motion_summary``; None on the
    #: simulator): actions outside tolerance, blocked, the largest errors
    link: dict | None = None

    @property
    def moving(self) -> bool:
        return self.spec.scenario == "moving-target"

    def to_json(self) -> dict:
        """The episode as result.json and episodes.json hold it (no ``error``)."""
        out = {
            **asdict(self.spec),
            "arena_name": self.arena_name,
            "actions": self.actions,
            "collisions": self.collisions,
            "contact_actions": self.contact_actions,
            "finished": self.finished,
            "stop_reason": self.stop_reason,
            "targets_found": list(self.targets_found),
            "found_at": list(self.found_at),
            "patterns_used": self.patterns_used,
            "unseen_patterns": self.unseen_patterns,
            "path_length_m": self.path_length_m,
            "wall_s": self.wall_s,
        }
        out["sequence"] = list(self.spec.sequence)
        if self.moving:
            out["caught"] = self.caught
            out["caught_at"] = self.caught_at
        if self.link is not None:
            out["link"] = self.link
        return out

    @classmethod
    def from_json(cls, d: dict) -> EpisodeResult:
        """An episode of result.json / episodes.json; one written before contact events were
        counted has ``collisions`` = actions in contact and no ``contact_actions``: both read
        that number."""
        return cls(spec=EpisodeSpec.from_json(d), arena_name=d["arena_name"],
                   actions=d["actions"], collisions=d["collisions"],
                   contact_actions=d.get("contact_actions", d["collisions"]),
                   finished=d["finished"],
                   stop_reason=d["stop_reason"], targets_found=tuple(d["targets_found"]),
                   found_at=tuple(d["found_at"]), patterns_used=d["patterns_used"],
                   unseen_patterns=d["unseen_patterns"], path_length_m=d["path_length_m"],
                   wall_s=d["wall_s"], caught=d.get("caught"), caught_at=d.get("caught_at"),
                   link=d.get("link"))

    def without_timing(self) -> EpisodeResult:
        """The same episode with ``wall_s`` zeroed: what a rerun must reproduce."""
        return replace(self, wall_s=0.0)


def resolve_sequence(config: ExperimentConfig, arena: Arena, text: str | None,
                     default_arena: bool) -> tuple[str, tuple[int, ...]]:
    """A sequence name of the config (P0-P3, ...), ``arena`` (the arena file's own), or a
    comma-separated list of target numbers. Default: P0 in the config's arena, else the
    arena's own sequence."""
    if text is None:
        text = "P0" if default_arena and "P0" in config.test.sequences else "arena"
    if not text.strip():
        raise ConfigError(located("--sequence", None, "empty: give a sequence name "
                                  f"({', '.join(config.test.sequences)}), arena, or target "
                                  "numbers like 1,3,5"))
    if text == "arena":
        name, ids = "arena", arena.default_sequence()
    elif text in config.test.sequences:
        name, ids = text, config.test.sequences[text]
    else:
        try:
            ids = tuple(int(v) for v in text.replace(" ", "").split(",") if v)
        except ValueError:
            raise ConfigError(located("--sequence", None, f"{text!r} is not a sequence name "
                                      f"({', '.join(config.test.sequences)}, arena) nor a list "
                                      "like 1,3,5")) from None
        name = "custom"
    known = {t.id for t in arena.targets}
    missing = [i for i in ids if i not in known]
    if not ids or missing:
        raise ConfigError(located("--sequence", text, f"targets {missing or 'none'} are not in "
                                  f"the arena {arena.name!r} (it has {sorted(known)})"))
    return name, tuple(ids)


def latest_model(config: ExperimentConfig) -> Path:
    """The model of the newest complete learn run under ``output_dir`` (its manifest says
    ``complete``: interrupted, failed, died and still running runs are passed over, and
    named when none is left)."""
    base = Path(config.output_dir)
    runs = sorted(base.glob("*-learn*/model.json")) if base.is_dir() else []
    passed: dict[str, int] = {}
    for m in reversed(runs):
        manifest = read_manifest(m.parent)
        if not manifest or manifest.get("command") != "learn":
            continue
        status = manifest.get("status")
        if status == "complete":
            return m
        passed[status] = passed.get(status, 0) + 1
    others = f"; passed over: {', '.join(f'{n} {s}' for s, n in passed.items())}" if passed else ""
    raise CnnavError(f"--policy learned needs --model RUN (no complete learn run under "
                     f"{base}/{others}; run `cnnav learn` first, or use --policy fixed|random)")


def run_episode(config: ExperimentConfig, spec: EpisodeSpec, *,
                model: ModelFile | CeilingFile | None = None,
                arena: Arena | None = None, log_path: Path | None = None,
                robot: RobotSpec | Robot | None = None,
                progress=None) -> tuple[EpisodeResult, TrajectoryRecorder]:
    """Drive one episode; returns its result and the trajectory (writes nothing but the log
    at ``log_path``).

    ``robot``: a :class:`RobotSpec` to open (default: the simulator), or an open
    :class:`~cnnav.robot.interface.Robot` to drive (left open)."""
    arena = arena or load_placed_arena(spec.arena, config.robot.body)
    kind = POLICIES[spec.policy]
    if (kind.uses_model or kind.uses_ceiling) and model is None:
        if spec.model is None:
            raise CnnavError(f"the {spec.policy} policy needs a model")
        model = (load_model(spec.model, config) if kind.uses_model
                 else load_ceiling(spec.model))
    rng = np.random.default_rng(spec.seed)
    policy = make_policy(spec.policy, config, model)
    controller = Controller(config, rng, policy, learning=False)
    known = controller.patterns.codes() if policy.uses_model else set()
    pose = arena.start_pose()
    if spec.heading_deg is not None:
        pose = Pose(pose.x, pose.y, spec.heading_deg)
    recorders = []
    t0 = time.perf_counter()
    opened = nullcontext(robot) if isinstance(robot, Robot) else make_robot(robot, config, arena)
    with opened as bot:
        reading = bot.reset(rng=rng, pose=pose, targets=list(spec.sequence))
        traj = TrajectoryRecorder(reading)
        recorders.append(traj)
        if log_path is not None:
            recorders.append(open_log(log_path, config, arena, {
                "phase": "test", "policy": spec.policy, "sequence": spec.sequence_name}))
        try:
            result = Phase(bot, controller, "test", spec.max_actions, recorders,
                           progress=progress).run(reading)
            link = bot.motion_summary() if hasattr(bot, "motion_summary") else None
            for r in recorders:  # the log holds the link's account too
                if link is not None and hasattr(r, "add_metadata"):
                    r.add_metadata("link", link)
        finally:
            for r in recorders:
                r.close()
    codes = traj.codes
    moving = spec.scenario == "moving-target"
    out = EpisodeResult(
        spec=spec,
        arena_name=arena.name,
        actions=result.actions,
        collisions=result.collisions,
        contact_actions=result.contact_actions,
        finished=result.done,
        stop_reason=result.stop_reason,
        targets_found=tuple(result.targets_found),
        found_at=tuple(result.found_at),
        patterns_used=len(set(codes)),
        unseen_patterns=len(set(codes) - known) if policy.uses_model else None,
        path_length_m=traj.path_length_m(),
        wall_s=time.perf_counter() - t0,
        error=str(result.error) if result.error is not None else None,
        caught=result.done if moving else None,
        caught_at=(result.found_at[0] + 1 if result.found_at else None) if moving else None,
        link=link,
    )
    return out, traj


def build_test_spec(config: ExperimentConfig, *, policy: str, sequence: str | None, model: Path | None,
              arena_path: str | None, heading: float | None, scenario: str) -> EpisodeSpec:
    """Check the test command's arguments and build its episode."""
    if policy not in POLICIES:
        raise ConfigError(located("--policy", None, f"{policy!r}: choose {', '.join(POLICIES)}"))
    if scenario not in SCENARIOS:
        raise ConfigError(located("--scenario", None, f"{scenario!r}: choose {', '.join(SCENARIOS)}"))
    if scenario == "moving-target":
        path = arena_path or config.test.moving_arena
    else:
        path = arena_path or config.arena
    arena = load_placed_arena(path, config.robot.body)
    if scenario == "moving-target" and arena.moving is None:
        raise ConfigError(located(path, "moving", "the moving-target scenario needs an arena "
                                  "with a `moving` section"))
    default_arena = arena_path is None and scenario == "sequence"
    name, ids = resolve_sequence(config, arena, sequence, default_arena)
    model_path = None
    if POLICIES[policy].uses_model:
        if model is not None:
            check_finished_run(model)
        model_path = resolve_model_path(model) if model is not None else latest_model(config)
        load_model(model_path, config)  # fail early on a bad file or another config
    elif POLICIES[policy].uses_ceiling:
        model_path = model if model is not None else config.ceiling.table
        if model_path is None:
            raise ConfigError(located("--model", None, "--policy ceiling needs a ceiling "
                                      "table (cnnav ceiling writes one), or ceiling.table"))
        load_ceiling(model_path)  # fail early on a bad file
    cap = config.test.moving_max_actions if scenario == "moving-target" else config.test.max_actions
    return EpisodeSpec(policy=policy, sequence_name=name, sequence=ids, arena=path,
                       seed=config.seed, heading_deg=heading,
                       model=str(model_path) if model_path else None, max_actions=cap,
                       scenario=scenario)


def write_test(run_dir: Path, arena: Arena, result: EpisodeResult,
               traj: TrajectoryRecorder) -> dict:
    """An episode's files: result.json (with the pattern runs), trajectory.png, patterns.png
    (if any action), distance.png (moving target); returns what result.json holds."""
    from cnnav.draw.trajectory import plot_distance, plot_pattern_sequence, plot_trajectory

    saved = {**result.to_json(), "pattern_runs": traj.pattern_runs()}
    atomic_write_json(run_dir / "result.json", saved)
    plot_trajectory(arena, traj, result, run_dir / "trajectory.png")
    if traj.codes:
        plot_pattern_sequence(traj.pattern_runs(), run_dir / "patterns.png")
    if result.moving:
        plot_distance(traj, result, run_dir / "distance.png")
    return saved


def run_test(config: ExperimentConfig, spec: EpisodeSpec, out: Path | None = None,
             log: bool = True, robot: RobotSpec | None = None,
             progress=None) -> tuple[Path, EpisodeResult]:
    """One test episode into a fresh run directory."""
    arena = load_placed_arena(spec.arena, config.robot.body)
    # connect first: a robot that cannot be reached leaves no run directory behind
    with make_robot(robot, config, arena) as bot, Run.create(
        config, "test", out, policy=spec.policy, sequence=spec.sequence_name, model=spec.model,
        robot=(robot or RobotSpec()).kind,
    ) as run:
        result, traj = run_episode(config, spec, arena=arena, robot=bot, progress=progress,
                                   log_path=run.path / "log.mcap" if log else None)
        bot.close()  # a robot is stopped and its link closed before the figures are drawn
        write_test(run.path, arena, result, traj)
        if result.stop_reason == "interrupted":
            run.status = "interrupted"
        if result.error is not None:
            run.status = "failed"
    if result.error is not None:
        raise CnnavError(result.error, f"what was done is saved in {run.path}")
    return run.path, result
