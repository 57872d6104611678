"""What an MCAP log holds: channels with message counts, time range, attachments, metadata.

Every record is read, every chunk decompressed and its CRC checked, so the counts are what a
reader gets, not what the file's summary claims. A file without a footer, typically a run
killed mid-way, is read up to the first record that cannot be read: everything in the
complete chunks before the cut is counted, and the result says where it stopped
(``truncated``). A file that has its end but a record that cannot be read (a corrupted
chunk), or whose summary counts other messages than were read, is ``damaged``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from cnnav.errors import CnnavError, located
from cnnav.userfiles import open_regular

MAGIC = b"\x89MCAP0\r\n"


#: a chunk may decompress to at most this [bytes] (cnnav writes 8 MB chunks); a damaged
#: chunk header claiming more is not believed
MAX_CHUNK_BYTES = 1 << 30


def _check_file(path: Path) -> None:
    """A regular file that starts with the MCAP magic, or CnnavError."""
    try:
        with open_regular(path) as fh:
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


def _summary_counts(path: Path) -> dict[int, int] | None:
    """The message counts by channel that the file's summary claims (None without one)."""
    try:
        with open(path, "rb") as fh:
            summary = SeekingReader(fh).get_summary()
    except Exception:  # noqa: BLE001 - no footer or summary (a killed run, a damaged end)
        return None
    if summary is None or summary.statistics is None:
        return None
    return dict(summary.statistics.channel_message_counts)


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
        size = os.fstat(fh.fileno()).st_size
        try:
            for r in _records(StreamReader(fh, emit_chunks=True, validate_crcs=True,
                                           record_size_limit=size)):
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
            # (a chunk cut or damaged); everything before it was read.
            stopped_at = f"{type(exc).__name__}: {exc}".rstrip(": ") + f" (after byte {fh.tell()})"
        fh.seek(max(0, size - len(MAGIC)))
        ends = fh.read() == MAGIC  # the file was finished: a failure inside it is damage
    out = _result(path, header, channels, schemas, counts, t_min, t_max, attachments, metadata)
    claimed = _summary_counts(path) if ends else None
    if claimed is not None and claimed != counts:
        read = f"the summary counts {sum(claimed.values())} messages, {sum(counts.values())} "
        stopped_at = f"{stopped_at}; {read}could be read" if stopped_at else f"{read}were read"
    complete = complete and stopped_at is None
    damaged = not complete and ends
    out.update(complete=complete, truncated=not complete and not damaged, damaged=damaged,
               stopped_at=stopped_at)
    return out


def _records(reader: StreamReader):
    """The reader's records with each chunk's opened (its CRC checked), a chunk claiming
    more than :data:`MAX_CHUNK_BYTES` refused instead of decompressed."""
    for r in reader.records:
        if isinstance(r, Chunk):
            if r.uncompressed_size > MAX_CHUNK_BYTES:
                raise ValueError(f"a chunk claims {r.uncompressed_size} bytes")
            yield from breakup_chunk(r, validate_crc=True)
        else:
            yield r


def log_info(path: str | Path) -> dict[str, Any]:
    """Channels (topic, schema, encoding, messages), time range [simulated s], attachments and
    metadata of an MCAP file, complete or truncated.

    Keys: ``path``, ``complete`` (read to its footer, every chunk whole, the counts those
    of its summary), ``truncated`` (ends early) or ``damaged`` (has its end, but a record
    cannot be read or the summary's counts differ): then ``stopped_at`` says how;
    ``messages``, ``start_s``, ``end_s``, ``channels`` (list of dicts), ``attachments``
    (name, media_type, bytes), ``metadata`` (name -> key/values), ``library``,
    ``profile``. A missing or non-MCAP file, or one that is not a regular file, raises
    CnnavError.
    """
    p = Path(path)
    _check_file(p)
    return _streamed(p)
