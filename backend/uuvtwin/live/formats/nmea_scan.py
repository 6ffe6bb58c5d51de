"""NMEA 0183 in compiled code: a whole buffer's sentences framed, checked and their fields
read into columns at once, as :mod:`.mavlink_scan` does for MAVLink frames.

A sentence runs from ``$`` or ``!`` to the line end (a log's leading timestamp or prefix is
skipped; one not yet ended is left for the next call); its XOR checksum is checked where it
has one. The sentences the decoder knows have their fields read where pynmeagps' payload
definitions put them (:data:`LAYOUTS` names them by its attribute names; the positions come
from its tables) and made into readings' values (:func:`convert_row`, the rules of
:mod:`.nmea`'s docstring).

A number is what NMEA writes: an optional sign, digits with an optional point, an optional
exponent, white space around it allowed; Python's ``float`` also takes ``inf``, ``nan`` and
``1_0``, which are no NMEA and make a field malformed here. It is read exactly (the value
``float`` gives): as an integer of at most 15 digits over (or times) an exact power of ten,
one correctly rounded operation; the rare longer one is marked and read by ``float``.
Coordinates are rounded to 10 decimals as pynmeagps' ``dmm2ddd`` does (Python's ``round``);
where the compiled rounding could differ from it (a value within 1e-3 of a tie in its 11th
decimal) the field is marked and read by ``dmm2ddd`` itself.
"""

import math
from typing import NamedTuple

import numpy as np
from pynmeagps import dmm2ddd
from pynmeagps.nmeatypes_core import CH, DE, ST
from pynmeagps.nmeatypes_get import NMEA_PAYLOADS_GET
from pynmeagps.nmeatypes_get_prop import NMEA_PAYLOADS_GET_PROP

from uuvtwin.core._jit import jit
from uuvtwin.live.reading import MAX_PROBLEMS

MAX_SENTENCE = 512
"""Bytes from ``$`` to the line end at most. NMEA's 82 is exceeded by Nortek's PNORBT9."""
KNOT = 1852.0 / 3600.0
"""m/s in one knot."""
NORTEK_INVALID_VELOCITY = -32.768
DEG = math.pi / 180.0
"""rad a degree, as ``math.radians`` multiplies"""
TAU = 2 * math.pi

# problems found by the scan
CUT, LONG, HEX, CHECKSUM, ASCII, HEADER = range(6)

# what a field is read as
NUM, CLOCK, COORD, INT, CHAR, DATE6 = range(6)
# what a field read is
OK, EMPTY, MISSING, BAD, SLOW = range(5)
"""SLOW: a number read by Python (:data:`NUM`, :data:`COORD`, :data:`CLOCK` seconds)"""

# what a sentence of a known kind makes
VALID, INVALID, NONE, UNREADABLE, PENDING = range(5)
"""NONE: counted, no reading; UNREADABLE: a field it needs missing or malformed; PENDING:
waits for its SLOW fields"""

VALUES = (
    "latitude",
    "longitude",
    "height",
    "speed",
    "course",
    "heading",
    "roll",
    "pitch",
    "u",
    "v",
    "w",
    "fom",
    "altitude",
)
"""The readings' values, a column each, in this order."""
(LAT, LON, HEIGHT, SPEED, COURSE, HEADING, ROLL, PITCH, U, V, W, FOM, ALTITUDE) = range(13)
TIME_BIT, TOD_BIT = 1 << len(VALUES), 1 << (len(VALUES) + 1)
"""in a row's ``bits`` beside one bit a value: it has a time, a time of day"""

_NORTEK_XYZ = dict.fromkeys(
    ("pingTime", "dt1", "dt2", "vx", "vy", "vz", "fom", "d1", "d2", "d3", "d4"), DE
)
_NORTEK_XYZ_SENSORS = _NORTEK_XYZ | dict.fromkeys(
    ("battery", "soundSpeed", "pressure", "temperature"), DE
)
_NORTEK_XYZ_SENSORS["status"] = ST

USER_DEFINED: dict[str, dict[str, str]] = {
    "HTRO": {"pitch": DE, "pitchSign": CH, "roll": DE, "rollSign": CH},
    "RDID": {"pitch": DE, "roll": DE, "heading": DE},
    **{f"NOR{track}{n}": _NORTEK_XYZ for track in ("BT", "WT") for n in (6, 7)},
    **{f"NOR{track}{n}": _NORTEK_XYZ_SENSORS for track in ("BT", "WT") for n in (8, 9)},
}
"""Layouts pynmeagps does not know, keyed by its message id (the header after the talker),
in its format (what its ``userdefined`` parameter takes)."""

LAYOUTS: dict[str, tuple[tuple[str, ...], tuple[tuple[str, int], ...]]] = {
    "GGA": (
        tuple(NMEA_PAYLOADS_GET["GGA"]),
        (
            ("time", CLOCK),
            ("lat", COORD),
            ("NS", CHAR),
            ("lon", COORD),
            ("EW", CHAR),
            ("quality", INT),
            ("alt", NUM),
            ("sep", NUM),
        ),
    ),
    "RMC": (
        tuple(NMEA_PAYLOADS_GET["RMC"]),
        (
            ("time", CLOCK),
            ("status", CHAR),
            ("lat", COORD),
            ("NS", CHAR),
            ("lon", COORD),
            ("EW", CHAR),
            ("spd", NUM),
            ("cog", NUM),
            ("date", DATE6),
        ),
    ),
    "VTG": (
        tuple(NMEA_PAYLOADS_GET["VTG"]),
        (("cogt", NUM), ("sogn", NUM), ("sogk", NUM), ("posMode", CHAR)),
    ),
    "ZDA": (
        tuple(NMEA_PAYLOADS_GET["ZDA"]),
        (("time", CLOCK), ("day", INT), ("month", INT), ("year", INT)),
    ),
    "HDT": (tuple(NMEA_PAYLOADS_GET["HDT"]), (("headingT", NUM),)),
    "THS": (tuple(NMEA_PAYLOADS_GET["THS"]), (("headt", NUM), ("mi", CHAR))),
    "PASHR": (
        tuple(NMEA_PAYLOADS_GET_PROP["ASHR"]),
        (
            ("utctime", CLOCK),
            ("trueHdg", NUM),
            ("trueHdgInd", CHAR),
            ("roll", NUM),
            ("pitch", NUM),
        ),
    ),
    "PASHR,ATT": (
        tuple(NMEA_PAYLOADS_GET_PROP["ASHRATT"]),
        (("trueHdg", NUM), ("pitch", NUM), ("roll", NUM), ("ambiguity", CHAR)),
    ),
    "PASHR,HPR": (
        tuple(NMEA_PAYLOADS_GET_PROP["ASHRHPR"]),
        (("utctime", CLOCK), ("trueHdg", NUM), ("pitch", NUM), ("roll", NUM)),
    ),
    "PHTRO": (
        tuple(USER_DEFINED["HTRO"]),
        (("pitch", NUM), ("pitchSign", CHAR), ("roll", NUM), ("rollSign", CHAR)),
    ),
    "PRDID": (
        tuple(USER_DEFINED["RDID"]),
        (("pitch", NUM), ("roll", NUM), ("heading", NUM)),
    ),
    "PNORBT": (
        tuple(_NORTEK_XYZ),
        tuple(
            (name, NUM) for name in ("pingTime", "vx", "vy", "vz", "fom", "d1", "d2", "d3", "d4")
        ),
    ),
}
"""Per layout: the sentence's fields (pynmeagps' definition, or ours in its form for those
it lacks) and the ones read, with what they are read as. The slot order is fixed by
:func:`_convert`."""
L_GGA, L_RMC, L_VTG, L_ZDA, L_HDT, L_THS, L_PASHR, L_ATT, L_HPR, L_HTRO, L_RDID, L_NORTEK = range(
    12
)
assert list(LAYOUTS)[L_NORTEK] == "PNORBT" and list(LAYOUTS)[L_ATT] == "PASHR,ATT"
SLOTS = max(len(slots) for _, slots in LAYOUTS.values())
WIDTH = max(len(fields) for fields, _ in LAYOUTS.values())

KINDS: tuple[str, ...] = ("GGA", "RMC", "VTG", "ZDA", "HDT", "THS", "PASHR", "PHTRO", "PRDID")
KINDS += tuple(f"PNORBT{n}" for n in (6, 7, 8, 9))
"""The kinds that make readings: standard sentences without their talker, proprietary ones
with their P."""
K_PASHR = KINDS.index("PASHR")
_KIND_LAYOUT = [L_GGA, L_RMC, L_VTG, L_ZDA, L_HDT, L_THS, L_PASHR, L_HTRO, L_RDID]
_KIND_LAYOUT += [L_NORTEK] * 4
TAGGED = {"PNORBT6", "PNORBT8"}
"""Nortek's even formats write ``TAG=`` before each value."""


def key_of(kind: bytes) -> int:
    """A kind of at most 8 characters as one integer (0 for a longer one)."""
    return int.from_bytes(kind, "little") if len(kind) <= 8 else 0


def kind_of(key: int) -> str:
    return key.to_bytes(8, "little").rstrip(b"\0").decode("ascii")


KIND_KEY = np.array([key_of(k.encode()) for k in KINDS], dtype=np.int64)
KIND_LAYOUT = np.array(_KIND_LAYOUT, dtype=np.int64)
KIND_TAGGED = np.array([k in TAGGED for k in KINDS], dtype=np.bool_)
FIELD_SLOT = np.full((len(LAYOUTS), WIDTH), -1, dtype=np.int64)
"""Per layout and field position: the slot it is read into (-1: not read)."""
SLOT_FIELD = np.full((len(LAYOUTS), SLOTS), -1, dtype=np.int64)
SLOT_TYPE = np.full((len(LAYOUTS), SLOTS), -1, dtype=np.int64)
LAST_FIELD = np.zeros(len(LAYOUTS), dtype=np.int64)
"""Per layout: the position of its last field read."""
N_SLOTS = np.array([len(slots) for _, slots in LAYOUTS.values()], dtype=np.int64)
for _l, (_fields, _slots) in enumerate(LAYOUTS.values()):
    for _s, (_name, _type) in enumerate(_slots):
        FIELD_SLOT[_l, _fields.index(_name)] = _s
        SLOT_FIELD[_l, _s] = _fields.index(_name)
        SLOT_TYPE[_l, _s] = _type
        LAST_FIELD[_l] = max(LAST_FIELD[_l], _fields.index(_name))
POW10 = np.array([10.0**k for k in range(23)])
"""The powers of ten that are exact doubles."""


AT, END, KEND, KEY, KIND, LAYOUT, REASON, BITS = range(8)
"""The integer columns of a sentence's row: its ``$`` in the buffer, its line end, its kind's
end, :func:`key_of` its kind, its index in :data:`KINDS` (-1: another kind), its layout (-1:
a kind without reading), the slot that makes it unreadable, which values it has (one bit a
value of :data:`VALUES`, and TIME_BIT, TOD_BIT)."""
F_VALUES = SLOTS
F_TIME, F_TOD = F_VALUES + len(VALUES), F_VALUES + len(VALUES) + 1
"""The float columns: the fields read (:data:`SLOTS` of them), the values, time, time of day."""
OUTCOME = SLOTS
"""The int8 columns: each slot's status, then the outcome."""


class Rows(NamedTuple):
    """A row a sentence; NaN where a float has no value."""

    ints: np.ndarray
    floats: np.ndarray
    flags: np.ndarray
    scratch: np.ndarray
    """a problem's (a, b)"""
    problem: np.ndarray
    """room for MAX_PROBLEMS problems"""


class Scan(NamedTuple):
    """One pass over a buffer: its sentences, their fields and readings' values, problems."""

    rows: Rows
    unreadable: int
    """rows of outcome UNREADABLE"""
    problem: np.ndarray
    """int64 rows (kind, at, a, b): CUT (the next start byte), CHECKSUM (given, computed),
    HEADER (the header's end); the first ones, as many as there was room for"""
    checksum_errors: int
    framing_errors: int
    skipped: int
    consumed: int
    """bytes of the buffer done with; the rest is a sentence still coming"""


@jit
def _space(b: int) -> bool:
    """White space as ``bytes.strip``, ``float`` and ``int`` take it."""
    return b == 32 or 9 <= b <= 13


@jit
def _digit(b: int) -> bool:
    return 48 <= b <= 57


@jit
def _hex(b: int) -> int:
    if 48 <= b <= 57:
        return b - 48
    if 65 <= b <= 70:
        return b - 55
    if 97 <= b <= 102:
        return b - 87
    return -1


@jit
def _number(buf: np.ndarray, start: int, end: int) -> tuple[int, float]:
    """(OK, BAD or SLOW, value) of the number in ``buf[start:end]``."""
    while start < end and _space(buf[start]):
        start += 1
    while end > start and _space(buf[end - 1]):
        end -= 1
    i = start
    negative = False
    if i < end and (buf[i] == 43 or buf[i] == 45):
        negative = buf[i] == 45
        i += 1
    mantissa = 0
    significant = scale = digits = 0
    point = False
    while i < end:
        b = buf[i]
        if _digit(b):
            digits += 1
            if mantissa > 0 or b != 48:
                significant += 1
            if significant <= 15:
                mantissa = mantissa * 10 + (b - 48)
                if point:
                    scale += 1
        elif b == 46 and not point:
            point = True
        else:
            break
        i += 1
    if digits == 0:
        return BAD, 0.0
    exponent = 0
    if i < end and (buf[i] == 101 or buf[i] == 69):
        i += 1
        minus = False
        if i < end and (buf[i] == 43 or buf[i] == 45):
            minus = buf[i] == 45
            i += 1
        if i == end or not _digit(buf[i]):
            return BAD, 0.0
        while i < end and _digit(buf[i]):
            if exponent < 10_000:
                exponent = exponent * 10 + (buf[i] - 48)
            i += 1
        if minus:
            exponent = -exponent
    if i != end:
        return BAD, 0.0
    if significant > 15:
        return SLOW, 0.0
    power = exponent - scale
    if mantissa == 0:
        value = 0.0
    elif 0 <= power <= 22:
        value = float(mantissa) * POW10[power]
    elif -22 <= power < 0:
        value = float(mantissa) / POW10[-power]
    else:
        return SLOW, 0.0
    return OK, -value if negative else value


@jit
def _integer(buf: np.ndarray, start: int, end: int) -> tuple[int, float]:
    """(OK or BAD, value) of an integer field (its value capped at 1e15, past any test)."""
    while start < end and _space(buf[start]):
        start += 1
    while end > start and _space(buf[end - 1]):
        end -= 1
    negative = False
    if start < end and (buf[start] == 43 or buf[start] == 45):
        negative = buf[start] == 45
        start += 1
    if start == end:
        return BAD, 0.0
    value = 0
    for i in range(start, end):
        if not _digit(buf[i]):
            return BAD, 0.0
        value = min(value * 10 + (buf[i] - 48), 10**15)
    return OK, float(-value if negative else value)


@jit
def _two(buf: np.ndarray, at: int) -> int:
    """The two digits at ``at`` as a number, -1 if they are not digits."""
    if _digit(buf[at]) and _digit(buf[at + 1]):
        return (buf[at] - 48) * 10 + (buf[at + 1] - 48)
    return -1


@jit
def _clock(buf: np.ndarray, start: int, end: int) -> tuple[int, float]:
    """hhmmss[.sss] -> s since midnight."""
    if end - start < 6:
        return BAD, 0.0
    hours, minutes = _two(buf, start), _two(buf, start + 2)
    if hours < 0 or minutes < 0:
        return BAD, 0.0
    status, seconds = _number(buf, start + 4, end)
    if status != OK:
        return status, 0.0
    if not (hours < 24 and minutes < 60 and 0 <= seconds < 61):
        return BAD, 0.0
    return OK, hours * 3600.0 + minutes * 60.0 + seconds


@jit
def _coordinate(buf: np.ndarray, start: int, end: int) -> tuple[int, float]:
    """(d)ddmm.mmmm -> unsigned degrees rounded to 10 decimals, as pynmeagps' dmm2ddd."""
    dot = -1
    for i in range(start, end):
        if buf[i] == 46:
            dot = i
            break
    if dot - start < 4:
        return BAD, 0.0
    s1, degrees = _number(buf, start, dot - 2)
    s2, minutes = _number(buf, dot - 2, end)
    if s1 == BAD or s2 == BAD:
        return BAD, 0.0
    if s1 == SLOW or s2 == SLOW:
        return SLOW, 0.0
    x = abs(degrees) + minutes / 60
    y = x * 1e10
    if not abs(y) < 2.0**41:
        return SLOW, 0.0
    whole = math.floor(y)
    if abs(y - whole - 0.5) < 1e-3:
        return SLOW, 0.0  # near a tie: Python's round decides
    rounded = (whole + 1.0 if y - whole > 0.5 else whole) / 1e10
    return OK, math.copysign(rounded, x) if rounded == 0 else rounded


@jit
def _field(buf: np.ndarray, start: int, end: int, kind: int) -> tuple[int, float]:
    if start == end:
        return EMPTY, math.nan
    if kind == NUM:
        return _number(buf, start, end)
    if kind == CLOCK:
        return _clock(buf, start, end)
    if kind == COORD:
        return _coordinate(buf, start, end)
    if kind == INT:
        return _integer(buf, start, end)
    if kind == CHAR:
        return OK, float(buf[start]) if end - start == 1 else 0.0
    # DATE6: ddmmyy, kept as the number ddmmyy
    if end - start != 6:
        return BAD, 0.0
    value = 0
    for i in range(start, end):
        if not _digit(buf[i]):
            return BAD, 0.0
        value = value * 10 + (buf[i] - 48)
    return OK, float(value)


@jit
def _days(year: int, month: int, day: int) -> int:
    """Days from 1970-01-01 to a date (proleptic Gregorian), -2**40 for no such date."""
    if not (1 <= year <= 9999 and 1 <= month <= 12 and day >= 1):
        return -(2**40)
    leap = year % 4 == 0 and (year % 100 != 0 or year % 400 == 0)
    length = (
        29 if month == 2 and leap else (31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31)[month - 1]
    )
    if day > length:
        return -(2**40)
    # Howard Hinnant's days_from_civil
    y = year - 1 if month <= 2 else year
    era = y // 400
    yoe = y - era * 400
    doy = (153 * (month + (-3 if month > 2 else 9)) + 2) // 5 + day - 1
    doe = yoe * 365 + yoe // 4 - yoe // 100 + doy
    return era * 146_097 + doe - 719_468


@jit
def _scan_sentence(buf: np.ndarray, s: int, e: int, row: int, out: Rows) -> int:
    """Reads the sentence buf[s:e] (e its line end) into row ``row``; -1 if good, else the
    problem's kind, with (a, b) in ``out.scratch``."""
    be = e
    while be > s + 1 and buf[be - 1] == 13:
        be -= 1
    star = -1
    for i in range(be - 1, s, -1):
        if buf[i] == 42:
            star = i
            break
    checksum = 0
    ascii_only = True
    body = be if star < 0 else star
    for i in range(s + 1, body):
        checksum ^= buf[i]
        if buf[i] >= 128:
            ascii_only = False
    if star >= 0:
        gs, ge = star + 1, be
        while gs < ge and _space(buf[gs]):
            gs += 1
        while ge > gs and _space(buf[ge - 1]):
            ge -= 1
        if ge - gs != 2 or _hex(buf[gs]) < 0 or _hex(buf[gs + 1]) < 0:
            return HEX
        if _hex(buf[gs]) * 16 + _hex(buf[gs + 1]) != checksum:
            out.scratch[0] = int(buf[gs]) * 256 + int(buf[gs + 1])
            out.scratch[1] = checksum
            return CHECKSUM
    if not ascii_only:
        return ASCII
    hend = body
    for i in range(s + 1, body):
        if buf[i] == 44:
            hend = i
            break
    alnum = hend - s - 1 >= 4
    for i in range(s + 1, hend):
        b = buf[i]
        if not (_digit(b) or 65 <= b <= 90 or 97 <= b <= 122):
            alnum = False
            break
    if not alnum:
        out.scratch[0] = hend
        return HEADER
    ks = s + 1 if buf[s + 1] == 80 else s + 3
    key = 0
    if hend - ks <= 8:
        for i in range(hend - 1, ks - 1, -1):
            key = (key << 8) | int(buf[i])
    ints = out.ints[row]
    ints[AT], ints[END], ints[KEND], ints[KEY] = s, e, hend, key
    kind = -1
    for k in range(len(KIND_KEY)):
        if KIND_KEY[k] == key and key != 0:
            kind = k
            break
    ints[KIND] = kind
    ints[LAYOUT] = -1
    ints[BITS] = 0
    out.flags[row, OUTCOME] = NONE
    if kind < 0:
        return -1
    layout = KIND_LAYOUT[kind]
    tagged = KIND_TAGGED[kind]
    if kind == K_PASHR and hend < body:
        # pynmeagps' rule: the time-first layout has no subtype, its first field is a time
        fe = hend + 1
        while fe < body and buf[fe] != 44:
            fe += 1
        first = hend + 1
        if (fe - first >= 2 and _digit(buf[first + 1])) or fe == first:
            layout = L_PASHR
        elif fe - first == 3 and buf[first] == 65 and buf[first + 1] == 84 and buf[first + 2] == 84:
            layout = L_ATT
        elif fe - first == 3 and buf[first] == 72 and buf[first + 1] == 80 and buf[first + 2] == 82:
            layout = L_HPR
        else:
            return -1  # another Ashtech message (LTN, POS, ...): no attitude
    ints[LAYOUT] = layout
    for k in range(SLOTS):
        out.flags[row, k] = MISSING if k < N_SLOTS[layout] else EMPTY
        out.floats[row, k] = math.nan
    last = LAST_FIELD[layout]
    j = 0
    fs = hend + 1
    slow = False
    while fs <= body and j <= last:
        fe = fs
        while fe < body and buf[fe] != 44:
            fe += 1
        k = FIELD_SLOT[layout, j]
        if k >= 0:
            start = fs
            if tagged:
                for i in range(fs, fe):
                    if buf[i] == 61:
                        start = i + 1
                        break
            status, value = _field(buf, start, fe, SLOT_TYPE[layout, k])
            out.flags[row, k] = status
            out.floats[row, k] = value
            slow = slow or status == SLOW
        j += 1
        fs = fe + 1
    if slow:
        out.flags[row, OUTCOME] = PENDING
    else:
        convert_row(out, row)
    return -1


@jit
def convert_row(out: Rows, row: int) -> None:
    """A known sentence's fields -> its outcome, values, time and time of day."""
    st = out.flags[row]
    v = out.floats[row]
    val = out.floats[row, F_VALUES:F_TIME]
    layout = out.ints[row, LAYOUT]
    bits = 0
    t = tod = math.nan
    outcome = VALID
    reason = -1
    for k in range(N_SLOTS[layout]):
        # every field a layout reads is looked at unless said below
        if st[k] == MISSING or st[k] == BAD:
            reason = k
            break
    if layout == L_GGA:
        # time, lat, NS, lon, EW, quality, alt, sep
        if st[1] == OK and st[3] == OK:
            val[LAT] = (-v[1] if v[2] == 83 else v[1]) * DEG
            val[LON] = (-v[3] if v[4] == 87 else v[3]) * DEG
            bits |= 1 << LAT | 1 << LON
        if st[6] == OK and st[7] == OK:
            val[HEIGHT] = v[6] + v[7]
            bits |= 1 << HEIGHT
        if st[0] == OK:
            tod = v[0]
            bits |= TOD_BIT
        outcome = VALID if st[5] == OK and v[5] > 0 else INVALID
    elif layout == L_RMC:
        # time, status, lat, NS, lon, EW, spd, cog, date: the date is read with a time only
        if reason == 8 and st[8] == BAD and st[0] != OK:
            reason = -1
        if st[2] == OK and st[4] == OK:
            val[LAT] = (-v[2] if v[3] == 83 else v[2]) * DEG
            val[LON] = (-v[4] if v[5] == 87 else v[4]) * DEG
            bits |= 1 << LAT | 1 << LON
        if st[6] == OK:
            val[SPEED] = v[6] * KNOT
            bits |= 1 << SPEED
        if st[7] == OK:
            val[COURSE] = (v[7] * DEG) % TAU
            bits |= 1 << COURSE
        if st[0] == OK:
            tod = v[0]
            bits |= TOD_BIT
            if st[8] == OK:
                ddmmyy = int(v[8])
                year = ddmmyy % 100  # two digits: 69 to 99 are 19xx, as strptime's %y
                year += 1900 if year >= 69 else 2000
                days = _days(year, ddmmyy // 100 % 100, ddmmyy // 10_000)
                if days < -(2**39):
                    reason = 8 if reason < 0 else reason
                t = float(days * 86_400) + v[0]
                bits |= TIME_BIT
        outcome = VALID if st[1] == OK and v[1] == 65 else INVALID
    elif layout == L_VTG:
        # cogt, sogn, sogk, posMode: posMode came with NMEA 2.3 and may be absent
        if reason == 3:
            reason = -1
        if st[2] == OK:
            val[SPEED] = v[2] / 3.6
            bits |= 1 << SPEED
        elif st[1] == OK:
            val[SPEED] = v[1] * KNOT
            bits |= 1 << SPEED
        if st[0] == OK:
            val[COURSE] = (v[0] * DEG) % TAU
            bits |= 1 << COURSE
        # N is "data not valid"
        outcome = INVALID if st[3] == OK and v[3] == 78 else VALID
    elif layout == L_ZDA:
        # time, day, month, year: the date is read when all four are there
        reason = -1
        for k in range(4):
            if st[k] == MISSING or (k == 0 and st[k] == BAD):
                reason = k
                break
        if st[0] != OK or st[1] == EMPTY or st[2] == EMPTY or st[3] == EMPTY:
            outcome = NONE
        else:
            for k in range(1, 4):
                if st[k] == BAD and reason < 0:
                    reason = k
            days = _days(int(v[3]), int(v[2]), int(v[1]))
            if days < -(2**39) and reason < 0:
                reason = 1
            t = float(days * 86_400) + v[0]
            tod = v[0]
            bits |= TIME_BIT | TOD_BIT
    elif layout == L_HDT:
        if st[0] == EMPTY:
            outcome = NONE
        else:
            val[HEADING] = (v[0] * DEG) % TAU
            bits |= 1 << HEADING
    elif layout == L_THS:
        # headt, mi (read with a heading only): A autonomous, E estimated, M manual,
        # S simulator, V not valid
        if st[0] == EMPTY:
            outcome = NONE
            reason = -1
        else:
            val[HEADING] = (v[0] * DEG) % TAU
            bits |= 1 << HEADING
            outcome = INVALID if st[1] == OK and v[1] == 86 else VALID
    elif layout == L_NORTEK:
        # pingTime, vx, vy, vz, fom, d1-d4: the rest read when u, v, w are there
        if st[1] == EMPTY or st[2] == EMPTY or st[3] == EMPTY:
            reason = -1
            for k in range(1, 4):
                if st[k] == MISSING or st[k] == BAD:
                    reason = k
                    break
            outcome = NONE
        else:
            val[U], val[V], val[W] = v[1], v[2], v[3]
            bits |= 1 << U | 1 << V | 1 << W
            if st[4] == OK:
                val[FOM] = v[4]
                bits |= 1 << FOM
            total = 0.0
            n = 0
            for k in range(5, 9):
                if st[k] == OK and v[k] > 0:
                    total += v[k]
                    n += 1
            if n:
                val[ALTITUDE] = total / n
                bits |= 1 << ALTITUDE
            if st[0] == OK:
                t = v[0]
                bits |= TIME_BIT
            invalid = NORTEK_INVALID_VELOCITY
            outcome = INVALID if v[1] == invalid or v[2] == invalid or v[3] == invalid else VALID
    else:
        # attitude: degrees in; no reading when the sentence had none of the three
        roll = pitch = heading = math.nan
        has_roll = has_pitch = has_heading = False
        if layout == L_PASHR:
            # utctime, trueHdg, trueHdgInd, roll, pitch
            has_roll, roll = st[3] == OK, v[3]
            has_pitch, pitch = st[4] == OK, v[4]
            has_heading, heading = st[1] == OK and st[2] == OK and v[2] == 84, v[1]
        elif layout in (L_ATT, L_HPR):
            # ATT: trueHdg, pitch, roll, ambiguity; HPR: utctime, trueHdg, pitch, roll
            first = 0 if layout == L_ATT else 1
            has_heading, heading = st[first] == OK, v[first]
            has_pitch, pitch = st[first + 1] == OK, v[first + 1]
            has_roll, roll = st[first + 2] == OK, v[first + 2]
            if layout == L_ATT:
                # the reset flag (pynmeagps' "ambiguity"): 0 good attitude, 1 bad
                outcome = VALID if st[3] == EMPTY or (st[3] == OK and v[3] == 48) else INVALID
        elif layout == L_HTRO:
            # pitch with M bow up / P bow down, roll with T port up / B port down
            has_pitch = st[0] == OK and (v[1] == 77 or v[1] == 80)
            pitch = v[0] if v[1] == 77 else -v[0]
            has_roll = st[2] == OK and (v[3] == 84 or v[3] == 66)
            roll = v[2] if v[3] == 84 else -v[2]
        else:
            # PRDID: pitch, roll, heading
            has_pitch, pitch = st[0] == OK, v[0]
            has_roll, roll = st[1] == OK, v[1]
            has_heading, heading = st[2] == OK, v[2]
        if has_roll:
            val[ROLL] = roll * DEG
            bits |= 1 << ROLL
        if has_pitch:
            val[PITCH] = pitch * DEG
            bits |= 1 << PITCH
        if has_heading:
            val[HEADING] = (heading * DEG) % TAU
            bits |= 1 << HEADING
        if bits == 0:
            outcome = NONE
        elif layout in (L_PASHR, L_HPR) and st[0] == OK:
            tod = v[0]
            bits |= TOD_BIT
    if reason >= 0:
        outcome = UNREADABLE
    out.flags[row, OUTCOME] = outcome
    out.ints[row, REASON] = reason
    out.ints[row, BITS] = bits
    out.floats[row, F_TIME] = t
    out.floats[row, F_TOD] = tod


@jit
def _scan(
    buf: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    flags: np.ndarray,
    scratch: np.ndarray,
    problem: np.ndarray,
    room: int,
) -> tuple[int, int, int, int, int, int, int, int]:
    # the arrays one by one: a NamedTuple argument costs the call ~2 us to type
    out = Rows(ints, floats, flags, scratch, problem)
    n = len(buf)
    pos = skipped = rows = n_problems = checksum = framing = unreadable = pending = 0
    while pos < n:
        s = pos
        while s < n and buf[s] != 36 and buf[s] != 33:
            s += 1
        skipped += s - pos
        if s == n:
            pos = n
            break
        bound = s + MAX_SENTENCE + 1
        what = LONG
        stop = -1
        for i in range(s + 1, min(n, bound)):
            b = buf[i]
            if b == 10:
                what = -1
                stop = i
                break
            if b == 36 or b == 33:
                what = CUT
                stop = i
                break
        if stop < 0 and n < bound:
            pos = s  # incomplete: wait for more bytes
            break
        a = b2 = 0
        if what == -1:
            what = _scan_sentence(buf, s, stop, rows, out)
            if what < 0:
                unreadable += out.flags[rows, OUTCOME] == UNREADABLE
                pending += out.flags[rows, OUTCOME] == PENDING
                rows += 1
                pos = stop + 1
                continue
            a, b2 = out.scratch[0], out.scratch[1]
            length = stop - s + 1
        elif what == CUT:
            length = stop - s
            a = buf[stop]
        else:
            length = MAX_SENTENCE + 1
        if what == CHECKSUM:
            checksum += 1
        else:
            framing += 1
        skipped += length
        if n_problems < room:
            problem[n_problems, 0] = what
            problem[n_problems, 1] = s
            problem[n_problems, 2] = a
            problem[n_problems, 3] = b2
            n_problems += 1
        pos = s + length
    return rows, n_problems, checksum, framing, skipped, pos, unreadable, pending


@jit
def _convert(
    ints: np.ndarray,
    floats: np.ndarray,
    flags: np.ndarray,
    scratch: np.ndarray,
    problem: np.ndarray,
    rows: np.ndarray,
) -> None:
    out = Rows(ints, floats, flags, scratch, problem)
    for row in rows:
        convert_row(out, row)


SHORT = 4096
"""bytes: a buffer at most this long has room enough in rows for its length's worth of the
shortest sentence ($, a 4-letter header, \n); a longer one's line ends are counted"""


def rows_for(buf: np.ndarray, out: Rows | None = None) -> Rows:
    """Room for the sentences of ``buf`` (one at most a line end): ``out`` if it has enough.
    A decoder keeps its rows, so a log's chunks do not each map and fault in fresh pages."""
    most = len(buf) // 6 + 1 if len(buf) <= SHORT else int(np.count_nonzero(buf == 10)) + 1
    if out is not None and len(out.ints) >= most:
        return out
    most = max(most, SHORT // 6 + 1)
    return Rows(
        np.empty((most, BITS + 1), dtype=np.int64),
        np.empty((most, F_TOD + 1)),
        np.empty((most, OUTCOME + 1), dtype=np.int8),
        np.zeros(2, dtype=np.int64),
        np.empty((MAX_PROBLEMS, 4), dtype=np.int64),
    )


def scan(buf: np.ndarray, room: int, out: Rows | None = None) -> Scan:
    """The sentences of ``buf`` (uint8), recording the first ``room`` problems (at most
    MAX_PROBLEMS); into ``out`` if it has room enough (:func:`rows_for`)."""
    out = rows_for(buf, out)
    problem = out.problem
    rows, n_problems, checksum, framing, skipped, consumed, unreadable, pending = _scan(
        buf, out.ints, out.floats, out.flags, out.scratch, problem, min(room, len(problem))
    )
    found = Rows(out.ints[:rows], out.floats[:rows], out.flags[:rows], out.scratch, problem)
    if pending:
        _read_slow(buf, found, np.flatnonzero(found.flags[:, OUTCOME] == PENDING))
        unreadable = int(np.count_nonzero(found.flags[:, OUTCOME] == UNREADABLE))
    problems = problem[:n_problems].copy() if n_problems else problem[:0]
    return Scan(found, unreadable, problems, checksum, framing, skipped, consumed)


def _read_slow(buf: np.ndarray, found: Rows, rows: np.ndarray) -> None:
    """The SLOW fields of ``rows`` read by Python, and their rows made."""
    for row in rows.tolist():
        at, end, _, _, kind, layout = found.ints[row, :REASON].tolist()
        line = bytes(buf[at + 1 : end]).rstrip(b"\r")
        star = line.rfind(b"*")
        fields = (line if star < 0 else line[:star]).decode("ascii").split(",")[1:]
        for k in np.flatnonzero(found.flags[row, :SLOTS] == SLOW).tolist():
            text = fields[SLOT_FIELD[layout, k]]
            if KIND_TAGGED[kind]:
                text = text.split("=", 1)[-1]
            what = SLOT_TYPE[layout, k]
            value: float | str
            if what == COORD:
                value = dmm2ddd(text)
            elif what == CLOCK:
                hours, minutes, seconds = int(text[:2]), int(text[2:4]), float(text[4:])
                good = hours < 24 and minutes < 60 and 0 <= seconds < 61
                value = hours * 3600.0 + minutes * 60.0 + seconds if good else ""
            else:
                value = float(text)
            if isinstance(value, float):
                found.floats[row, k], found.flags[row, k] = value, OK
            else:
                found.flags[row, k] = BAD
    _convert(*found, rows)


def describe(kind: int, a: int, b: int, buf: np.ndarray, at: int) -> str:
    """A problem of the scan in words."""
    if kind == CUT:
        return f"sentence cut short by the next {chr(a)}"
    if kind == LONG:
        return f"no line end within {MAX_SENTENCE} bytes"
    if kind == HEX:
        return "checksum field is not two hex digits"
    if kind == CHECKSUM:
        return f"checksum {bytes((a >> 8, a & 0xFF))!r} != {b:02X}"
    if kind == ASCII:
        return "not ASCII"
    header = bytes(buf[at + 1 : a]).decode("ascii")
    return f"bad sentence header {header[:12]!r}"
