"""A damaged .tlog or NMEA log imported from the reader's columns (the path their imports take)
makes the recording and the report that its readings fed one by one make: truncated at random,
with bit flips, with garbage inserted (hypothesis). Never anything but a report, or the refusal
both paths give; nothing that one path reads is lost by the other.

The reference is the one-by-one path, which tests/test_imports.py holds to the damaged files'
own clean readings."""

import random
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from test_import_columns import dive, nmea_dive, topics
from uuvtwin.imports import build, readers
from uuvtwin.imports.report import UnreadableLogError

CLEAN = {
    "tlog": b"".join(dive(5, 90.0)),
    "nmea": nmea_dive(120.0),
}
"""A dive of each by its format's own writer (pymavlink's, pynmeagps')"""


def damage(data: bytes, draw: st.DataObject) -> bytes:
    damaged = bytearray(data[: draw.draw(st.integers(len(data) // 2, len(data)), "cut")])
    for _ in range(draw.draw(st.integers(0, 4), "flips")):
        i = draw.draw(st.integers(0, len(damaged) - 1))
        damaged[i] ^= 1 << draw.draw(st.integers(0, 7))
    for _ in range(draw.draw(st.integers(0, 2), "garbage")):
        at = draw.draw(st.integers(0, len(damaged)))
        damaged[at:at] = draw.draw(st.binary(max_size=300))
    return bytes(damaged)


def imported(path: Path, out: Path, columns: bool) -> tuple[Any, dict[str, Any] | None]:
    """(the report or the refusal's words, the recording's topics)"""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(readers, "COLUMNS", readers.COLUMNS if columns else ())
        try:
            report = build.import_file(path, out)
        except UnreadableLogError as refused:
            return f"{type(refused).__name__}: {refused}", None
    found = topics(out / report.pop("recording"))
    found["/uuvtwin/hello"] = [(t, {**h, "session": None}) for t, h in found["/uuvtwin/hello"]]
    return report, found


@pytest.mark.parametrize("fmt", sorted(CLEAN))
@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(draw=st.data())
def test_a_damaged_log_from_columns_makes_the_recording_of_its_readings(
    tmp_path_factory: pytest.TempPathFactory, fmt: str, draw: st.DataObject
) -> None:
    folder = tmp_path_factory.mktemp(fmt)
    path = folder / f"damaged.{fmt}"
    path.write_bytes(damage(CLEAN[fmt], draw))
    ours, recorded = imported(path, folder / "columns", True)
    theirs, reference = imported(path, folder / "readings", False)
    assert ours == theirs
    assert recorded == reference


def test_damage_is_reported_and_the_rest_imported(tmp_path: Path) -> None:
    """A flip in the middle of each: the import says where, and keeps the frames around it."""
    for fmt, data in CLEAN.items():
        damaged = bytearray(data)
        middle = random.Random(1).randrange(len(data) // 3, 2 * len(data) // 3)
        damaged[middle] ^= 0x10
        path = tmp_path / f"flip.{fmt}"
        path.write_bytes(bytes(damaged))
        report, recording = imported(path, tmp_path / fmt, True)
        clean, whole = imported(
            _write(tmp_path / f"clean.{fmt}", data), tmp_path / f"c-{fmt}", True
        )
        assert recording is not None and whole is not None and isinstance(report, dict), report
        assert report["problem_count"] >= 1, report
        assert 1 <= clean["messages"]["decoded"] - report["messages"]["decoded"] <= 3
        assert len(recording["/uuvtwin/frame"]) == len(whole["/uuvtwin/frame"])


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path
