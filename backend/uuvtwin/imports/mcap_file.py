"""MCAP files from other tools: Foxglove's schemas in JSON, ROS 2 messages in CDR (a rosbag2
``.mcap`` too), and BlueOS's MAVLink-as-JSON on ``mavlink/out``.

Read record by record from the data section, not through the summary, so that a damaged
file gives everything that can be read: a record that does not parse (a bad length, a chunk
whose CRC fails, garbage) is located and skipped, and the scan picks up at the next record
that parses whole, a chunk whose CRC holds. Channels and schemas come from the records as
they are met, and from the summary where the damage took their first copy.
"""

import contextlib
import io
import json
import mmap
import zlib
from collections.abc import Callable, Iterator
from io import BytesIO
from pathlib import Path
from typing import Any

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    Schema,
)
from mcap.stream_reader import breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from uuvtwin.imports import foxglove_json, mavlink_json, ros
from uuvtwin.imports.mapped import forget
from uuvtwin.imports.report import Report, UnreadableLogError
from uuvtwin.imports.topics import Timed, message
from uuvtwin.live.reading import Reading

Progress = Callable[[float], None]
MAGIC = b"\x89MCAP0\r\n"
_DATA = {Opcode.CHUNK, Opcode.MESSAGE, Opcode.SCHEMA, Opcode.CHANNEL}
_SKIP: dict[int, Any] = {
    Opcode.HEADER: Header,
    Opcode.MESSAGE_INDEX: MessageIndex,
    Opcode.ATTACHMENT: Attachment,
    Opcode.METADATA: Metadata,
}
"""Records of the data section that hold no messages: stepped over once they parse whole
(a length taken on trust could jump over good chunks)."""
_MAX_RECORD = 1 << 31
MAX_CHUNK = 64 * 2**20
"""bytes, the most a chunk may decompress to (as the server's own check of uploads)"""

BLUEOS_TOPICS = ("mavlink/out", "/mavlink/out")


def _parse(op: int, body: bytes) -> list[McapRecord]:
    stream = ReadDataStream(BytesIO(body))
    if op == Opcode.CHUNK:
        chunk = Chunk.read(stream)
        declared = chunk.uncompressed_size
        if chunk.compression == "zstd":
            declared = max(declared, zstandard.frame_content_size(chunk.data))
        if declared > MAX_CHUNK:
            # a few kilobytes of zstd may claim gigabytes: never decompress such a chunk
            raise ValueError(f"a chunk declares {declared} bytes uncompressed")
        return breakup_chunk(chunk, validate_crc=True)
    if op == Opcode.MESSAGE:
        return [Message.read(stream, len(body))]
    if op == Opcode.SCHEMA:
        return [Schema.read(stream)]
    return [Channel.read(stream)]


def _parses_whole(op: int, body: bytes) -> bool:
    stream = ReadDataStream(BytesIO(body))
    try:
        record = _SKIP[op].read(stream)
    except Exception:
        return False
    if isinstance(record, Attachment):
        # its CRC covers the whole record: a damaged one is skipped as damage
        crc = int.from_bytes(body[-4:], "little")
        return stream.count == len(body) and crc in (0, zlib.crc32(body[:-4]))
    return stream.count == len(body)


def records(
    data: bytes | mmap.mmap, report: Report, start: int = len(MAGIC)
) -> Iterator[tuple[int, McapRecord]]:
    """(byte offset of its record, record) of every message, channel and schema readable."""
    end = len(data)
    pos = start
    bad: int | None = None
    while pos + 9 <= end:
        op = data[pos]
        length = int.from_bytes(data[pos + 1 : pos + 9], "little")
        whole = length < _MAX_RECORD and pos + 9 + length <= end
        if _ends_data(data, op, pos, length) and bad is None:
            return
        parsed: list[McapRecord] | None = None
        if whole and op in _DATA:
            try:
                parsed = _parse(op, bytes(data[pos + 9 : pos + 9 + length]))
            except Exception:
                parsed = None
        elif whole and op in _SKIP and _parses_whole(op, data[pos + 9 : pos + 9 + length]):
            parsed = []
        if parsed is None:
            if bad is None:
                bad = pos
            pos += 1
            continue
        if bad is not None:
            report.bytes_skipped += pos - bad
            report.problem(f"byte {bad}", f"{pos - bad} bytes that are no MCAP record, skipped")
            bad = None
        for record in parsed:
            yield pos, record
        pos += 9 + length
    if bad is not None or pos < end:
        start = bad if bad is not None else pos
        report.bytes_skipped += end - start
        report.problem(f"byte {start}", f"the file ends in a damaged record ({end - start} bytes)")


FOOTER_RECORD = 1 + 8 + 8 + 8 + 4
"""opcode, length, summary start, summary offset start, CRC"""
DATA_END_RECORD = 1 + 8 + 4
"""opcode, length, the data section's CRC"""


def _ends_data(data: bytes | mmap.mmap, op: int, pos: int, length: int) -> bool:
    """A DataEnd record, or the footer before the closing magic: the end of the messages.
    Only one of their exact length: a flipped bit makes a message index's opcode DataEnd's
    (0x07 -> 0x0F), which would end the scan there and lose the rest unsaid."""
    if op == Opcode.DATA_END:
        return length == DATA_END_RECORD - 9 and pos + DATA_END_RECORD <= len(data)
    at_end = pos + FOOTER_RECORD + len(MAGIC) == len(data)
    return op == Opcode.FOOTER and length == FOOTER_RECORD - 9 and at_end


def _summary_channels(data: bytes | mmap.mmap) -> tuple[dict[int, Schema], dict[int, Channel]]:
    """The schemas and channels of the summary section, which the footer points to: read
    with the same scan, so a damaged magic or a shifted offset does not lose them."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    footer = len(data) - len(MAGIC) - FOOTER_RECORD
    if footer < len(MAGIC) or data[footer] != Opcode.FOOTER:
        return schemas, channels  # truncated: the data section's own records will do
    start = int.from_bytes(data[footer + 9 : footer + 17], "little")
    if not len(MAGIC) <= start < footer:
        return schemas, channels
    for _, record in records(data, Report("summary"), start):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
    return schemas, channels


def _decoder(
    channel: Channel, schema: Schema | None, blueos: Callable[[], mavlink_json.Reader]
) -> tuple[str, Callable[[bytes], list[Reading]] | None]:
    """(the type's name, bytes -> readings or None where the twin has no use for it)."""
    name = schema.name if schema is not None else ""
    encoding = channel.message_encoding
    if encoding == "cdr" and schema is not None:
        msgtype = ros.short_type(name)
        if msgtype not in ros.CONVERTERS:
            return msgtype, None
        decode = DecoderFactory().decoder_for("cdr", schema)
        if decode is None:
            return msgtype, None
        return msgtype, lambda data: ros.readings(msgtype, decode(data))
    if encoding == "json":
        if channel.topic in BLUEOS_TOPICS:
            return "mavlink2rest", lambda data: blueos().readings(json.loads(data))
        fox = foxglove_json.CONVERTERS.get(name)
        if fox is None:
            return name or "json", None
        return name, lambda data: fox(json.loads(data))
    return name or encoding, None


def read(path: Path, report: Report, progress: Progress | None = None) -> Iterator[Timed]:
    with open(path, "rb") as f:
        size = f.seek(0, 2)
        if size < len(MAGIC):
            raise UnreadableLogError(f"{path.name} is too short for an MCAP file ({size} bytes)")
        data = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        if data[: len(MAGIC)] != MAGIC:
            report.problem("byte 0", "the MCAP magic is damaged: reading the records after it")
        schemas, channels = _summary_channels(data)
        decoders: dict[int, tuple[str, Callable[[bytes], list[Reading]] | None]] = {}
        mav: list[mavlink_json.Reader] = []

        def blueos() -> mavlink_json.Reader:
            # one MAVLink decoder a file: it keeps the autopilot's boot time
            if not mav:
                mav.append(mavlink_json.Reader())
            return mav[0]

        count = 0
        released = 0
        try:
            for offset, record in records(data, report):
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    decoders.pop(record.id, None)
                elif isinstance(record, Message):
                    count += 1
                    yield from _message(record, offset, channels, schemas, decoders, report, blueos)
                    if count % 256 == 0:
                        released = forget(data, released, offset)
                        if progress is not None:
                            progress(offset / size)
        finally:
            data.close()


def _message(
    record: Message,
    offset: int,
    channels: dict[int, Channel],
    schemas: dict[int, Schema],
    decoders: dict[int, tuple[str, Callable[[bytes], list[Reading]] | None]],
    report: Report,
    blueos: Callable[[], mavlink_json.Reader],
) -> Iterator[Timed]:
    channel = channels.get(record.channel_id)
    where = f"byte {offset}"
    if channel is None:
        report.seen(f"channel #{record.channel_id}", False)
        report.problem(where, f"a message on channel {record.channel_id}, which no record defines")
        return
    if record.channel_id not in decoders:
        schema = schemas.get(channel.schema_id)
        out = io.StringIO()
        try:
            # mcap-ros2-support prints what it cannot parse in a message definition
            with contextlib.redirect_stdout(out):
                decoders[record.channel_id] = _decoder(channel, schema, blueos)
        except Exception as exc:
            name = schema.name if schema is not None else "no schema"
            report.problem(where, f"the schema of {channel.topic} ({name!r}) is unreadable: {exc}")
            decoders[record.channel_id] = (name, None)
    msgtype, decode = decoders[record.channel_id]
    convert = None if decode is None else (lambda: decode(record.data))
    yield from message(report, channel.topic, msgtype, record.log_time * 1e-9, where, convert)
