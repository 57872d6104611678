"""The sidecar process (cnnav.jobs.sidecar): the log it writes is the recorder's, byte for
byte; a killed job still leaves a complete log; errors come back; Ctrl-C does not reach it;
a learning run gives the same files with it and without it."""

import os
import signal

import pytest
from mcap.reader import make_reader
from waiting import until, wait_for

from cnnav.arena import load_arena
from cnnav.bench.mcap import synthetic_records
from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.jobs.learn import run_learn
from cnnav.jobs.sidecar import Sidecar, SidecarError, SidecarLog, start_sidecar
from cnnav.recording.inspect import log_info
from cnnav.recording.mcap_log import McapRecorder

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")


@pytest.fixture
def side():
    with Sidecar() as s:
        yield s


def _messages(path):
    with open(path, "rb") as fh:
        return [(ch.topic, m.log_time, m.data)
                for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]


def test_the_log_is_the_recorders_byte_for_byte(side, tmp_path):
    config, arena = ExperimentConfig(seed=5), load_arena("three_rooms")
    records = synthetic_records(config, arena, 730, seed=2)
    slow = {"flush_interval_s": 1e9}  # chunks by count only: the same in both
    with McapRecorder(tmp_path / "here.mcap", config, arena, {"phase": "learn"}, **slow) as rec:
        for r in records:
            rec.record(r)
    log = SidecarLog(side, McapRecorder, tmp_path / "there.mcap", config, arena,
                     {"phase": "learn"}, batch=64, **slow)
    for r in records:
        log.record(r)
    log.close()
    assert log.closed and log.path == tmp_path / "there.mcap"
    there = (tmp_path / "there.mcap").read_bytes()
    assert there == (tmp_path / "here.mcap").read_bytes()
    assert len(_messages(tmp_path / "there.mcap")) > 3 * 730
    with pytest.raises(RuntimeError, match="after close"):
        log.record(records[0])


def test_a_killed_job_still_leaves_a_complete_log(tmp_path):
    out = tmp_path / "log.mcap"
    config, arena = ExperimentConfig(seed=1), load_arena("three_rooms")
    records = synthetic_records(config, arena, 1050, seed=4)
    pid = os.fork()
    if pid == 0:  # the job: it logs 1,050 actions through a sidecar, then is killed
        try:
            log = SidecarLog(Sidecar(), McapRecorder, out, config, arena, {}, batch=100,
                             interval_s=1e9)
            for r in records:
                log.record(r)
        finally:
            os.kill(os.getpid(), signal.SIGKILL)  # 1,000 rows sent, 50 not
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    wait_for(lambda: out.exists() and log_info(out)["complete"], what="the complete log")
    info = log_info(out)
    metrics = {c["topic"]: c["messages"] for c in info["channels"]}["/metrics"]
    assert metrics == 1000


def test_errors_come_back(side, tmp_path):
    with pytest.raises(SidecarError, match=r"(?s)in the sidecar process.*ZeroDivisionError"):
        side.call(divmod, 1, 0)
    assert side.call(divmod, 7, 2) == (3, 1)  # it goes on serving
    config, arena = ExperimentConfig(), load_arena("three_rooms")
    (tmp_path / "taken.mcap").write_bytes(b"mine")
    with pytest.raises(CnnavError, match="taken.mcap: already exists") as got:
        SidecarLog(side, McapRecorder, tmp_path / "taken.mcap", config, arena, {})
    assert got.value.problems == [f"{tmp_path / 'taken.mcap'}: already exists; not overwritten"]
    assert (tmp_path / "taken.mcap").read_bytes() == b"mine"


def test_a_request_that_does_not_wait_fails_at_the_next_one(side):
    handle = side.new(list)
    side.send(handle, "append", 1)
    assert side.call_method(handle, "copy") == [1]

    def fails(method: str) -> bool:  # reported by this send, or by one after it
        try:
            side.send(handle, method)
        except SidecarError as exc:
            assert "AttributeError" in str(exc) and "no_such_method" in str(exc)
            return True
        return False

    assert fails("no_such_method") or until(lambda: fails("clear"), timeout=10)
    with pytest.raises(SidecarError, match="no_such_method"):  # and so does every later one
        side.call(divmod, 7, 2)


def test_a_function_by_name_and_a_failing_warm_up(tmp_path):
    with Sidecar(warm=("cnnav.no_such_module", "json")) as side:
        assert side.call("sys:modules.__contains__", "json")
        assert side.call("os:getpid") == side.pid != os.getpid()
        assert side.call("os.path:join", "a", "b") == os.path.join("a", "b")


def test_ctrl_c_does_not_reach_it_and_a_death_is_reported(side):
    os.kill(side.pid, signal.SIGINT)
    os.kill(side.pid, signal.SIGTERM)
    assert side.call("os:getpid") == side.pid
    os.kill(side.pid, signal.SIGKILL)
    with pytest.raises(SidecarError, match="has died"):
        side.call("os:getpid")


def test_close_ends_it_and_is_idempotent():
    side = Sidecar()
    pid = side.pid
    side.close()
    side.close()
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # reaped
    with pytest.raises(SidecarError, match="closed"):
        side.call("os:getpid")


def test_only_with_a_spare_core():
    assert start_sidecar(cores=1) is None
    side = start_sidecar(cores=2)
    try:
        assert isinstance(side, Sidecar)
    finally:
        side.close()


def test_a_learning_run_is_the_same_with_and_without_it(default_config_path, tmp_path,
                                                      monkeypatch):
    from cnnav.config import load_config
    from cnnav.draw import learning

    def drawn_by(curves, out, diagnostics=None, processes=1):
        """plot_learning's stand-in, which names the process that called it (the figures
        themselves: tests/draw/test_learning.py; drawn by a sidecar after a real SIGINT:
        test_learn_sigint.py)"""
        for name in learning.LEARN_FIGURES:
            (out / name).write_text(str(os.getpid()))
        return [out / name for name in learning.LEARN_FIGURES]

    monkeypatch.setattr(learning, "plot_learning", drawn_by)  # the sidecar forks with it
    config = load_config(default_config_path, ["learning.max_actions=150",
                                               f"output_dir={tmp_path}"])
    with_it, s1 = run_learn(config, tmp_path / "with", sidecar=True)
    assert s1.figures == learning.LEARN_FIGURES  # in the order listed, drawn there
    (drew,) = {(with_it / png).read_text() for png in s1.figures}
    assert int(drew) != os.getpid()
    without, s2 = run_learn(config, tmp_path / "without", sidecar=False)
    assert {(without / png).read_text() for png in s2.figures} == {str(os.getpid())}
    for name in ("model.json", "state.json", "curves.csv"):
        assert (with_it / name).read_bytes() == (without / name).read_bytes(), name
    assert _messages(with_it / "log.mcap") == _messages(without / "log.mcap")
    assert log_info(with_it / "log.mcap")["complete"]
    assert s1.actions == s2.actions == 150
