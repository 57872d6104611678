import json

from typer.testing import CliRunner

from cnnav.cli import app

runner = CliRunner()


def test_log_info_prints_channels_and_counts(write_log):
    path, _ = write_log(40)
    res = runner.invoke(app, ["log", "info", str(path)])
    assert res.exit_code == 0, res.output
    lines = {ln.split("│")[1].strip(): ln for ln in res.stdout.splitlines() if "│ /" in ln}
    assert set(lines) == {"/arena", "/robot", "/targets", "/tf", "/sonar", "/metrics"}
    assert "cnnav.Metrics" in lines["/metrics"] and " 40 " in lines["/metrics"]
    assert "foxglove.FrameTransform" in lines["/tf"] and " 41 " in lines["/tf"]
    assert "(complete, every chunk read)" in res.stdout
    assert "config.yaml" in res.stdout and "seed=7" in res.stdout


def test_log_info_json_and_truncated(write_log, tmp_path):
    path, _ = write_log(200, flush_records=50)
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    res = runner.invoke(app, ["log", "info", "--json", str(cut)])
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["truncated"] and 0 < info["messages"]
    res = runner.invoke(app, ["log", "info", str(cut)])
    assert res.exit_code == 0 and "TRUNCATED" in res.stdout
    damaged = tmp_path / "damaged.mcap"  # its middle chunk's bytes flipped: not "complete"
    middle = len(data) // 2
    damaged.write_bytes(data[:middle] + bytes(b ^ 0xFF for b in data[middle:middle + 40])
                        + data[middle + 40:])
    res = runner.invoke(app, ["log", "info", str(damaged)])
    assert res.exit_code == 0 and "(DAMAGED: " in res.stdout and "complete" not in res.stdout


def test_log_info_bad_files_exit_2(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_text("hello\n")
    for target, needle in (
        (bad, "not an MCAP file"),
        (tmp_path / "missing.mcap", "file not found"),
    ):
        res = runner.invoke(app, ["log", "info", str(target)])
        assert res.exit_code == 2, res.output
        (line,) = res.stderr.strip().splitlines()
        assert line.startswith(f"error: {target}: ") and needle in line
        assert "Traceback" not in res.output
