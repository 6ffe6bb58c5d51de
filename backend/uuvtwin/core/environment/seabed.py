"""The seabed under the vehicle: a depth grid, bilinear between nodes, and rays against it.

The paper builds its seabed from a raw heightmap of the sea floor near Zhoushan (3.1.2). Here
a seabed is a regular grid of depths (positive down, m) in the NED plane: node [i, j] lies at
north0 + i·cell_size, east0 + j·cell_size, so rows run south to north and columns west to
east. Between nodes the depth is bilinear and beyond the grid it is the edge value, so the
surface is continuous everywhere and the DVL always has something to see.

It comes from a seeded synthetic terrain or from a file:

- raw16: Unity's terrain heightmap, little-endian uint16, square of side 2^k + 1. Unity's rows
  run along its z axis; with Unity z taken as north, row r is north index r (a file written
  with Unity's "flip vertically" needs flipping). Height = value/65535·height_range above
  the terrain base, depth = base_depth - height.
- ESRI ASCII grid (.asc): elevations, negative below sea level, so depth = -elevation. The
  first data row is the northernmost, so rows are flipped. The corner coordinates of the
  header are in the file's own map projection, which the core cannot know: the grid is
  placed by north0/east0 instead, and the header's cellsize is used.
- .npy: a 2-D array of depths, positive down, indexed [north, east].

These loaders are the only functions of the core that read files.
"""

import math
import os
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit

SeabedFormat = Literal["raw16", "esri_ascii", "npy"]

EXTENSIONS: dict[str, SeabedFormat] = {
    ".raw": "raw16",
    ".r16": "raw16",
    ".asc": "esri_ascii",
    ".npy": "npy",
}
"""File extension (lower case) → format, when the settings leave the format out."""

MAX_NODES = 2049 * 2049
"""Largest synthetic grid (nodes): a 10 km square at 5 m is 4 M nodes, 32 MB of float64."""


class Seabed(NamedTuple):
    """A depth grid in the NED plane."""

    north0: float
    """m, north of node [0, 0]."""
    east0: float
    """m, east of node [0, 0]."""
    cell_size: float
    """m, spacing of the nodes, the same north and east."""
    depth: np.ndarray
    """(n_north, n_east) m, seabed depth below the mean surface, positive down."""
    shallowest: float = -math.inf
    """m, the grid's least depth (NaN if a node is): :func:`ray_intersect` marches above it
    without looking the seabed up. -inf: not known, look up every step."""


class SeabedSettings(BaseModel):
    """Where the seabed comes from: seeded synthetic terrain or a heightmap file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    source: Literal["synthetic", "file"] = Field(
        "synthetic", description="synthetic seeded terrain, or a heightmap file"
    )
    path: str | None = Field(None, description="path of the heightmap file (source 'file')")
    format: SeabedFormat | None = Field(
        None,
        description="file format; none: from the extension (.raw/.r16, .asc, .npy)",
    )
    cell_size: float = Field(
        5.0, gt=0.0, description="m, node spacing (synthetic, raw16, npy; .asc has its own)"
    )
    mean_depth: float = Field(60.0, gt=0.0, description="m, mean depth of the synthetic seabed")
    relief: float = Field(
        6.0, ge=0.0, description="m, peak amplitude of the synthetic seabed's roughness"
    )
    north_min: float = Field(
        -300.0,
        description="m, south edge of the synthetic grid; for a file, north of node [0, 0]",
    )
    north_max: float = Field(1300.0, description="m, north edge of the synthetic grid")
    east_min: float = Field(
        -300.0, description="m, west edge of the synthetic grid; for a file, east of node [0, 0]"
    )
    east_max: float = Field(1300.0, description="m, east edge of the synthetic grid")
    height_range: float = Field(
        100.0, gt=0.0, description="m, raw16: terrain height that the value 65535 stands for"
    )
    base_depth: float = Field(
        100.0, description="m, raw16: depth of terrain height 0 (the deepest possible point)"
    )

    @model_validator(mode="after")
    def _check(self) -> "SeabedSettings":
        if self.source == "file":
            if not self.path:
                raise ValueError("seabed source 'file' needs a path")
            if self.format is None and Path(self.path).suffix.lower() not in EXTENSIONS:
                raise ValueError(
                    f"cannot tell the format of {self.path!r} from its extension; set format "
                    f"or use one of {', '.join(EXTENSIONS)}"
                )
            return self
        if self.relief >= self.mean_depth:
            raise ValueError(
                f"relief ({self.relief} m) must be smaller than mean_depth ({self.mean_depth} m)"
                ", or the synthetic seabed breaks the surface"
            )
        if self.north_max <= self.north_min or self.east_max <= self.east_min:
            raise ValueError(
                "the synthetic grid needs north_min < north_max and east_min < east_max, got "
                f"north {self.north_min}..{self.north_max} m, "
                f"east {self.east_min}..{self.east_max} m"
            )
        n_north, n_east = _grid_shape(self)
        if n_north * n_east > MAX_NODES:
            raise ValueError(
                f"synthetic grid of {n_north} × {n_east} nodes is too large (at most {MAX_NODES});"
                " raise cell_size or shrink the extent"
            )
        return self


def _grid_shape(settings: SeabedSettings) -> tuple[int, int]:
    """Nodes north and east that cover the extent (the far edge rounded up to a node)."""
    n_north = math.ceil((settings.north_max - settings.north_min) / settings.cell_size - 1e-9)
    n_east = math.ceil((settings.east_max - settings.east_min) / settings.cell_size - 1e-9)
    return n_north + 1, n_east + 1


def _seabed(north0: float, east0: float, cell_size: float, depth: np.ndarray) -> Seabed:
    """A Seabed of plain floats and a contiguous float64 grid (one numba signature)."""
    grid = np.ascontiguousarray(depth, np.float64)
    return Seabed(float(north0), float(east0), float(cell_size), grid, float(np.min(grid)))


@jit
def _undulations(
    sin_a: np.ndarray, cos_a: np.ndarray, cos_b: np.ndarray, sin_b: np.ndarray
) -> np.ndarray:
    """sin_a @ cos_b + cos_a @ sin_b, (n_north, n_waves) by (n_waves, n_east), each sum over
    the waves in their order. Not BLAS: its rounding depends on how it splits a product, so
    the seabed's bits changed with its thread count (OPENBLAS_NUM_THREADS), and its worker
    threads, woken by a product this size, spun a twentieth of a docking's CPU after it."""
    n_north, n_waves = sin_a.shape
    n_east = cos_b.shape[1]
    out = np.empty((n_north, n_east))
    x = np.empty(n_east)
    y = np.empty(n_east)
    for i in range(n_north):
        x[:] = 0.0
        y[:] = 0.0
        for w in range(n_waves):
            for j in range(n_east):
                x[j] += sin_a[i, w] * cos_b[w, j]
                y[j] += cos_a[i, w] * sin_b[w, j]
        for j in range(n_east):
            out[i, j] = x[j] + y[j]
    return out


def synthetic_seabed(settings: SeabedSettings, rng: np.random.Generator) -> Seabed:
    """Seeded smooth terrain: mean_depth plus a sum of random long-crested undulations.

    Sixteen sinusoids, wavelengths log-uniform from 100 m (at least 20 cells, so bilinear
    interpolation follows them) to 1.5 km, amplitudes growing with wavelength (gentle long
    swells, small short ripples), random headings and phases; scaled so the largest
    departure from mean_depth is exactly ``relief``.
    """
    n_north, n_east = _grid_shape(settings)
    north = settings.north_min + settings.cell_size * np.arange(n_north)
    east = settings.east_min + settings.cell_size * np.arange(n_east)
    n_waves = 16
    shortest = max(100.0, 20.0 * settings.cell_size)
    longest = max(1500.0, 2.0 * shortest)
    wavelength = np.exp(rng.uniform(math.log(shortest), math.log(longest), n_waves))
    heading = rng.uniform(0.0, 2.0 * math.pi, n_waves)
    phase = rng.uniform(0.0, 2.0 * math.pi, n_waves)
    weight = wavelength * rng.uniform(0.5, 1.0, n_waves)
    k = 2.0 * math.pi / wavelength
    # sin(a + b) = sin a cos b + cos a sin b keeps this to outer products of 1-D arrays
    a = np.outer(north, k * np.cos(heading)) + phase  # (n_north, n_waves)
    b = np.outer(east, k * np.sin(heading))  # (n_east, n_waves)
    roughness = _undulations(
        np.sin(a) * weight,
        np.cos(a) * weight,
        np.ascontiguousarray(np.cos(b).T),
        np.ascontiguousarray(np.sin(b).T),
    )
    peak = float(np.max(np.abs(roughness)))
    if peak > 0.0:
        roughness *= settings.relief / peak
    return _seabed(
        settings.north_min, settings.east_min, settings.cell_size, settings.mean_depth + roughness
    )


def infer_format(path: str | os.PathLike[str]) -> SeabedFormat:
    """The heightmap format from the file extension (.raw/.r16, .asc, .npy)."""
    suffix = Path(path).suffix.lower()
    if suffix not in EXTENSIONS:
        raise ValueError(
            f"{os.fspath(path)}: cannot tell the heightmap format from the extension "
            f"{suffix or '(none)'!r}; expected one of {', '.join(EXTENSIONS)}"
        )
    return EXTENSIONS[suffix]


def _check_grid(path: str, depth: np.ndarray) -> np.ndarray:
    if depth.ndim != 2:
        raise ValueError(f"{path}: depth grid must be 2-D, got {depth.ndim}-D {depth.shape}")
    if depth.shape[0] < 2 or depth.shape[1] < 2:
        raise ValueError(f"{path}: depth grid must be at least 2 × 2 nodes, got {depth.shape}")
    bad = ~np.isfinite(depth)
    if np.any(bad):
        i, j = np.argwhere(bad)[0]
        raise ValueError(
            f"{path}: {int(bad.sum())} non-finite depth values (first at node [{i}, {j}])"
        )
    return depth


def _read_raw16(path: str, height_range: float, base_depth: float) -> np.ndarray:
    data = Path(path).read_bytes()
    side = math.isqrt(len(data) // 2)
    if len(data) % 2 or 2 * side * side != len(data) or side < 2 or (side - 1) & (side - 2):
        hint = ", ".join(f"{2 * (2**p + 1) ** 2} ({2**p + 1}²)" for p in (7, 8, 9, 10))
        raise ValueError(
            f"{path}: raw16 heightmap has {len(data)} bytes, which is not a square of side "
            f"2^k + 1 at 2 bytes a value; expected e.g. {hint} bytes"
        )
    values = np.frombuffer(data, dtype="<u2").reshape(side, side)
    height = values.astype(np.float64) / 65535.0 * height_range
    return base_depth - height


def _read_esri_ascii(path: str) -> tuple[np.ndarray, float]:
    """Depths [north, east] and the cell size of an ESRI ASCII grid."""
    lines = Path(path).read_text().splitlines()
    required = ("ncols", "nrows", "xll", "yll", "cellsize")
    header: dict[str, float] = {}
    data_start = len(lines)
    for index, line in enumerate(lines):
        parts = line.split()
        if not parts:
            continue
        key = parts[0].lower()
        if not key[0].isalpha():  # the first number starts the data
            data_start = index
            break
        name = key[:3] if key in ("xllcorner", "xllcenter", "yllcorner", "yllcenter") else key
        if name not in (*required, "nodata_value") or len(parts) != 2:
            raise ValueError(
                f"{path}: bad header line {index + 1}: {line.strip()!r}; expected "
                "'<key> <number>' with key ncols, nrows, xllcorner/xllcenter, "
                "yllcorner/yllcenter, cellsize or NODATA_value"
            )
        try:
            value = float(parts[1])
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ValueError(f"{path}: bad header line {index + 1}: {parts[1]!r} is not a number")
        header[name] = value
    missing = [key for key in required if key not in header]
    if missing:
        raise ValueError(f"{path}: header lacks {', '.join(missing)}")
    ncols, nrows = header["ncols"], header["nrows"]
    if ncols != int(ncols) or nrows != int(nrows) or ncols < 2 or nrows < 2:
        raise ValueError(f"{path}: ncols and nrows must be integers >= 2, got {ncols}, {nrows}")
    cell_size = header["cellsize"]
    if not cell_size > 0.0:
        raise ValueError(f"{path}: cellsize must be positive, got {cell_size}")
    try:
        values = np.array(" ".join(lines[data_start:]).split(), dtype=np.float64)
    except ValueError as error:
        raise ValueError(f"{path}: data after the header is not all numbers ({error})") from None
    expected = int(nrows) * int(ncols)
    if values.size != expected:
        raise ValueError(
            f"{path}: expected {int(nrows)} × {int(ncols)} = {expected} values after the "
            f"header, found {values.size}"
        )
    elevation = values.reshape(int(nrows), int(ncols))
    if "nodata_value" in header:
        holes = elevation == header["nodata_value"]
        if np.any(holes):
            raise ValueError(
                f"{path}: {int(holes.sum())} NODATA cells (value {header['nodata_value']:g}); "
                "fill them before loading"
            )
    return -elevation[::-1], cell_size


def load_heightmap(
    path: str | os.PathLike[str],
    fmt: SeabedFormat | None,
    cell_size: float,
    *,
    height_range: float = 100.0,
    base_depth: float = 100.0,
    north0: float = 0.0,
    east0: float = 0.0,
) -> Seabed:
    """Read a seabed from a heightmap file; node [0, 0] goes to (north0, east0).

    ``fmt`` None infers it from the extension; ``cell_size`` (m) is ignored for .asc, whose
    header has its own. Anything wrong with the file raises ValueError naming it.
    """
    name = os.fspath(path)
    fmt = fmt or infer_format(name)
    if fmt == "raw16":
        if not height_range > 0.0:
            raise ValueError(f"{name}: height_range must be positive, got {height_range}")
        depth = _read_raw16(name, height_range, base_depth)
    elif fmt == "esri_ascii":
        depth, cell_size = _read_esri_ascii(name)
    elif fmt == "npy":
        try:
            array = np.load(name, allow_pickle=False)
        except ValueError as error:
            raise ValueError(f"{name}: not a plain .npy array ({error})") from None
        if not np.issubdtype(array.dtype, np.number) or np.iscomplexobj(array):
            raise ValueError(f"{name}: depth grid must be real numbers, got dtype {array.dtype}")
        depth = array.astype(np.float64)
    else:
        raise ValueError(f"{name}: unknown heightmap format {fmt!r}")
    if not cell_size > 0.0:
        raise ValueError(f"{name}: cell_size must be positive, got {cell_size}")
    return _seabed(north0, east0, cell_size, _check_grid(name, depth))


def seabed_from_settings(settings: SeabedSettings, rng: np.random.Generator) -> Seabed:
    """The seabed the settings describe (rng is used by the synthetic terrain only)."""
    if settings.source == "synthetic":
        return synthetic_seabed(settings, rng)
    assert settings.path is not None  # the validator makes sure
    return load_heightmap(
        settings.path,
        settings.format,
        settings.cell_size,
        height_range=settings.height_range,
        base_depth=settings.base_depth,
        north0=settings.north_min,
        east0=settings.east_min,
    )


@jit
def seabed_depth(bed: Seabed, x: float, y: float) -> float:
    """Depth (m, positive down) at north x, east y: bilinear, the edge value beyond the grid."""
    d = bed.depth
    n, m = d.shape
    u = (x - bed.north0) / bed.cell_size
    v = (y - bed.east0) / bed.cell_size
    if np.isnan(u) or np.isnan(v):
        return np.nan
    u = min(max(u, 0.0), n - 1.0)
    v = min(max(v, 0.0), m - 1.0)
    i = max(min(int(u), n - 2), 0)
    j = max(min(int(v), m - 2), 0)
    i1 = min(i + 1, n - 1)
    j1 = min(j + 1, m - 1)
    fu = u - i
    fv = v - j
    south = (1.0 - fv) * d[i, j] + fv * d[i, j1]
    north = (1.0 - fv) * d[i1, j] + fv * d[i1, j1]
    return (1.0 - fu) * south + fu * north


_MARCH_FRACTION = 0.25
"""Ray march step as a fraction of a cell of horizontal travel."""
_BISECT_TOL = 1e-4
"""m, bracket left by bisection before the last (linear) step; the error is far below it."""
_CLEAR = 1e-9
"""m, how far above the shallowest node a point must be to skip its look-up (a bilinear
depth can round below its nodes' by some 1e-14 m)."""


@jit
def ray_intersect(
    bed: Seabed, origin: np.ndarray, direction: np.ndarray, max_range: float
) -> float:
    """Distance (m) along unit ``direction`` (3,) NED from ``origin`` (3,) to the seabed.

    The first point where the ray reaches or passes below the seabed (z >= depth), or nan if
    there is none within max_range (0 if the origin already is below it). Marches a quarter
    cell of horizontal travel at a time (along a vertical ray the seabed is flat, so one
    step), bisects the step that crosses, and ends with a linear step: accurate to far below
    a millimetre. A crossing shorter than a step (a ray grazing a crest) can be missed.
    """
    if not np.isfinite(max_range):
        raise ValueError("ray_intersect: max_range must be finite")
    x0 = origin[0]
    y0 = origin[1]
    z0 = origin[2]
    dx = direction[0]
    dy = direction[1]
    dz = direction[2]
    f_lo = z0 - seabed_depth(bed, x0, y0)
    if f_lo >= 0.0:
        return 0.0
    if not max_range > 0.0 or np.isnan(f_lo):
        return np.nan
    horizontal = math.sqrt(dx * dx + dy * dy)
    step = max_range
    if horizontal * max_range > _MARCH_FRACTION * bed.cell_size:
        step = _MARCH_FRACTION * bed.cell_size / horizontal
    s_lo = 0.0
    # Above the shallowest node no point is below the seabed (a bilinear depth lies between
    # its nodes'), so the march steps on there without looking, by the same sums as it would
    # with each look-up: the same points, the same result.
    clear = bed.shallowest - _CLEAR if math.isfinite(dx + dy + dz) else -math.inf
    looked = True  # whether f_lo is s_lo's
    while True:
        s_hi = min(s_lo + step, max_range)
        if z0 + s_hi * dz < clear and s_hi < max_range:
            s_lo = s_hi
            looked = False
            continue
        f_hi = z0 + s_hi * dz - seabed_depth(bed, x0 + s_hi * dx, y0 + s_hi * dy)
        if f_hi >= 0.0:
            break
        if s_hi >= max_range or np.isnan(f_hi):
            return np.nan
        s_lo = s_hi
        f_lo = f_hi
        looked = True
    if not looked:
        f_lo = z0 + s_lo * dz - seabed_depth(bed, x0 + s_lo * dx, y0 + s_lo * dy)
    while s_hi - s_lo > _BISECT_TOL:
        s_mid = 0.5 * (s_lo + s_hi)
        f_mid = z0 + s_mid * dz - seabed_depth(bed, x0 + s_mid * dx, y0 + s_mid * dy)
        if f_mid >= 0.0:
            s_hi = s_mid
            f_hi = f_mid
        else:
            s_lo = s_mid
            f_lo = f_mid
    return s_lo + (s_hi - s_lo) * (-f_lo) / (f_hi - f_lo)
