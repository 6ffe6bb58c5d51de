"""MAVLink framing in compiled code: the shared scan of :mod:`.binary` (its resync rule and
its counts), the frame's header and its CRC (X.25 with the message's CRC_EXTRA) for a whole
buffer at once, and the payloads of one message id as rows of a numpy structured array.

pymavlink checks one frame in ~8 µs and builds an object for it; a log has millions. The
rule is the one pymavlink's ``MAVLink.decode`` applies (and the tests hold this to it): a
message id the dialect does not have cannot have its CRC checked; MAVLink 2 incompat flags
other than 'signed' are not a frame; a signature is not checked (the twin holds no key); a
MAVLink 2 payload cut after its last non-zero byte is padded with zeros to its full length,
and a longer one than the message's is read to that length.

The payload's layout is pymavlink's own (its ``unpacker`` and ``ordered_fieldnames``: the
wire order, fields sorted by size), never written out here.
"""

import functools
from typing import Any, NamedTuple

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from uuvtwin.core._jit import jit

V1, V2 = mavlink.PROTOCOL_MARKER_V1, mavlink.PROTOCOL_MARKER_V2
SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
SIGNATURE = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN
HEADER_V1, HEADER_V2 = mavlink.HEADER_LEN_V1, mavlink.HEADER_LEN_V2

GOOD, INCOMPLETE, FLAGS, UNKNOWN, CRC, TRUNCATED = 0, -1, 1, 2, 3, 4
"""What :func:`_frame` finds at a sync byte, and the kinds of the problems recorded."""

_IDS = max(mavlink.mavlink_map) + 1
CRC_EXTRA = np.zeros(_IDS, dtype=np.int32)
"""Per message id: its CRC_EXTRA, or -1 where the dialect has no such message."""
CRC_EXTRA[:] = -1
for _id, _type in mavlink.mavlink_map.items():
    CRC_EXTRA[_id] = _type.crc_extra
NAMES = {i: t.msgname for i, t in mavlink.mavlink_map.items()}


class Scan(NamedTuple):
    """One pass over a buffer: the good frames, the problems counted, what was consumed."""

    at: np.ndarray
    """int64, each good frame's first byte in the buffer"""
    msgid: np.ndarray
    """int32"""
    problem_at: np.ndarray
    """int64, in the buffer: the first problems counted, as many as there was room for"""
    problem: np.ndarray
    """int64 rows (kind, a, b, c): FLAGS (flags), UNKNOWN (msgid), CRC (msgid, got, wanted),
    TRUNCATED"""
    checksum_errors: int
    framing_errors: int
    skipped: int
    consumed: int
    """bytes of the buffer done with; the rest is a frame still coming"""
    quiet: int
    """stream offset up to which a bad frame's claim runs (the next call's ``quiet``)"""


@jit
def _next_sync(buf: np.ndarray, pos: int) -> int:
    for i in range(pos, len(buf)):
        if buf[i] == V2 or buf[i] == V1:
            return i
    return -1


@jit
def _x25(buf: np.ndarray, start: int, end: int, extra: int) -> int:
    crc = 0xFFFF
    for i in range(start, end + 1):
        b = extra if i == end else buf[i]
        tmp = (b ^ crc) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


@jit
def _frame(buf: np.ndarray, at: int, extra: np.ndarray) -> tuple[int, int, int, int, int]:
    """(outcome, size, a, b, c) of the frame whose sync byte is ``buf[at]``."""
    n = len(buf)
    if n - at < 3:
        return INCOMPLETE, 0, 0, 0, 0
    length = int(buf[at + 1])
    if buf[at] == V2:
        flags = int(buf[at + 2])
        if flags & ~SIGNED:
            return FLAGS, 1, flags, 0, 0
        head = HEADER_V2
        size = HEADER_V2 + length + 2 + (SIGNATURE if flags & SIGNED else 0)
    else:
        head = HEADER_V1
        size = HEADER_V1 + length + 2
    if n - at < size:
        return INCOMPLETE, 0, 0, 0, 0
    if buf[at] == V2:
        msgid = int(buf[at + 7]) | (int(buf[at + 8]) << 8) | (int(buf[at + 9]) << 16)
    else:
        msgid = int(buf[at + 5])
    if msgid >= len(extra) or extra[msgid] < 0:
        return UNKNOWN, size, msgid, 0, 0
    end = at + head + length
    wanted = _x25(buf, at + 1, end, extra[msgid])
    got = int(buf[end]) | (int(buf[end + 1]) << 8)
    if got != wanted:
        return CRC, size, msgid, got, wanted
    return GOOD, size, msgid, 0, 0


@jit
def _scan(
    buf: np.ndarray,
    start: int,
    quiet: int,
    extra: np.ndarray,
    good_at: np.ndarray,
    good_id: np.ndarray,
    problem_at: np.ndarray,
    problem: np.ndarray,
) -> tuple[int, int, int, int, int, int, int]:
    n = len(buf)
    pos = skipped = n_good = n_problems = checksum = framing = 0
    while True:
        at = _next_sync(buf, pos)
        if at < 0:
            skipped += n - pos
            pos = n
            break
        skipped += at - pos
        outcome, size, a, b, c = _frame(buf, at, extra)
        if outcome == GOOD:
            good_at[n_good] = at
            good_id[n_good] = a
            n_good += 1
            quiet = 0
            pos = at + size
            continue
        if outcome == INCOMPLETE:
            # truncated (or garbage) if a complete good frame begins after it: not held back
            ahead = -1
            j = _next_sync(buf, at + 1)
            while j >= 0:
                if _frame(buf, j, extra)[0] == GOOD:
                    ahead = j
                    break
                j = _next_sync(buf, j + 1)
            if ahead < 0:
                pos = at
                break
            outcome, size, a = TRUNCATED, ahead - at, 0
            step = ahead - at
        else:
            step = 1
        offset = start + at
        if offset >= quiet:
            if outcome == CRC:
                checksum += 1
            else:
                framing += 1
            if n_problems < len(problem_at):
                problem_at[n_problems] = at
                problem[n_problems, 0] = outcome
                problem[n_problems, 1] = a
                problem[n_problems, 2] = b
                problem[n_problems, 3] = c
                n_problems += 1
        quiet = max(quiet, offset + size)
        skipped += step
        pos = at + step
    return n_good, n_problems, checksum, framing, skipped, pos, quiet


def scan(buf: np.ndarray, start: int, quiet: int, room: int) -> Scan:
    """The frames of ``buf`` (uint8; its first byte at stream offset ``start``), recording
    the first ``room`` problems."""
    most = len(buf) // (HEADER_V1 + 2) + 1
    good_at = np.empty(most, dtype=np.int64)
    good_id = np.empty(most, dtype=np.int32)
    problem_at = np.empty(room, dtype=np.int64)
    problem = np.empty((room, 4), dtype=np.int64)
    n_good, n_problems, checksum, framing, skipped, pos, quiet = _scan(
        buf, start, quiet, CRC_EXTRA, good_at, good_id, problem_at, problem
    )
    return Scan(
        good_at[:n_good],
        good_id[:n_good],
        problem_at[:n_problems],
        problem[:n_problems],
        checksum,
        framing,
        skipped,
        pos,
        quiet,
    )


def describe(kind: int, a: int, b: int, c: int) -> str:
    """A problem as pymavlink words it (and the shared scan, for a truncated frame)."""
    if kind == FLAGS:
        return f"MAVLink 2 incompat_flags 0x{a:02x}"
    if kind == UNKNOWN:
        return f"UNKNOWN_{a}: not in the dialect, CRC not checkable"
    if kind == CRC:
        return f"invalid MAVLink CRC in msgID {a} 0x{b:04x} should be 0x{c:04x}"
    return "truncated frame"


_NUMPY = {"b": "i1", "B": "u1", "h": "<i2", "H": "<u2", "i": "<i4", "I": "<u4"}
_NUMPY |= {"q": "<i8", "Q": "<u8", "f": "<f4", "d": "<f8", "c": "S1", "s": "S"}


@functools.cache
def layout(name: str) -> np.dtype[Any]:
    """The structured dtype of a message's full payload, from pymavlink's unpacker."""
    msgtype = mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{name}")]
    fmt = msgtype.unpacker.format
    fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
    codes: list[str] = []
    count = ""
    for ch in fmt.lstrip("<"):
        if ch.isdigit():
            count += ch
            continue
        if ch == "s":
            codes.append(f"S{count or 1}")
        else:
            codes += [_NUMPY[ch]] * int(count or 1)
        count = ""
    if len(codes) != len(msgtype.ordered_fieldnames):
        raise ValueError(f"{name}: arrays in its payload are not laid out here")
    dtype = np.dtype(list(zip(msgtype.ordered_fieldnames, codes, strict=True)))
    assert dtype.itemsize == msgtype.unpacker.size
    return dtype


@jit
def _gather(buf: np.ndarray, at: np.ndarray, size: int, out: np.ndarray) -> None:
    for row in range(len(at)):
        a = at[row]
        head = HEADER_V2 if buf[a] == V2 else HEADER_V1
        n = min(int(buf[a + 1]), size)
        for k in range(n):
            out[row, k] = buf[a + head + k]


def payloads(buf: np.ndarray, at: np.ndarray, dtype: np.dtype[Any]) -> np.ndarray:
    """The payloads of the frames at ``at`` (all of one message id) as rows of ``dtype``."""
    out = np.zeros((len(at), dtype.itemsize), dtype=np.uint8)
    _gather(buf, at, dtype.itemsize, out)
    return out.view(dtype).reshape(len(at))
