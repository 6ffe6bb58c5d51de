"""The NMEA decoder against pynmea2 (an independent parser) on a real log and pynmea2's own
test sentences; its encoder read back by pynmea2; and fuzzed streams it must survive."""

import math
from collections.abc import Callable
from datetime import UTC, datetime
from functools import reduce
from pathlib import Path
from typing import Any

import pynmea2
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pynmeagps import NMEAReader, dmm2ddd

from uuvtwin.live.formats import decoder, encoder
from uuvtwin.live.formats.nmea import KNOT, Decoder, encode
from uuvtwin.live.reading import Reading
from uuvtwin.live.reading import readings as readings_of

LOG = Path(__file__).parent / "data" / "nmea_log.txt"

ANGLE = math.radians(0.5e-7 / 60)
"""Half the last digit of the log's 7-decimal minutes, in rad."""
DECODED = ANGLE + math.radians(0.5e-10)
"""... and pynmeagps' dmm2ddd rounds degrees to 10 decimals."""


def checksummed(body: str) -> str:
    """``$body*HH`` with NMEA's XOR checksum, computed here independently of the decoder."""
    return f"${body}*{reduce(lambda a, b: a ^ b, body.encode()):02X}"


def decode_all(data: bytes) -> tuple[list[Reading], Decoder]:
    dec = Decoder()
    return dec.feed(data), dec


def seconds_of_day(t: object) -> float:
    assert isinstance(t, datetime) or hasattr(t, "hour")
    return t.hour * 3600 + t.minute * 60 + t.second + t.microsecond * 1e-6  # type: ignore[attr-defined]


def test_registry_makes_this_decoder() -> None:
    assert isinstance(decoder("nmea"), Decoder)
    assert encoder("nmea") is encode


# -- the ardusub_log_tools log ---------------------------------------------------------------


def log_sentences() -> list[str]:
    lines = LOG.read_text().splitlines()
    return [line[line.index("$") :] for line in lines if "$" in line]


def test_log_agrees_with_pynmea2() -> None:
    data = LOG.read_bytes()
    readings, dec = decode_all(data)
    sentences = log_sentences()
    oracle = [pynmea2.parse(s, check=True) for s in sentences]
    with_values = [m for m in oracle if m.sentence_type in ("GGA", "RMC")]
    assert [r.kind for r in readings] == [m.sentence_type for m in with_values]
    for reading, msg in zip(readings, with_values, strict=True):
        v = reading.values
        assert v["latitude"] == pytest.approx(math.radians(msg.latitude), abs=ANGLE)
        assert v["longitude"] == pytest.approx(math.radians(msg.longitude), abs=ANGLE)
        assert reading.time_of_day == pytest.approx(seconds_of_day(msg.timestamp), abs=1e-6)
        if msg.sentence_type == "GGA":
            assert v["height"] == pytest.approx(msg.altitude + float(msg.geo_sep), abs=5e-4)
            assert reading.valid == (msg.gps_qual > 0)
        else:
            assert v["speed"] == pytest.approx(msg.spd_over_grnd * KNOT, abs=1e-9)
            assert v["course"] == pytest.approx(math.radians(msg.true_course), abs=1e-9)
            assert reading.time == pytest.approx(msg.datetime.timestamp(), abs=1e-6)
            assert reading.valid == msg.is_valid
        assert reading.offset is not None
        assert data[reading.offset : reading.offset + 6] == b"$GP" + msg.sentence_type.encode()
    counted = dec.counters
    assert counted.kinds == {"RMC": 44, "HDT": 44, "GGA": 11}
    assert counted.messages == len(sentences)
    assert (counted.checksum_errors, counted.framing_errors) == (0, 0)
    # every byte is a sentence (with its line end) or skipped: the header, the log prefixes
    sentence_bytes = sum(len(s) + 1 for s in sentences)
    assert counted.skipped == len(data) - sentence_bytes
    assert counted.bytes == len(data)


def test_log_agrees_with_pynmeagps_own_parse() -> None:
    """The same values as pynmeagps' NMEAReader.parse, whose definitions the decoder uses."""
    readings, _ = decode_all(LOG.read_bytes())
    parsed = [NMEAReader.parse(s.encode()) for s in log_sentences()]
    positions = [m for m in parsed if m.msgID in ("GGA", "RMC")]
    for reading, msg in zip(readings, positions, strict=True):
        assert reading.values["latitude"] == math.radians(msg.lat)
        assert reading.values["longitude"] == math.radians(msg.lon)
        t = msg.time
        assert reading.time_of_day == pytest.approx(
            t.hour * 3600 + t.minute * 60 + t.second + t.microsecond * 1e-6, abs=1e-9
        )


# -- pynmea2's own test sentences ------------------------------------------------------------

ATTITUDE = math.radians(0.5e-3)  # half the last digit of 3-decimal degrees


def expect_gga(m: pynmea2.GGA) -> dict[str, float]:
    return {
        "latitude": math.radians(m.latitude),
        "longitude": math.radians(m.longitude),
        "height": m.altitude + float(m.geo_sep),
    }


def expect_rmc(m: pynmea2.RMC) -> dict[str, float]:
    return {
        "latitude": math.radians(m.latitude),
        "longitude": math.radians(m.longitude),
        "speed": m.spd_over_grnd * KNOT,
        "course": math.radians(m.true_course),
    }


def expect_ashratt(m: pynmea2.ash.ASHRATT) -> dict[str, float]:
    return {
        "roll": math.radians(m.roll),
        "pitch": math.radians(m.pitch),
        "heading": math.radians(m.true_heading),
    }


def expect_nortek(m: pynmea2.nor.NORBT7) -> dict[str, float]:
    return {
        "u": m.vx,
        "v": m.vy,
        "w": m.vz,
        "fom": m.fom,
        "altitude": (m.d1 + m.d2 + m.d3 + m.d4) / 4,
    }


def expect_prdid(m: pynmea2.rdi.RDID) -> dict[str, float]:
    return {
        "pitch": math.radians(m.pitch),
        "roll": math.radians(m.roll),
        "heading": math.radians(m.heading),
    }


PYNMEA2_SENTENCES = [
    # test_types.py
    ("$GPGGA,184353.07,1929.045,S,02410.506,E,1,04,2.6,100.00,M,-33.9,M,,0000*6D", expect_gga),
    ("$GPRMC,225446,A,4916.45,N,12311.12,W,000.5,054.7,191194,020.3,E*68", expect_rmc),
    # test_ash.py: the time-first PASHR, with 3 and 2 decimals of seconds
    ("$PASHR,130533.620,0.311,T,-80.467,-1.395,0.25,0.066,0.067,0.215,2,3*12", expect_ashratt),
    ("$PASHR,130533.62,0.311,T,-80.467,-1.395,,0.066,0.067,0.215,2,3*3B", expect_ashratt),
    # test_rdi.py
    ("$PRDID,-1.31,7.81,47.31*68", expect_prdid),
    # test_nor.py
    (
        "$PNORBT7,1452244916.7508,1.234,-1.234,0.1234,0.1234,0.1234,12.34,23.45,23.45,23.45,"
        "23.45*39",
        expect_nortek,
    ),
    (
        "$PNORBT9,1452244916.7508,1.234,-1.234,0.1234,0.1234,0.1234,12.34,23.45,23.45,23.45,"
        "23.45,23.4,1567.8,1.2,12.3,0x000FFFFF*1E",
        expect_nortek,
    ),
]


@pytest.mark.parametrize(("sentence", "expect"), PYNMEA2_SENTENCES)
def test_pynmea2_sentences_agree(sentence: str, expect: Callable[[Any], dict[str, float]]) -> None:
    oracle = pynmea2.parse(sentence, check=True)
    readings, dec = decode_all(sentence.encode() + b"\r\n")
    assert len(readings) == 1, dec.counters
    got = readings[0].values
    want = expect(oracle)
    assert got.keys() == want.keys()
    for name, value in want.items():
        if name in ("heading", "course"):
            value %= math.tau
        tolerance = 1e-9 if name in ("u", "v", "w", "fom", "altitude", "height") else ATTITUDE
        assert got[name] == pytest.approx(value, abs=tolerance), name
    if hasattr(oracle, "timestamp") and not isinstance(oracle.timestamp, datetime):
        assert readings[0].time_of_day == pytest.approx(seconds_of_day(oracle.timestamp))


def test_rmc_full_time_and_validity_match_pynmea2() -> None:
    sentences = [
        "$GPRMC,225446,A,4916.45,N,12311.12,W,000.5,054.7,191194,020.3,E*68",
        "$GPRMC,123519.00,A,4807.038,N,01131.000,E,,,230394,,*33",
        "$GPRMC,123519.00,V,4807.038,N,01131.000,E,,,230394,,*24",
    ]
    for sentence in sentences:
        oracle = pynmea2.parse(sentence, check=True)
        (reading,), _ = decode_all(sentence.encode() + b"\n")
        assert reading.time == pytest.approx(oracle.datetime.timestamp())
        assert reading.valid == (oracle.status == "A")


def test_zda_without_checksum_is_accepted() -> None:
    sentence = "$GPZDA,010203.05,06,07,2008,-08,30"
    oracle = pynmea2.parse(sentence)
    (reading,), dec = decode_all(sentence.encode() + b"\r\n")
    assert reading.kind == "ZDA"
    assert reading.time == pytest.approx(oracle.datetime.timestamp())
    assert dec.counters.checksum_errors == 0


def test_ths() -> None:
    """pynmea2's test_THS sentence (the installed pynmea2 predates THS: its test's values)."""
    sentence = "$INTHS,304.5,A*25"
    assert checksummed("INTHS,304.5,A") == sentence
    invalid = checksummed("INTHS,12.5,V")
    readings, _ = decode_all(f"{sentence}\r\n{invalid}\r\n".encode())
    assert readings[0].values == pytest.approx({"heading": math.radians(304.5)})
    assert [r.valid for r in readings] == [True, False]


def test_vtg_and_hdt() -> None:
    vtg = "$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48"
    hdt = checksummed("HEHDT,271.1,T")
    readings, _ = decode_all(f"{vtg}\r\n{hdt}\r\n".encode())
    oracle_vtg, oracle_hdt = pynmea2.parse(vtg, check=True), pynmea2.parse(hdt, check=True)
    assert readings[0].values["speed"] == pytest.approx(oracle_vtg.spd_over_grnd_kmph / 3.6)
    assert readings[0].values["course"] == pytest.approx(math.radians(oracle_vtg.true_track))
    assert readings[1].sensor == "ins"
    assert readings[1].values["heading"] == pytest.approx(math.radians(float(oracle_hdt.heading)))


def test_phtro_signs() -> None:
    """iXblue's letters: M bow up, P bow down; B port down (negative FRD roll), T port up."""
    example = "$PHTRO,0.03,M,0.15,B*59"  # the example of SMC's IMU manual
    assert pynmea2.parse(example, check=True).data == ["O", "0.03", "M", "0.15", "B"]
    other = checksummed("PHTRO,2.50,P,1.25,T")
    readings, _ = decode_all(f"{example}\r\n{other}\r\n".encode())
    assert readings[0].values == pytest.approx(
        {"pitch": math.radians(0.03), "roll": math.radians(-0.15)}
    )
    assert readings[1].values == pytest.approx(
        {"pitch": math.radians(-2.5), "roll": math.radians(1.25)}
    )


def test_ashtech_att_and_hpr_layouts() -> None:
    att = checksummed("PASHR,ATT,480000.50,271.25,-1.50,2.25,0.0020,0.0100,0")
    bad_att = checksummed("PASHR,ATT,480000.50,271.25,-1.50,2.25,0.0020,0.0100,1")
    hpr = checksummed("PASHR,HPR,130533.62,271.25,-1.50,2.25,0.01,0.02,0,2,1.5,1.2")
    assert pynmea2.parse(hpr, check=True).heading == pytest.approx(271.25)
    readings, _ = decode_all(f"{att}\r\n{bad_att}\r\n{hpr}\r\n".encode())
    want = {
        "heading": math.radians(271.25),
        "pitch": math.radians(-1.5),
        "roll": math.radians(2.25),
    }
    for reading in readings:
        assert reading.values == pytest.approx(want)
    assert [r.valid for r in readings] == [True, False, True]
    assert readings[2].time_of_day == pytest.approx(13 * 3600 + 5 * 60 + 33.62)


def test_nortek_tagged_invalid_and_unused_formats() -> None:
    tagged = checksummed(
        "PNORBT6,TIME=1452244916.7508,DT1=1.234,DT2=-1.234,VX=0.5,VY=-0.25,VZ=0.01,FM=0.02,"
        "D1=10.00,D2=0.00,D3=12.00,D4=11.00"
    )
    lost = checksummed(
        "PNORBT7,1452244916.7508,1.234,-1.234,-32.768,-32.768,-32.768,10.00,0.00,0.00,0.00,0.00"
    )
    others = [
        "$PNORBT0,1,040721,131335.3341,23.961,-48.122,-32.76800,10.00000,0.00,0x00000000*48",
        "$PNORBT4,1.234,-1.234,1.234,23.4,12.34567,12.3*3D",
        "$PNORWT7,1452244916.7508,1.234,-1.234,0.1234,0.1234,0.1234,12.34,23.45,23.45,23.45,"
        "23.45*2C",
        "$PASHR,LTN,3*3D",
    ]
    for sentence in others:
        pynmea2.parse(sentence, check=True)
    stream = "\r\n".join([tagged, lost, *others]) + "\r\n"
    readings, dec = decode_all(stream.encode())
    assert readings[0].values == pytest.approx(
        {"u": 0.5, "v": -0.25, "w": 0.01, "fom": 0.02, "altitude": 11.0}
    )
    assert readings[0].time == pytest.approx(1452244916.7508)
    assert readings[1].valid is False and "altitude" not in readings[1].values
    assert len(readings) == 2
    assert dec.counters.messages == 6
    assert dec.counters.framing_errors == dec.counters.checksum_errors == 0


def test_prdid_with_signs_and_no_checksum() -> None:
    """Norwegian Subsea's documented example: explicit + signs, no checksum."""
    (reading,), dec = decode_all(b"$PRDID,-000.19,+000.04,158.32\r\n")
    assert reading.values == pytest.approx(
        {"pitch": math.radians(-0.19), "roll": math.radians(0.04), "heading": math.radians(158.32)}
    )
    assert dec.counters.checksum_errors == 0


def test_checksum_error_is_counted_and_the_next_sentence_decodes() -> None:
    good = "$PRDID,-1.31,7.81,47.31*68"
    readings, dec = decode_all(f"$PRDID,-1.31,7.81,47.32*68\r\n{good}\r\n".encode())
    assert [r.kind for r in readings] == ["PRDID"]
    assert dec.counters.checksum_errors == 1
    assert dec.counters.problems[0][0] == 0


# -- encoding --------------------------------------------------------------------------------

latitudes = st.floats(-89.9, 89.9).map(math.radians)
longitudes = st.floats(-179.9, 179.9).map(math.radians)
stamps = st.floats(946684800.0, 3100000000.0)  # 2000 to 2068: NMEA years have two digits


@given(latitudes, longitudes, st.floats(-100, 5000), st.floats(0, 20), st.floats(0, 6.28), stamps)
def test_gps_round_trip_and_pynmea2_reads_it(
    lat: float, lon: float, height: float, speed: float, course: float, stamp: float
) -> None:
    values = {"latitude": lat, "longitude": lon, "height": height, "speed": speed}
    values["course"] = course
    data = encode(Reading("GGA", "gps", False, values, time=stamp))
    gga, rmc = data.decode().split("\r\n")[:2]
    oracle_gga, oracle_rmc = pynmea2.parse(gga, check=True), pynmea2.parse(rmc, check=True)
    assert math.radians(oracle_gga.latitude) == pytest.approx(lat, abs=DECODED)
    assert math.radians(oracle_rmc.longitude) == pytest.approx(lon, abs=DECODED)
    assert oracle_gga.altitude == pytest.approx(height, abs=5e-4)
    assert oracle_rmc.spd_over_grnd * KNOT == pytest.approx(speed, abs=5e-4 * KNOT)
    assert oracle_rmc.datetime.timestamp() == pytest.approx(stamp, abs=0.01)
    (back_gga, back_rmc), dec = decode_all(data)
    assert back_gga.values["latitude"] == pytest.approx(lat, abs=DECODED)
    assert back_gga.values["longitude"] == pytest.approx(lon, abs=DECODED)
    assert back_gga.values["height"] == pytest.approx(height, abs=5e-4)
    assert back_rmc.values["latitude"] == pytest.approx(lat, abs=DECODED)
    assert back_rmc.values["course"] == pytest.approx(course % math.tau, abs=math.radians(0.005))
    assert back_rmc.time == pytest.approx(stamp, abs=0.01)
    assert dec.counters.checksum_errors == 0


@given(
    st.floats(-1.5, 1.5),
    st.floats(-1.5, 1.5),
    st.floats(0, 6.283),
    st.floats(0, 86399.99),
)
def test_attitude_round_trip_and_pynmea2_reads_it(
    roll: float, pitch: float, heading: float, time_of_day: float
) -> None:
    values = {"roll": roll, "pitch": pitch, "heading": heading}
    data = encode(Reading("PASHR", "ins", False, values, time_of_day=time_of_day))
    oracle = pynmea2.parse(data.decode().strip(), check=True)
    assert isinstance(oracle, pynmea2.ash.ASHRATT)
    assert math.radians(oracle.roll) == pytest.approx(roll, abs=ATTITUDE)
    assert math.radians(oracle.pitch) == pytest.approx(pitch, abs=ATTITUDE)
    (back,), _ = decode_all(data)
    assert back.values["roll"] == pytest.approx(roll, abs=ATTITUDE)
    assert back.values["pitch"] == pytest.approx(pitch, abs=ATTITUDE)
    assert math.remainder(back.values["heading"] - heading, math.tau) == pytest.approx(
        0, abs=ATTITUDE
    )
    assert back.time_of_day == pytest.approx(time_of_day, abs=0.01)


def test_heading_alone_is_hdt() -> None:
    data = encode(Reading("HDT", "ins", False, {"heading": 1.0}))
    assert pynmea2.parse(data.decode().strip(), check=True).sentence_type == "HDT"
    (back,), _ = decode_all(data)
    assert back.values["heading"] == pytest.approx(1.0, abs=ATTITUDE)


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5), st.floats(0.1, 200), stamps)
def test_dvl_round_trip_and_pynmea2_reads_it(
    u: float, v: float, w: float, altitude: float, stamp: float
) -> None:
    values = {"u": u, "v": v, "w": w, "altitude": altitude, "fom": 0.01}
    data = encode(Reading("PNORBT7", "dvl", False, values, time=stamp))
    oracle = pynmea2.parse(data.decode().strip(), check=True)
    # four decimals: half their last place off at most (a tie such as 0.03125 -> 0.0312 is
    # exactly that, give or take the subtraction's rounding)
    assert (oracle.vx, oracle.vy, oracle.vz) == pytest.approx((u, v, w), abs=5e-5 + 1e-12)
    (back,), _ = decode_all(data)
    assert back.values == pytest.approx(values, abs=5e-3)
    assert back.time == pytest.approx(stamp, abs=1e-4)
    assert back.valid


def test_what_nmea_cannot_carry_is_empty() -> None:
    assert encode(Reading("x", "depth", False, {"depth": 3.0})) == b""
    assert encode(Reading("x", "gps", False, {"height": 3.0})) == b""
    assert encode(Reading("x", "dvl", False, {"u": 3.0})) == b""


# -- robustness ------------------------------------------------------------------------------

GOOD = [s.encode() + b"\r\n" for s in log_sentences()[:20]] + [
    s.encode() + b"\r\n" for s, _ in PYNMEA2_SENTENCES
]
"""Sentences that each make one reading or none (HDT without a heading), all checksummed."""

fuzz = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def kinds_and_values(readings: list[Reading]) -> list[tuple[str, dict[str, float]]]:
    return [(r.kind, r.values) for r in readings]


WHOLE = decode_all(b"".join(GOOD))[0]


@fuzz
@given(st.binary(max_size=2000))
def test_random_bytes_never_raise(data: bytes) -> None:
    dec = Decoder()
    dec.feed(data)
    dec.feed(b"\n")
    assert dec.counters.bytes == len(data) + 1


@fuzz
@given(st.lists(st.integers(1, 200), min_size=1, max_size=60))
def test_any_chunking_gives_the_same_readings(sizes: list[int]) -> None:
    data = b"".join(GOOD)
    dec, readings, pos = Decoder(), [], 0
    for size in sizes * (len(data) // sum(sizes) + 1):
        readings += dec.feed(data[pos : pos + size])
        pos += size
    assert kinds_and_values(readings) == kinds_and_values(WHOLE)
    assert [r.offset for r in readings] == [r.offset for r in WHOLE]


garbage = st.binary(max_size=80).map(lambda b: b.replace(b"\n", b""))


@fuzz
@given(st.lists(garbage, min_size=len(GOOD) + 1, max_size=len(GOOD) + 1))
def test_garbage_between_sentences_loses_nothing_and_is_counted(junk: list[bytes]) -> None:
    data = b"".join(j + s for j, s in zip(junk, [*GOOD, b""], strict=True))
    readings, dec = decode_all(data)
    assert kinds_and_values(readings) == kinds_and_values(WHOLE)
    counted = dec.counters
    assert counted.messages == len(GOOD)
    # a $ or ! in the garbage starts a sentence the next one cuts short
    assert counted.framing_errors == sum(j.count(b"$") + j.count(b"!") for j in junk[:-1])
    tail = junk[-1]
    last = max(tail.rfind(b"$"), tail.rfind(b"!"))
    pending = len(tail) - last if last >= 0 else 0
    assert counted.skipped == sum(len(j) for j in junk) - pending


@fuzz
@given(st.integers(0, len(GOOD) - 1), st.data())
def test_truncated_sentence_is_counted_and_the_rest_decode(k: int, data: st.DataObject) -> None:
    cut = data.draw(st.integers(1, len(GOOD[k]) - 3))  # keep its $, lose at least its line end
    stream = [*GOOD[:k], GOOD[k][:cut], *GOOD[k + 1 :]]
    readings, dec = decode_all(b"".join(stream))
    expected = decode_all(b"".join(GOOD[:k] + GOOD[k + 1 :]))[0]
    assert kinds_and_values(readings) == kinds_and_values(expected)
    if k < len(GOOD) - 1:
        assert dec.counters.framing_errors == 1


@fuzz
@given(st.integers(0, len(GOOD) - 1), st.data())
def test_a_bit_flip_loses_at_most_its_sentence_and_is_counted(k: int, data: st.DataObject) -> None:
    sentence = GOOD[k]
    # a flipped * would make a sentence without checksum, which NMEA allows: not detectable
    positions = [i for i in range(len(sentence)) if sentence[i : i + 1] != b"*"]
    i = data.draw(st.sampled_from(positions))
    bit = data.draw(st.integers(0, 7))
    flipped = bytearray(sentence)
    flipped[i] ^= 1 << bit
    stream = b"".join([*GOOD[:k], bytes(flipped), *GOOD[k + 1 :]]) + b"\n"
    readings, dec = decode_all(stream)
    got = kinds_and_values(readings)
    if got == kinds_and_values(WHOLE):
        return  # the flip missed the data (a line end turned into other white space)
    assert got == kinds_and_values(decode_all(b"".join(GOOD[:k] + GOOD[k + 1 :]))[0])
    counted = dec.counters
    assert counted.checksum_errors + counted.framing_errors >= 1 or counted.skipped > 0


# -- the compiled reading, against Python's and pynmeagps' own ---------------------------------

digits = st.text("0123456789", min_size=0, max_size=20)
numbers = st.builds(
    lambda sign, whole, frac, point, exponent, pad: (
        f"{pad}{sign}{whole}{point}{frac}{exponent}{pad}"
    ),
    st.sampled_from(["", "+", "-"]),
    digits,
    digits,
    st.sampled_from([".", ""]),
    st.sampled_from(["", "e5", "E-3", "e+22", "e-30", "e400", "e"]),
    st.sampled_from(["", " ", "\t"]),
)


@fuzz
@given(numbers)
def test_a_number_reads_as_python_float_reads_it(text: str) -> None:
    """The compiled reading is exact: the value ``float`` gives, or malformed where it fails."""
    dec = Decoder()
    readings = dec.feed(checksummed(f"HEHDT,{text},T").encode() + b"\r\n")
    try:
        want = float(text) if text.strip() else None
    except ValueError:
        assert not readings and dec.counters.framing_errors == 1
        assert dec.counters.problems[0][1] == "HDT: unreadable (headingT malformed)"
        return
    if want is None:
        assert not readings  # an empty heading: no reading
    else:
        (reading,) = readings
        heading = math.radians(want) % math.tau  # NaN for a number too large for a float
        assert reading.values["heading"] == heading or math.isnan(reading.values["heading"])
        assert math.isnan(reading.values["heading"]) == math.isnan(heading)


coordinates = st.builds(
    lambda degrees, minutes, decimals: f"{degrees:03d}{minutes:0{decimals + 3}.{decimals}f}",
    st.integers(0, 180),
    st.floats(0, 59.999999999999, allow_nan=False),
    st.integers(1, 13),
)
"""(d)ddmm.mmm... with 1 to 13 decimals of minutes: pynmeagps' dmm2ddd rounds the degrees to
10 decimals, so the 11th decimal is often a 5 near a tie"""


@fuzz
@given(coordinates, coordinates, st.sampled_from("NS"), st.sampled_from("EW"))
def test_gga_reads_as_pynmeagps_parses_it(lat: str, lon: str, ns: str, ew: str) -> None:
    """Every value to the bit against pynmeagps' NMEAReader on the same sentence."""
    sentence = checksummed(f"GPGGA,123519.25,{lat},{ns},{lon},{ew},1,08,0.9,545.4,M,-46.9,M,,")
    oracle = NMEAReader.parse(sentence.encode())
    (reading,), _ = decode_all(sentence.encode() + b"\r\n")
    assert reading.values["latitude"] == math.radians(oracle.lat)
    assert reading.values["longitude"] == math.radians(oracle.lon)
    assert reading.values["height"] == oracle.alt + oracle.sep
    assert reading.time_of_day == pytest.approx(seconds_of_day(oracle.time), abs=1e-6)


def test_ties_of_dmm2ddd_rounding_are_pythons() -> None:
    """Degrees whose 11th decimal is a 5 (within the compiled rounding's error) are rounded
    by pynmeagps' dmm2ddd itself; both sides of such ties, and a long mantissa."""
    cases = ["0000.000000003", "0000.000000009", "4807.0380000000003", "0000.00000000003"]
    cases += ["12345.6789012345678901", "1800.0000000000", "-4807.038"]
    for lat in cases:
        sentence = checksummed(f"GPGGA,123519,{lat},S,01131.000,W,1,08,0.9,545.4,M,46.9,M,,")
        (reading,), _ = decode_all(sentence.encode() + b"\r\n")
        assert reading.values["latitude"] == math.radians(-dmm2ddd(lat)), lat
        assert math.copysign(1, reading.values["latitude"]) == math.copysign(1, -dmm2ddd(lat))


def test_sentences_of_other_kinds_against_pynmeagps() -> None:
    """RMC, VTG, ZDA, THS and Ashtech's PASHR,HPR exactly as pynmeagps parses them."""
    rmc = checksummed("GPRMC,123519.5,A,4807.038,N,01131.000,W,022.4,084.4,230394,003.1,W")
    vtg = checksummed("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K,A")
    zda = checksummed("GPZDA,201530.25,04,07,2002,00,00")
    ths = checksummed("INTHS,304.5,V")
    hpr = checksummed("PASHR,HPR,130533.62,271.25,-1.50,2.25,0.01,0.02,0,2,1.5,1.2")
    data = "".join(f"{s}\r\n" for s in (rmc, vtg, zda, ths, hpr)).encode()
    got, _ = decode_all(data)
    m = [NMEAReader.parse(s.encode()) for s in (rmc, vtg, zda, ths, hpr)]
    assert got[0].values == {
        "latitude": math.radians(m[0].lat),
        "longitude": math.radians(m[0].lon),
        "speed": m[0].spd * KNOT,
        "course": math.radians(m[0].cog),
    }
    assert got[0].time == datetime.combine(m[0].date, m[0].time).timestamp()
    assert got[1].values == {"speed": m[1].sogk / 3.6, "course": math.radians(m[1].cogt)}
    stamp = datetime(m[2].year, m[2].month, m[2].day, tzinfo=UTC).timestamp()
    assert got[2].time == stamp + seconds_of_day(m[2].time)
    assert (got[3].values, got[3].valid) == ({"heading": math.radians(m[3].headt)}, False)
    assert got[4].values == {
        "roll": math.radians(m[4].roll),
        "pitch": math.radians(m[4].pitch),
        "heading": math.radians(m[4].trueHdg),
    }


def test_columns_are_the_readings() -> None:
    """decode's columns, made objects, are feed's readings (one reading of a kind a row)."""
    data = b"".join(GOOD) * 3
    columns = Decoder().decode(data)
    assert {c.kind for c in columns} == {r.kind for r in WHOLE}
    assert readings_of(columns) == Decoder().feed(data)
    for c in columns:
        assert all(len(v) == len(c.order) for v in c.values.values())


@fuzz
@given(st.binary(max_size=300), st.integers(0, len(b"".join(GOOD))))
def test_columns_are_the_readings_of_a_damaged_stream(junk: bytes, at: int) -> None:
    data = b"".join(GOOD)
    data = data[:at] + junk + data[at:] + b"\n"
    a, b = Decoder(), Decoder()
    assert readings_of(a.decode(data)) == b.feed(data)
    assert a.counters == b.counters


def test_ais_sentences_start_with_a_bang() -> None:
    """``!`` starts a sentence as ``$`` does (AIS): counted by its kind, and it cuts short a
    sentence it interrupts."""
    vdm = "!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5C"
    hdt = checksummed("HEHDT,271.1,T")
    readings, dec = decode_all(f"$GPGG{vdm}\r\n{hdt}\r\n".encode())
    assert [r.kind for r in readings] == ["HDT"]
    assert dec.counters.kinds == {"VDM": 1, "HDT": 1}
    assert dec.counters.problems == [(0, "sentence cut short by the next !")]


def test_an_unreadable_sentence_says_which_field() -> None:
    short = checksummed("GPGGA,123519,4807.038,N")
    bad = checksummed("PRDID,1.5,x,3.0")
    _, dec = decode_all(f"{short}\r\n{bad}\r\n".encode())
    assert dec.counters.problems == [
        (0, "GGA: unreadable (lon missing)"),
        (len(short) + 2, "PRDID: unreadable (roll malformed)"),
    ]
    assert dec.counters.framing_errors == 2
    assert dec.counters.skipped == len(short) + len(bad) + 4


# -- the import's reader: times from the sentences and the log's prefixes ---------------------


@pytest.mark.parametrize("chunk", [1 << 20, 50])
def test_import_times_from_sentences_prefixes_and_midnight(
    tmp_path: Path, chunk: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The clock's rules, on a log read a chunk at a time (50 bytes: a reading waits across
    chunks): a reading before any time takes the first; a GGA with a prefix takes the
    prefix's nearest day (the prefix clock two hours ahead, local time); a prefix alone is
    shifted by that offset; an RMC dates the GGAs after it, across midnight; a reading with no
    time at all takes the last."""
    from uuvtwin.imports import readers, stream
    from uuvtwin.imports.report import Report

    monkeypatch.setattr(stream, "CHUNK", chunk)
    hdt = checksummed("HEHDT,10.0,T")
    rmc = checksummed("GPRMC,000001.00,A,4807.038,N,01131.000,E,022.4,084.4,010923,003.1,W")

    def gga(clock: str) -> str:
        return checksummed(f"GPGGA,{clock},4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")

    lines = [
        hdt,
        f"2023-09-01 01:59:59.5 | {gga('235959.00')}",
        f"2023-09-01 02:00:00.5 | {hdt}",
        rmc,
        gga("235959.50"),
        gga("000000.50"),
        hdt,
    ]
    path = tmp_path / "times.nmea"
    path.write_text("\n".join(lines) + "\n")
    report = Report("nmea")
    items = list(readers.read(path, "nmea", report))

    def utc(*when: float) -> float:
        whole = datetime(*(int(w) for w in when), tzinfo=UTC).timestamp()  # type: ignore[misc]
        return whole + when[-1] % 1

    first = utc(2023, 8, 31, 23, 59, 59)
    assert [r.kind for _, r in items] == ["HDT", "GGA", "HDT", "RMC", "GGA", "GGA", "HDT"]
    assert [t for t, _ in items] == [
        first,
        first,
        utc(2023, 9, 1, 0, 0, 0),  # 02:00:00.5 on the prefix clock, 7200.5 s ahead
        utc(2023, 9, 1, 0, 0, 1),
        utc(2023, 9, 1, 23, 59, 59.5),
        utc(2023, 9, 2, 0, 0, 0.5),
        utc(2023, 9, 2, 0, 0, 0.5),
    ]
    assert "readings before the log's first time take that time" in report.notes
