"""Child process of test_log_sigkill: logs synthetic actions at ~1000 per second until killed.

Usage: python mcap_child.py OUT.mcap ARENA_SOURCE N. Prints "ready" once the records are
made, then the number of actions recorded after every 100 of them (flushed at once).
"""

import sys
import time
from pathlib import Path

from cnnav.arena import load_arena, parse_arena
from cnnav.bench.mcap import BENCH_ARENA, synthetic_records
from cnnav.config import ExperimentConfig
from cnnav.recording.mcap_log import McapRecorder


def main() -> None:
    out, arena_src, n = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    arena = parse_arena(BENCH_ARENA, "child") if arena_src == "-" else load_arena(arena_src)
    config = ExperimentConfig(seed=11)
    recs = synthetic_records(config, arena, n)
    rec = McapRecorder(out, config, arena, {"child": "1"})
    print("ready", flush=True)
    t0 = time.monotonic()
    for i, r in enumerate(recs):
        rec.record(r)
        if (i + 1) % 100 == 0:
            print(i + 1, flush=True)
        lag = t0 + (i + 1) / 1000.0 - time.monotonic()  # pace: 1000 actions per second
        if lag > 0:
            time.sleep(lag)
    rec.close()
    print("closed", flush=True)


if __name__ == "__main__":
    main()
