import pytest

from cnnav.errors import CnnavError
from cnnav.recording.inspect import log_info


def counts(info):
    return {c["topic"]: c["messages"] for c in info["channels"]}


def test_complete_file_from_summary(write_log):
    path, recs = write_log(120, flush_records=50)
    info = log_info(path)
    assert info["complete"] and not info["truncated"] and info["stopped_at"] is None
    c = counts(info)
    assert c["/metrics"] == 120 and c["/tf"] == 121 and c["/arena"] == 1
    assert info["messages"] == sum(c.values())
    assert info["start_s"] == 0.0
    assert info["end_s"] == pytest.approx(recs[-1].after.time_s)
    schemas = {c["topic"]: (c["schema"], c["encoding"]) for c in info["channels"]}
    assert schemas["/tf"] == ("foxglove.FrameTransform", "json")
    assert schemas["/metrics"] == ("cnnav.Metrics", "json")
    names = {a["name"]: a["media_type"] for a in info["attachments"]}
    assert names == {"config.yaml": "application/yaml", "arena.yaml": "application/yaml"}
    assert info["metadata"]["cnnav"]["seed"] == "7"


def test_truncated_files_read_up_to_the_cut(write_log, tmp_path):
    path, recs = write_log(300, flush_records=50)
    data = path.read_bytes()
    full = counts(log_info(path))
    last = -1
    for frac in [i / 23 for i in range(1, 23)] + [0.999]:
        cut = tmp_path / "cut.mcap"
        cut.write_bytes(data[: max(8, int(len(data) * frac))])
        info = log_info(cut)
        assert info["truncated"] and not info["complete"]
        assert info["stopped_at"]
        c = counts(info)
        n = c.get("/metrics", 0)
        assert n >= last  # a longer prefix never holds fewer messages
        last = n
        assert all(c[t] <= full[t] for t in c)
        if n:  # the metrics read are the first n actions: the time range ends at action n
            assert info["end_s"] == pytest.approx(recs[n - 1].after.time_s)
            assert n % 50 == 0 or n == 300  # whole chunks only
    assert last == 300  # near the end, every chunk is there (the summary is what is cut)


def test_streaming_reads_the_same_as_the_summary(write_log, tmp_path):
    path, _ = write_log(80, flush_records=30)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:-1])  # only the closing magic is damaged
    a, b = log_info(path), log_info(cut)
    assert a["channels"] == b["channels"]
    assert (a["start_s"], a["end_s"]) == (b["start_s"], b["end_s"])
    assert a["attachments"] == b["attachments"] and a["metadata"] == b["metadata"]
    assert b["truncated"]


def test_missing_and_non_mcap_files(tmp_path):
    with pytest.raises(CnnavError, match="file not found"):
        log_info(tmp_path / "nope.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_text("not an mcap file at all\n")
    with pytest.raises(CnnavError, match="not an MCAP file"):
        log_info(bad)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(CnnavError, match="empty"):
        log_info(empty)
    with pytest.raises(CnnavError, match="not a file"):
        log_info(tmp_path)


def test_a_damaged_chunk_is_found_not_counted_from_the_summary(write_log, tmp_path):
    """The summary of a log whose middle chunk is corrupted still claims every message (it
    said "complete"): every chunk is read, and the log is damaged, with what could be read."""
    path, _ = write_log(300, flush_records=50)
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 40] = bytes(b ^ 0xFF for b in data[middle:middle + 40])
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data))
    info = log_info(bad)
    assert info["damaged"] and not info["complete"] and not info["truncated"]
    n = counts(info).get("/metrics", 0)
    assert 0 < n < 300 and n % 50 == 0  # the whole chunks before the damaged one
    assert info["stopped_at"].endswith(f"the summary counts {log_info(path)['messages']} "
                                       f"messages, {info['messages']} could be read")
