"""The MCAP log of a run, for Foxglove: arena, robot pose, sonar beams, targets and metrics.

Channels (JSON messages with JSON Schemas, see :mod:`cnnav.recording.schemas`):

- ``/arena`` (``foxglove.SceneUpdate``), once at t = 0: floor, walls, obstacles, target areas
  with their numbers, start poses, in frame ``world``;
- ``/robot`` (``foxglove.SceneUpdate``), once at t = 0: body octagon, heading arrow, sonar
  transducers, in ``base_link``, frame-locked (it follows ``/tf``);
- ``/targets`` (``foxglove.SceneUpdate``), at t = 0 and whenever the active target changes or
  moves or a target is found: the active one orange, those found grey, with labels;
- ``/tf`` (``foxglove.FrameTransform``), every action and the start pose: ``world`` ->
  ``base_link`` from ``rec.after.pose``;
- ``/sonar`` (``foxglove.SceneUpdate``), every action and the start: one beam per sonar from
  the transducer to its range, in ``base_link``;
- ``/metrics`` (``cnnav.Metrics``), every action: every scalar of the StepRecord, flat, for
  the Plot panel (``/metrics.rf``, ``/metrics.sigma``, ``/metrics.k_a`` ...); its keys, schema
  and message are derived from the record's dataclass fields
  (:func:`cnnav.recording.schemas.metric_quantities`).

Log times are **simulated** time (``rec.after.time_s`` in nanoseconds, the static scene at
0), never the wall clock, so one recorder holds one episode (times must not go back). The file also
carries the resolved config (attachment ``config.yaml``, ``application/yaml``), the arena
(``arena.yaml``) and a metadata record ``cnnav`` (seed, cnnav version, config digest, arena
name, and the caller's ``metadata``).

Loss on SIGKILL. Messages collect in an MCAP chunk in memory; the chunk is finished
(compressed, written with its message index) and the file flushed to the kernel as soon as
``flush_interval_s`` (0.5 s) of wall-clock time or ``flush_records`` (500) actions have passed
since the last flush, checked at every record. A killed process loses only the open chunk:
at most the last 0.5 s, or 500 actions, of what it recorded. Data handed to the kernel
survives the death of the process; ``fsync`` would only guard against a power cut, at a cost
per call, so it is not used. A killed file has no summary or footer; it reads up to its last
complete chunk with a streaming reader (:func:`cnnav.recording.inspect.log_info`, Foxglove).
(If the loop stalls between two records, the open chunk waits for the next record or close.)
A learning run's log is written by a sidecar process (:class:`cnnav.jobs.sidecar.SidecarLog`:
the same recorder, fed the records' :func:`log_row`); killed, the run loses only the rows not
yet sent to it (at most 100 actions, or 0.5 s), and the sidecar finishes the file.

Choice of the writer. Prototypes of each candidate, measured on this machine (2 shared
cores) on 5,000 synthetic actions of /tf, /sonar (8 beams) and a 45-number /metrics each,
flushed every second, zstd chunks [us per action, KiB per 1,000 actions]:

- mcap 1.6 (pure Python writer) + stdlib ``json`` messages: 101-110 us, 816 KiB;
- mcap 1.6 + ``orjson`` messages: 37 us, 816 KiB  (chosen);
- mcap 1.6 + protobuf (foxglove-schemas-protobuf 0.4, mcap-protobuf-support 0.6, protobuf
  7.37; metrics as orjson JSON): 41 us, 761 KiB;
- foxglove-sdk 0.30.3 (it installs here: one abi3 Rust wheel; protobuf with its built-in
  schemas, written by its Rust MCAP writer; metrics as orjson JSON): 30 us, 764 KiB.

All fit the ~150 us budget once the encoder is fast; stdlib ``json`` spends ~0.5 us per float.
The SDK is ~7 us per action faster, but it is a large native extension with a global default
context, a module rename inside its 0.x API (``foxglove.schemas`` deprecated for
``foxglove.messages``) and multi-threaded zstd by default (the two cores are the
simulator's); its protobuf messages, like those of mcap + protobuf, need protobuf and the
Foxglove descriptors to be read back. mcap (already a dependency) with JSON gives one
encoding for every channel, ``/metrics`` included, messages that any tool reads and that the
tests validate against the declared schemas, and full control of chunking and flushing;
orjson (a small, widely used wheel) makes it fast. Foxglove reads JSON messages whose schema
is named ``foxglove.SceneUpdate`` etc. like its protobuf ones; the field names, arrays and
enums of the schemas here were checked against foxglove-schemas-protobuf 0.4.

This recorder as written (full SceneEntity fields, /targets, the start pose): ``bench_mcap``
46-52 us and 807 KiB per 1,000 synthetic actions; on the records of a real 3,000-action learn
run, 45-56 us replayed alone and ~70 us measured inside the run (caches shared with the
simulator), 720 KiB per 1,000 actions (about 11 MB for 15,000).
"""

from __future__ import annotations

import functools
import math
import struct
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import orjson
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

from cnnav import __version__
from cnnav.arena import Arena
from cnnav.config import ExperimentConfig, yaml_dump
from cnnav.errors import CnnavError, located
from cnnav.quantities import flat_quantities
from cnnav.recording import scene
from cnnav.recording.schemas import frame_transform_schema, metrics_schema, scene_update_schema
from cnnav.records import StepRecord
from cnnav.robot.interface import Pose, Reading

_DUMPS_OPT = orjson.OPT_SERIALIZE_NUMPY  # numpy scalars from the model serialise as numbers


def time_ns(t_s: float) -> int:
    """Simulated seconds as MCAP log time [ns] (never negative)."""
    return max(0, int(round(t_s * 1e9)))


def _dumps(obj) -> bytes:
    return orjson.dumps(obj, option=_DUMPS_OPT)


@functools.cache
def _metrics_builder(record: type) -> tuple[tuple[str, ...], Callable[[StepRecord], tuple]]:
    """The ``/metrics`` keys of :func:`~cnnav.recording.schemas.metric_quantities` (without
    the log's counts), in their order, and a function ``rec -> values`` giving their values
    in that order (None where a value is None): generated once per record type from its flat
    quantities (the way :mod:`dataclasses` writes ``__init__``), one attribute chain per key,
    so that an action costs no loop over getters (~3 us instead of ~8). The values are a
    plain tuple, cheap to hand to another process (:func:`log_row`)."""
    lines = ["def values(rec):"]
    groups: list[tuple[tuple[str, ...], list[str], bool]] = []  # path, keys, element-wise
    for q in flat_quantities(record):
        if q.index is None or q.index == 0:
            groups.append((q.path, [q.key], q.index is not None))
        else:
            groups[-1][1].append(q.key)
    out: list[str] = []
    for n, (path, keys, elements) in enumerate(groups):
        for name in path:
            if not name.isidentifier():  # pragma: no cover - dataclass fields are identifiers
                raise TypeError(f"{record.__name__}: field {name!r}")
        lines.append(f"    v{n} = rec.{'.'.join(path)}")
        if not elements:
            out.append(f"v{n}")
        else:
            names = [f"e{n}_{i}" for i in range(len(keys))]
            # as many elements as keys, or an error; all None where the value is None
            lines.append(f"    {', '.join(names)}, = (None,) * {len(keys)} if v{n} is None "
                         f"else v{n}")
            out.extend(names)
    lines.append(f"    return ({', '.join(out)},)")
    namespace: dict = {}
    exec("\n".join(lines), namespace)  # noqa: S102 - source built above from field names
    keys = tuple(k for _, ks, _ in groups for k in ks)
    return keys, namespace["values"]


def _metrics_from(keys: tuple[str, ...], values: tuple, found: tuple, found_total: int) -> dict:
    """The ``/metrics`` message from the values of ``keys`` (None ones left out), the targets
    this action found and the run's total."""
    msg = {k: v for k, v in zip(keys, values, strict=True) if v is not None}
    msg["n_found"] = len(found)
    msg["found_total"] = found_total
    return msg


def metrics_message(rec: StepRecord, found_total: int) -> dict:
    """The ``/metrics`` message of one action: the keys of ``schemas.metric_quantities``.

    Optional values that are None are left out: Foxglove's JSON Schema support has no null.
    """
    keys, values = _metrics_builder(type(rec))
    return _metrics_from(keys, values(rec), rec.after.targets_found, found_total)


class JsonTemplate:
    """The JSON of ``build(*values)`` for messages whose only varying parts are numbers: built
    once with a marker in place of each value and cut at the markers; :meth:`encode` dumps the
    numbers in one orjson call and splices them in. The bytes are those of
    ``_dumps(build(*values))`` (orjson writes a number the same way wherever it stands).

    ``values`` must be ints, floats or bools (no strings, no containers: their JSON could hold
    the comma the numbers are split at); ``build`` must place each value once, unchanged.
    """

    def __init__(self, build: Callable[..., dict], n: int):
        markers = [f"\x00cnnav-value-{i}\x00" for i in range(n)]
        data = _dumps(build(*markers))
        pieces, order, rest = [], [], data
        while True:
            found = [(rest.find(_dumps(m)), i) for i, m in enumerate(markers) if i not in order]
            found = [(at, i) for at, i in found if at >= 0]
            if not found:
                break
            at, i = min(found)
            pieces.append(rest[:at])
            order.append(i)
            rest = rest[at + len(_dumps(markers[i])):]
        if sorted(order) != list(range(n)):
            raise ValueError(f"build placed {len(order)} of its {n} values")
        pieces.append(rest)
        self._pieces = tuple(pieces)
        self._order = tuple(order)
        self._in_order = self._order == tuple(range(n))

    def encode(self, values) -> bytes:
        nums = _dumps(values)[1:-1].split(b",")
        if not self._in_order:
            nums = [nums[i] for i in self._order]
        if len(nums) != len(self._order):
            raise ValueError(f"{len(nums)} values for a template of {len(self._order)}")
        out = [b""] * (2 * len(nums) + 1)
        out[0::2] = self._pieces
        out[1::2] = nums
        return b"".join(out)


def encode_metrics(msg: dict) -> bytes:
    """``msg`` as JSON; non-finite numbers (which JSON cannot carry, orjson writes them as
    null) are left out, so the message still matches its schema."""
    data = _dumps(msg)
    if b"null" in data:  # rare: NaN or inf somewhere (or the word in a string)
        data = _dumps({k: v for k, v in msg.items()
                       if not (isinstance(v, float) and not math.isfinite(v))})  # fmt: skip
    return data


#: a Message record's head: opcode, record length, channel id, sequence, log and publish time
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIXED = 22  # bytes of a Message record's content before its data


class MessageAdder:
    """``Writer.add_message(channel, t, data, t)`` of mcap 1.x's chunked writer, faster: the
    same Message record (packed in one call instead of six writes through a RecordBuilder),
    the same chunk index entry, chunk and file statistics, and the same check for a full
    chunk; the file's bytes are those ``add_message`` writes (tests/recording/test_mcap_log.py
    compares them). It reaches into the writer's private state, so :meth:`of` returns None
    for a writer laid out otherwise (another mcap version), and the caller uses add_message.
    Measured: 2-3 us per message instead of ~10 (the log's three messages of an action)."""

    def __init__(self, writer: Writer):
        self._writer = writer
        self._stats = writer._Writer__statistics
        self._chunk = writer._Writer__chunk_builder
        self._chunk_size = writer._Writer__chunk_size
        self._finalize = writer._Writer__maybe_finalize_chunk

    @classmethod
    def of(cls, writer: Writer) -> MessageAdder | None:
        try:
            adder = cls(writer)
            chunk = adder._chunk
            ok = (chunk is not None and hasattr(chunk.record_writer, "_buffer")
                  and isinstance(chunk.message_indices, dict)
                  and all(hasattr(chunk, a) for a in ("num_messages", "message_start_time",
                                                       "message_end_time"))
                  and all(hasattr(adder._stats, a) for a in (
                      "message_count", "message_start_time", "message_end_time",
                      "channel_message_counts")))
        except AttributeError:
            return None
        return adder if ok else None

    def __call__(self, channel_id: int, t_ns: int, data: bytes) -> None:
        st = self._stats
        if st.message_count == 0 or t_ns < st.message_start_time:
            st.message_start_time = t_ns
        if t_ns > st.message_end_time:
            st.message_end_time = t_ns
        st.channel_message_counts[channel_id] += 1
        st.message_count += 1
        chunk = self._chunk
        if chunk.num_messages == 0 or t_ns < chunk.message_start_time:
            chunk.message_start_time = t_ns
        if t_ns > chunk.message_end_time:
            chunk.message_end_time = t_ns
        buf = chunk.record_writer._buffer
        offset = buf.tell()
        index = chunk.message_indices.get(channel_id)
        if not index:
            index = chunk.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                     records=[])
        index.records.append((t_ns, offset))
        chunk.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(_MESSAGE_OPCODE, _MESSAGE_FIXED + len(data), channel_id, 0,
                                     t_ns, t_ns))
        buf.write(data)
        if buf.tell() > self._chunk_size:
            self._finalize()


def reading_part(r: Reading) -> tuple:
    """What the log takes of a reading, as plain values: time [s], pose x, y [m], theta
    [deg], the sonar ranges [m], the targets found, the active target and its position."""
    p = r.pose
    return (r.time_s, p.x, p.y, p.theta_deg, r.sonar, r.targets_found, r.active_target,
            r.target_xy)


def log_row(rec: StepRecord, start: bool = False) -> tuple:
    """What :meth:`McapRecorder.record_row` logs of ``rec``, as plain values: the reading
    before it (with ``start``: the first record of a log, whose start it is; else None), the
    reading after it (:func:`reading_part`), the ``/metrics`` keys and values. Cheap to make
    (~4 us) and to hand to another process (:class:`cnnav.jobs.sidecar.SidecarLog`),
    unlike the record's dataclasses; the keys are one tuple per record type, which a pickle
    of many rows holds once."""
    keys, values = _metrics_builder(type(rec))
    return (reading_part(rec.before) if start else None, reading_part(rec.after), keys,
            values(rec))


class McapRecorder:
    """Writes a run's MCAP log (see the module docstring); a :class:`cnnav.records.Recorder`.

    ``path``: the new file (an existing file is never overwritten: CnnavError);
    ``config``, ``arena``: the run's, for the attachments and the static scene;
    ``metadata``: extra key/value strings for the ``cnnav`` metadata record;
    ``flush_interval_s`` [s, wall clock] and ``flush_records`` [actions]: finish the chunk and
    flush the file when either has passed since the last flush (bounds the loss on SIGKILL);
    ``compression``: "zstd", "lz4" or "none" for the chunks; ``fast``: messages through
    :class:`MessageAdder` (False: mcap's ``Writer.add_message``; the same bytes).

    ``record(rec)`` once per action, ``close()`` once at the end (idempotent; also on leaving a
    ``with`` block) writes the summary and footer.
    """

    def __init__(
        self,
        path: Path,
        config: ExperimentConfig,
        arena: Arena,
        metadata: dict[str, str] | None = None,
        *,
        flush_interval_s: float = 0.5,
        flush_records: int = 500,
        compression: str = "zstd",
        fast: bool = True,
    ):
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.flush_records = int(flush_records)
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                 "none": CompressionType.NONE}  # fmt: skip
        if compression not in kinds:
            raise ValueError(f"compression must be one of {sorted(kinds)}, not {compression!r}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._fh = open(self.path, "xb")  # noqa: SIM115 - closed in close()
        except FileExistsError:
            raise CnnavError(located(self.path, None, "already exists; not overwritten")) from None
        self._closed = False
        try:
            self._w = Writer(self._fh, chunk_size=8 * 1024 * 1024, compression=kinds[compression])
            adder = MessageAdder.of(self._w) if fast else None
            self._add = adder or (lambda ch, t, data: self._w.add_message(ch, t, data, t))
            self._start(config, arena, metadata or {})
        except BaseException:
            self._fh.close()
            self._closed = True
            self.path.unlink(missing_ok=True)  # no half-made file blocking a retry
            raise

    # ----------------------------------------------------------------------- setup
    def _start(self, config: ExperimentConfig, arena: Arena, metadata: dict[str, str]) -> None:
        w = self._w
        w.start(profile="", library=f"cnnav {__version__}")
        w.add_attachment(0, 0, "config.yaml", "application/yaml", config.to_yaml().encode())
        arena_yaml = yaml_dump(arena.model_dump(mode="json"))
        w.add_attachment(0, 0, "arena.yaml", "application/yaml", arena_yaml.encode())
        meta = {
            "seed": str(config.seed),
            "cnnav_version": __version__,
            "config_digest": config.digest(),
            "arena": arena.name,
            **{str(k): str(v) for k, v in metadata.items()},
        }
        w.add_metadata("cnnav", meta)

        def channel(topic: str, name: str, schema: dict) -> int:
            sid = w.register_schema(name, "jsonschema", _dumps(schema))
            return w.register_channel(topic, "json", sid)

        scene_schema = scene_update_schema()
        self._ch_arena = channel("/arena", "foxglove.SceneUpdate", scene_schema)
        self._ch_robot = channel("/robot", "foxglove.SceneUpdate", scene_schema)
        self._ch_targets = channel("/targets", "foxglove.SceneUpdate", scene_schema)
        self._ch_tf = channel("/tf", "foxglove.FrameTransform", frame_transform_schema())
        self._ch_sonar = channel("/sonar", "foxglove.SceneUpdate", scene_schema)
        self._ch_metrics = channel("/metrics", "cnnav.Metrics", metrics_schema())

        self._sonar = scene.SonarBeams(config.robot)
        self._sonar_json = JsonTemplate(self._sonar.message_from, self._sonar.n_values)
        self._positions = {t.id: (t.x, t.y) for t in arena.targets}
        self._found: dict[int, int] = {}
        self._found_total = 0
        self._active: int | None = None
        self._started = False  # the first record also logs the start (rec.before)
        self._last_t = 0
        self._write(self._ch_arena, 0, scene.arena_scene(arena))
        self._write(self._ch_robot, 0, scene.robot_scene(config.robot))
        self._write(self._ch_targets, 0, self._targets_msg(0))
        self._flush()

    # ----------------------------------------------------------------------- writing
    def _write(self, channel: int, t_ns: int, msg: dict) -> None:
        self._add(channel, t_ns, _dumps(msg))

    def _write_tf_sonar(self, t_ns: int, part: tuple) -> None:
        """``/tf`` and ``/sonar`` of a reading's part of a row (:func:`reading_part`;
        ``/sonar``: the bytes of :meth:`scene.SonarBeams.update`, spliced from a template)."""
        add = self._add
        _, x, y, theta_deg, sonar = part[:5]
        add(self._ch_tf, t_ns, _dumps(scene.frame_transform(t_ns, Pose(x, y, theta_deg))))
        add(self._ch_sonar, t_ns, self._sonar_json.encode(self._sonar.values(t_ns, sonar)))

    def _flush(self) -> None:
        self._w.flush()
        self._since_flush = 0
        self._flushed_at = time.monotonic()

    def _targets_msg(self, t_ns: int) -> dict:
        return scene.targets_scene(t_ns, self._positions, self._active, self._found)

    def _targets_changed(self, part: tuple) -> bool:
        """Update the target state from a reading's part of a row; True if ``/targets`` must
        be re-sent."""
        found, active, target_xy = part[5:]
        changed = bool(found)
        for tid in found:
            self._found[tid] = self._found.get(tid, 0) + 1
        if active != self._active:
            self._active = active
            changed = True
        if active is not None and target_xy is not None:
            xy = (float(target_xy[0]), float(target_xy[1]))
            if self._positions.get(active) != xy:
                self._positions[active] = xy
                changed = True
        return changed

    def record(self, rec: StepRecord) -> None:
        """Log one action at simulated time ``rec.after.time_s``."""
        self.record_row(log_row(rec, start=not self._started))

    def record_row(self, row: tuple) -> None:
        """Log one action from its :func:`log_row` (the rows of one run, in order, the first
        with ``start``)."""
        if self._closed:
            raise RuntimeError(f"{self.path}: record() after close()")
        self._started = True
        before, after, keys, values = row
        t = time_ns(after[0])
        if before is not None:
            t0 = min(time_ns(before[0]), t)
            self._write_tf_sonar(t0, before)
            if self._targets_changed(before):
                self._write(self._ch_targets, t0, self._targets_msg(t0))
        self._write_tf_sonar(t, after)
        if self._targets_changed(after):
            self._write(self._ch_targets, t, self._targets_msg(t))
        found = after[5]
        self._found_total += len(found)
        data = encode_metrics(_metrics_from(keys, values, found, self._found_total))
        self._add(self._ch_metrics, t, data)
        self._last_t = t
        self._since_flush += 1
        if (
            self._since_flush >= self.flush_records
            or time.monotonic() - self._flushed_at >= self.flush_interval_s
        ):
            self._flush()

    def record_rows(self, rows: list[tuple]) -> None:
        """:meth:`record_row` of each row, in order."""
        for row in rows:
            self.record_row(row)

    def add_metadata(self, name: str, data: dict) -> None:
        """A metadata record ``name`` of key/value strings (e.g. how a robot's link drove the
        actions, at the end of a run)."""
        self._w.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def close(self) -> None:
        """Finish the file (summary, footer); idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._w.finish()
        finally:
            self._fh.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
