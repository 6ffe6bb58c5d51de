"""``uuvtwin view``: a researcher's 3-D view of runs in viser, scripted from Python.

    from uuvtwin.view import load, open_view
    view = open_view(*load(Path("campaign-dir")))   # http://127.0.0.1:8080
    view.select("seed 7")

:mod:`tracks` reads a campaign's folder (with ``--traces``), a recording or a trace;
:mod:`scene` draws them.
"""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from uuvtwin.view.scene import View, open_view
    from uuvtwin.view.tracks import DockMark, Track, load

__all__ = ["DockMark", "Track", "View", "load", "open_view"]


_HOMES = {"View": "scene", "open_view": "scene", "DockMark": "tracks", "Track": "tracks",
          "load": "tracks"}  # fmt: skip


def __getattr__(name: str) -> Any:
    # viser (~0.5 s) loads when the view is used, not with every command's parser
    # (uuvtwin.view.command is this package's too)
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
