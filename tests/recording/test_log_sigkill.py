import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from cnnav.recording.inspect import log_info

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

CHILD = Path(__file__).with_name("mcap_child.py")


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_sigkill_loses_at_most_about_the_last_second(tmp_path):
    out = tmp_path / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, str(CHILD), str(out), "three_rooms", "3000"],  # 3 s worth
        stdout=subprocess.PIPE,
        text=True,
    )
    progress: list[tuple[float, int]] = []  # (when the parent read it, actions recorded)
    try:
        assert child.stdout.readline().strip() == "ready"

        def read():
            for line in child.stdout:
                if line.strip().isdigit():
                    progress.append((time.monotonic(), int(line)))

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        time.sleep(1.5)
        killed_at = time.monotonic()
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
        reader.join(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL
    assert progress, "the child printed no progress"
    printed = max(n for _, n in progress)
    # everything the child had recorded 1 s before the kill is in the file
    before = [n for t, n in progress if t <= killed_at - 1.0]
    must_have = max(before, default=0)

    info = log_info(out)
    assert info["truncated"] and not info["complete"]
    metrics = {c["topic"]: c["messages"] for c in info["channels"]}["/metrics"]
    assert must_have <= metrics <= printed + 99
    assert metrics >= printed - 1000  # well under ~1 s of actions lost
    assert info["metadata"]["cnnav"]["child"] == "1"
    assert info["end_s"] == pytest.approx(metrics * 0.7)  # synthetic actions are 0.7 s apart
