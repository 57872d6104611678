"""``cnnav compare``: the paper's evaluation (§4.3) in one command, over several seeds.

Per seed: a learning run (unless ``--model`` is given), then random, fixed and learned on the
sequences P0-P3 in the learning arena (Tables 2-3) and fixed and learned from ten initial
headings in the second arena (Table 4) and, the same protocol, in the third arena
(``test.third_arena``, Table 5: generalisation; none when it is null). Everything runs in parallel (``--jobs`` processes,
or Ray: :mod:`cnnav.jobs.executor`); the learned tests of a seed start as soon as its learning
ends. The tasks return their results and this process writes every file (but the learning
logs of ``--logs``, which the workers stream into the run directory).

Outputs in the run directory: ``table2.*`` ... ``table5.*`` (Markdown, CSV, JSON),
``tables.md`` (all of them), ``episodes.json`` (every episode), ``summary.json``, figures
(``actions.png``, ``collisions.png``: mean and 95 % CI per sequence and policy;
``fig8_P0.png``, ``fig9_second_arena.png`` and ``third_arena.png``: a trajectory per policy;
``table4.png``, ``table5.png``), ``learning.*`` (the learning runs' diagnostics, one row per
seed) and ``learn/seed-N/`` with each learning run.

``--baselines sac,ppo,...`` adds, per seed, a training run of each deep-RL baseline in the
learning arena with the motor map's budget (``baseline/NAME-seed-N/``,
:mod:`cnnav.jobs.baseline`) and its columns to Tables 2-5 and the figures: the same episodes,
seeds, caps and CIs, played with the policy's deterministic action (NAME) and with actions
sampled from it (NAME-stoch; ``baseline.evaluation``). ``learned-task`` adds the motor map
learning from the task reward (``learning.signal: task``, ``learn-task/seed-N/``).
``baselines.md`` reports the training runs (wall times and where they went), every column's
learner, reward, action and observation with its results over P0-P3, the 2 x 2 of learner
(motor map, SAC) and reward (DRF, task), and the reflex-weight ablation;
``learning_curve.*`` the learners' P0-P3 test actions against their training actions
(``baseline.curve_points``).
"""

from __future__ import annotations

import signal
from dataclasses import replace
from pathlib import Path

from cnnav.config import ExperimentConfig
from cnnav.connect import RobotSpec
from cnnav.errors import CnnavError
from cnnav.evaluation import (
    HEADING_ORDER,
    MOTOR_MAP_BASELINES,
    POLICY_ORDER,
    STOCHASTIC,
    curve_steps,
)
from cnnav.jobs.baseline_report import learning_curves
from cnnav.jobs.diagnostics import write_learning_table
from cnnav.jobs.executor import Interrupted, check_executor, make_executor, stop_signals
from cnnav.jobs.learn import LearnOutcome, LearnSummary, learn, write_learn
from cnnav.jobs.report import (
    CompareSummary,
    LearnedSeed,
    heading_tables,
    write_report,
)
from cnnav.jobs.test import EpisodeResult, EpisodeSpec, check_finished_run, run_episode
from cnnav.model.policies import POLICIES
from cnnav.modelfile import (
    CEILING_SECTIONS,
    CeilingFile,
    ModelFile,
    ceiling_digest,
    load_ceiling,
    load_model,
    resolve_model_path,
)
from cnnav.recording.trajectory import TrajectoryRecorder
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import Run, now

#: the compared policies that test a learned model (they wait for their seed's learning run)
MODEL_POLICIES = tuple(p for p in POLICY_ORDER if POLICIES[p].uses_model)


# --------------------------------------------------------------------------- worker tasks
def learn_task(config: ExperimentConfig, log_path: str | None,
               robot: RobotSpec | None, checkpoint_dir: str | None = None) -> LearnOutcome:
    """A seed's learning run; returns what it learned (the parent writes its files; only the
    log, with ``log_path``, and the checkpoints, in ``checkpoint_dir``, are written by the
    worker)."""
    return learn(config, robot=robot, log_path=Path(log_path) if log_path else None,
                 log_meta={"phase": "learn", "robot": (robot or RobotSpec()).kind},
                 checkpoint_dir=Path(checkpoint_dir) if checkpoint_dir else None)


def baseline_task(config: ExperimentConfig, name: str, steps: int | None, snapshots=()):
    """A seed's baseline training run (:func:`cnnav.rl.baseline.train_baseline`, keeping the
    models after the ``snapshots`` actions); returns its
    :class:`~cnnav.rl.baseline.BaselineOutcome` (the parent writes its files)."""
    from cnnav.rl.baseline import train_baseline

    return train_baseline(config, name, steps, snapshots=snapshots)


def baseline_episode_task(config: ExperimentConfig, spec: EpisodeSpec, model_zip: bytes,
                          keep_traj: bool) -> tuple[EpisodeResult, TrajectoryRecorder | None]:
    """A baseline's episode (:func:`cnnav.rl.baseline.baseline_episode`)."""
    from cnnav.rl.baseline import baseline_episode

    return baseline_episode(config, spec, model_zip, keep_traj)


def episode_task(config: ExperimentConfig, spec: EpisodeSpec,
                 model: ModelFile | CeilingFile | None,
                 keep_traj: bool, robot: RobotSpec | None
                 ) -> tuple[EpisodeResult, TrajectoryRecorder | None]:
    """The episode's result (``model``: the learned policy's content), and its trajectory if
    ``keep_traj`` (for the figures)."""
    result, traj = run_episode(config, spec, model=model, robot=robot)
    if result.error is not None:
        raise CnnavError(f"{spec.policy} {spec.sequence_name}: {result.error}")
    return result, traj if keep_traj else None


# --------------------------------------------------------------------------- the plan
def compared_policies(config: ExperimentConfig) -> tuple[str, ...]:
    """The policies a compare (and a sweep's task) tests: the paper's three, and the ceiling
    when ``ceiling.table`` names one."""
    return POLICY_ORDER + (("ceiling",) if config.ceiling.table is not None else ())


def episode_specs(config: ExperimentConfig, seed: int, model: str | None,
                  policies=None, oracles: dict[str, str] | None = None) -> list[EpisodeSpec]:
    """The episodes of one seed: the Tables 2-3 sequences, then per heading table (Table 4 in
    the second arena, Table 5 in the third: :func:`~cnnav.jobs.report.heading_tables`) the
    arena's own sequence from every heading, its ``sequence_name`` the table's. ``model``:
    the learned policy's file; ``policies``: default :func:`compared_policies` (the ceiling
    drives ``ceiling.table``); ``oracles``: the oracle's table per heading table (the oracle
    drives only those)."""
    policies = compared_policies(config) if policies is None else policies
    ceiling = config.ceiling.table
    specs = []
    tables = [(t.name, path, load_placed_arena(path, config.robot.body).default_sequence())
              for t, path in heading_tables(config)]
    cap = config.test.max_actions
    for policy in policies:
        kind = POLICIES.get(policy)
        m = (model if kind is not None and kind.uses_model
             else ceiling if kind is not None and kind.uses_ceiling else None)
        if policy != "oracle":
            for name, ids in config.test.sequences.items():
                specs.append(EpisodeSpec(policy=policy, sequence_name=name, sequence=ids,
                                         arena=config.arena, seed=seed, model=m,
                                         max_actions=cap))
        if policy not in HEADING_ORDER:
            continue
        for name, path, sequence in tables:
            if policy == "oracle":
                if name not in (oracles or {}):
                    continue
                m = oracles[name]
            for h in config.test.headings_deg:
                specs.append(EpisodeSpec(policy=policy, sequence_name=name,
                                         sequence=sequence, arena=path, seed=seed,
                                         heading_deg=float(h), model=m, max_actions=cap))
    return specs


def search_oracles(config: ExperimentConfig, run_dir: Path, jobs, executor, address,
                   figures: bool, progress=None) -> dict[str, str]:
    """The oracle of every heading table: a ceiling search in its own arena (Table 4's
    protocol, :func:`cnnav.jobs.ceiling.search_ceiling`), written to
    ``oracle/<table>/ceiling.json``; returns the files by table. A Ctrl-C during a search
    ends the compare (:class:`~cnnav.jobs.executor.Interrupted`)."""
    from cnnav.jobs.ceiling import protocol, search_ceiling, write_ceiling

    out = {}
    for t, arena in heading_tables(config):
        bar = (lambda d, n, w, name=t.name: progress(d, n, f"oracle {name}: {w}")
               ) if progress else None
        result = search_ceiling(config, protocol(config, "headings", arena), jobs=jobs,
                                executor=executor, address=address, progress=bar)
        folder = run_dir / "oracle" / t.name
        write_ceiling(folder, result, figures)
        if result.interrupted:
            raise Interrupted(result.interrupted)
        out[t.name] = str(folder / "ceiling.json")
    return out


def baseline_columns(config: ExperimentConfig, baselines) -> tuple[str, ...]:
    """The compare columns of ``baselines``: learned-task's own, each deep-RL baseline's
    per ``baseline.evaluation``."""
    from cnnav.rl.baseline import evaluation_columns

    return tuple(c for b in baselines for c in (
        (b,) if b in MOTOR_MAP_BASELINES else evaluation_columns(config, b)))


#: a training action's share of the work against a learning action's (the progress bar's
#: estimate: SAC ~ 8 ms, PPO ~ 1 ms, the motor map ~ 0.2 ms per action here)
TRAINING_COST = {"sac": 40, "ppo": 5}


def training_units(name: str, steps: int, learn_units: int) -> int:
    """A baseline's training run in units of work (:data:`TRAINING_COST`)."""
    if name in MOTOR_MAP_BASELINES:
        return learn_units
    return steps * TRAINING_COST[name.split("-")[0]]


def task_config(config: ExperimentConfig) -> ExperimentConfig:
    """``config`` with the motor map learning from the task reward (learned-task)."""
    return config.model_copy(update={"learning": config.learning.model_copy(
        update={"signal": "task"})})


def curve_plan(config: ExperimentConfig, learning: bool, motor, sb3, b_units: int
               ) -> dict[str, tuple[int, ...]]:
    """The learning curve's points below each learner's budget: per learner column, the
    training actions after which it is tested on P0-P3 (its final model is the compare's
    own column); the motor map's (learned, if ``learning``, and learned-task) at shares of
    ``learning.max_actions``, the baselines' at shares of ``b_units``. Empty without a
    baseline or with ``baseline.curve_points`` below 2."""
    points = config.baseline.curve_points
    if not (motor or sb3) or points < 2:
        return {}
    own = curve_steps(config.learning.max_actions, points)[:-1]
    plan = {"learned": own} if learning else {}
    plan.update({m: own for m in motor})
    plan.update({b: curve_steps(b_units, points)[:-1] for b in sb3})
    return plan


def motor_summary(summary: LearnSummary, signal: str) -> dict:
    """A motor-map learning run as a row of the baselines' training table."""
    return {"baseline": "motor map", "algorithm": "motor map", "seed": summary.seed,
            "budget_actions": summary.actions, "actions": summary.actions,
            "training_wall_s": summary.wall_s, "targets_found": summary.targets_found,
            "collisions": summary.collisions, "reward": signal}


#: seconds an interrupted compare waits for the running tasks to stop after their current
#: action (a learning run then saves its model so far)
GRACE_S = 20.0
#: the most seeds of a compare (or a sweep's cell), and episodes of a compare: each seed is
#: a learning run of seconds; 10^12 seeds grew to 4.5 GB before the first was run
MAX_SEEDS = 1000
MAX_EPISODES = 100_000


def run_compare(config: ExperimentConfig, *, model: Path | None = None, seeds: int = 5,
                jobs: int | None = None, out: Path | None = None, log: bool = False,
                progress=None, robot: RobotSpec | None = None, executor: str = "local",
                address: str | None = None, figures: bool = True, baselines=(),
                baseline_steps: int | None = None,
                oracle: bool = False) -> tuple[Path, CompareSummary]:
    """Learn (unless ``model``), test, tabulate and plot; returns the run dir and summary.

    The ceiling table of ``ceiling.table`` (searched once in the learning arena, ``cnnav
    ceiling``) drives the ceiling column of every table; ``oracle`` first searches a table
    in each heading table's own arena (Table 4's protocol, validation seeds:
    :mod:`cnnav.jobs.ceiling`) into ``oracle/<table>/`` and adds its column there.

    ``executor``: local (``jobs`` processes), inline or ray (see
    :mod:`cnnav.jobs.executor`); with a real robot (p3at, mobilesim), or local with ``jobs``
    1, everything runs one after the other in this process. ``baselines``: names of
    :data:`~cnnav.evaluation.BASELINE_ORDER` to train per seed (``baseline_steps`` actions,
    default ``baseline.steps``, else ``learning.max_actions``) and test beside the policies
    (simulator only). ``figures``: False writes the
    tables and no PNG (nor the learning runs' figures). SIGINT and SIGTERM stop the workers,
    keep what finished and write its tables; the summary's ``interrupted`` says which."""
    warnings: list[str] = []
    if not 1 <= seeds <= MAX_SEEDS:
        raise CnnavError(f"--seeds: must be in 1..{MAX_SEEDS:,} (got {seeds:,})")
    if jobs is not None and jobs < 1:
        raise CnnavError(f"--jobs: must be at least 1 (got {jobs})")
    # a real robot is one: run everything in this process, one task after the other
    if robot is not None and not robot.simulated:
        if executor == "ray":
            raise CnnavError(f"--executor ray: not with --robot {robot.kind} (one robot, here)")
        executor = "inline"
    elif executor == "local" and jobs == 1:
        executor = "inline"
    check_executor(executor, jobs, address)
    sb3: tuple[str, ...] = ()
    motor: tuple[str, ...] = ()
    b_units = 0
    if baselines:
        from cnnav.rl.baseline import budget, check_baselines

        baselines = check_baselines(baselines)
        if robot is not None and not robot.simulated:
            raise CnnavError(f"--baselines: the simulator only (not --robot {robot.kind})")
        if model is not None and "learned-task" in baselines:
            raise CnnavError("--baselines learned-task: not with --model (it learns, per seed, "
                             "from the task reward)")
        motor = tuple(b for b in baselines if b in MOTOR_MAP_BASELINES)
        sb3 = tuple(b for b in baselines if b not in MOTOR_MAP_BASELINES)
        b_units = budget(config, baseline_steps, "--baseline-steps")
    if executor == "ray" and log:
        raise CnnavError("--logs: not with --executor ray (the workers would write the logs "
                         "on their own disks)")
    model_path, model_file = None, None
    if model is not None:
        check_finished_run(model)
        model_path = str(resolve_model_path(model))
        model_file = load_model(model_path, config)
    ceiling_path, contents = config.ceiling.table, {}
    policies = compared_policies(config)
    if ceiling_path is not None:
        contents["ceiling"] = load_ceiling(ceiling_path)
        if contents["ceiling"].settings_digest != ceiling_digest(config):
            warnings.append(f"the ceiling table {ceiling_path} was searched with other "
                            f"{', '.join(CEILING_SECTIONS)} settings than this config's: "
                            "`cnnav ceiling` searches one for them")
    seed_list = [config.seed + i for i in range(seeds)]
    # work estimate: a learning run ~ max_actions, an episode ~ its cap / 4
    learn_units = config.learning.max_actions
    ep_units = max(1, config.test.max_actions // 4)
    kind = (robot or RobotSpec()).kind
    n_eps = len(episode_specs(config, seed_list[0], model_path))
    total = len(seed_list) * n_eps * ep_units + (0 if model_path else len(seed_list) * learn_units)
    plan = curve_plan(config, model_path is None, motor, sb3, b_units)
    n_b = n_curve = 0
    if baselines:
        n_b = len(episode_specs(config, seed_list[0], None, baseline_columns(config, baselines)))
        n_curve = sum(len(v) for v in plan.values()) * len(config.test.sequences)
        total += len(seed_list) * (n_b * ep_units + n_curve * ep_units
                                   + sum(training_units(b, b_units, learn_units)
                                         for b in baselines)
                                   + sum(sum(v) for k, v in plan.items() if k in POLICIES))
    n_all = n_eps + n_b + n_curve
    if len(seed_list) * n_all > MAX_EPISODES:
        raise CnnavError(f"compare: {len(seed_list) * n_all:,} episodes ({seeds:,} "
                         f"seeds x {n_all:,}); at most {MAX_EPISODES:,} (fewer --seeds, "
                         "test.headings_deg, test.sequences or baseline.curve_points)")
    with Run.create(config, "compare", out, seeds=seed_list, model=model_path,
                    robot=kind, executor=executor, baselines=list(baselines),
                    baseline_steps=baseline_steps) as run, stop_signals() as got:
        episodes: list[EpisodeResult] = []
        trajectories: dict[tuple[str, str], TrajectoryRecorder] = {}
        learned: dict[int, LearnedSeed] = {}
        learn_runs: dict[tuple[str, int], Run] = {}
        baseline_runs: dict[tuple[str, int], Run] = {}
        trained: dict[str, dict[int, dict]] = {b: {} for b in baselines}
        curve_eps: dict[str, dict[int, list[EpisodeResult]]] = {}
        failure: CnnavError | None = None
        done = {"units": 0, "stopped": False}
        fresh = tuple(p for p in policies if not POLICIES[p].uses_model)
        oracles: dict[str, str] = {}  # filled by the searches, before any task
        ex = make_executor(executor, jobs, address)
        panelled = [t.name for t, _ in heading_tables(config)]

        def keep_traj(seed, spec) -> bool:
            return (figures and seed == seed_list[0] and not spec.policy.endswith(STOCHASTIC)
                    and spec.sequence_name in ("P0", *panelled)
                    and spec.heading_deg in (None, config.test.headings_deg[0]))

        def submit_episodes(seed, policies, m_path, m, curve=None):
            for spec in episode_specs(config, seed, m_path, policies, oracles):
                if curve is not None and spec.sequence_name not in config.test.sequences:
                    continue  # a learning curve's point: P0-P3 only
                keep = curve is None and keep_traj(seed, spec)
                kind = POLICIES[spec.policy]
                content = (m if kind.uses_model else contents.get(
                    f"oracle:{spec.sequence_name}" if spec.policy == "oracle"
                    else spec.policy))
                key = ("episode", seed, ep_units) if curve is None else (
                    "curve", seed, ep_units, spec.policy, curve)
                ex.submit(key, episode_task, config.model_copy(update={"seed": seed}), spec,
                          content, keep, robot)

        def submit_baseline_episodes(seed, name, model_zip, curve=None):
            from cnnav.rl.baseline import evaluation_columns

            cols = evaluation_columns(config, name) if curve is None else (name,)
            for spec in episode_specs(config, seed, None, cols):
                if curve is not None and spec.sequence_name not in config.test.sequences:
                    continue
                key = ("episode", seed, ep_units) if curve is None else (
                    "curve", seed, ep_units, name, curve)
                ex.submit(key, baseline_episode_task, config.model_copy(update={"seed": seed}),
                          spec, model_zip, curve is None and keep_traj(seed, spec))

        def take(key, res, late=False):
            """One finished task; returns False when it was interrupted."""
            what, seed, units = key[:3]
            done["units"] += units
            if progress:
                progress(done["units"], total, f"{what} seed {seed}")
            if what == "baseline":
                from cnnav.jobs.baseline import write_baseline

                name = key[3]
                brun = baseline_runs.pop((name, seed))
                cfg = config.model_copy(update={"seed": seed})
                with brun:  # its manifest's end, also when its files cannot be written
                    trained[name][seed] = write_baseline(brun.path, cfg, res, figures)
                if not late:
                    submit_baseline_episodes(seed, name, res.model_zip)
                    for step, zip_ in sorted(res.snapshots.items()):
                        submit_baseline_episodes(seed, name, zip_, curve=step)
                return True
            if what in ("learn", "learn-task"):
                lrun = learn_runs.pop((what, seed))
                with lrun:  # its manifest's end, also when its files cannot be written
                    if res.result.interrupted:
                        lrun.status = "interrupted"
                    summary = write_learn(lrun.path, res, figures)
                path = str(lrun.path / "model.json")
                if what == "learn":
                    learned[seed] = LearnedSeed(model=path, summary=summary)
                else:
                    trained["learned-task"][seed] = motor_summary(summary, "task")
                if res.result.interrupted:
                    return False
                if not late:
                    pol = MODEL_POLICIES if what == "learn" else ("learned-task",)
                    submit_episodes(seed, pol, path, res.model)
                return True
            if what == "curve-learn":
                if res.result.interrupted:
                    return False
                if not late:
                    submit_episodes(seed, (key[3],), None, res.model, curve=key[4])
                return True
            result, traj = res
            if result.stop_reason == "interrupted":
                return False
            if what == "curve":
                curve_eps.setdefault(key[3], {}).setdefault(key[4], []).append(result)
                return True
            episodes.append(result)
            if traj is not None:
                trajectories[(result.spec.policy, result.spec.sequence_name)] = traj
            return True

        def submit_learn(what, seed, cfg, folder):
            lrun = Run.create(cfg, "learn", run.path / folder / f"seed-{seed}",
                              resumed_from=None, first_step=0, robot=kind)
            learn_runs[(what, seed)] = lrun
            # Ray's workers would write on their own disks
            ex.submit((what, seed, learn_units), learn_task, cfg,
                      str(lrun.path / "log.mcap") if log else None, robot,
                      None if executor == "ray" else str(lrun.path))

        if progress:
            progress(0, total, "starting")
        try:
            with ex:
                try:
                    if oracle:
                        oracles.update(search_oracles(config, run.path, jobs, executor,
                                                      address, figures, progress))
                        contents.update({f"oracle:{n}": load_ceiling(p)
                                         for n, p in oracles.items()})
                    for name in sb3:  # the longest tasks first
                        for seed in seed_list:
                            cfg = config.model_copy(update={"seed": seed})
                            brun = Run.create(cfg, "baseline",
                                              run.path / "baseline" / f"{name}-seed-{seed}",
                                              baseline=name, steps=b_units)
                            baseline_runs[(name, seed)] = brun
                            ex.submit(("baseline", seed, training_units(name, b_units,
                                                                         learn_units), name),
                                      baseline_task, cfg, name, baseline_steps,
                                      plan.get(name, ()))
                    for seed in seed_list:
                        cfg = config.model_copy(update={"seed": seed})
                        if model_path is None:
                            submit_learn("learn", seed, cfg, "learn")
                            submit_episodes(seed, fresh + tuple(oracles and ("oracle",)),
                                            None, None)
                        else:
                            submit_episodes(seed, policies + tuple(oracles and ("oracle",)),
                                            model_path, model_file)
                        if "learned-task" in motor:
                            submit_learn("learn-task", seed, task_config(cfg), "learn-task")
                        for learner in (p for p in plan if p in POLICIES):
                            for step in plan[learner]:
                                c = task_config(cfg) if learner == "learned-task" else cfg
                                c = c.model_copy(update={"learning": c.learning.model_copy(
                                    update={"max_actions": step})})
                                ex.submit(("curve-learn", seed, step, learner, step),
                                          learn_task, c, None, robot, None)
                    for key, res in ex.as_completed():
                        if not take(key, res):
                            raise Interrupted(got["signal"] or signal.SIGINT)
                except KeyboardInterrupt as exc:
                    run.status = "interrupted"
                    got["signal"] = got["signal"] or getattr(exc, "signum", None)
                    for key, res in ex.interrupt(GRACE_S):
                        take(key, res, late=True)
                except CnnavError as exc:  # a lost robot link: keep what was done, report
                    ex.cancel()
                    run.status, failure = "failed", exc
        finally:
            for lrun in [*learn_runs.values(), *baseline_runs.values()]:  # never came back
                lrun.write_manifest(run.status or "failed", ended=now())
        if learned and baselines:  # the motor map's own training, beside the baselines'
            trained = {"learned": {s: motor_summary(x.summary, config.learning.signal)
                                   for s, x in learned.items()}} | trained
        curves = learning_curves(config, episodes, curve_eps, plan, b_units) if plan else None
        summary = write_report(run.path, config, episodes, trajectories, learned, seed_list,
                               model_path, figures=figures, baselines=trained,
                               notes=warnings, curves=curves)
        write_learning_table(run.path, {s: x.summary for s, x in learned.items()})
        if run.status == "interrupted":
            summary = replace(summary, interrupted=got["signal"] or signal.SIGINT)
    if failure is not None:
        raise CnnavError(*failure.problems, f"partial results are saved in {run.path}")
    return run.path, summary
