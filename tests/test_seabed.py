"""The seabed: bilinear depth, rays against it, the file formats, the synthetic default."""

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from plain_python import assert_compiled, run_plain
from uuvtwin.core.environment.seabed import (
    Seabed,
    SeabedSettings,
    _undulations,
    load_heightmap,
    ray_intersect,
    seabed_depth,
    seabed_from_settings,
    synthetic_seabed,
)

DOCK_DEPTH = 25.0
"""m, depth of the docking station in the paper's scenario."""

# a tilted plane d = A + B north + C east on a 1 km square of 10 m cells from (-200, 100)
A, B, C = 40.0, 0.02, -0.015
NORTH0, EAST0, CELL = -200.0, 100.0, 10.0


def _plane_depth(x: Any, y: Any) -> Any:
    return A + B * x + C * y


@pytest.fixture(scope="module")
def plane() -> Seabed:
    north = NORTH0 + CELL * np.arange(101)
    east = EAST0 + CELL * np.arange(101)
    return Seabed(NORTH0, EAST0, CELL, _plane_depth(north[:, None], east[None, :]))


@pytest.fixture(scope="module")
def bed() -> Seabed:
    return synthetic_seabed(SeabedSettings(), np.random.default_rng(2022))


@settings(max_examples=200, deadline=None)
@given(x=st.floats(NORTH0, NORTH0 + 1000.0), y=st.floats(EAST0, EAST0 + 1000.0))
def test_bilinear_reproduces_a_plane(plane: Seabed, x: float, y: float) -> None:
    assert seabed_depth(plane, x, y) == pytest.approx(_plane_depth(x, y), abs=1e-10)


def test_grid_nodes_are_exact(bed: Seabed) -> None:
    n, m = bed.depth.shape
    for i in (0, 1, n // 2, n - 2, n - 1):
        for j in (0, 7, m // 3, m - 1):
            x = bed.north0 + i * bed.cell_size
            y = bed.east0 + j * bed.cell_size
            assert seabed_depth(bed, x, y) == bed.depth[i, j]


def test_outside_the_grid_is_the_edge_value(bed: Seabed) -> None:
    north_end = bed.north0 + (bed.depth.shape[0] - 1) * bed.cell_size
    assert seabed_depth(bed, bed.north0 - 500.0, bed.east0 - 9.0) == bed.depth[0, 0]
    assert seabed_depth(bed, north_end + 1e6, bed.east0 + 12.5) == seabed_depth(
        bed, north_end, bed.east0 + 12.5
    )
    assert seabed_depth(bed, math.inf, -math.inf) == bed.depth[-1, 0]
    assert math.isnan(seabed_depth(bed, math.nan, 0.0))


def test_rows_run_north_and_columns_east() -> None:
    depth = np.array([[10.0, 20.0], [30.0, 40.0]])
    bed = Seabed(0.0, 0.0, 1.0, depth)
    assert seabed_depth(bed, 1.0, 0.0) == 30.0  # one cell north
    assert seabed_depth(bed, 0.0, 1.0) == 20.0  # one cell east
    assert seabed_depth(bed, 0.5, 0.5) == 25.0


@settings(max_examples=300, deadline=None)
@given(
    x0=st.floats(0.0, 600.0),
    y0=st.floats(300.0, 900.0),
    z0=st.floats(-5.0, 35.0),
    azimuth=st.floats(0.0, 2.0 * math.pi),
    elevation=st.floats(0.05, math.pi / 2),
)
def test_ray_against_a_tilted_plane(
    plane: Seabed, x0: float, y0: float, z0: float, azimuth: float, elevation: float
) -> None:
    direction = np.array(
        [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
    )
    assume(z0 < _plane_depth(x0, y0))  # start above the seabed
    # z0 + s dz = A + B (x0 + s dx) + C (y0 + s dy)
    s = (_plane_depth(x0, y0) - z0) / (direction[2] - B * direction[0] - C * direction[1])
    hit = np.array([x0, y0, z0]) + s * direction
    assume(NORTH0 < hit[0] < NORTH0 + 1000.0 and EAST0 < hit[1] < EAST0 + 1000.0)
    got = ray_intersect(plane, np.array([x0, y0, z0]), direction, 1000.0)
    assert got == pytest.approx(s, abs=1e-6)


def test_vertical_ray_sees_depth_minus_z(bed: Seabed) -> None:
    down = np.array([0.0, 0.0, 1.0])
    for x, y in np.random.default_rng(0).uniform(-300.0, 1300.0, size=(50, 2)):
        origin = np.array([x, y, DOCK_DEPTH])
        expected = seabed_depth(bed, x, y) - DOCK_DEPTH
        assert ray_intersect(bed, origin, down, 200.0) == pytest.approx(expected, abs=1e-9)


def test_slant_rays_land_on_the_seabed(bed: Seabed) -> None:
    # the DVL's Janus beams, 30° off vertical: the hit point lies on the surface
    origin = np.array([512.3, 487.1, DOCK_DEPTH])
    for azimuth in (0.25 * math.pi, 0.75 * math.pi, 1.25 * math.pi, 1.75 * math.pi):
        beam = np.array([0.5 * math.cos(azimuth), 0.5 * math.sin(azimuth), math.cos(math.pi / 6.0)])
        r = ray_intersect(bed, origin, beam, 200.0)
        hit = origin + r * beam
        assert hit[2] == pytest.approx(seabed_depth(bed, hit[0], hit[1]), abs=1e-6)
        # and nothing before it is below the seabed
        s = np.linspace(0.0, r, 400)[:-1]
        points = origin + s[:, None] * beam
        assert all(p[2] < seabed_depth(bed, p[0], p[1]) for p in points)


def test_no_hit_is_nan(bed: Seabed) -> None:
    origin = np.array([500.0, 500.0, DOCK_DEPTH])
    assert math.isnan(ray_intersect(bed, origin, np.array([0.0, 0.0, -1.0]), 200.0))
    assert math.isnan(ray_intersect(bed, origin, np.array([1.0, 0.0, 0.0]), 200.0))
    assert math.isnan(ray_intersect(bed, origin, np.array([0.0, 0.0, 1.0]), 10.0))
    assert math.isnan(ray_intersect(bed, origin, np.array([0.0, 0.0, 1.0]), 0.0))


def test_origin_below_the_seabed_is_distance_zero(bed: Seabed) -> None:
    origin = np.array([500.0, 500.0, 100.0])
    assert ray_intersect(bed, origin, np.array([0.0, 0.0, -1.0]), 200.0) == 0.0


def test_infinite_range_is_refused(bed: Seabed) -> None:
    with pytest.raises(ValueError, match="max_range"):
        ray_intersect(bed, np.zeros(3), np.array([0.0, 0.0, 1.0]), math.inf)


def twin_values() -> list[float]:
    """Depth and a ray's hit on the synthetic seabed (the twin's plain run)."""
    bed = synthetic_seabed(SeabedSettings(), np.random.default_rng(2022))
    origin = np.array([100.0, 200.0, 20.0])
    beam = np.array([0.5, 0.0, math.sqrt(0.75)])
    return [seabed_depth(bed, 123.4, 567.8), ray_intersect(bed, origin, beam, 200.0)]


def test_compiled_and_plain_agree() -> None:
    assert_compiled(seabed_depth, ray_intersect)
    plain = run_plain(
        "import json; from tests.test_seabed import twin_values; print(json.dumps(twin_values()))"
    )
    assert twin_values() == plain  # bit for bit


def _rays(bed: Seabed, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    north = bed.north0 + bed.cell_size * (bed.depth.shape[0] - 1)
    east = bed.east0 + bed.cell_size * (bed.depth.shape[1] - 1)
    out = np.empty(n)
    for k in range(n):
        origin = np.array(
            [rng.uniform(bed.north0, north), rng.uniform(bed.east0, east), rng.uniform(-5, 70)]
        )
        direction = rng.standard_normal(3)
        direction[2] = abs(direction[2]) if k % 4 else -abs(direction[2])
        out[k] = ray_intersect(bed, origin, direction / np.linalg.norm(direction), 80.0)
    return out


def test_the_march_above_the_shallowest_node_changes_no_bit(bed: Seabed) -> None:
    # the march skips its look-ups above the shallowest node: the same points, the same sums
    assert bed.shallowest == bed.depth.min()
    blind = bed._replace(shallowest=-math.inf)
    hits = _rays(bed, 3000, 7)
    np.testing.assert_array_equal(hits, _rays(blind, 3000, 7))  # NaN where both miss
    assert 1000 < np.isfinite(hits).sum() < 2900
    # a node without a depth makes the bound NaN, so every step looks and meets it: a ray
    # passing over the hole well above the seabed is lost, as it was before the bound
    holed = bed.depth.copy()
    holed[160, 160] = np.nan
    assert math.isnan(float(np.min(holed)))
    over = np.array([bed.north0 + 150 * bed.cell_size, bed.east0 + 160 * bed.cell_size, 10.0])
    slope = np.array([1.0, 0.0, 0.1]) / math.hypot(1.0, 0.1)
    for shallowest in (float(np.min(holed)), -math.inf):
        assert math.isnan(
            ray_intersect(bed._replace(depth=holed, shallowest=shallowest), over, slope, 900.0)
        )
    # (a bound that ignored the NaN would skip the hole and find the seabed far beyond it)
    skipping = bed._replace(depth=holed, shallowest=float(np.nanmin(holed)))
    assert ray_intersect(skipping, over, slope, 900.0) > 300.0


# ---- synthetic -----------------------------------------------------------------------------


def test_synthetic_default_is_deeper_than_the_mission() -> None:
    s = SeabedSettings()
    for seed in range(10):
        bed = synthetic_seabed(s, np.random.default_rng(seed))
        assert bed.depth.min() > 40.0
        assert np.max(np.abs(bed.depth - s.mean_depth)) == pytest.approx(s.relief)


def test_synthetic_covers_the_extent() -> None:
    s = SeabedSettings()
    bed = synthetic_seabed(s, np.random.default_rng(0))
    assert (bed.north0, bed.east0) == (s.north_min, s.east_min)
    assert bed.depth.shape == (321, 321)
    assert bed.north0 + (bed.depth.shape[0] - 1) * bed.cell_size == s.north_max
    assert bed.depth.flags.c_contiguous
    assert bed.depth.dtype == np.float64


def test_synthetic_terrain_is_the_same_whatever_blas_threads() -> None:
    # the undulations' sums in a fixed order, not BLAS (whose bits followed its thread count)
    s = SeabedSettings()
    here = synthetic_seabed(s, np.random.default_rng(4)).depth
    script = (
        "import hashlib, numpy as np; "
        "from uuvtwin.core.environment.seabed import SeabedSettings, synthetic_seabed; "
        "d = synthetic_seabed(SeabedSettings(), np.random.default_rng(4)).depth; "
        "print(hashlib.sha256(d.tobytes()).hexdigest())"
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    one = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    assert one.stdout.strip() == hashlib.sha256(here.tobytes()).hexdigest()
    # and they are the products BLAS makes, to its rounding
    rng = np.random.default_rng(9)
    sin_a, cos_a = rng.uniform(-900, 900, (2, 40, 16))
    cos_b, sin_b = rng.uniform(-1, 1, (2, 16, 30))
    np.testing.assert_allclose(
        _undulations(sin_a, cos_a, cos_b, sin_b), sin_a @ cos_b + cos_a @ sin_b, rtol=0, atol=1e-11
    )


def test_synthetic_is_reproducible_per_seed() -> None:
    s = SeabedSettings()
    a = synthetic_seabed(s, np.random.default_rng(5)).depth
    b = synthetic_seabed(s, np.random.default_rng(5)).depth
    c = synthetic_seabed(s, np.random.default_rng(6)).depth
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_synthetic_is_smooth(bed: Seabed) -> None:
    # neighbouring nodes differ by a small part of a metre: bilinear follows the terrain
    assert np.max(np.abs(np.diff(bed.depth, axis=0))) < 0.5
    assert np.max(np.abs(np.diff(bed.depth, axis=1))) < 0.5
    # bilinear interpolation misses by about an eighth of the second difference: under 1 cm
    for axis in (0, 1):
        assert np.abs(np.diff(bed.depth, 2, axis=axis)).max() / 8.0 < 0.01


def test_settings_validation(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="needs a path"):
        SeabedSettings(source="file")
    with pytest.raises(ValidationError, match="extension"):
        SeabedSettings(source="file", path=str(tmp_path / "bed.tif"))
    with pytest.raises(ValidationError, match="relief"):
        SeabedSettings(mean_depth=10.0, relief=12.0)
    with pytest.raises(ValidationError, match="north_min < north_max"):
        SeabedSettings(north_min=100.0, north_max=0.0)
    with pytest.raises(ValidationError, match="too large"):
        SeabedSettings(cell_size=0.1)
    with pytest.raises(ValidationError, match="Extra inputs"):
        SeabedSettings.model_validate({"depth": 3.0})
    SeabedSettings(source="file", path=str(tmp_path / "bed.tif"), format="npy")


# ---- files ---------------------------------------------------------------------------------


def _test_depths(n_north: int, n_east: int) -> np.ndarray:
    """A grid that is different in every row and column, to catch flips and transposes."""
    i, j = np.meshgrid(np.arange(n_north), np.arange(n_east), indexing="ij")
    return 50.0 + 0.7 * i - 0.3 * j + 0.01 * i * j


def test_npy_round_trip(tmp_path: Path) -> None:
    depth = _test_depths(6, 9)
    path = tmp_path / "bed.npy"
    np.save(path, depth)
    bed = load_heightmap(path, None, 2.5, north0=10.0, east0=-4.0)
    np.testing.assert_array_equal(bed.depth, depth)
    assert (bed.north0, bed.east0, bed.cell_size) == (10.0, -4.0, 2.5)


def test_npy_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "cube.npy"
    np.save(path, np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match=r"cube\.npy.*2-D"):
        load_heightmap(path, None, 1.0)
    depth = _test_depths(4, 4)
    depth[2, 1] = np.nan
    np.save(path, depth)
    with pytest.raises(ValueError, match=r"cube\.npy.*non-finite.*\[2, 1\]"):
        load_heightmap(path, "npy", 1.0)


def test_raw16_round_trip(tmp_path: Path) -> None:
    side = 33
    height_range, base_depth = 80.0, 90.0
    depth = _test_depths(side, side)
    values = np.round((base_depth - depth) / height_range * 65535.0).astype("<u2")
    path = tmp_path / "terrain.r16"
    path.write_bytes(values.tobytes())
    bed = load_heightmap(path, None, 5.0, height_range=height_range, base_depth=base_depth)
    assert bed.depth.shape == (side, side)
    np.testing.assert_allclose(bed.depth, depth, atol=height_range / 65535.0)
    # row 0 of the file is the southern edge
    assert bed.depth[0, 0] == pytest.approx(base_depth - values[0, 0] / 65535.0 * height_range)


@pytest.mark.parametrize("n_bytes", [2 * 33 * 33 + 2, 2 * 30 * 30, 2 * 33 * 33 - 1, 0])
def test_raw16_of_the_wrong_size(tmp_path: Path, n_bytes: int) -> None:
    path = tmp_path / "terrain.raw"
    path.write_bytes(bytes(n_bytes))
    with pytest.raises(ValueError, match=rf"terrain\.raw.*{n_bytes} bytes.*2\^k \+ 1"):
        load_heightmap(path, None, 5.0)


def _write_asc(path: Path, elevation: np.ndarray, header: str | None = None) -> None:
    nrows, ncols = elevation.shape
    header = header or (
        f"ncols {ncols}\nnrows {nrows}\nxllcorner 398000.0\nyllcorner 3320000.0\n"
        "cellsize 7.5\nNODATA_value -9999\n"
    )
    rows = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in elevation)
    path.write_text(header + rows + "\n")


def test_esri_ascii_round_trip(tmp_path: Path) -> None:
    depth = _test_depths(5, 7)
    path = tmp_path / "zhoushan.asc"
    # the file holds elevations (negative below sea level), northernmost row first
    _write_asc(path, -depth[::-1])
    bed = load_heightmap(path, None, 1.0, north0=-50.0, east0=20.0)
    np.testing.assert_allclose(bed.depth, depth, atol=1e-6)
    assert bed.cell_size == 7.5  # from the header
    assert (bed.north0, bed.east0) == (-50.0, 20.0)


def test_esri_ascii_header_variants(tmp_path: Path) -> None:
    depth = _test_depths(3, 4)
    path = tmp_path / "grid.asc"
    header = "NCOLS 4\nNROWS 3\nXLLCENTER 0\nYLLCENTER 0\nCELLSIZE 2\n"
    _write_asc(path, -depth[::-1], header)
    np.testing.assert_allclose(load_heightmap(path, "esri_ascii", 1.0).depth, depth, atol=1e-6)


@pytest.mark.parametrize(
    ("header", "message"),
    [
        ("ncols 7\nnrows 5\nxllcorner 0\nbogus 3\ncellsize 1\n", "bad header line 4"),
        ("ncols 7\nnrows 5\nxllcorner 0\nyllcorner zero\ncellsize 1\n", "bad header line 4"),
        ("ncols 7\nnrows 5\nxllcorner 0\nyllcorner 0\n", "lacks cellsize"),
        ("ncols 7\nnrows 4\nxllcorner 0\nyllcorner 0\ncellsize 1\n", "expected 4 × 7 = 28"),
        ("ncols 7\nnrows 5\nxllcorner 0\nyllcorner 0\ncellsize -1\n", "cellsize must be"),
    ],
)
def test_esri_ascii_bad_header(tmp_path: Path, header: str, message: str) -> None:
    path = tmp_path / "bad.asc"
    _write_asc(path, -_test_depths(5, 7), header)
    with pytest.raises(ValueError, match=rf"bad\.asc.*{message}"):
        load_heightmap(path, None, 1.0)


def test_esri_ascii_with_nodata(tmp_path: Path) -> None:
    elevation = -_test_depths(5, 7)
    elevation[1, 3] = -9999.0
    path = tmp_path / "holes.asc"
    _write_asc(path, elevation)
    with pytest.raises(ValueError, match=r"holes\.asc.*1 NODATA"):
        load_heightmap(path, None, 1.0)


def test_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"bed\.tif.*extension"):
        load_heightmap(tmp_path / "bed.tif", None, 1.0)


def test_seabed_from_settings(tmp_path: Path) -> None:
    depth = _test_depths(4, 6)
    path = tmp_path / "bed.npy"
    np.save(path, depth)
    s = SeabedSettings(source="file", path=str(path), cell_size=3.0, north_min=-9.0)
    bed = seabed_from_settings(s, np.random.default_rng(0))
    np.testing.assert_array_equal(bed.depth, depth)
    assert (bed.north0, bed.east0, bed.cell_size) == (-9.0, -300.0, 3.0)
    synthetic = seabed_from_settings(SeabedSettings(), np.random.default_rng(1))
    np.testing.assert_array_equal(
        synthetic.depth, synthetic_seabed(SeabedSettings(), np.random.default_rng(1)).depth
    )
