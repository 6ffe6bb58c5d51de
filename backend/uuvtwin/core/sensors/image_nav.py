"""Image navigation: the dock light's bearing from one camera frame (paper Sec. 3.4.3).

The paper's pipeline, with OpenCV:

1. a light Gaussian smoothing (``smoothing_sigma``, in floating point; the paper binarises
   the raw image, but pixel noise breaks a faint light into fragments that the area filter
   then discards, and the smoothing, about as wide as a distant light's blur, favours the
   light over the sub-pixel marine snow);
2. Otsu's threshold (eqs. 38–39, as ``cv2.threshold`` with ``THRESH_OTSU`` finds it, below)
   on the smoothed image rounded to 8 bits, never below the noise floor (below);
3. removal of connected bright areas smaller than ``min_area`` (marine snow, noise): the
   bright areas are the connected pixels above the noise floor, and the light is the largest
   (hysteresis: an area is judged by its whole extent above the noise, because at Otsu's level
   a bright compact light at 30 m is a core no bigger than two touching specks), labelled by
   ``cv2.connectedComponentsWithStats`` (8-connected) on the frame's occupied rows and
   columns only (below);
4. the centroid (eq. 40, every pixel weighted 1) of the light's pixels above Otsu's
   threshold, its bright core, which neither snow touching its faint rim nor the frame's
   edge cutting its glow can pull aside;
5. the bearings (eqs. 42–43 corrected: each axis with its own *half* field of view)

       α_h = atan((u − c_x)/(W/2) · tan(hfov/2)) = atan((u − c_x)/f_x),
       α_v = atan((v − c_y)/(H/2) · tan(vfov/2)) = atan((v − c_y)/f_y).

The printed eqs. 42–43 use one "viewing angle" for both axes; with the full angle the bearing
at the image edge would be atan(tan(hfov)) = hfov instead of hfov/2, and a single angle is
wrong for the vertical axis of a 4:3 image. Both bearings are in the camera frame: positive
to the right (α_h, toward camera/body y) and down (α_v, toward z); they are the angles of the
image coordinates, tan α_h = y/x and tan α_v = z/x, not azimuth and elevation.

**The noise floor: when Otsu splits noise.** Otsu always returns a threshold. With only a
faint light, or none, the largest between-class variance splits the background noise itself
and a good part of the frame comes out "bright" (tested). The floor is the background plus
``noise_k`` σ of the smoothed background noise; both are measured in each frame from the dark
side of its histogram (:func:`background_statistics`), which neither the light nor the snow
reaches, σ scaled by the smoothing kernel's noise gain. A light whose smoothed peak does not
clear the floor over ``min_area`` pixels is not detected: that, and nothing else, sets the
camera's range.

**Speed.** The bright pixels are few (the light, the specks that clear the floor): the rows
and the columns that hold one are a small part of the frame. No area crosses an empty row or
column, so the areas are labelled on the occupied ones alone, with one empty line kept after
each run of occupied lines to keep the runs apart: the same areas as the whole frame's
(tested), for a labelling pass that costs next to nothing. The histograms (Otsu's, the
background's) are counted by compiled loops: a frame's pixels crowd into two or three bins,
and OpenCV's single histogram makes each count wait for the last, so the background's
(:func:`_histogram`, a quarter of the pixels) takes eight histograms in turn, and Otsu's
counts the bins around the background by comparisons, 32 or 64 pixels at once; Otsu's
search over the 256 bins is OpenCV's, step for step, so the threshold is the one
``cv2.threshold`` returns (tested). After OpenCV's smoothing, one compiled pass over the
smoothed frame (:func:`_scan`) rounds it to 8 bits as ``cv2.convertScaleAbs`` does, counts
Otsu's histogram and finds the occupied rows and columns, where five passes (rounding,
histogram, comparison, two maxima) did the same (tested); one more (:func:`_occupied`) cuts
the occupied lines out for the labelling, and one (:func:`_light`) measures the largest
area.

Pixel coordinates are OpenCV's: pixel (u, v) = (column, row), its centre at the integers,
so the image centre is ((W − 1)/2, (H − 1)/2).
"""

import functools
import math

import cv2
import numpy as np
from scipy.special import ndtri

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.sensors.camera import CameraSettings, camera_geometry, vertical_fov

# One OpenCV thread in the process: a frame is too small to share (its pool's threads spun
# ~12 % of a docking's CPU in sched_yield), and the twin runs its sessions and a campaign's
# runs side by side, which is where the cores go.
cv2.setNumThreads(1)

FIELDS: tuple[str, ...] = (
    "t",
    "valid",
    "u",
    "v",
    "bearing_h",
    "bearing_v",
    "area",
    "peak",
    "threshold",
    "background",
    "noise",
)
"""Image navigation message: t (s), valid (1/0), u, v (px, centroid; 0 when invalid),
bearing_h, bearing_v (rad, camera frame, right/down positive; 0 when invalid), area (px of the
light's area above the noise floor; 0 when invalid), peak (DN, brightest smoothed pixel of
that area; 0 when invalid), threshold (DN, Otsu's or the floor, whichever is higher),
background (DN, mean level of the background), noise (DN, σ of the smoothed background; the
floor is background + noise_k · noise)."""
T, VALID, U, V, BEARING_H, BEARING_V, AREA, PEAK, THRESHOLD, BACKGROUND, NOISE = range(len(FIELDS))

_FIT_RANGE = (1e-3, 0.9)
"""Cumulative shares of the histogram fitted: the dark side and the middle, which neither the
light nor the snow reaches (both only add pixels above the background)."""
_FLT_EPSILON = float(np.finfo(np.float32).eps)
"""OpenCV's Otsu skips the levels that leave a class with less than this share of pixels."""
UNRESOLVED_SIGMA = 0.25
"""DN; when the noise is too small for two histogram edges inside the fit range, it is at
most about this, and the floor uses it."""


@jit
def _histogram(image: np.ndarray) -> np.ndarray:
    """(256,) pixel counts of an 8-bit image. Most pixels of a frame share two or three
    bins, and one histogram would make each count wait for the one before (OpenCV's Otsu and
    calcHist do, at about twice the cost): eight histograms take the columns in turn."""
    parts = np.zeros((8, 256), dtype=np.int64)
    for r in range(image.shape[0]):
        for c in range(image.shape[1]):
            parts[c & 7, image[r, c]] += 1
    return parts.sum(axis=0)


_WINDOW = 8
"""Bins of the smoothed background counted by comparisons in :func:`_scan`."""


@jit
def _scan(smooth: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One pass over the smoothed frame: the histogram of its values rounded to 8 bits (to
    the nearest, ties to even, saturated: as ``cv2.convertScaleAbs`` rounds a frame that is
    never negative), and which rows and which columns hold a pixel above ``floor``. Row by
    row, in loops the compiler vectorises.

    Almost every smoothed pixel falls in the few bins of the background, a window of
    ``_WINDOW`` bins around the first row's most common one: those are counted per column by
    comparisons, 64 pixels at a time, in 8-bit counters added up every 255 rows. Only a row
    with a pixel outside the window (the light, the snow) counts those one by one."""
    h, w = smooth.shape
    counts = np.zeros(256, dtype=np.int64)
    near = np.zeros((_WINDOW, w), dtype=np.uint8)
    rows = np.zeros(h, dtype=np.bool_)
    cols = np.zeros(w, dtype=np.bool_)
    bins = np.empty(w, dtype=np.uint8)
    lo = last = np.uint8(0)  # the window's first and last bin
    zero, top = smooth.dtype.type(0), smooth.dtype.type(255)  # float32 stays float32
    pending = 0
    for r in range(h):
        line = smooth[r]
        for c in range(w):
            bins[c] = np.uint8(min(max(np.rint(line[c]), zero), top))
        if r == 0:
            for c in range(w):
                counts[bins[c]] += 1
            first = min(max(int(np.argmax(counts)) - _WINDOW // 2 + 1, 0), 256 - _WINDOW)
            lo, last = np.uint8(first), np.uint8(first + _WINDOW - 1)
        else:
            for k in range(_WINDOW):
                v = np.uint8(int(lo) + k)
                near_k = near[k]
                for c in range(w):
                    near_k[c] = np.uint8(near_k[c] + np.uint8(bins[c] == v))
            far = 0
            for c in range(w):
                far += (bins[c] < lo) | (bins[c] > last)
            if far:
                for c in range(w):
                    if bins[c] < lo or bins[c] > last:
                        counts[bins[c]] += 1
            pending += 1
        if pending == 255 or (r == h - 1 and pending):
            for k in range(_WINDOW):
                near_k = near[k]
                total = 0
                for c in range(w):
                    total += int(near_k[c])
                    near_k[c] = 0
                counts[int(lo) + k] += total
            pending = 0
        above = 0
        for c in range(w):
            above += line[c] > floor
        if above:
            rows[r] = True
            for c in range(w):
                if line[c] > floor:
                    cols[c] = True
    return counts, rows, cols


@jit
def _otsu(counts: np.ndarray) -> float:
    """Otsu's threshold (eqs. 38–39) of a 256-bin histogram: the level k that maximises the
    between-class variance of (≤ k, > k), searched as ``cv2.threshold`` with ``THRESH_OTSU``
    does (the same sums in the same order, so the same threshold, tested)."""
    scale = 1.0 / counts.sum()
    mu = 0.0
    for i in range(256):
        mu += i * float(counts[i])
    mu *= scale
    mu1 = 0.0
    q1 = 0.0
    best_sigma = 0.0
    best = 0.0
    for i in range(256):
        p = counts[i] * scale
        mu1 *= q1
        q1 += p
        q2 = 1.0 - q1
        if min(q1, q2) < _FLT_EPSILON or max(q1, q2) > 1.0 - _FLT_EPSILON:
            continue
        mu1 = (mu1 + i * p) / q1
        mu2 = (mu - q1 * mu1) / q2
        sigma = q1 * q2 * (mu1 - mu2) * (mu1 - mu2)
        if sigma > best_sigma:
            best_sigma = sigma
            best = float(i)
    return best


def background_statistics(image: np.ndarray) -> tuple[float, float]:
    """(mean DN, σ DN) of the background noise of an 8-bit image, before its rounding.

    A pixel rounds to k when its value lies in [k − ½, k + ½), so the cumulative histogram at
    the edge k + ½ is Φ((k + ½ − μ)/σ) of the noise itself, exactly: the probit of the
    cumulative histogram is a straight line in the edge, of slope 1/σ. The interpolated
    median and quantiles would instead be biased by the rounding when σ is near 1 DN.
    """
    sample = image[::2, ::2]  # a quarter of the pixels is plenty
    cdf = np.cumsum(_histogram(sample)[:-1]) / sample.size
    fit = np.flatnonzero((cdf > _FIT_RANGE[0]) & (cdf < _FIT_RANGE[1]))
    if fit.size >= 2:
        # the least-squares line in closed form: np.polyfit costs as much as the histogram
        edges = fit + 0.5
        probit = ndtri(cdf[fit])
        dx = edges - edges.mean()
        slope = float(np.dot(dx, probit) / np.dot(dx, dx))
        if slope > 0.0:
            return float(edges.mean() - probit.mean() / slope), 1.0 / slope
    # the noise fits in a bin or two: the level is the median bin's, the σ a small bound
    k = int(np.searchsorted(cdf, 0.5))
    below = cdf[k - 1] if k > 0 else 0.0
    above = cdf[k] if k < cdf.size else 1.0
    # the edges either side hold the median: place it where the Gaussian would
    mean = k - 0.5 + (0.5 - below) / max(above - below, 1e-12)
    return float(mean), UNRESOLVED_SIGMA


@functools.cache
def _kernel(sigma: float) -> tuple[np.ndarray, float]:
    """OpenCV's Gaussian kernel of ``sigma`` (px) and its noise gain: the σ of white noise
    after the 2-D kernel, per σ before."""
    size = 2 * math.ceil(3.0 * sigma) + 1
    w = cv2.getGaussianKernel(size, sigma).ravel()
    w.flags.writeable = False  # shared by every frame
    return w, float(np.sum(w * w))


@jit_inline
def _kept_lines(occupied: np.ndarray) -> np.ndarray:
    """Indices of the rows (or columns) holding a bright pixel (``occupied``), each run of
    them followed by one empty line: that line keeps the runs either side apart once the
    other empty lines are dropped."""
    keep = occupied.copy()
    keep[1:] |= occupied[:-1]
    return np.flatnonzero(keep)


@jit
def _occupied(
    smooth: np.ndarray, occupied_rows: np.ndarray, occupied_cols: np.ndarray, floor: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kept rows, kept columns, the frame's pixels above ``floor`` on them as 0/1): the
    occupied lines, each run followed by one empty line (:func:`_kept_lines`)."""
    rows = _kept_lines(occupied_rows)
    cols = _kept_lines(occupied_cols)
    if cols.size == 0:
        rows = cols
    compact = np.empty((rows.size, cols.size), dtype=np.uint8)
    for i in range(rows.size):
        line = smooth[rows[i]]
        for j in range(cols.size):
            compact[i, j] = line[cols[j]] > floor
    return rows, cols, compact


@jit
def _light(
    labels: np.ndarray,
    areas: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    smooth: np.ndarray,
    threshold: float,
) -> tuple[int, float, float, float]:
    """(area, u, v, peak) of the largest labelled area (the first, of equal ones): its pixel
    count, the centroid of its pixels above ``threshold`` (eq. 40: every pixel of the
    binarised light weighs 1; all its pixels when Otsu split off something brighter
    elsewhere) and its brightest smoothed value."""
    best = int(np.argmax(areas[1:])) + 1
    peak = -np.inf
    n = n_all = 0
    su = sv = su_all = sv_all = 0
    for i in range(labels.shape[0]):
        for j in range(labels.shape[1]):
            if labels[i, j] == best:
                value = smooth[rows[i], cols[j]]
                peak = max(peak, float(value))
                su_all += cols[j]
                sv_all += rows[i]
                n_all += 1
                if value > threshold:
                    su += cols[j]
                    sv += rows[i]
                    n += 1
    if n == 0:
        su, sv, n = su_all, sv_all, n_all
    return int(areas[best]), su / n, sv / n, peak


def image_navigation(image: np.ndarray, settings: CameraSettings, t: float = 0.0) -> np.ndarray:
    """The light's centroid and bearings in one frame (H, W) uint8, as a FIELDS array."""
    if image.dtype != np.uint8 or image.shape != (settings.height, settings.width):
        raise ValueError(
            f"image must be uint8 of shape ({settings.height}, {settings.width}), "
            f"got {image.dtype} {image.shape}"
        )
    nav = settings.navigation
    out = np.zeros(len(FIELDS))
    out[T] = t

    background, sigma_raw = background_statistics(image)
    if nav.smoothing_sigma > 0.0:
        w, gain = _kernel(nav.smoothing_sigma)
        smooth = cv2.sepFilter2D(image, cv2.CV_32F, w, w, borderType=cv2.BORDER_REPLICATE)
    else:
        smooth = image
        gain = 1.0
    noise = gain * math.sqrt(sigma_raw**2 + 1.0 / 12.0)  # the raw rounding is noise too
    floor = background + nav.noise_k * noise
    # the smoothed frame's 8-bit histogram (Otsu's input) and, areas being judged by their
    # whole extent above the noise (hysteresis: at Otsu's level a bright compact light at
    # 30 m is a core no bigger than two touching specks), the lines holding such a pixel
    # (compared as numpy compares the frame with a Python float: float32 for the smoothed)
    as_frame = np.float32 if smooth.dtype == np.float32 else float
    counts, occupied_rows, occupied_cols = _scan(smooth, as_frame(floor))
    threshold = max(_otsu(counts), floor)
    out[THRESHOLD] = threshold
    out[BACKGROUND] = background
    out[NOISE] = noise

    # no area crosses an empty column or row, and the bright pixels are few: the areas are
    # labelled on the occupied columns and rows alone, a small fraction of the frame
    rows, cols, compact = _occupied(smooth, occupied_rows, occupied_cols, as_frame(floor))
    if cols.size == 0:
        return out
    _, labels, stats, _ = cv2.connectedComponentsWithStats(compact, connectivity=8)
    area, u, v, peak = _light(
        labels, stats[:, cv2.CC_STAT_AREA], rows, cols, smooth, as_frame(threshold)
    )
    if area < nav.min_area:
        return out
    geom = camera_geometry(settings)
    out[VALID] = 1.0
    out[U] = u
    out[V] = v
    out[BEARING_H] = math.atan((u - geom.cx) / (0.5 * geom.width) * math.tan(0.5 * settings.hfov))
    out[BEARING_V] = math.atan(
        (v - geom.cy) / (0.5 * geom.height) * math.tan(0.5 * vertical_fov(settings))
    )
    out[AREA] = area
    out[PEAK] = peak
    return out
