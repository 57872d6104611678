"""Every bad input is one line naming the culprit, exit 2, no traceback, nothing written.

One table of bad config files, ``--set`` overrides, arenas, model files, ``--out`` paths,
arguments, MCAP files and robot addresses, run in-process (``CliRunner``) in a directory of
prepared files; each case checks the exit code, the one ``error:`` line and its culprit, and
that the directory tree (names, sizes, modes, modification times) is as it was. Every case
fails before any work: none learns, drives or draws.
"""

from __future__ import annotations

import json
import os
import shlex
from pathlib import Path

import numpy as np
import pytest
from runner import tree
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.config import ExperimentConfig
from cnnav.jobs.learn import LearnState
from cnnav.modelfile import ModelFile, SensingState, save_model
from cnnav.robot.interface import Pose

ARENA = """\
name: tiny
bounds: {xmin: 0.0, ymin: 0.0, xmax: 4.0, ymax: 4.0}
walls:
  - points: [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
    closed: true
targets:
  - {id: 1, x: 3.0, y: 3.0, radius: 0.4}
starts:
  H: {x: 1.0, y: 1.0, theta_deg: 0.0}
start: H
sequence: [1]
"""

#: name -> file text of the prepared directory (``{dir}``: its absolute path)
FILES = {
    "configs/default.yaml": "seed: 0\n",
    "missing_arena.yaml": "arena: nowhere/arena.yaml\n",
    "unknown_arena.yaml": "arena: no_such_arena\n",
    "bad_third.yaml": "test:\n  third_arena: nope.yaml\n",
    "syntax.yaml": "rdcnn: [1, 2\n",
    "list.yaml": "- 1\n- 2\n",
    "unknown_key.yaml": "rdcnn:\n  wrong: 1\n",
    "wrong_type.yaml": "rdcnn:\n  dt: fast\n",
    "range.yaml": "rdcnn:\n  dt: 0\n",
    "inf.yaml": "rdcnn:\n  t_max: .inf\n",
    "nan.yaml": "rdcnn:\n  mu: .nan\n",
    "euler.yaml": "rdcnn:\n  integrator: euler\n",
    "arena.yaml": ARENA,
    "arena_syntax.yaml": "bounds: {xmin: 0\n",
    "arena_key.yaml": ARENA + "colour: red\n",
    "arena_nan.yaml": ARENA.replace("theta_deg: 0.0", "theta_deg: .nan"),
    "not_json.json": "{model",
    "list.json": "[1, 2]\n",
    "format.json": '{"format": "other", "version": 2, "sensing": {"theta": '
                   + str([[0.0]] * 6) + "}}\n",
    "nan_model.json": None,  # written by the fixture: NaN in theta
    "notes.txt": "not an mcap file\n",
    "empty.mcap": "",
    "keep.png": "an existing file that must stay as it is\n",
    "full/result.json": "{}\n",
    # YAML that expands, repeats a key, nests without end (issue 26)
    "bomb.yaml": "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{n}: &{n} [{', '.join([f'*{p}'] * 9)}]\n" for p, n in zip("abcdefgh", "bcdefghi", strict=True)),
    "dup.yaml": "seed: 1\nrdcnn:\n  dt: 0.1\n  dt: 0.2\n",
    "deep.yaml": "a: " + "[" * 40 + "]" * 40 + "\n",
    "bool_int.yaml": "learning:\n  max_actions: true\n",
    "no_sequences.yaml": "test:\n  sequences: {}\n",
    "missing_target.yaml": "test:\n  sequences: {P9: [1, 99]}\n",
    "big_arena.yaml": ARENA.replace("xmax: 4.0, ymax: 4.0", "xmax: 600.0, ymax: 600.0"),
    "far_arena.yaml": ARENA.replace("xmax: 4.0", "xmax: 1.0e+308"),
    "cutmanifest/manifest.json": '{"command": "le',
}

#: (id, argv, culprit that the one error line must name)
CASES = [
    # config files
    ("config-missing", ["config", "validate", "none.yaml"], "none.yaml: file not found"),
    ("config-dir", ["config", "validate", "full"], "full: not a file"),
    ("config-syntax", ["config", "validate", "syntax.yaml"], "syntax.yaml: line 2"),
    ("config-list", ["config", "validate", "list.yaml"], "list.yaml: the top level"),
    ("config-unknown-key", ["config", "validate", "unknown_key.yaml"],
     "unknown_key.yaml: rdcnn.wrong: unknown key"),
    ("config-type", ["config", "validate", "wrong_type.yaml"], "wrong_type.yaml: rdcnn.dt:"),
    ("config-range", ["config", "validate", "range.yaml"], "range.yaml: rdcnn.dt:"),
    ("config-inf", ["config", "validate", "inf.yaml"], "inf.yaml: rdcnn.t_max: Input should be a finite number"),
    ("config-nan", ["config", "validate", "nan.yaml"], "nan.yaml: rdcnn.mu: Input should be a finite number"),
    ("config-euler-dt", ["config", "validate", "euler.yaml"], "euler.yaml: rdcnn: dt"),
    ("config-arena-missing", ["config", "validate", "missing_arena.yaml"],
     "nowhere/arena.yaml: file not found"),
    ("config-arena-unknown", ["config", "validate", "unknown_arena.yaml"], "no_such_arena"),
    ("config-third-arena", ["config", "validate", "bad_third.yaml"],
     "bad_third.yaml: test.third_arena: "),
    ("set-arena", ["config", "validate", "configs/default.yaml", "--set", "arena=gone.yaml"],
     "--set: arena: "),
    ("set-sequence", ["config", "validate", "configs/default.yaml", "--set",
                      "test.sequences.P0=[1, 99]"], "--set: test.sequences.P0: targets [99]"),
    ("learn-config-inf", ["learn", "-c", "inf.yaml", "--out", "new"],
     "inf.yaml: rdcnn.t_max"),
    ("test-config-arena", ["test", "-c", "missing_arena.yaml", "--policy", "fixed",
                           "--out", "new"], "nowhere/arena.yaml: file not found"),
    # --set
    ("set-unknown", ["config", "validate", "configs/default.yaml", "--set", "nosuch.key=1"],
     "--set: nosuch: unknown key"),
    ("set-no-equals", ["learn", "--set", "rdcnn.dt", "--out", "new"], "--set: rdcnn.dt:"),
    ("set-empty-key", ["config", "show", "--set", "=1"], "--set: =1: empty key"),
    ("set-type", ["basins", "--set", "rdcnn.dt=abc", "--out", "new"], "--set: rdcnn.dt:"),
    ("set-inf", ["learn", "--set", "rdcnn.t_max=inf", "--out", "new"],
     "--set: rdcnn.t_max: Input should be a finite number"),
    ("set-nan", ["test", "--set", "behaviours.forward_m=.nan", "--policy", "fixed",
                 "--out", "new"], "--set: behaviours.forward_m: Input should be a finite number"),
    ("set-section", ["config", "show", "--set", "rdcnn.dt.x=1"], "--set: rdcnn.dt:"),
    ("set-choice", ["config", "show", "--set", "rdcnn.integrator=rk4"],
     "--set: rdcnn.integrator:"),
    ("set-seed", ["compare", "--set", "seed=-1", "--out", "new"], "--set: seed:"),
    # arenas
    ("arena-unknown", ["arena", "validate", "no_such_arena"], "no_such_arena"),
    ("arena-missing", ["arena", "validate", "gone.yaml"], "gone.yaml: file not found"),
    ("arena-syntax", ["arena", "validate", "arena_syntax.yaml"], "arena_syntax.yaml:"),
    ("arena-key", ["arena", "validate", "arena_key.yaml"], "arena_key.yaml: colour"),
    ("arena-nan", ["arena", "validate", "arena_nan.yaml"],
     "arena_nan.yaml: starts.H.theta_deg: Input should be a finite number"),
    ("test-arena", ["test", "--policy", "fixed", "--arena", "gone.yaml", "--out", "new"],
     "gone.yaml: file not found"),
    ("arena-show-existing", ["arena", "show", "arena.yaml", "--out", "keep.png"],
     "--out keep.png: exists"),
    ("arena-show-dir", ["arena", "show", "arena.yaml", "--out", "full"], "--out full:"),
    ("arena-show-under-file", ["arena", "show", "arena.yaml", "--out", "keep.png/a.png"],
     "--out keep.png/a.png:"),
    ("arena-show-start", ["arena", "show", "arena.yaml", "--start", "Q", "--out", "a.png"],
     "Q"),
    # model files
    ("model-missing", ["test", "--model", "none.json", "--out", "new"],
     "none.json: model file not found"),
    ("model-not-json", ["test", "--model", "not_json.json", "--out", "new"],
     "not_json.json: line 1: not valid JSON"),
    ("model-list", ["basins", "--model", "list.json", "--out", "new"], "list.json: the top"),
    ("model-format", ["basins", "--model", "format.json", "--out", "new"],
     "format.json: format: not a cnnav model file"),
    ("model-nan", ["test", "--model", "nan_model.json", "--out", "new"],
     "nan_model.json: sensing.theta[0][0]: Input should be a finite number"),
    ("model-bins", ["test", "--model", "six_bins.json", "--out", "new"],
     "six_bins.json: sensing.theta: the model has 6 SN bins, this config 10"),
    ("model-other-config", ["compare", "--model", "other.json", "--out", "new"],
     "other.json: learned with a different config"),
    ("model-run-bins", ["basins", "--model", "sixrun", "--out", "new"],
     "sixrun/model.json: sensing.theta: the model has 6 SN bins, this config 10 "
     "(sensing.bins); learned with a different config (section sensing differs from this "
     "config); rerun with --config sixrun/config.yaml"),
    ("test-model-run-bins", ["test", "--model", "sixrun", "--out", "new"],
     "sixrun/model.json: sensing.theta: the model has 6 SN bins"),
    ("model-no-run", ["test", "--out", "new"], "--policy learned needs --model"),
    # --out
    ("out-not-empty", ["basins", "--out", "full"], "--out full: exists and is not empty"),
    ("out-file", ["test", "--policy", "fixed", "--out", "keep.png"],
     "--out keep.png: exists and is a file, not a directory"),
    ("out-dev-null", ["learn", "--out", "/dev/null"],
     "--out /dev/null: exists and is a device, not a directory"),
    ("out-empty", ["learn", "--out", ""], "'--out': an empty path"),
    ("config-empty-path", ["learn", "-c", "", "--out", "new"], "'--config' / '-c': an empty path"),
    ("out-under-file", ["test", "--policy", "fixed", "--out", "keep.png/sub"],
     "--out keep.png/sub:"),
    ("out-proc", ["learn", "--out", "/proc/cnnav/x"], "--out /proc/cnnav/x:"),
    # arguments
    ("heading-inf", ["test", "--policy", "fixed", "--heading", "inf", "--out", "new"],
     "--heading"),
    ("heading-nan", ["test", "--policy", "fixed", "--heading", "nan", "--out", "new"],
     "--heading"),
    ("policy", ["test", "--policy", "smart", "--out", "new"], "--policy"),
    ("scenario", ["test", "--scenario", "maze", "--out", "new"], "--scenario"),
    ("sequence-name", ["test", "--policy", "fixed", "--sequence", "P9", "--out", "new"],
     "--sequence"),
    ("sequence-targets", ["test", "--policy", "fixed", "--sequence", "1,9", "--out", "new"],
     "--sequence: 1,9:"),
    ("jobs-zero", ["compare", "--jobs", "0", "--out", "new"], "--jobs"),
    ("sweep-jobs-zero", ["sweep", "--grid", "rdcnn.dt=0.1,0.2", "--jobs", "0", "--out", "new"],
     "--jobs"),
    ("seeds-zero", ["compare", "--seeds", "0", "--out", "new"], "--seeds"),
    ("seed-negative", ["learn", "--seed", "-1", "--out", "new"], "seed"),
    ("grid-one", ["basins", "--grid", "1", "--out", "new"], "--grid: must be in 2..1001"),
    ("grid-huge", ["basins", "--grid", "100000", "--out", "new"], "--grid: must be in 2..1001"),
    ("grid-text", ["basins", "--grid", "many"], "--grid"),
    ("unknown-option", ["learn", "--speed", "2"], "--speed"),
    ("baseline-name", ["baseline", "train", "nosuch", "--out", "new"], "baseline: nosuch"),
    ("sweep-grid-inf", ["sweep", "--grid", "rdcnn.t_max=inf,1", "--out", "new"],
     "--grid: rdcnn.t_max: Input should be a finite number"),
    ("sweep-file", ["sweep", "none.yaml", "--out", "new"], "none.yaml: file not found"),
    ("output-dir", ["test", "--policy", "fixed", "--set", "output_dir=keep.png/runs"],
     "output_dir keep.png/runs: cannot create"),
    ("bench-only", ["bench", "--only", "nosuch"], "--only nosuch"),
    ("resume-missing", ["learn", "--resume", "none"], "--resume none: not found"),
    ("resume-file", ["learn", "--resume", "keep.png"], "--resume keep.png: not a directory"),
    ("sweep-resume-missing", ["sweep", "--resume", "none"], "--resume none: not found"),
    ("resume-config", ["learn", "--resume", "full", "-c", "configs/default.yaml"], "--resume"),
    ("emulate-speed", ["emulate", "--tcp", "0", "--speed", "nan"],
     "'--speed': nan is not a finite number"),
    ("emulate-speed-range", ["emulate", "--tcp", "0", "--speed", "1000"],
     "'--speed': must be in 0.05..100 (got 1000)"),
    ("emulate-tcp-negative", ["emulate", "--tcp", "-1"], "--tcp"),
    ("emulate-tcp-large", ["emulate", "--tcp", "70000"], "--tcp"),
    # issue 26: bounded work, strict values, checks before anything is made
    ("config-bomb", ["config", "validate", "bomb.yaml"],
     "bomb.yaml: its aliases expand to more than 100,000 values"),
    ("learn-bomb", ["learn", "-c", "bomb.yaml", "--out", "new"], "bomb.yaml: its aliases"),
    ("config-duplicate-key", ["config", "validate", "dup.yaml"],
     "dup.yaml: rdcnn.dt: the key is given twice (lines 3 and 4)"),
    ("set-duplicate-key", ["config", "show", "--set", "rdcnn={dt: 0.1, dt: 0.2}"],
     "--set: rdcnn.dt: the key is given twice"),
    ("config-deep", ["config", "validate", "deep.yaml"], "deep.yaml: a[0]"),
    ("config-bool-int", ["config", "validate", "bool_int.yaml"],
     "bool_int.yaml: learning.max_actions: Input should be an integer, not a boolean"),
    ("set-int-bool", ["config", "show", "--set", "sensing.monotone=1"],
     "--set: sensing.monotone: Input should be true or false (got 1)"),
    ("config-no-sequences", ["test", "-c", "no_sequences.yaml", "--policy", "fixed",
                             "--out", "new"], "no_sequences.yaml: test.sequences:"),
    ("set-empty-sequence", ["config", "show", "--set", "test.sequences.P0=[]"],
     "--set: test.sequences.P0:"),
    ("compare-missing-target", ["compare", "-c", "missing_target.yaml", "--seeds", "1",
                                "--out", "new"],
     "missing_target.yaml: test.sequences.P9: targets [99] are not in the arena"),
    ("sweep-missing-target", ["sweep", "--grid", "learning.lam=0.99", "-c",
                              "missing_target.yaml", "--out", "new"],
     "missing_target.yaml: test.sequences.P9: targets [99] are not in the arena"),
    ("compare-seeds-huge", ["compare", "--seeds", "1000000000000", "--out", "new"],
     "--seeds: must be in 1..1,000 (got 1,000,000,000,000)"),
    ("sweep-seeds-huge", ["sweep", "--grid", "learning.lam=0.99", "--seeds", "5000",
                          "--out", "new"], "--seeds: must be in 1..1,000 (got 5,000)"),
    ("sweep-cells", ["sweep", "--grid", "learning.lam=" + ",".join(map(str, range(101))),
                     "--grid", "learning.eps=" + ",".join(map(str, range(11))), "--out", "new"],
     "--grid: 1,111 cells (101 x 11); at most 1,000"),
    ("sweep-tasks", ["sweep", "--grid", "learning.lam=" + ",".join(map(str, range(100))),
                     "--seeds", "101", "--out", "new"],
     "--grid: 10,100 tasks (100 cells x 101 seeds); at most 10,000"),
    ("compare-episodes", ["compare", "--seeds", "1000", "--set",
                          "test.headings_deg=[" + ",".join(map(str, range(360))) + "]",
                          "--out", "new"], "compare: 2,176,000 episodes"),
    ("arena-huge", ["arena", "show", "big_arena.yaml", "--out", "a.png"],
     "big_arena.yaml: bounds: the arena is 600 x 600 m; at most 200 m a side"),
    ("arena-far", ["test", "--policy", "fixed", "--arena", "far_arena.yaml", "--out", "new"],
     "far_arena.yaml: bounds.xmax: Input should be less than or equal to 10000"),
    ("baseline-steps-zero", ["baseline", "train", "ppo", "--steps", "0", "--out", "new"],
     "--steps: must be at least 1 (got 0)"),
    ("compare-baseline-steps-zero", ["compare", "--baselines", "ppo", "--baseline-steps", "0",
                                     "--out", "new"], "--baseline-steps: must be at least 1"),
    ("sequence-empty", ["test", "--policy", "fixed", "--sequence", "", "--out", "new"],
     "--sequence: empty"),
    ("model-device", ["test", "--model", "/dev/zero", "--out", "new"],
     "/dev/zero: not a file (a device)"),
    ("model-fifo", ["test", "--model", "fifo.json", "--out", "new"],
     "fifo.json: not a file (a FIFO)"),
    ("model-json-dir", ["test", "--model", "dirrun/model.json", "--out", "new"],
     "dirrun/model.json: not a file (a directory)"),
    ("model-run-json-dir", ["basins", "--model", "dirrun", "--out", "new"],
     "dirrun/model.json: not a file (a directory)"),
    ("model-no-manifest", ["test", "--model", "nomanifest", "--out", "new"],
     "--model nomanifest: has no manifest.json"),
    ("model-cut-manifest", ["compare", "--model", "cutmanifest", "--out", "new"],
     "--model cutmanifest: has a manifest.json that cannot be read"),
    ("resume-step", ["learn", "--resume", "bad_step"], "bad_step/state.json: step: Input "
     "should be greater than or equal to 0"),
    ("resume-rng", ["learn", "--resume", "bad_rng"],
     "bad_rng/state.json: rng: not a numpy PCG64 generator state"),
    ("resume-pose-text", ["learn", "--resume", "bad_pose", "--out", "new"],
     "bad_pose/state.json: pose: Input should be a valid dictionary"),
    ("resume-window", ["learn", "--resume", "bad_window"],
     "bad_window/state.json: sigma_window: Input should be a valid tuple"),
    ("resume-window-sum", ["learn", "--resume", "no_sum"],
     "no_sum/state.json: sigma_window and sigma_sum go together"),
    ("resume-pose-in-wall", ["learn", "--resume", "in_wall"],
     "in_wall/state.json: pose: the robot's body overlaps walls[0]"),
    ("resume-target", ["learn", "--resume", "bad_target"],
     "bad_target/state.json: active_target: 9 is not a target of the arena 'tiny'"),
    ("resume-state-fifo", ["learn", "--resume", "fifo_state"],
     "fifo_state/state.json: not a file (a FIFO)"),
    ("host-empty", ["test", "--policy", "fixed", "--robot", "mobilesim", "--host", "",
                    "--out", "new"], "'--host': empty"),
    ("port-empty", ["robot", "check", "--port", ""], "'--port': empty"),
    ("baud-zero", ["learn", "--robot", "p3at", "--port", "/dev/null", "--baud", "0",
                   "--out", "new"], "'--baud': 0 is not a P3-AT serial rate"),
    # MCAP files
    ("mcap-missing", ["log", "info", "none.mcap"], "none.mcap"),
    ("mcap-text", ["log", "info", "notes.txt"], "notes.txt"),
    ("mcap-empty", ["log", "info", "empty.mcap"], "empty.mcap"),
    ("mcap-dir", ["log", "info", "full"], "full"),
    # robot addresses
    ("robot-kind", ["test", "--policy", "fixed", "--robot", "roomba", "--out", "new"],
     "--robot"),
    ("robot-no-port", ["learn", "--robot", "p3at", "--out", "new"], "--port"),
    ("robot-host-port", ["test", "--policy", "fixed", "--robot", "mobilesim", "--host",
                         "127.0.0.1:99999", "--out", "new"], "--host"),
    ("robot-host-text", ["robot", "check", "--host", "127.0.0.1:x"], "--host"),
    ("robot-both", ["robot", "check", "--host", "127.0.0.1", "--port", "/dev/null"],
     "--port"),
    ("robot-port-missing", ["robot", "check", "--port", "/nonexistent/tty"],
     "cannot open serial port /nonexistent/tty"),
    ("robot-port-not-serial", ["test", "--policy", "fixed", "--robot", "p3at", "--port",
                               "/dev/null", "--out", "new"], "cannot open serial port /dev/null"),
    # issue 24: the baselines' keys and names
    ("compare-baselines-unknown", ["compare", "--baselines", "sac,nosuch", "--out", "new"],
     "--baselines: nosuch: choose"),
    ("baseline-train-motor-map", ["baseline", "train", "learned-task", "--out", "new"],
     "baseline: learned-task: choose"),
    ("baseline-reward", ["baseline", "train", "sac", "--set", "baseline.reward=win",
                         "--out", "new"], "--set: baseline.reward:"),
    ("baseline-evaluation", ["compare", "--baselines", "sac", "--set",
                             "baseline.evaluation=often", "--out", "new"],
     "--set: baseline.evaluation:"),
    ("sac-train-freq-zero", ["baseline", "train", "sac", "--set", "baseline.sac.train_freq=0",
                             "--out", "new"], "--set: baseline.sac.train_freq:"),
    ("task-reward-negative", ["learn", "--set", "reward.task.step_cost=-1", "--out", "new"],
     "--set: reward.task.step_cost:"),
    ("learning-signal", ["learn", "--set", "learning.signal=rf", "--out", "new"],
     "--set: learning.signal:"),
    ("curve-points-huge", ["compare", "--baselines", "sac", "--set",
                           "baseline.curve_points=1000", "--out", "new"],
     "--set: baseline.curve_points:"),
    ("set-bool-in-checked-model", ["config", "show", "--set", "robot.bumpers.rear_x_m=true"],
     "--set: robot.bumpers.rear_x_m: Input should be a number, not a boolean"),
    ("compare-learned-task-model", ["compare", "--baselines", "learned-task", "--model",
                                    "full", "--out", "new"],
     "--baselines learned-task: not with --model"),
]


#: the manifest of a finished learn run
LEARNED = '{"command": "learn", "status": "complete", "seed": 0}\n'


def resumable(root: Path, name: str, **state) -> None:
    """A learn run to ``--resume`` in ``root / name`` (the tiny arena, a model of its config,
    a state of 10 actions) with ``state``'s keys set in its state.json."""
    cfg = ExperimentConfig(arena=str(root / "arena.yaml"))
    run = root / name
    run.mkdir()
    (run / "config.yaml").write_text(cfg.to_yaml())
    (run / "manifest.json").write_text(LEARNED)
    save_model(ModelFile(config_digest=cfg.model_digest(),
                         sensing=SensingState(theta=[[0.0] * 10] * 6)), run / "model.json")
    good = LearnState(step=10, targets_found=0, collisions=0, pose=Pose(1.0, 1.0, 0.0),
                      active_target=1, rng=np.random.default_rng(0).bit_generator.state)
    (run / "state.json").write_text(json.dumps({**good.to_json(), **state}))


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A directory holding the prepared files, the working directory of every case."""
    root = tmp_path_factory.mktemp("bad")
    for name, text in FILES.items():
        if text is not None:
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_text(text)
    six = ModelFile(sensing=SensingState(theta=[[0.0] * 6] * 6))
    save_model(six, root / "six_bins.json")
    # a model learned with 6 SN bins, in its run directory (the case)
    learned_with = ExperimentConfig(sensing={"bins": 6})
    (root / "sixrun").mkdir()
    (root / "sixrun" / "config.yaml").write_text(learned_with.to_yaml())
    (root / "sixrun" / "manifest.json").write_text(LEARNED)
    (root / "nomanifest").mkdir()
    save_model(six, root / "nomanifest" / "model.json")
    save_model(six, root / "cutmanifest" / "model.json")
    (root / "dirrun" / "model.json").mkdir(parents=True)
    (root / "dirrun" / "manifest.json").write_text(LEARNED)
    os.mkfifo(root / "fifo.json")
    resumable(root, "bad_step", step=-1)
    resumable(root, "bad_rng", rng={"bit_generator": "MT19937", "state": {}})
    resumable(root, "bad_pose", pose="here")
    resumable(root, "bad_window", sigma_window="abc", sigma_sum=0.0)
    resumable(root, "no_sum", sigma_window=[0.1, 0.2])
    resumable(root, "in_wall", pose={"x": 0.0, "y": 0.0, "theta_deg": 0.0})
    resumable(root, "bad_target", active_target=9)
    resumable(root, "fifo_state")
    (root / "fifo_state" / "state.json").unlink()
    os.mkfifo(root / "fifo_state" / "state.json")
    save_model(six.model_copy(update={"config_digest": learned_with.model_digest()}),
               root / "sixrun" / "model.json")
    other = ExperimentConfig(rdcnn={"mu": -0.6}).model_digest()
    save_model(ModelFile(config_digest=other, sensing=SensingState(theta=[[0.0] * 10] * 6)),
               root / "other.json")
    (root / "nan_model.json").write_text(
        '{"format": "cnnav-model", "version": 2, "sensing": {"theta": '
        + str([[0.0] * 10] * 6).replace("0.0", "NaN", 1) + "}}\n")
    cwd = os.getcwd()
    os.chdir(root)
    try:
        yield root
    finally:
        os.chdir(cwd)


@pytest.fixture
def no_work(monkeypatch):
    """A case that got as far as driving a robot, serving an emulator, settling a basins map,
    running a benchmark or drawing an arena fails loudly: a bad input fails before any work."""
    import cnnav.bench
    from cnnav.draw import arena
    from cnnav.jobs import basins
    from cnnav.p3at import emulator
    from cnnav.phases import Phase

    def work(*args, **kwargs):
        raise AssertionError("a bad input started work")

    monkeypatch.setattr(Phase, "run", work)
    monkeypatch.setattr(emulator.Emulator, "serve_tcp", work)
    monkeypatch.setattr(basins, "basins_map", work)
    monkeypatch.setattr(cnnav.bench, "run_bench", work)
    monkeypatch.setattr(arena, "save_arena_png", work)


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize(("argv", "culprit"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(world, argv, culprit):
    before = tree(world)
    res = CliRunner().invoke(app, argv)
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2, (res.stdout, res.stderr, res.exception)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output
    assert len(lines) == 1 and culprit in lines[0], lines
    assert tree(world) == before


DOCS = Path(__file__).resolve().parents[1] / "docs" / "bad-inputs.md"
#: where docs/bad-inputs.md's list of these cases begins (the rest of the page is it)
DOCS_MARK = "<!-- written from tests/test_bad_inputs.py"


def _arg(a: str) -> str:
    a = shlex.quote(a)
    return a if len(a) <= 40 else a[:30] + "…"


def docs_table() -> str:
    """The list of :data:`CASES` in docs/bad-inputs.md: id, command line, the line's culprit."""
    rows = ["| id | command | the error line holds |", "|---|---|---|"]
    for name, argv, culprit in CASES:
        cmd = ("cnnav " + " ".join(_arg(a) for a in argv)).replace("|", "\\|")
        rows.append(f"| {name} | `{cmd}` | `{culprit}` |".replace("``", "` `"))
    return "\n".join(rows) + "\n"


def test_the_docs_list_every_case():
    text = DOCS.read_text()
    assert DOCS_MARK in text
    listed = text[text.index(DOCS_MARK):].split("\n", 1)[1]
    assert listed == docs_table(), "run `python tests/test_bad_inputs.py` to write it again"


def test_the_table_covers_every_kind_of_input():
    assert len(CASES) >= 125 and len({c[0] for c in CASES}) == len(CASES)


if __name__ == "__main__":  # write docs/bad-inputs.md's list of the cases again
    page = DOCS.read_text()
    head = page[:page.index(DOCS_MARK)]
    mark = page[page.index(DOCS_MARK):].split("\n", 1)[0]
    DOCS.write_text(f"{head}{mark}\n{docs_table()}")
