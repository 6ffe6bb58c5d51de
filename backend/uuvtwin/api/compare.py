"""``POST /api/compare``: the browser's button for ``uuvtwin compare A B``. Each recording
comes with the token that opens it (a field log and a simulation are usually opened by
different ones), so the request is a body, not a query."""

import math
from typing import Any

import numpy as np

from uuvtwin.imports.compare import as_json, compare
from uuvtwin.io.protocol import CompareRequest, Comparison
from uuvtwin.session.manager import Manager
from uuvtwin.session.session import SessionError

POINTS = 2000
"""the most points a series is sent with: a plot's width, not an hour of 50 Hz frames"""


def comparison(manager: Manager, req: CompareRequest) -> Comparison:
    """B minus A, if both tokens open their recordings; 422 when they cannot be compared."""
    _, a = manager.recording_for(req.a.name, req.a.token)
    _, b = manager.recording_for(req.b.name, req.b.token)
    try:
        result = compare(a, b, req.by, req.offset)
    except ValueError as exc:
        # the recordings by their names: a server path never reaches a caller
        detail = str(exc).replace(str(a), req.a.name).replace(str(b), req.b.name)
        raise SessionError("cannot_compare", detail, 422) from None
    series: dict[str, Any] = result["series"]
    n = len(series["x"])
    keep = np.unique(np.linspace(0, max(n - 1, 0), min(n, POINTS)).round().astype(int))
    thinned = {
        k: [float(v) if math.isfinite(v) else None for v in np.asarray(s)[keep]]
        for k, s in series.items()
    }
    return Comparison.model_validate(as_json(result) | {"series": thinned})
