"""Format name -> the reader that makes its readings."""

from collections.abc import Callable, Iterator
from pathlib import Path

from uuvtwin.imports import csv_table, dataflash, mcap_file, rosbag, stream
from uuvtwin.imports.report import Report, UnreadableLogError
from uuvtwin.imports.topics import Timed

Progress = Callable[[float], None]

IMPORTABLE = (
    "raw",
    "mcap",
    "rosbag1",
    "rosbag2",
    "dataflash",
    "tlog",
    "mavlink",
    "uuvtwin",
    "nmea",
    "wl-dvl",
    "csv",
)
COLUMNS = ("tlog", "nmea")
"""formats whose reader also gives its readings as columns (:func:`batches`): an import of
them never makes an object a reading"""


def read(
    path: Path,
    fmt: str,
    report: Report,
    progress: Progress | None = None,
    mapping: csv_table.Mapping | None = None,
) -> Iterator[Timed]:
    if fmt == "raw":
        from uuvtwin.imports import raw_capture

        return raw_capture.read(path, report, progress)
    if fmt == "recording":
        raise UnreadableLogError(
            f"{path.name} is already a recording of the twin: upload it as it is"
        )
    if fmt == "mcap":
        return mcap_file.read(path, report, progress)
    if fmt in ("rosbag1", "rosbag2"):
        return rosbag.read(path, report, progress)
    if fmt == "dataflash":
        return dataflash.read(path, report, progress)
    if fmt == "csv":
        return csv_table.read(path, report, progress, mapping)
    if fmt == "tlog":
        from uuvtwin.imports import tlog

        return tlog.read(path, report, progress)
    if fmt in ("mavlink", "uuvtwin", "nmea", "wl-dvl"):
        return stream.read(path, report, fmt, progress)
    raise UnreadableLogError(f"format {fmt!r}: the formats are {', '.join(IMPORTABLE)}")


def batches(
    path: Path, fmt: str, report: Report, progress: Progress | None = None
) -> Iterator[stream.Batch]:
    """The readings of a format in :data:`COLUMNS` as columns, a stretch at a time."""
    if fmt == "tlog":
        from uuvtwin.imports import tlog

        return tlog.batches(path, report, progress)
    if fmt == "nmea":
        return stream.batches(path, report, progress)
    raise ValueError(f"format {fmt!r} has no column reader: those are {', '.join(COLUMNS)}")
