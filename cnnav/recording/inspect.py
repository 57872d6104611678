"""What an MCAP log holds: channels with message counts, time range, attachments, metadata.

A complete file is read from its summary (statistics, indexes) without touching the data. A
file without one, typically a run killed mid-way (no summary, no footer), is read from the
start with the streaming reader until the first record that cannot be read: everything in
the complete chunks before the cut is counted, and the result says where it stopped.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from cnnav.errors import CnnavError, located

MAGIC = b"\x89MCAP0\r\n"


def _check_file(path: Path) -> None:
    if not path.exists():
        raise CnnavError(located(path, None, "file not found"))
    if not path.is_file():
        raise CnnavError(located(path, None, "not a file"))
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(MAGIC))
    except OSError as exc:
        raise CnnavError(located(path, None, f"cannot read: {exc.strerror or exc}")) from None
    if head != MAGIC:
        what = "empty file" if not head else "no MCAP magic at the start"
        raise CnnavError(located(path, None, f"not an MCAP file ({what})"))


def _result(path, header, channels, schemas, counts, t_min, t_max, attachments, metadata):
    return {
        "path": str(path),
        "library": header.library if header else "",
        "profile": header.profile if header else "",
        "messages": sum(counts.values()),
        "start_s": None if t_min is None else t_min / 1e9,
        "end_s": None if t_max is None else t_max / 1e9,
        "channels": [
            {
                "topic": ch.topic,
                "schema": schemas[ch.schema_id].name if ch.schema_id in schemas else "",
                "encoding": ch.message_encoding,
                "messages": counts.get(cid, 0),
            }
            for cid, ch in sorted(channels.items())
        ],
        "attachments": attachments,
        "metadata": metadata,
    }


def _from_summary(path: Path) -> dict[str, Any] | None:
    """The info of a complete file, from its summary; None if it has no usable summary."""
    try:
        with open(path, "rb") as fh:
            reader = SeekingReader(fh)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            header = reader.get_header()
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception:  # noqa: BLE001 - no footer or summary (a killed run, a damaged end):
        return None  # the streaming read reads what there is and says where it stopped
    st = summary.statistics
    attachments = [
        {"name": a.name, "media_type": a.media_type, "bytes": a.data_size}
        for a in summary.attachment_indexes
    ]
    empty = st.message_count == 0
    out = _result(
        path, header, summary.channels, summary.schemas, dict(st.channel_message_counts),
        None if empty else st.message_start_time, None if empty else st.message_end_time,
        attachments, metadata,
    )  # fmt: skip
    out.update(complete=True, truncated=False, stopped_at=None)
    return out


def _streamed(path: Path) -> dict[str, Any]:
    """The info of any MCAP file, read record by record up to its first unreadable record."""
    header = None
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    counts: dict[int, int] = {}
    t_min = t_max = None
    attachments: list[dict] = []
    metadata: dict[str, dict[str, str]] = {}
    complete, stopped_at = False, None  # complete: the footer and the closing magic read
    with open(path, "rb") as fh:
        try:
            for r in StreamReader(fh).records:
                if isinstance(r, Message):
                    counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                    t_min = r.log_time if t_min is None else min(t_min, r.log_time)
                    t_max = r.log_time if t_max is None else max(t_max, r.log_time)
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Schema):
                    schemas[r.id] = r
                elif isinstance(r, Attachment):
                    attachments.append(
                        {"name": r.name, "media_type": r.media_type, "bytes": len(r.data)}
                    )
                elif isinstance(r, Metadata):
                    metadata[r.name] = dict(r.metadata)
                elif isinstance(r, Header):
                    header = r
                elif isinstance(r, Footer):
                    complete = True
        except Exception as exc:  # noqa: BLE001 - the cut of a killed run shows up as any of
            # EndOfFile, struct.error (a record's header cut), a decompression or CRC error
            # (a chunk cut); everything before it was read.
            stopped_at = f"{type(exc).__name__}: {exc}".rstrip(": ") + f" (after byte {fh.tell()})"
    out = _result(path, header, channels, schemas, counts, t_min, t_max, attachments, metadata)
    complete = complete and stopped_at is None
    out.update(complete=complete, truncated=not complete, stopped_at=stopped_at)
    return out


def log_info(path: str | Path) -> dict[str, Any]:
    """Channels (topic, schema, encoding, messages), time range [simulated s], attachments and
    metadata of an MCAP file, complete or truncated.

    Keys: ``path``, ``complete`` (has its footer), ``truncated`` (ends early; then
    ``stopped_at`` says how), ``messages``, ``start_s``, ``end_s``, ``channels`` (list of
    dicts), ``attachments`` (name, media_type, bytes), ``metadata`` (name -> key/values),
    ``library``, ``profile``. A missing or non-MCAP file raises CnnavError.
    """
    p = Path(path)
    _check_file(p)
    return _from_summary(p) or _streamed(p)
