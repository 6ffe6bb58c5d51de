"""Session recordings: every session is written to an MCAP file as it runs, and read by time.

A recording holds the protocol's own messages (``/uuvtwin/hello``, ``/uuvtwin/frame``,
``/uuvtwin/event``, ``/uuvtwin/camera``), JSON with the pydantic models' JSON Schemas, so a
replay sends exactly what the live session sent; and the same data as Foxglove's well-known
schemas (:mod:`uuvtwin.io.foxglove`) so the file opens in Foxglove as it is. The JPEG of a
camera message is stored once, in ``/camera/image``; ``/uuvtwin/camera`` is its header.

**Crash safety.** MCAP writes a chunk only when it is full (256 KiB here, some 2 s of
frames at 50 Hz), so a killed process would lose them all. :class:`Recorder` finishes the chunk
whenever ``flush_interval`` wall seconds have passed, on the next write or on
:meth:`Recorder.flush` (for a timer when nothing is written), and hands each chunk to the
operating system at once: a ``kill -9`` loses at most the chunk in progress. A file whose
writer never closed it lacks its summary (the index); :func:`recover` rebuilds it.

**Seeking.** :class:`Recording` reads through the summary's chunk indexes: a lookup by time
decompresses only the chunk or two around that time, whatever the length of the file.

Synchronous on purpose: the session calls these from a worker thread.
"""

import base64
import json
import os
import struct
import threading
import time
from bisect import bisect_right
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Self, TypeVar

import orjson
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import FOOTER_SIZE, NonSeekingReader, SeekingReader
from mcap.records import Chunk, Header, Message, MessageIndex
from mcap.stream_reader import StreamReader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, MCAP0_MAGIC, CompressionType, Writer
from pydantic import BaseModel, ValidationError

from uuvtwin import __version__
from uuvtwin.io import foxglove
from uuvtwin.io.protocol import CameraHeader, Event, Frame, Hello

_PROFILE = "uuvtwin"
_LIBRARY = f"uuvtwin/{__version__} {LIBRARY_IDENTIFIER}"

_HELLO = "/uuvtwin/hello"
_FRAME = "/uuvtwin/frame"
_EVENT = "/uuvtwin/event"
_CAMERA = "/uuvtwin/camera"
_POSE = "/vehicle/pose"
_ESTIMATE = "/vehicle/estimate"
_FIX = "/vehicle/fix"
_TF = "/tf"
_TF_STATIC = "/tf_static"
"""Transforms that never change, on their own topic so that a player seeking anywhere finds
the last one (on /tf the vehicle's would hide it)."""
_IMAGE = "/camera/image"
_RAW = "/uuvtwin/raw"
RAW_ENCODING = "application/octet-stream"
"""The raw topic's message encoding: bytes as they came, in the link's own format."""
_LOG = "/log"

_TOPICS: dict[str, str] = {
    _HELLO: "uuvtwin.Hello",
    _FRAME: "uuvtwin.Frame",
    _EVENT: "uuvtwin.Event",
    _CAMERA: "uuvtwin.CameraHeader",
    _POSE: "foxglove.PoseInFrame",
    _ESTIMATE: "foxglove.PoseInFrame",
    _FIX: "foxglove.LocationFix",
    _TF: "foxglove.FrameTransform",
    _TF_STATIC: "foxglove.FrameTransform",
    _IMAGE: "foxglove.CompressedImage",
    _LOG: "foxglove.Log",
}
"""Every channel of a recording: topic → schema name."""

_MODELS: dict[str, type[BaseModel]] = {
    "uuvtwin.Hello": Hello,
    "uuvtwin.Frame": Frame,
    "uuvtwin.Event": Event,
    "uuvtwin.CameraHeader": CameraHeader,
}

_CHUNK_SIZE = 256 * 1024
"""bytes, uncompressed, at most in a chunk. A seek parses a whole chunk: a quarter of mcap's
default 1 MiB keeps it to milliseconds (instead of ~12 ms) when chunks fill before the flush
interval ends (a session faster than real time, a recovered file); the file is no larger
(zstd does as well on 256 KiB as on 1 MiB of frames)."""

_RECOVERY = "uuvtwin.recovery"
"""Name of the metadata record that :func:`recover` adds to the files it rebuilt."""

_DAMAGED = (McapError, ValueError, struct.error, zstandard.ZstdError, KeyError)
"""What mcap's reader raises on bytes that are not what they claim: an early end, a short
read, a truncated zstd frame, a CRC mismatch, an id no record defines. The half-written
record a killed writer leaves last is one of them."""


class RecordingError(ValueError):
    """A file that is not a usable recording; the message names the file and the fault."""


@dataclass(frozen=True)
class RecoveryReport:
    messages: int
    """messages saved in the rebuilt file"""
    last_log_time: int | None
    """ns since the Unix epoch, of the last message saved; None: none was"""


def _json(obj: object) -> bytes:
    # orjson: NaN and infinities as null like the models, numpy's floats as floats; a third
    # of pydantic_core.to_json's time on a Foxglove pose (0.38 against 1.3 µs)
    return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY)


class _File:
    """A file kept open for the object's life: ``with`` closes it."""

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""A Message record's head: opcode, record length, channel id, sequence, log and publish
time."""


class _Index(MessageIndex):
    """A chunk's message index written in one piece (mcap's writes 8 bytes a call)."""

    def write(self, stream: RecordBuilder) -> None:
        flat = [x for record in self.records for x in record]
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write(struct.pack(f"<HI{len(flat)}Q", self.channel_id, 8 * len(flat), *flat))
        stream.finish_record()


class _Writer(Writer):
    """mcap's writer, adding the messages of one log time in one call.

    Its own ``add_message`` builds a Message object and writes it in ten small pieces: a
    frame is up to six messages, recorded 50 times a simulated second (an import: ten times a
    second of log, at 880 bytes of a .tlog a frame). This writes the same records straight
    into the chunk in progress, byte for byte what mcap's writer writes (a test compares the
    files): 14 µs against 5–8.5 µs for a frame's four messages, the chunk's compression
    included, measured. It reaches into the
    writer's private chunk builder and statistics: mcap is pinned in uv.lock."""

    def add_messages(self, log_time: int, messages: list[tuple[int, bytes]]) -> None:
        """``messages``: (channel id, data), all logged and published at ``log_time``."""
        t = log_time
        chunk = self._Writer__chunk_builder  # type: ignore[attr-defined]
        buffer = chunk.record_writer._buffer
        at = buffer.tell()
        limit = self._Writer__chunk_size  # type: ignore[attr-defined]
        # the messages up to the one that fills the chunk (mcap ends the chunk after it)
        n, end = 0, at
        for _, data in messages:
            n += 1
            end += 31 + len(data)
            if end > limit:
                break
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        # the file's and the chunk's time spans (mcap's Statistics and ChunkBuilder)
        for span, empty in ((stats, stats.message_count == 0), (chunk, chunk.num_messages == 0)):
            span.message_start_time = t if empty else min(span.message_start_time, t)
            span.message_end_time = max(span.message_end_time, t)
        stats.message_count += n
        chunk.num_messages += n
        counts, indices = stats.channel_message_counts, chunk.message_indices
        parts: list[bytes] = []
        head = _MESSAGE_HEAD.pack
        for channel, data in messages[:n]:
            counts[channel] += 1
            index = indices.get(channel)
            if index is None:
                index = indices[channel] = _Index(channel, records=[])
            index.records.append((t, at))
            parts += (head(Opcode.MESSAGE, 22 + len(data), channel, 0, t, t), data)
            at += 31 + len(data)
        buffer.write(b"".join(parts))
        if end > limit:
            self._Writer__finalize_chunk()  # type: ignore[attr-defined]
            if n < len(messages):
                self.add_messages(log_time, messages[n:])


class Recorder(_File):
    """Writes one recording. Thread-safe: :meth:`flush` may come from a timer thread."""

    def __init__(self, path: Path, start_ns: int, *, flush_interval: float = 0.5) -> None:
        self.path = path
        self.start_ns = start_ns
        self._flush_interval = flush_interval
        self._lock = threading.Lock()
        self._closed = False
        # "x": a recording is never overwritten. Open for the recorder's life, closed by close().
        self._file = open(path, "xb")  # noqa: SIM115
        self._writer = _Writer(self._file, _CHUNK_SIZE, CompressionType.ZSTD)
        self._writer.start(profile=_PROFILE, library=_LIBRARY)
        schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        for topic, name in _TOPICS.items():
            if name not in schema_ids:
                model = _MODELS.get(name)
                schema = model.model_json_schema() if model else foxglove.SCHEMAS[name]
                schema_ids[name] = self._writer.register_schema(
                    name, SchemaEncoding.JSONSchema, _json(schema)
                )
            self._channels[topic] = self._writer.register_channel(
                topic, MessageEncoding.JSON, schema_ids[name]
            )
        self._flush()

    def write_hello(self, hello: Hello) -> None:
        if hello.start_ns != self.start_ns:
            raise ValueError(
                f"hello.start_ns {hello.start_ns} is not the recording's {self.start_ns}"
            )
        self._add(
            self.start_ns,
            [
                (_HELLO, hello.model_dump_json().encode()),
                (_TF_STATIC, _json(foxglove.enu_to_ned(self.start_ns))),
            ],
        )

    def write_frame(self, frame: Frame) -> None:
        """The frame, plus the vehicle's poses, position and transforms for Foxglove."""
        self.write_frame_json(frame.model_dump(), frame.model_dump_json().encode())

    def write_frame_json(self, frame: dict[str, Any], data: bytes) -> None:
        """A frame as the protocol's JSON: ``frame`` the object and ``data`` its text, as a
        session's source made it and sent it to the watchers (no model in between)."""
        t = frame["log_time"]
        truth, estimate, dock = frame["truth"], frame["estimate"], frame["dock"]
        messages = [(_FRAME, data)]
        if frame["latitude"] is not None and frame["longitude"] is not None:
            messages.append((_FIX, _json(foxglove.location_fix(frame))))
        if truth is not None:
            messages.append((_POSE, _json(foxglove.pose_in_frame(truth, t))))
        if estimate is not None:
            messages.append((_ESTIMATE, _json(foxglove.pose_in_frame(estimate, t))))
        # the scene shows where the vehicle is; live telemetry only knows where it thinks it is
        body = truth if truth is not None else estimate
        if body is not None:
            messages.append((_TF, _json(foxglove.frame_transform(foxglove.VEHICLE, body, t))))
        if dock is not None:
            messages.append((_TF, _json(foxglove.frame_transform(foxglove.DOCK, dock, t))))
        self._add(t, messages)

    def write_event(self, event: Event) -> None:
        self._add(
            event.log_time,
            [(_EVENT, event.model_dump_json().encode()), (_LOG, _json(foxglove.log(event)))],
        )

    def write_camera(self, header: CameraHeader, jpeg: bytes) -> None:
        t = header.log_time
        self._add(
            t,
            [
                (_CAMERA, header.model_dump_json().encode()),
                (_IMAGE, _json(foxglove.compressed_image(t, jpeg))),
            ],
        )

    def write_raw(self, log_time: int, data: bytes) -> None:
        """Bytes as a live link delivered them, at their arrival time, on ``/uuvtwin/raw``
        (no schema: they are the link's format), so the session can be decoded again bit
        for bit. The channel appears with the first bytes: other sessions have none."""
        with self._lock:
            if _RAW not in self._channels:
                self._channels[_RAW] = self._writer.register_channel(_RAW, RAW_ENCODING, 0)
        self._add(log_time, [(_RAW, data)])

    def flush(self) -> None:
        """Finish the chunk in progress and hand it to the OS. A no-op once closed, so that
        a timer may outlive the recording."""
        with self._lock:
            if not self._closed:
                self._flush()

    def close(self) -> None:
        """Write the summary (the index) and the footer, and sync the file to disk."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()

    def _add(self, log_time: int, messages: list[tuple[str, bytes]]) -> None:
        with self._lock:
            if self._closed:
                raise ValueError(f"recording {self.path} is closed")
            channels = self._channels
            self._writer.add_messages(log_time, [(channels[t], data) for t, data in messages])
            if time.monotonic() - self._last_flush >= self._flush_interval:
                self._flush()

    def _flush(self) -> None:
        # Writer.flush ends the chunk and flushes our file object: the bytes are the OS's,
        # which keeps them through a SIGKILL. No fsync: that guards against power loss only,
        # at a disk write every flush.
        self._writer.flush()
        self._last_flush = time.monotonic()


def is_complete(path: Path) -> bool:
    """The file ends with an MCAP footer and magic: its writer closed it."""
    magic = len(MCAP0_MAGIC)
    with open(path, "rb") as f:
        head = f.read(magic)
        if f.seek(0, os.SEEK_END) < 2 * magic + FOOTER_SIZE:
            return False
        f.seek(-(FOOTER_SIZE + magic), os.SEEK_END)
        tail = f.read()
    return (
        head == MCAP0_MAGIC
        and tail[-magic:] == MCAP0_MAGIC
        and tail[0] == Opcode.FOOTER
        and int.from_bytes(tail[1:9], "little") == FOOTER_SIZE - 9
    )


MAX_CHUNK = 64 * 2**20
"""bytes, the most one chunk may decompress to (ours are 256 KiB)."""


def check_bounded(path: Path, limit: int) -> None:
    """Refuse a file whose chunks would decompress to more than ``limit`` bytes in all or
    :data:`MAX_CHUNK` in one, reading each chunk's declared sizes without decompressing it:
    a few kilobytes of zstd may declare gigabytes."""
    total = 0
    size = path.stat().st_size
    with open(path, "rb") as f, _reading(path, "is not a readable MCAP file"):
        reader = StreamReader(f, emit_chunks=True, record_size_limit=max(size, 1))
        for record in reader.records:
            if not isinstance(record, Chunk):
                continue
            declared = record.uncompressed_size
            if record.compression == "zstd":
                framed = zstandard.frame_content_size(record.data)
                declared = max(declared, framed)
            elif record.compression != "":
                raise RecordingError(
                    f"{path}: chunk compression {record.compression!r}; this server reads "
                    "zstd or uncompressed chunks"
                )
            if declared > MAX_CHUNK:
                raise RecordingError(
                    f"{path}: a chunk declares {declared} bytes uncompressed, over the "
                    f"{MAX_CHUNK // 2**20} MiB a chunk may hold"
                )
            total += declared
            if total > limit:
                raise RecordingError(
                    f"{path}: its chunks decompress to more than {limit // 2**20} MiB, too "
                    "much for a file of its size"
                )


@contextmanager
def _reading(path: Path, fault: str = "is damaged") -> Iterator[None]:
    """Whatever mcap's reader raises on a damaged file becomes one RecordingError."""
    try:
        yield
    except RecordingError:
        raise
    except _DAMAGED as exc:
        raise RecordingError(f"{path} {fault} ({exc!r})") from exc


def _open_reader(path: Path, f: IO[bytes]) -> tuple[SeekingReader, Header]:
    with _reading(path, "is not an MCAP file"):
        reader = SeekingReader(f)
        return reader, reader.get_header()


def _copy_messages(source: IO[bytes], writer: Writer) -> tuple[int, int | None]:
    """Every message the source holds up to its first damaged record, with its channel and
    schema; returns the count and the last log_time."""
    messages, last_log_time = 0, None
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    try:
        for schema, channel, message in NonSeekingReader(source, validate_crcs=True).iter_messages(
            log_time_order=False
        ):
            if channel.id not in channel_ids:
                schema_id = 0
                if schema is not None:
                    if schema.id not in schema_ids:
                        schema_ids[schema.id] = writer.register_schema(
                            schema.name, schema.encoding, schema.data
                        )
                    schema_id = schema_ids[schema.id]
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_id, channel.metadata
                )
            writer.add_message(
                channel_ids[channel.id],
                log_time=message.log_time,
                data=message.data,
                publish_time=message.publish_time,
                sequence=message.sequence,
            )
            messages += 1
            last_log_time = message.log_time
    except _DAMAGED:
        pass  # the record the kill interrupted, and nothing can follow it
    return messages, last_log_time


def recover(path: Path) -> RecoveryReport:
    """Rebuild an unfinished recording (its writer was killed) as a complete, indexed file,
    with every message up to the half-written tail. The file is replaced atomically."""
    if is_complete(path):
        raise RecordingError(f"{path} is complete: nothing to recover")
    partial = path.with_name(path.name + ".recovering")
    with open(path, "rb") as source:
        _, header = _open_reader(path, source)
        source.seek(0)
        with open(partial, "wb") as out:
            writer = Writer(out, _CHUNK_SIZE, CompressionType.ZSTD)
            writer.start(profile=header.profile, library=header.library)
            messages, last_log_time = _copy_messages(source, writer)
            writer.add_metadata(
                _RECOVERY, {"messages": str(messages), "last_log_time": str(last_log_time)}
            )
            writer.finish()
            out.flush()
            os.fsync(out.fileno())
    os.replace(partial, path)
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)  # the rename itself must survive a crash too
    finally:
        os.close(directory)
    return RecoveryReport(messages, last_log_time)


_M = TypeVar("_M", bound=BaseModel)


class Recording(_File):
    """One complete recording, read by time through its index. Times ``t`` are seconds
    since the session started (``hello.start_ns``), as in frames."""

    hello: Hello
    start_ns: int
    """log_time of t = 0"""
    end_ns: int
    """log_time of the last message"""
    counts: dict[str, int]
    """messages per topic"""
    recovered: bool
    """:func:`recover` rebuilt the file after its writer was killed"""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file = open(path, "rb")  # noqa: SIM115 (kept open for seeks; see close())
        try:
            self._open()
        except BaseException:
            self._file.close()
            raise

    def _open(self) -> None:
        path = self.path
        self._reader, _ = _open_reader(path, self._file)
        if not is_complete(path):
            raise RecordingError(f"{path} is unfinished (its writer did not close it): recover it")
        with _reading(path):
            summary = self._reader.get_summary()
            if summary is None or summary.statistics is None:
                raise RecordingError(f"{path} has no summary: it cannot be read by time")
            channels = summary.channels
            starts: dict[str, list[int]] = defaultdict(list)
            for chunk in summary.chunk_indexes:
                # without message indexes a chunk may hold any topic
                for channel_id in chunk.message_index_offsets or channels:
                    starts[channels[channel_id].topic].append(chunk.message_start_time)
            self._chunk_starts = {topic: sorted(s) for topic, s in starts.items()}
            statistics = summary.statistics
            self.counts = {
                channels[channel_id].topic: count
                for channel_id, count in statistics.channel_message_counts.items()
            }
            first = next(self._reader.iter_messages(_HELLO), None)
            if first is None:
                raise RecordingError(f"{path} has no {_HELLO} message: not a uuvtwin recording")
            self.hello = self._decode(Hello, _HELLO, first[2])
            self.start_ns = self.hello.start_ns
            self.end_ns = statistics.message_end_time
            self.recovered = any(m.name == _RECOVERY for m in self._reader.iter_metadata())

    @property
    def duration(self) -> float:
        """s, from t = 0 to the last message"""
        return (self.end_ns - self.start_ns) / 1e9

    def frame_at(self, t: float) -> Frame | None:
        """The last frame at or before ``t``; None before the first."""
        with _reading(self.path):
            message = self._last_at(_FRAME, self._ns(t))
            return None if message is None else self._decode(Frame, _FRAME, message)

    def frames(self, t0: float = 0.0, t1: float | None = None) -> Iterator[Frame]:
        """The frames from ``t0`` (inclusive) to ``t1`` (exclusive; None: the end), in time
        order."""
        with _reading(self.path):
            for _, _, message in self._reader.iter_messages(
                _FRAME,
                starting_at=self._ns(t0),
                ending_before=None if t1 is None else self._ns(t1),
            ):
                yield self._decode(Frame, _FRAME, message)

    def frame_data(self) -> Iterator[bytes]:
        """Every frame's JSON as recorded, in time order: for a reader that keeps a few of
        many (validating each as a Frame costs ten times the reading)."""
        with _reading(self.path):
            for _, _, message in self._reader.iter_messages(_FRAME):
                yield message.data

    def events(self) -> list[Event]:
        with _reading(self.path):
            messages = self._reader.iter_messages(_EVENT)
            return [self._decode(Event, _EVENT, m) for _, _, m in messages]

    def camera_at(self, t: float) -> tuple[CameraHeader, bytes] | None:
        """The last camera image at or before ``t``: its header and the JPEG."""
        with _reading(self.path):
            message = self._last_at(_CAMERA, self._ns(t))
            if message is None:
                return None
            header = self._decode(CameraHeader, _CAMERA, message)
            for _, _, image in self._reader.iter_messages(
                _IMAGE, starting_at=message.log_time, ending_at=message.log_time
            ):
                return header, base64.b64decode(json.loads(image.data)["data"])
        raise RecordingError(f"{self.path}: the camera header at t = {header.t} has no image")

    def close(self) -> None:
        self._file.close()

    def _ns(self, t: float) -> int:
        return self.start_ns + round(t * 1e9)

    def _last_at(self, topic: str, t_ns: int) -> Message | None:
        """The topic's last message at or before ``t_ns``. Searches back from the chunk that
        starts last before ``t_ns``, one chunk further each time the window holds none of the
        topic's messages; the reader decompresses only the chunks overlapping the window."""
        starts = self._chunk_starts.get(topic, [])
        i = bisect_right(starts, t_ns)
        while i > 0:
            i -= 1
            for _, _, message in self._reader.iter_messages(
                topic, reverse=True, starting_at=starts[i], ending_at=t_ns
            ):
                return message
        return None

    def _decode(self, model: type[_M], topic: str, message: Message) -> _M:
        try:
            return model.model_validate_json(message.data)
        except ValidationError as exc:
            raise RecordingError(
                f"{self.path}: a {topic} message is not a valid {model.__name__}: {exc}"
            ) from exc
