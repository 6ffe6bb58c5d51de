"""Decoding speed of the live formats: messages a second on one core, against a baseline
parse loop over the same messages measured in the same run.

Run from backend/:  ``uv run --frozen python ../bench/bench_decoders.py``

Each row of :data:`ROWS` is a format: a stream of typical messages, fed to
``uuvtwin.live.formats.decoder(format)`` in 4 KiB chunks as a link delivers them, and a
baseline that parses the same messages one by one with the usual library:

- nmea: GGA, RMC and HDT lines of the ardusub_log_tools log (tests/data), PASHR and
  PNORBT7 from our encoder; baseline ``pynmea2.parse`` of each sentence.
- wl-dvl: Water Linked JSON velocity reports shaped as the documented json_v3.2 example
  (covariance, four transducers) and position_local reports, 3 to 1; baseline
  ``json.loads`` of each line (what any client of the JSON API does at least).
- mavlink: a BlueROV2's MAVLink 2 mix (ATTITUDE every other message, GLOBAL_POSITION_INT,
  LOCAL_POSITION_NED, SCALED_PRESSURE2, VFR_HUD, AHRS2, HEARTBEAT) made by pymavlink;
  baseline pymavlink's own parse loop, ``MAVLink.parse_buffer`` of each message.
- uuvtwin: our frame, every sensor message type in turn; baseline the least any reader does,
  its CRC (``binascii.crc_hqx``) and one ``struct`` unpack of the payload.

Best of 5 runs each, in wall time and in this process' CPU time (one core's work, what the
target means on a machine shared with other jobs; the ratio is of CPU times); ``us/call``:
the CPU time of a ``feed`` of one message, as a serial port or a datagram delivers them. Target:
>= 20,000 messages per CPU second per format. A format is one more :class:`Row`.
"""

import binascii
import json
import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import pynmea2
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from _common import best, machine
from uuvtwin.live.formats import decoder
from uuvtwin.live.formats import frame as uuvtwin_frame
from uuvtwin.live.formats import nmea as nmea_format
from uuvtwin.live.reading import Reading

TARGET = 20_000.0
"""messages/s"""
MESSAGES = 20_000
CHUNK = 4096
REPEATS = 5
ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Row:
    format: str
    messages: Callable[[random.Random], list[bytes]]
    """The stream, one entry a message with its line end or framing."""
    baseline: str
    parse: Callable[[bytes], object]
    """The baseline's parse of one message."""


def nmea_messages(rng: random.Random) -> list[bytes]:
    lines = (ROOT / "tests" / "data" / "nmea_log.txt").read_text().splitlines()
    logged = [line[line.index("$") :].encode() + b"\r\n" for line in lines if "$" in line]
    made = []
    for i in range(len(logged)):
        attitude = {"roll": rng.uniform(-0.3, 0.3), "pitch": rng.uniform(-0.3, 0.3)}
        attitude["heading"] = rng.uniform(0, math.tau)
        made.append(
            nmea_format.encode(Reading("PASHR", "ins", False, attitude, time_of_day=i * 0.1))
        )
        velocity = {k: rng.uniform(-1, 1) for k in ("u", "v", "w")}
        velocity |= {"altitude": rng.uniform(1, 30), "fom": 0.01}
        made.append(nmea_format.encode(Reading("PNORBT7", "dvl", False, velocity, time=1.7e9 + i)))
    mix = logged + made
    return [mix[i % len(mix)] for i in range(MESSAGES)]


def wl_dvl_messages(rng: random.Random) -> list[bytes]:
    out = []
    for i in range(MESSAGES):
        if i % 4 == 3:
            report: dict[str, object] = {
                "ts": 1.7e9 + i * 0.2,
                "x": rng.uniform(-100, 100),
                "y": rng.uniform(-100, 100),
                "z": rng.uniform(0, 50),
                "std": rng.uniform(0, 1),
                "roll": rng.uniform(-10, 10),
                "pitch": rng.uniform(-10, 10),
                "yaw": rng.uniform(0, 360),
                "type": "position_local",
                "status": 0,
                "format": "json_v3.1",
            }
        else:
            report = {
                "time": rng.uniform(60, 500),
                **{k: rng.uniform(-1, 1) for k in ("vx", "vy", "vz")},
                "fom": rng.uniform(0, 0.01),
                "covariance": [[rng.uniform(-1e-8, 1e-8) for _ in range(3)] for _ in range(3)],
                "altitude": rng.uniform(0.3, 50),
                "transducers": [
                    {
                        "id": t,
                        "velocity": rng.uniform(-1, 1),
                        "distance": rng.uniform(0.3, 60),
                        "rssi": rng.uniform(-120, -20),
                        "nsd": rng.uniform(-120, -80),
                        "beam_valid": True,
                    }
                    for t in range(4)
                ],
                "velocity_valid": True,
                "status": 0,
                "tracking_mode": "bottom",
                "format": "json_v3.2",
                "type": "velocity",
                "time_of_validity": 1_700_000_000_000_000 + i * 100_000,
                "time_of_transmission": 1_700_000_000_000_000 + i * 100_000 + 4000,
            }
        out.append(json.dumps(report).encode() + b"\n")
    return out


def mavlink_messages(rng: random.Random) -> list[bytes]:
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)

    def angle() -> float:
        return rng.uniform(-math.pi, math.pi)

    def position() -> tuple[int, int]:
        return rng.randint(-900_000_000, 900_000_000), rng.randint(-1_800_000_000, 1_800_000_000)

    others = [
        lambda i: tx.global_position_int_encode(
            i, *position(), -5000, rng.randint(-100_000, 0), 10, -20, 5, rng.randint(0, 35999)
        ),
        lambda i: tx.local_position_ned_encode(i, *(rng.uniform(-50, 50) for _ in range(6))),
        lambda i: tx.scaled_pressure2_encode(i, rng.uniform(1000, 3000), 0.0, 1500),
        lambda i: tx.vfr_hud_encode(0.0, rng.uniform(0, 2), rng.randint(0, 359), 0, 0.0, 0.1),
        lambda i: tx.ahrs2_encode(angle(), angle(), angle(), 0.0, *position()),
        lambda i: tx.heartbeat_encode(12, 3, 0, 0, 4),
    ]
    out = []
    for i in range(MESSAGES):
        if i % 2 == 0:
            rates = (rng.uniform(-1, 1) for _ in range(3))
            msg = tx.attitude_encode(i, angle(), angle(), angle(), *rates)
        else:
            msg = others[(i // 2) % len(others)](i)
        out.append(bytes(msg.pack(tx)))
        tx.seq = (tx.seq + 1) % 256
    return out


def pymavlink_parse() -> Callable[[bytes], object]:
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    return rx.parse_buffer


# what a vehicle's live link carries (the control channel's types are another decoder's)
LINK_LAYOUTS = [layout for layout in uuvtwin_frame.LAYOUTS if layout.sensor != "control"]


def uuvtwin_messages(rng: random.Random) -> list[bytes]:
    out = []
    for i in range(MESSAGES):
        layout = LINK_LAYOUTS[i % len(LINK_LAYOUTS)]
        values = {name: rng.uniform(-1, 1) for name, _ in layout.fields}
        reading = Reading(layout.kind, layout.sensor, True, values, time=1.7e9 + i * 0.01)
        out.append(uuvtwin_frame.frame(layout, reading, i))
    return out


UUVTWIN_STRUCTS = {layout.type: layout.struct for layout in uuvtwin_frame.LAYOUTS}


def uuvtwin_floor(message: bytes) -> object:
    if binascii.crc_hqx(message[2:-2], 0xFFFF) != int.from_bytes(message[-2:], "little"):
        raise ValueError("bad CRC")
    return UUVTWIN_STRUCTS[message[3]].unpack_from(message, uuvtwin_frame.HEADER.size)


ROWS = [
    Row("nmea", nmea_messages, "pynmea2.parse", lambda m: pynmea2.parse(m.decode().strip())),
    Row("wl-dvl", wl_dvl_messages, "json.loads", json.loads),
    Row("mavlink", mavlink_messages, "parse_buffer", pymavlink_parse()),
    Row("uuvtwin", uuvtwin_messages, "crc+unpack", uuvtwin_floor),
]


def decode_stream(format: str, stream: bytes) -> int:
    dec = decoder(format)
    for i in range(0, len(stream), CHUNK):
        dec.feed(stream[i : i + CHUNK])
    return dec.counters.messages


def decode_each(format: str, messages: list[bytes]) -> int:
    """A message a call, as a serial port or a datagram delivers them."""
    dec = decoder(format)
    for message in messages:
        dec.feed(message)
    return dec.counters.messages


def parse_all(parse: Callable[[bytes], object], messages: list[bytes]) -> None:
    for message in messages:
        parse(message)


def main() -> None:
    print(machine())
    print(f"{MESSAGES} messages a format, fed in {CHUNK} B chunks; best of {REPEATS}")
    print("msg/s: per wall second; msg/CPU-s: per second of this process' CPU time (one core)")
    header = (
        f"{'format':<8} {'msg/s':>8} {'msg/CPU-s':>10} {'baseline':<15} {'msg/s':>8} "
        f"{'msg/CPU-s':>10} {'ratio':>6} {'us/call':>8}  target {TARGET:,.0f} msg/CPU-s"
    )
    print(header)
    print("-" * len(header))
    for row in ROWS:
        messages = row.messages(random.Random(7))
        stream = b"".join(messages)
        decoded = decode_stream(row.format, stream)
        assert decoded == len(messages), f"{row.format}: decoded {decoded} of {len(messages)}"
        ours, base = (
            partial(decode_stream, row.format, stream),
            partial(parse_all, row.parse, messages),
        )
        n = len(messages)
        ours_wall, base_wall = n / best(ours, REPEATS), n / best(base, REPEATS)
        cpu = time.process_time
        ours_cpu, base_cpu = n / best(ours, REPEATS, cpu), n / best(base, REPEATS, cpu)
        each = best(partial(decode_each, row.format, messages), REPEATS, cpu) / n * 1e6
        met = "met" if ours_cpu >= TARGET else "NOT met"
        print(
            f"{row.format:<8} {ours_wall:>8,.0f} {ours_cpu:>10,.0f} {row.baseline:<15} "
            f"{base_wall:>8,.0f} {base_cpu:>10,.0f} {ours_cpu / base_cpu:>6.2f} {each:>8.1f}  {met}"
        )


if __name__ == "__main__":
    main()
