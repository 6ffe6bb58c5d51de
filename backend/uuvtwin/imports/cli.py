"""``uuvtwin import FILE``: a field log made into a recording, and one JSON report on stdout
(a progress bar on stderr when it is a terminal, or JSON lines with ``--json-progress``).

``python -m uuvtwin.imports.cli import ...`` is the same command without the rest of the
command line's imports: the server's import jobs run it as a child process
(:mod:`uuvtwin.imports.child`)."""

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uuvtwin.imports.detect import FORMATS
from uuvtwin.imports.report import NothingToShowError, UnreadableLogError

if TYPE_CHECKING:
    from uuvtwin.imports.build import Options

# the readers (rosbags, pymavlink, mcap) are imported when an import runs: every other
# command of the CLI would wait for them
Progress = Callable[[str, float, int], None]

REPO = Path(__file__).resolve().parents[3]


def _recordings(args: argparse.Namespace) -> Path:
    # as ``uuvtwin serve``: --recordings, else DIR/recordings, else the repository's recordings/
    if getattr(args, "recordings", None):
        return Path(args.recordings)
    return Path(args.data) / "recordings" if args.data else REPO / "recordings"


def _options(args: argparse.Namespace) -> "Options":
    from uuvtwin.imports.build import Options
    from uuvtwin.imports.csv_table import Mapping
    from uuvtwin.imports.scene import parse_dock, parse_origin

    mapping = None
    if args.mapping:
        try:
            mapping = Mapping.model_validate_json(Path(args.mapping).read_text())
        except OSError as exc:
            raise ValueError(f"cannot read the mapping {args.mapping}: {exc.strerror}") from exc
    return Options(
        format=args.format,
        mapping=mapping,
        origin=parse_origin(args.origin) if args.origin else None,
        dock=parse_dock(args.dock) if args.dock else None,
    )


def _run(args: argparse.Namespace, progress: Progress | None) -> dict[str, Any]:
    from uuvtwin.imports.build import import_file, rebuild

    recordings = _recordings(args)
    if args.rebuild:
        return rebuild(recordings, args.rebuild, progress)
    if args.file is None:
        raise ValueError("give the FILE to import, or --rebuild NAME")
    path = Path(args.file)
    if not path.exists():
        raise ValueError(f"no file {path}")
    name = args.name
    if name is not None and (Path(name).name != name or not name.endswith(".mcap")):
        raise ValueError(f"--name {name!r}: a file name ending in .mcap")
    if name is not None and (recordings / name).exists():
        raise ValueError(f"--name {name}: {recordings} has a recording of that name")
    options = _options(args)
    try:
        return import_file(path, recordings, options, progress, name)
    except UnreadableLogError:
        raise
    except ValueError as exc:
        # a damaged file's last word (a decoder's, the recorder's): a report, as the server
        # answers it with a 422
        raise UnreadableLogError(str(exc)) from exc


def _json_lines(phase: str, fraction: float, decoded: int) -> None:
    # flushed a step at a time for the program reading them; once that program is gone the
    # write raises BrokenPipeError, which ends the import (its partial file removed)
    step = {"phase": phase, "fraction": fraction, "decoded": decoded}
    sys.stderr.write(json.dumps(step) + "\n")
    sys.stderr.flush()


def _with_bar(args: argparse.Namespace) -> dict[str, Any]:
    if args.json_progress:
        return _run(args, _json_lines)
    if not sys.stderr.isatty():
        return _run(args, None)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f} %"),
        TimeRemainingColumn(),
    )
    # the bar goes to stderr: stdout is the JSON report alone
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(str(args.file or args.rebuild), total=1.0)

        def step(phase: str, done: float, _decoded: int) -> None:
            bar.update(task, completed=done, description=phase)

        return _run(args, step)


def cmd_import(args: argparse.Namespace) -> int:
    try:
        report = _with_bar(args)
    except NothingToShowError as exc:
        print(json.dumps({"error": "nothing_to_show", "detail": str(exc), "found": exc.found}))
        return 2
    except UnreadableLogError as exc:
        print(json.dumps({"error": "unreadable", "detail": str(exc)}))
        return 2
    print(json.dumps(report, indent=2))
    return 0


def _recording(args: argparse.Namespace, name: str) -> Path:
    """A path as given, else a name in the recordings folder."""
    path = Path(name)
    if path.is_file():
        return path
    inside = _recordings(args) / name
    if inside.is_file():
        return inside
    raise ValueError(f"no recording {name} (a file, or a name in {_recordings(args)})")


def cmd_compare(args: argparse.Namespace) -> int:
    from uuvtwin.imports.compare import as_json, as_text, compare, plot

    try:
        a, b = _recording(args, args.a), _recording(args, args.b)
        result = compare(a, b, args.by, args.offset)
    except ValueError as exc:
        print(json.dumps({"error": "cannot_compare", "detail": str(exc)}))
        return 2
    if args.plot:
        plot(result, Path(args.plot))
    print(as_text(result) if args.text else json.dumps(as_json(result), indent=2))
    return 0


def add_import_command(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """``uuvtwin import`` and ``uuvtwin compare``."""
    imp = sub.add_parser(
        "import", help="make a field log (bag, .tlog, .bin, MCAP, NMEA, CSV, ...) a recording"
    )
    imp.add_argument("file", nargs="?", metavar="FILE", help="the log (a rosbag2 folder too)")
    imp.add_argument(
        "--format",
        choices=[f for f in FORMATS if f != "recording"],
        help="the log's format (default: found from its content)",
    )
    imp.add_argument("--mapping", metavar="MAP.json", help="a CSV's columns (see csv_table)")
    imp.add_argument("--origin", metavar="LAT,LON", help="degrees: the local NED frame's origin")
    imp.add_argument("--dock", metavar="LAT,LON,DEPTH,HEADING_DEG", help="the surveyed dock entry")
    imp.add_argument("--data", metavar="DIR", help="writes into DIR/recordings (as serve --data)")
    imp.add_argument("--recordings", metavar="DIR", help="writes into DIR (as serve --recordings)")
    imp.add_argument("--name", metavar="NAME.mcap", help="the recording's file name")
    imp.add_argument(
        "--json-progress",
        action="store_true",
        help='a JSON line a step on stderr ({"phase", "fraction", "decoded"}), not a bar',
    )
    imp.add_argument(
        "--rebuild", metavar="NAME", help="import a recording's attached original again"
    )
    imp.set_defaults(func=cmd_import)

    comp = sub.add_parser(
        "compare",
        help="B's position, depth and heading minus A's (e.g. a field log and its simulation)",
    )
    comp.add_argument("a", metavar="A", help="a recording: a file, or a name in DIR/recordings")
    comp.add_argument("b", metavar="B", help="the recording compared with A")
    comp.add_argument(
        "--by",
        choices=["time", "distance"],
        default="time",
        help="match by time since start (default) or by distance to the dock",
    )
    comp.add_argument(
        "--offset", type=float, default=0.0, help="s added to A's times to find B's (by time)"
    )
    comp.add_argument("--plot", metavar="OUT.png", help="also plot the differences")
    comp.add_argument("--text", action="store_true", help="a table instead of JSON")
    comp.add_argument("--data", metavar="DIR", help="recordings by name from DIR/recordings")
    comp.set_defaults(func=cmd_compare)


def main(argv: list[str] | None = None) -> int:
    top = argparse.ArgumentParser(prog="python -m uuvtwin.imports.cli")
    add_import_command(top.add_subparsers(required=True))
    args = top.parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
