"""Every bad input is one line naming the culprit, exit 2, no traceback, nothing written.

One table of bad config files, ``--set`` overrides, arenas, model files, ``--out`` paths,
arguments, MCAP files and robot addresses, run in-process (``CliRunner``) in a directory of
prepared files; each case checks the exit code, the one ``error:`` line and its culprit, and
that the directory tree (names, sizes, modes, modification times) is as it was. Every case
fails before any work: none learns, drives or draws.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.config import ExperimentConfig
from cnnav.modelfile import ModelFile, SensingState, save_model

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
    ("out-file", ["test", "--policy", "fixed", "--out", "keep.png"], "--out keep.png: exists"),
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
    ("resume-missing", ["learn", "--resume", "none"], "none"),
    ("resume-config", ["learn", "--resume", "full", "-c", "configs/default.yaml"], "--resume"),
    ("emulate-speed", ["emulate", "--tcp", "0", "--speed", "nan"], "--speed"),
    ("emulate-tcp-negative", ["emulate", "--tcp", "-1"], "--tcp"),
    ("emulate-tcp-large", ["emulate", "--tcp", "70000"], "--tcp"),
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
]


def tree(root: Path) -> dict[str, tuple]:
    """Every file and directory under ``root``: (size, mode, mtime) by relative path."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath) / name
            st = p.lstat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mode, st.st_mtime_ns)
    return out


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


def test_the_table_covers_every_kind_of_input():
    assert len(CASES) >= 40 and len({c[0] for c in CASES}) == len(CASES)
