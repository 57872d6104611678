"""``cnnav learn``: the learning phase (SPEC §5) on the simulated robot, into a fresh run.

Targets appear one after another in a seeded random order until a stop rule (mean sigma over
the last window, targets found, or ``learning.max_actions``). The run directory receives
``model.json``, ``state.json`` (to ``--resume``), the learning-curve PNGs, ``curves.csv``,
``log.mcap`` and ``summary.json``. Ctrl-C stops cleanly: everything done so far is written
and the manifest says ``interrupted``.

Checkpoints: every ``checkpoint_every`` actions (config, default 1,000) ``model.json`` and
``state.json`` of the run so far are written, each atomically (``state.json`` names the
model it goes with by its sha256), so a run killed outright (SIGKILL, a crash) can be
continued with ``--resume`` losing at most that many actions; its manifest reads ``died``
(:func:`cnnav.runs.read_manifest`). A checkpoint at action k is byte for byte what a run
stopped at action k writes. What a resume keeps and what it cannot: README, "Checkpoints".

On the simulator with two cores or more, :func:`run_learn` hands the log and the figures to a
sidecar process on the other core (:mod:`cnnav.jobs.sidecar`): the same files, byte for
byte, about 0.9 s sooner.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterator
from contextlib import nullcontext
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from cnnav.arena import Arena, Target
from cnnav.config import ExperimentConfig, load_config
from cnnav.connect import RobotSpec, make_robot
from cnnav.errors import ConfigError, located
from cnnav.jobs.common import cores
from cnnav.jobs.sidecar import Sidecar, open_log, start_sidecar
from cnnav.jobs.statefile import STATE_FORMAT, check_state, read_state
from cnnav.model.controller import Controller
from cnnav.model.policies import LearnedPolicy
from cnnav.modelfile import ModelFile, check_model, load_model, model_text
from cnnav.phases import LearningStop, Phase, PhaseResult
from cnnav.recording.curves import CurveRecorder, Curves
from cnnav.recording.diagnostics import LearningDiagnostics, learning_diagnostics
from cnnav.robot.interface import Pose, Reading, Robot
from cnnav.robot.placement import load_placed_arena, random_free_targets
from cnnav.robot.sim import SimRobot
from cnnav.robot.targets import random_target_order
from cnnav.runs import (
    DIED,
    BackgroundWriter,
    Run,
    atomic_write_files,
    atomic_write_json,
    atomic_write_text,
    check_run_dir,
    read_manifest,
    still_running,
    strict_json,
)
from cnnav.userfiles import read_bytes

#: the learning figures, by name: a sidecar imports it, this process need not
PLOT_LEARNING = "cnnav.draw.learning:plot_learning"
#: what a sidecar imports while the loop runs (matplotlib: ~0.4 s in a fresh process;
#: drawing a made-up figure as well, to warm matplotlib's caches, measured no better)
DRAW_WARM_UP = ("cnnav.draw.learning",)
#: run_learn's sidecar pays from about this many actions (its fork against ~40 us of the
#: log's per action)
SIDECAR_ACTIONS = 1000


def _curves_csv(c: Curves) -> str:
    """curves.csv: per 100 actions; ``collisions`` = contact events, ``contact_actions`` =
    actions in contact (docs/collisions.md)."""
    w = c.windows(100)
    lines = ["start,actions,new_patterns,targets,collisions,contact_actions,mean_rf,mean_sigma"]
    for i in range(len(w["start"])):
        lines.append(f"{w['start'][i]},{w['actions'][i]},{w['new_patterns'][i]},{w['targets'][i]},"
                     f"{w['collisions'][i]},{w['contact_actions'][i]},{w['mean_rf'][i]:.6g},"
                     f"{w['mean_sigma'][i]:.6g}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class LearnState:
    """Where a learn run stopped (state.json), to ``--resume`` it: the step to go on from,
    the totals so far (``collisions``: contact events; ``contact_actions``: actions in
    contact, 0 in a state written before it was kept), the robot's pose, the active target
    and the generator's state."""

    step: int
    targets_found: int
    collisions: int
    pose: Pose
    active_target: int | None
    rng: dict
    contact_actions: int = 0
    #: where the active target is [m], when it is not one of the arena's (learning.targets:
    #: random)
    active_target_xy: tuple[float, float] | None = None
    #: the last rotation A_F [deg] (the optomotor behaviour's and RF_o's A_F(t-1))
    prev_rotation_deg: float = 0.0
    #: the bumper reflex drove the last action (the next escape turns its way)
    prev_reflex: bool = False
    #: the sigma stop rule's window and running sum (None in a state written before they
    #: were kept: the window starts empty)
    sigma_window: tuple[tuple[float, ...], float] | None = None
    #: the last reading (its sonar noise drawn): the simulator, placed back at ``pose``,
    #: goes on from it instead of reading its sonars again (None in an older state)
    reading: Reading | None = None

    def to_json(self) -> dict:
        out = {"format": STATE_FORMAT, "version": 1, "step": self.step,
               "targets_found": self.targets_found, "collisions": self.collisions,
               "contact_actions": self.contact_actions,
               "pose": {"x": self.pose.x, "y": self.pose.y, "theta_deg": self.pose.theta_deg},
               "active_target": self.active_target, "rng": self.rng,
               "prev_rotation_deg": self.prev_rotation_deg, "prev_reflex": self.prev_reflex}
        if self.active_target_xy is not None:
            out["active_target_xy"] = list(self.active_target_xy)
        if self.sigma_window is not None:
            out["sigma_window"] = list(self.sigma_window[0])
            out["sigma_sum"] = self.sigma_window[1]
        if self.reading is not None:
            out["reading"] = asdict(self.reading)
        return out

    @classmethod
    def from_json(cls, d: dict) -> LearnState:
        xy = d.get("active_target_xy")
        window = d.get("sigma_window")
        return cls(step=int(d["step"]), targets_found=int(d["targets_found"]),
                   collisions=int(d["collisions"]), pose=Pose(**d["pose"]),
                   active_target=d.get("active_target"), rng=d["rng"],
                   contact_actions=int(d.get("contact_actions", 0)),
                   active_target_xy=None if xy is None else (float(xy[0]), float(xy[1])),
                   prev_rotation_deg=float(d.get("prev_rotation_deg", 0.0)),
                   prev_reflex=bool(d.get("prev_reflex", False)),
                   sigma_window=None if window is None else (
                       tuple(float(v) for v in window), float(d["sigma_sum"])),
                   reading=_reading_from_json(d["reading"]) if "reading" in d else None)


def _reading_from_json(d: dict) -> Reading:
    """A :class:`Reading` from its ``asdict`` (JSON turned its tuples into lists)."""
    xy = d["target_xy"]
    return Reading(**{**d, "pose": Pose(**d["pose"]), "sonar": tuple(d["sonar"]),
                      "target_xy": None if xy is None else tuple(xy),
                      "targets_found": tuple(d["targets_found"])})


@dataclass(frozen=True)
class LearnWindow:
    """One window of 1,000 actions of a learn run (the last may be short). ``collisions``:
    contact events; ``contact_actions``: actions in contact (None in a summary written before
    it was kept, whose ``collisions`` were actions in contact)."""

    start: int
    actions: int
    targets: int
    collisions: int
    mean_rf: float
    new_patterns: int
    contact_actions: int | None = None


@dataclass(frozen=True)
class LearnSummary:
    """summary.json of a learn run. ``targets_found``, ``collisions`` (contact events, the
    paper's count), ``contact_actions`` (actions in contact; None in a summary written before
    it was kept): this run's; ``total_*``: with the run it resumes.
    ``mean_sigma_last_window``: what the sigma stop rule saw (None before any action).
    ``figures``: the PNGs written (empty until then). ``diagnostics``: this run's curves and
    the final model's patterns (:mod:`cnnav.recording.diagnostics`; None in a summary
    written before they existed)."""

    seed: int
    actions: int
    total_actions: int
    targets_found: int
    total_targets_found: int
    collisions: int
    patterns: int
    stop_reason: str
    mean_sigma_last_window: float | None
    per_1000_actions: tuple[LearnWindow, ...]
    wall_s: float
    actions_per_s: float | None
    figures: tuple[str, ...] = ()
    diagnostics: LearningDiagnostics | None = None
    contact_actions: int | None = None

    def to_json(self) -> dict:
        out = asdict(self)
        out["per_1000_actions"] = [asdict(w) for w in self.per_1000_actions]
        out["figures"] = list(self.figures)
        out["diagnostics"] = self.diagnostics.to_json() if self.diagnostics else None
        return out

    @classmethod
    def from_json(cls, d: dict) -> LearnSummary:
        fields = {k: d[k] for k in cls.__dataclass_fields__
                  if k not in ("diagnostics", "contact_actions")}
        fields["contact_actions"] = d.get("contact_actions")
        fields["per_1000_actions"] = tuple(LearnWindow(**w) for w in d["per_1000_actions"])
        fields["figures"] = tuple(d["figures"])
        diag = d.get("diagnostics")
        fields["diagnostics"] = LearningDiagnostics.from_json(diag) if diag else None
        return cls(**fields)


@dataclass(frozen=True)
class LearnOutcome:
    """What :func:`learn` computed: the learned model, the curves, the phase's result, the
    summary (without figures) and the state to resume from."""

    model: ModelFile
    curves: Curves
    result: PhaseResult
    summary: LearnSummary
    state: LearnState


def checkpoint_files(run_dir: Path, model: ModelFile, state: LearnState
                     ) -> list[tuple[Path, bytes]]:
    """``model.json`` and ``state.json`` of a checkpoint, the state naming the model by its
    sha256 (a kill between the two replacements leaves a state for the older model, which
    :func:`load_resume` then sees, and the newer state pending beside it)."""
    text = model_text(model).encode()
    st = {**state.to_json(), "model_sha256": hashlib.sha256(text).hexdigest()}
    # a key a line, each value compact: json's indent takes its pure-Python encoder, ten
    # times slower on the sigma window's thousand numbers
    lines = ",\n".join(f"  {strict_json(k)}: {strict_json(v)}" for k, v in st.items())
    return [(run_dir / "model.json", text), (run_dir / "state.json", f"{{\n{lines}\n}}\n".encode())]


def write_checkpoint(run_dir: Path, model: ModelFile, state: LearnState,
                     fsync: bool = True) -> None:
    """:func:`checkpoint_files`, each written atomically (synced unless not ``fsync``)."""
    atomic_write_files(checkpoint_files(run_dir, model, state), fsync=fsync)


def _state_for_model(run_dir: Path) -> dict:
    """The state that goes with the run's model.json: state.json, or, if the run was killed
    between writing the two, the state it was about to write (left pending beside it)."""
    state = read_state(run_dir / "state.json")
    want = state.get("model_sha256")
    if want is None:  # written before states named their model
        return state
    have = hashlib.sha256(read_bytes(run_dir / "model.json")).hexdigest()
    if want == have:
        return state
    for pending in sorted(run_dir.glob(".state.json.*.tmp")):
        try:
            other = read_state(pending)
        except ConfigError:
            continue
        if other.get("model_sha256") == have:
            return other
    raise ConfigError(located(run_dir / "state.json", "model_sha256", "is not that of "
                              "model.json (the two are from different checkpoints)"))


def load_resume(run_dir: Path, overrides: list[str]) -> tuple[ExperimentConfig, ModelFile,
                                                               LearnState]:
    """Config, model and state of a learn run to continue: one that ended, or one whose
    process died (from its last checkpoint); not one still running."""
    run_dir = Path(run_dir)
    check_run_dir(run_dir, "--resume")
    manifest = read_manifest(run_dir)
    if who := still_running(manifest):
        raise ConfigError(located(run_dir, None, f"still running ({who}): its model.json is "
                                  "a checkpoint; stop it first, or wait for its end"))
    for name in ("config.yaml", "model.json", "state.json"):
        if not (run_dir / name).exists():
            why = (f"it died before its first checkpoint (checkpoint_every), so no {name}"
                   if manifest and manifest.get("status") == DIED else f"no {name}")
            raise ConfigError(located(run_dir, None, f"not a resumable learn run ({why})"))
    config = load_config(run_dir / "config.yaml", overrides)
    model = load_model(run_dir / "model.json")
    check_model(model, config, run_dir / "model.json",
                hint="--resume continues with the run's own config.yaml: --set must leave "
                "these sections as they are")
    state = LearnState.from_json(_state_for_model(run_dir))
    arena = load_placed_arena(config.arena, config.robot.body)
    check_state(state, config, arena, run_dir / "state.json")
    return config, model, state


def learn(config: ExperimentConfig, *, model: ModelFile | None = None,
          state: LearnState | None = None, arena: Arena | None = None,
          robot: RobotSpec | Robot | None = None, log_path: Path | None = None,
          log_meta: dict | None = None, progress=None,
          checkpoint_dir: Path | None = None, sidecar: Sidecar | None = None) -> LearnOutcome:
    """Run the learning phase (continuing ``model`` from ``state`` if given); writes nothing
    but the log at ``log_path`` and, with ``checkpoint_dir``, a checkpoint there every
    ``config.checkpoint_every`` actions of the run (:func:`write_checkpoint`).

    ``robot``: a :class:`RobotSpec` to open (default: the simulator), or an open
    :class:`~cnnav.robot.interface.Robot` to drive (left open). ``sidecar``: the process
    that writes the log (:mod:`cnnav.jobs.sidecar`; default: this one); the checkpoints are
    written here, in a thread without a sidecar, at once beside one."""
    arena = arena or load_placed_arena(config.arena, config.robot.body)
    rng = np.random.default_rng(config.seed)
    first_step, prev_targets, prev_collisions, prev_contact, pose = 0, 0, 0, 0, None
    if state is not None:
        rng.bit_generator.state = state.rng
        first_step, pose = state.step, state.pose
        prev_targets, prev_collisions = state.targets_found, state.collisions
        prev_contact = state.contact_actions
    remaining = config.learning.max_actions - first_step
    opened = nullcontext(robot) if isinstance(robot, Robot) else make_robot(robot, config, arena)
    with opened as bot:
        controller = Controller(config, rng, LearnedPolicy(model), learning=True,
                                task=task_ground(config, arena))
        if state is not None:
            controller.step = first_step
        curves = CurveRecorder()
        recorders = [curves]
        if log_path is not None:
            recorders.append(open_log(log_path, config, arena, log_meta or {"phase": "learn"},
                                      sidecar=sidecar))
        targets = learning_targets(config, arena, rng, state)
        t0 = time.perf_counter()
        reading = bot.reset(rng=rng, pose=pose, targets=targets)
        if isinstance(bot, SimRobot) and state is not None and state.reading is not None:
            # placed back where the run was: go on from its last reading and generator state
            # (the reset drew sonar noise of its own), as if it had never stopped
            reading = state.reading
            rng.bit_generator.state = state.rng
        stop = LearningStop(config.learning, prev_targets,
                            state.sigma_window if state is not None else None)

        def state_now(result: PhaseResult) -> LearnState:
            last = result.last_reading
            return LearnState(
                step=first_step + result.actions,
                targets_found=prev_targets + len(result.targets_found),
                collisions=prev_collisions + result.collisions,
                contact_actions=prev_contact + result.contact_actions,
                pose=last.pose, active_target=last.active_target, rng=rng.bit_generator.state,
                active_target_xy=last.target_xy if config.learning.targets == "random" else None,
                prev_rotation_deg=controller.prev_rotation,
                prev_reflex=controller.prev_reflex, sigma_window=stop.window,
                reading=last)

        every = config.checkpoint_every
        # alone, the loop goes on while a checkpoint is synced. Beside a sidecar a writer
        # thread cost ~0.2 s of GIL hand-offs per run, and syncing each in the loop ~0.15 s:
        # they are written at once, not synced (a kill of this process, what they are for,
        # loses nothing the kernel has; the run's last model and state are synced). They stay
        # in this process: a killed run's checkpoint is final once it is gone
        writer = BackgroundWriter() if sidecar is None else None

        def checkpoint(rec, result: PhaseResult) -> None:
            if (rec.step + 1) % every == 0:
                model, st = controller.model(), state_now(result)  # taken now, written after
                if writer is None:
                    write_checkpoint(checkpoint_dir, model, st, fsync=False)
                else:
                    writer.submit(lambda: checkpoint_files(checkpoint_dir, model, st))

        try:
            result = Phase(bot, controller, "learn", remaining, recorders, stop=stop,
                           progress=progress, first_step=first_step,
                           checkpoint=checkpoint if checkpoint_dir and every else None,
                           prev_rotation_deg=state.prev_rotation_deg if state else 0.0,
                           prev_reflex=state.prev_reflex if state else False).run(reading)
        finally:
            for r in recorders:
                r.close()
            if writer is not None:
                writer.close()
        wall = time.perf_counter() - t0
    new_state = state_now(result)
    c = curves.curves()
    w = c.windows(1000)
    model_out = controller.model()
    mean_sigma = stop.mean_sigma
    summary = LearnSummary(
        seed=config.seed,
        actions=result.actions,
        total_actions=new_state.step,
        targets_found=len(result.targets_found),
        total_targets_found=new_state.targets_found,
        collisions=result.collisions,
        contact_actions=result.contact_actions,
        patterns=len(controller.patterns),
        stop_reason=result.stop_reason,
        # what the sigma stop rule saw: the used patterns' sigma after their decay
        mean_sigma_last_window=mean_sigma if np.isfinite(mean_sigma) else None,
        per_1000_actions=tuple(
            LearnWindow(start=int(w["start"][i]), actions=int(w["actions"][i]),
                        targets=int(w["targets"][i]), collisions=int(w["collisions"][i]),
                        contact_actions=int(w["contact_actions"][i]),
                        mean_rf=float(w["mean_rf"][i]), new_patterns=int(w["new_patterns"][i]))
            for i in range(len(w["start"]))),
        wall_s=wall,
        actions_per_s=result.actions / wall if wall > 0 else None,
        diagnostics=learning_diagnostics(c, model_out),
    )
    return LearnOutcome(model=model_out, curves=c, result=result, summary=summary,
                        state=new_state)


def write_learn(run_dir: Path, outcome: LearnOutcome, figures: bool = True,
                figure_processes: int = 1, sidecar: Sidecar | None = None) -> LearnSummary:
    """A learn run's files: model.json and state.json (:func:`write_checkpoint`), curves.csv,
    the figures (unless not ``figures``; drawn by ``figure_processes`` processes, in
    ``sidecar`` if given, while this one writes the rest), summary.json; returns the summary
    with its figures."""
    args = (outcome.curves, run_dir, outcome.summary.diagnostics)
    # in the sidecar, where matplotlib is imported already, while this process writes
    ticket = (sidecar.submit(PLOT_LEARNING, *args, processes=figure_processes)
              if figures and sidecar is not None else None)
    write_checkpoint(run_dir, outcome.model, outcome.state)
    atomic_write_text(run_dir / "curves.csv", _curves_csv(outcome.curves))
    made = ()
    if ticket is not None:
        made = tuple(p.name for p in sidecar.result(ticket))
    elif figures:
        from cnnav.draw.learning import plot_learning

        made = tuple(p.name for p in plot_learning(*args, processes=figure_processes))
    summary = replace(outcome.summary, figures=made)
    atomic_write_json(run_dir / "summary.json", summary.to_json())
    return summary


def run_learn(config: ExperimentConfig, out: Path | None = None, resume: Path | None = None,
              resume_overrides: list[str] | None = None, progress=None,
              log: bool = True, robot: RobotSpec | None = None,
              sidecar: bool | None = None) -> tuple[Path, LearnSummary]:
    """Run the learning phase (on the simulator unless ``robot`` says otherwise) into a fresh
    run directory; returns the directory and the summary. ``sidecar``: write the log and draw
    the figures in a forked process on the spare core
    (:mod:`cnnav.jobs.sidecar`); default (None): on the simulator, with two cores or more,
    for a run of ``SIDECAR_ACTIONS`` actions or more."""
    model, state = None, None
    if resume is not None:
        config, model, state = load_resume(resume, resume_overrides or [])
    arena = load_placed_arena(config.arena, config.robot.body)
    first_step = state.step if state is not None else 0
    if config.learning.max_actions - first_step <= 0:
        raise ConfigError(located(resume, "learning.max_actions",
                                  f"the run already did {first_step} actions; raise it with "
                                  "--set learning.max_actions=N to continue"))
    extra = {"resumed_from": str(resume) if resume else None, "first_step": first_step,
             "robot": (robot or RobotSpec()).kind}
    if resume is not None:  # e.g. died: the run resumed from its last checkpoint
        extra["resumed_from_status"] = (read_manifest(resume) or {}).get("status")
    remaining = config.learning.max_actions - first_step
    if sidecar is None:  # not for a robot: a forked process would hold its link too
        sidecar = (robot is None or robot.kind == "sim") and remaining >= SIDECAR_ACTIONS
    # connect first: a robot that cannot be reached leaves no run directory behind
    with (make_robot(robot, config, arena) as bot,
          Run.create(config, "learn", out, **extra) as run,
          (start_sidecar(warm=DRAW_WARM_UP) if sidecar else None) or nullcontext() as side):
        outcome = learn(config, model=model, state=state, arena=arena, robot=bot,
                        log_path=run.path / "log.mcap" if log else None,
                        log_meta={"phase": "learn", **extra}, progress=progress,
                        checkpoint_dir=run.path, sidecar=side)
        bot.close()  # a robot is stopped and its link closed before the figures are drawn
        # the figures on two cores (0.85 -> 0.5 s): the run's last step, nothing else runs
        summary = write_learn(run.path, outcome, figure_processes=min(2, cores()),
                              sidecar=side)
        result = outcome.result
        if result.interrupted:
            run.status = "interrupted"
        if result.error is not None:
            run.status = "failed"
    if result.error is not None:
        raise type(result.error)(*result.error.problems,
                                 f"what was done is saved in {run.path}") from None
    return run.path, summary


def task_ground(config: ExperimentConfig, arena: Arena):
    """The task reward's ground truth for ``learning.signal: task`` (the geodesic distance
    field of the arena: :class:`cnnav.robot.geodesic.GeodesicField`); None for ``drf``."""
    if config.learning.signal != "task":
        return None
    from cnnav.robot.geodesic import GeodesicField

    return GeodesicField(arena)


def learning_targets(config: ExperimentConfig, arena: Arena, rng: np.random.Generator,
                     state: LearnState | None = None) -> Iterator[int | Target]:
    """The endless target sequence of a learning run (config ``learning.targets``): a random
    order over the arena's targets, or targets at random free points; a resumed run
    (``state``) first goes on to the target it was heading for."""
    first = None
    if config.learning.targets == "random":
        start = 1 if state is None or state.active_target is None else state.active_target + 1
        rest = random_free_targets(arena, config.learning.target_clearance_m, rng, start)
        if state is not None and state.active_target_xy is not None:
            x, y = state.active_target_xy
            first = Target(id=state.active_target, x=x, y=y, radius=arena.targets[0].radius)
    else:
        first = state.active_target if state is not None else None
        rest = random_target_order(tuple(t.id for t in arena.targets), rng, prev=first)
    return rest if first is None else _prepend(first, rest)


def _prepend(first, rest):
    yield first
    yield from rest
