import json
import os

import numpy as np
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.modelfile import ModelFile, SensingState, save_model

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def assert_user_error(res, *needles):
    assert res.exit_code == 2, res.output
    assert (
        "Traceback" not in res.output
        and res.exception is None
        or isinstance(res.exception, SystemExit)
    )
    for n in needles:
        assert n in res.stderr, res.stderr


def test_config_validate_ok_and_bad(tmp_path, default_config_path):
    res = invoke("config", "validate", default_config_path)
    assert res.exit_code == 0 and "ok" in res.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("rdcnn:\n  dt: 0\n  wrong: 1\n")
    res = invoke("config", "validate", bad)
    assert_user_error(res, f"{bad}: rdcnn.dt:", f"{bad}: rdcnn.wrong: unknown key")
    assert len(res.stderr.strip().splitlines()) == 2


def test_config_show_and_schema(default_config_path):
    res = invoke("config", "show", default_config_path, "--set", "rdcnn.dt=0.1")
    assert res.exit_code == 0
    assert "dt: 0.1" in res.stdout and "check_every:" in res.stdout
    res = invoke("config", "schema")
    assert json.loads(res.stdout)["title"] == "ExperimentConfig"


def test_missing_config_file_is_a_user_error(tmp_path):
    res = invoke("basins", "--config", tmp_path / "none.yaml", "--out", tmp_path / "o")
    assert_user_error(res, "none.yaml: file not found")
    assert not (tmp_path / "o").exists()


def test_basins_writes_its_run(tmp_path, default_config_path):
    out = tmp_path / "run"
    res = invoke("basins", "--grid", 11, "--seed", 3, "--config", default_config_path, "--out", out)
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    codes = np.load(out / "codes.npy")
    assert codes.shape == (11, 11) and codes.dtype == np.uint16
    assert summary["distinct_patterns"] == len(np.unique(codes))
    assert summary["seed"] == 3 and summary["grid"] == 11
    assert sum(p["cells"] for p in summary["patterns"]) == 121
    assert f"11x11 grid: {summary['distinct_patterns']} distinct patterns -> {out}" in res.stdout
    csv = (out / "codes.csv").read_text().splitlines()
    assert len(csv) == 12 and csv[1].split(",")[1:] == [str(c) for c in codes[0]]
    for png in ("basins.png", "patterns.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["seed"] == 3
    assert (out / "config.yaml").exists()


def test_basins_same_seed_same_codes_and_never_overwrites(
    tmp_path, default_config_path, no_figures
):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        assert invoke("basins", "--grid", 9, "-c", default_config_path, "--out", d).exit_code == 0
    assert (a / "codes.npy").read_bytes() == (b / "codes.npy").read_bytes()
    before = (a / "summary.json").read_text()
    res = invoke("basins", "--grid", 9, "-c", default_config_path, "--out", a)
    assert_user_error(res, "not empty")
    assert (a / "summary.json").read_text() == before


def test_basins_with_learned_sensing_neurons(tmp_path, default_config_path, no_figures):
    # SN_L shifted by -2.5 in its top bin only (u in [0.8, 1]); all other steps zero
    theta = [[0.0] * 10 for _ in range(6)]
    theta[1][9] = -2.5
    model = tmp_path / "model.json"
    save_model(ModelFile(sensing=SensingState(theta=theta)), model)
    learned, plain, zero = tmp_path / "learned", tmp_path / "plain", tmp_path / "zero"
    common = ("--grid", 21, "-c", default_config_path)
    assert invoke("basins", *common, "--model", model, "--out", learned).exit_code == 0
    assert invoke("basins", *common, "--out", plain).exit_code == 0
    save_model(ModelFile(sensing=SensingState(theta=[[0.0] * 10] * 6)), tmp_path / "z.json")
    assert invoke("basins", *common, "--model", tmp_path / "z.json", "--out", zero).exit_code == 0
    a, b = np.load(learned / "codes.npy"), np.load(plain / "codes.npy")
    x = np.linspace(-1, 1, 21)
    # the x2 draws are the same: columns left of the changed bin are identical ...
    np.testing.assert_array_equal(a[:, x < 0.8 - 1e-9], b[:, x < 0.8 - 1e-9])
    # ... the columns of the changed bin now see C(1,4) ~ -1.6 and change
    assert (a[:, x >= 0.8 - 1e-9] != b[:, x >= 0.8 - 1e-9]).any()
    # untrained sensing neurons are the identity: the same map as without a model
    np.testing.assert_array_equal(np.load(zero / "codes.npy"), b)
    assert json.loads((learned / "summary.json").read_text())["learned_sensing_neurons"] is True


def test_basins_bad_model_and_grid(tmp_path, default_config_path):
    bad = tmp_path / "model.json"
    bad.write_text('{"format": "cnnav-model", "version": 2}')
    res = invoke("basins", "-c", default_config_path, "--model", bad, "--out", tmp_path / "x")
    assert_user_error(res, f"{bad}: sensing: required key is missing")
    narrow = tmp_path / "narrow.json"
    save_model(ModelFile(sensing=SensingState(theta=[[0.0] * 5] * 6)), narrow)
    res = invoke("basins", "-c", default_config_path, "--model", narrow, "--out", tmp_path / "n")
    assert_user_error(res, f"{narrow}: sensing.theta: the model has 5 SN bins, this config 10")
    assert not (tmp_path / "n").exists()
    res = invoke("basins", "-c", default_config_path, "--grid", 1, "--out", tmp_path / "y")
    assert_user_error(res, "--grid")
    res = invoke("basins", "--grid", "many")
    assert res.exit_code == 2


def test_bench_json_has_stable_keys(default_config_path):
    res = invoke("bench", "--json", "--only", "settle_single", "-c", default_config_path)
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    row = data["rows"]["settle_single_us"]
    assert row["unit"] == "us" and row["value"] > 0 and row["target"] == "<= 20"
    assert set(data["machine"]) >= {"python", "cpus", "numba"}


def test_without_a_checkout_the_built_in_defaults_and_bundled_arenas_serve(
    tmp_path, monkeypatch, default_config_path
):
    monkeypatch.chdir(tmp_path)  # no configs/default.yaml here
    res = invoke("config", "show", "--set", "seed=3")
    assert res.exit_code == 0, res.output
    import yaml

    from cnnav.config import ExperimentConfig, load_config

    shown = yaml.safe_load(res.stdout)
    assert shown == yaml.safe_load(load_config(default_config_path, ["seed=3"]).to_yaml())
    assert ExperimentConfig.model_validate(shown) == ExperimentConfig(seed=3)
    res = invoke("arena", "show", "second_arena", "--out", tmp_path / "a.png")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"
    res = invoke("config", "show", "--set", "rdcnn.dt=-1")
    assert_user_error(res, "--set: rdcnn.dt:")


def test_basins_fig3b_learns_with_two_inputs_and_writes_both_counts(
    tmp_path, default_config_path, no_figures
):
    out = tmp_path / "f3"
    res = invoke("basins", "--fig3b", "--grid", 7, "-c", default_config_path, "--quiet",
                 "--set", "learning.max_actions=150", "--out", out)
    assert res.exit_code == 0, res.output
    s = json.loads((out / "summary.json").read_text())
    before, after = np.load(out / "before" / "codes.npy"), np.load(out / "after" / "codes.npy")
    assert s["patterns_before"] == len(np.unique(before))
    assert s["patterns_after"] == len(np.unique(after))
    assert (s["paper_before"], s["paper_after"]) == (39, 15)
    assert (f"Fig. 3: {s['patterns_before']} patterns before learning, "
            f"{s['patterns_after']} after (paper 39 -> 15)") in res.output
    assert s["sensing_inputs"] == "two_obstacle" and s["learning"]["actions"] == 150
    assert "inputs: two_obstacle" in (out / "learn" / "config.yaml").read_text()
    # the map before learning is the plain map of the same seed and grid
    plain = tmp_path / "plain"
    assert invoke("basins", "--grid", 7, "-c", default_config_path, "--out", plain).exit_code == 0
    np.testing.assert_array_equal(np.load(plain / "codes.npy"), before)
    # the two-input model maps again with the default config: the same "after" map
    again = tmp_path / "again"
    res = invoke("basins", "--grid", 7, "-c", default_config_path, "--model", out / "learn",
                 "--out", again)
    assert res.exit_code == 0, res.output
    np.testing.assert_array_equal(np.load(again / "codes.npy"), after)
    assert json.loads((again / "summary.json").read_text())["sensing_inputs"] == "two_obstacle"
    assert_user_error(invoke("basins", "--fig3b", "--model", out / "learn", "-c",
                             default_config_path, "--out", tmp_path / "x"), "--fig3b")


# CLI conventions ---------------------------------------------------------------------------
def test_version_short_help_and_completion():
    from cnnav import __version__

    res = invoke("--version")
    assert res.exit_code == 0 and res.stdout == f"cnnav {__version__}\n"
    top = invoke("-h")
    assert top.exit_code == 0 and "--install-completion" in top.stdout
    assert invoke("test", "-h").stdout == invoke("test", "--help").stdout


def test_help_shows_choices_flags_without_placeholder_and_arguments_in_capitals():
    import re

    for args in (("test",), ("compare",), ("config", "validate"), ("arena", "show"),
                 ("log", "info"), ("baseline", "train"), ("-h",)):
        text = invoke(*args, "-h").stdout
        assert "<bool>" not in text and not re.search(r"\{\w+\}", text), (args, text)
    text = invoke("test", "-h").stdout
    assert "<learned|learned-task|fixe" in text and "<sim|p3at|mobilesim>" in text
    assert "<sequence|moving-target>" in text and "[deg]" in text  # units are not markup
    assert "Usage: root config validate [OPTIONS] FILE" in invoke("config", "validate",
                                                                  "-h").stdout


def test_the_choices_are_the_librarys():
    from cnnav.cli import Executor, Policy, RobotKind, Scenario, _complete_set
    from cnnav.connect import ROBOT_KINDS
    from cnnav.jobs.executor import EXECUTORS
    from cnnav.jobs.test import SCENARIOS
    from cnnav.model.policies import POLICIES

    assert [p.value for p in Policy] == list(POLICIES)
    assert tuple(RobotKind) == ROBOT_KINDS and tuple(Scenario) == SCENARIOS
    assert tuple(Executor) == EXECUTORS
    assert _complete_set("rdcnn.int") == ["rdcnn.integrator=etd2", "rdcnn.integrator=euler"]
    assert "learning.max_actions=" in _complete_set("learning.")


def fake_compare(monkeypatch, tmp_path):
    """``run_compare`` returning a one-seed summary at once (no run)."""
    from cnnav.jobs import compare
    from cnnav.jobs.report import CompareSummary, compare_tables
    from cnnav.jobs.test import EpisodeResult, EpisodeSpec

    def ep(policy, actions):
        spec = EpisodeSpec(policy=policy, sequence_name="P0", sequence=(1,), arena="a",
                           seed=0, max_actions=300)
        return EpisodeResult(spec=spec, arena_name="a", actions=actions, collisions=1,
                             contact_actions=2, finished=True, stop_reason="done",
                             targets_found=(1,), found_at=(actions - 1,), patterns_used=3,
                             unseen_patterns=None, path_length_m=1.0, wall_s=0.1)

    eps = [ep("random", 500), ep("fixed", 300), ep("learned", 100)]
    summary = CompareSummary(seeds=[0], model=None, episodes=3, learning={},
                             tables=compare_tables(eps, ["P0"]), figures=[], panels=[])
    monkeypatch.setattr(compare, "run_compare", lambda *a, **k: (tmp_path / "run", summary))


def test_compare_quiet_json_and_tables_as_wide_as_they_are(monkeypatch, tmp_path):
    fake_compare(monkeypatch, tmp_path)
    res = invoke("compare", "--quiet")
    assert res.exit_code == 0 and res.stdout == f"{tmp_path / 'run'}\n"
    res = invoke("compare", "--json")
    data = json.loads(res.stdout)
    assert data["run_dir"] == str(tmp_path / "run") and data["interrupted"] is None
    cell = data["tables"]["table2"]["P0"]["ours"]["learned"]
    assert cell["mean"] == 100 and cell["ci95"] is None and cell["std"] is None  # one seed
    res = invoke("compare")
    assert "over 1 seed;" in res.stdout and "compare done: 3 episodes over seed 0" in res.stdout
    row = next(line for line in res.stdout.splitlines() if "│ P0" in line)
    # not a terminal: one line per row however wide (no wrapping at 80 or 120 columns), the
    # mean alone (one seed: no CI)
    assert "146 (75.1%) │" in row and "100.0 │" in row and "±" not in row


def test_result_files_respect_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        assert invoke("arena", "show", "three_rooms", "--out", tmp_path / "a.png").exit_code == 0
    finally:
        os.umask(old)
    assert (tmp_path / "a.png").stat().st_mode & 0o777 == 0o640
    before = (tmp_path / "a.png").read_bytes()
    assert_user_error(invoke("arena", "show", "second_arena", "--out", tmp_path / "a.png"),
                      "--force")
    assert (tmp_path / "a.png").read_bytes() == before
    res = invoke("arena", "show", "second_arena", "--out", tmp_path / "a.png", "--force")
    assert res.exit_code == 0 and (tmp_path / "a.png").read_bytes() != before


def test_json_writers_refuse_nan(tmp_path):
    import pytest

    from cnnav.runs import atomic_write_json

    with pytest.raises(ValueError, match="NaN or infinity"):
        atomic_write_json(tmp_path / "x.json", {"heading": float("nan")})
    assert not list(tmp_path.iterdir())


def test_config_validate_checks_arenas_and_accepts_a_config_anywhere(tmp_path):
    anywhere = tmp_path / "mine.yaml"  # outside configs/, no arena key: the bundled default
    anywhere.write_text("seed: 4\n")
    res = invoke("config", "validate", anywhere)
    assert res.exit_code == 0 and res.stdout == f"{anywhere}: ok\n"
    anywhere.write_text("arena: rooms.yaml\ntest:\n  sequences: {P9: [1, 99]}\n")
    res = invoke("config", "validate", anywhere)
    assert_user_error(res, f"{anywhere}: arena: {tmp_path / 'rooms.yaml'}: file not found")
    anywhere.write_text("test:\n  sequences: {P9: [1, 99]}\n")
    assert_user_error(invoke("config", "validate", anywhere),
                      f"{anywhere}: test.sequences.P9: targets [99] are not in the arena")
