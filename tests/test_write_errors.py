"""Places that cannot be written (issue 26): a full disk, a read-only filesystem, no
permission. One ``error:`` line naming the file or the option, exit 2, no traceback; a run
that had started says ``failed`` and what it wrote before is whole; one that could not start
leaves nothing. The place is simulated in this process: a disk that fills up once the run
directory is made (a new file cannot be created, ENOSPC, while a file's own blocks can be
rewritten, as on a real full disk) and a directory whose mkdir says EROFS. (A real 2 MB
tmpfs and a read-only mount give the same lines: the README's bad-input paragraph.)"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from pathlib import Path

import pytest
from runner import invoke

import cnnav.cli
import cnnav.runs
from cnnav.runs import Run, rewrite_in_place

TINY = ["--set", "learning.max_actions=20", "--set", "test.max_actions=5", "--set",
        "test.headings_deg=[0]", "--set", "test.third_arena=null"]


@pytest.fixture
def disk_fills_up(monkeypatch):
    """Once the last run directory is made (the compare's learning run's too, for a
    compare), no new file can be made (the atomic writers' temporary files: ENOSPC), as on
    a disk that has just filled up."""
    made = []
    mkstemp, create = tempfile.mkstemp, Run.create

    def no_space(*args, **kwargs):
        if made and made[0].command != "compare" or len(made) >= 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return mkstemp(*args, **kwargs)

    def filling(*args, **kwargs):
        made.append(create(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(cnnav.runs.tempfile, "mkstemp", no_space)
    monkeypatch.setattr(Run, "create", filling)


def whole(run: Path) -> dict:
    """Every JSON file of ``run`` parses, no temporary file is left; its manifest."""
    assert not list(run.rglob("*.tmp"))
    for f in run.rglob("*.json"):
        json.loads(f.read_text())
    return json.loads((run / "manifest.json").read_text())


@pytest.mark.usefixtures("no_figures", "disk_fills_up")
def test_a_full_disk_fails_learn_with_one_line_and_a_failed_manifest(tmp_path):
    out = tmp_path / "run"
    res = invoke(["learn", "--out", str(out), "--no-log", *TINY])
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"error: {out / 'model.json'}: cannot write: No space left on device (the disk is "
        f"full); the run {out} is marked failed"]
    manifest = whole(out)
    assert manifest["status"] == "failed" and manifest["ended"]
    assert sorted(p.name for p in out.iterdir()) == ["config.yaml", "manifest.json"]


@pytest.mark.usefixtures("no_figures", "disk_fills_up")
def test_a_full_disk_fails_compare_and_its_learning_run(tmp_path):
    out = tmp_path / "cmp"
    res = invoke(["compare", "--seeds", "1", "--jobs", "1", "--out", str(out), "--quiet",
                  "--no-figures", *TINY])
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1
    assert "cannot write: No space left on device (the disk is full)" in res.stderr
    assert whole(out)["status"] == "failed"
    assert whole(out / "learn" / "seed-0")["status"] == "failed"


def test_the_manifest_is_rewritten_in_its_own_blocks_when_no_file_can_be_made(tmp_path):
    path = tmp_path / "manifest.json"
    path.write_text('{"status": "running"}\n')
    assert rewrite_in_place(path, b'{"status": "failed"}\n')
    assert json.loads(path.read_text()) == {"status": "failed"}
    blocks = os.stat(path).st_blocks * 512
    if blocks:  # a filesystem that reports its blocks: more than they hold is not written
        assert not rewrite_in_place(path, b" " * (blocks + 1))
        assert json.loads(path.read_text()) == {"status": "failed"}
    assert not rewrite_in_place(tmp_path / "none.json", b"{}")


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """``tmp_path / "ro"``: a directory in which nothing can be made (EROFS)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    mkdir = os.mkdir

    def refused(path, *args, **kwargs):
        if Path(path).parent == ro or ro in Path(path).parents:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "mkdir", refused)
    return ro


@pytest.mark.parametrize("argv", [
    ["learn"], ["compare", "--seeds", "1"], ["sweep", "--grid", "learning.lam=0.99"],
    ["test", "--policy", "fixed"]], ids=["learn", "compare", "sweep", "test"])
def test_output_dir_on_a_read_only_filesystem_is_one_line(read_only, argv):
    res = invoke([*argv, "--set", f"output_dir={read_only}", *TINY])
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"error: output_dir {read_only}: cannot create a run directory in it: Read-only "
        "file system"]
    assert not list(read_only.iterdir())


def test_out_on_a_read_only_filesystem_is_one_line(read_only):
    res = invoke(["learn", "--out", str(read_only / "a" / "b")])
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"error: --out {read_only / 'a' / 'b'}: cannot create the directory: Read-only file "
        "system"]


@pytest.mark.parametrize(("flags", "why"), [(os.ST_RDONLY, "a read-only filesystem"),
                                            (0, "permission denied")])
def test_a_file_out_tells_read_only_from_permission_denied(tmp_path, monkeypatch, flags, why):
    statvfs = os.statvfs

    class Vfs:
        def __init__(self, path):
            self.f_flag = flags | (statvfs(path).f_flag & ~os.ST_RDONLY)

    monkeypatch.setattr(cnnav.cli.os, "access", lambda path, mode: False)
    monkeypatch.setattr(cnnav.cli.os, "statvfs", Vfs)
    res = invoke(["arena", "export-map", "three_rooms", "--out", str(tmp_path / "a.map")])
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"error: --out {tmp_path / 'a.map'}: cannot write in {tmp_path} ({why})"]
