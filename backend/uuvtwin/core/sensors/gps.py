"""GPS receiver on the vehicle's mast: a fix only while the antenna is out of the water.

L-band signals do not pass through more than a few centimetres of sea water, so the paper's
remote guidance (Sec. 3.4.1) takes its fix at the surface and dives on the INS. Here the
receiver reports a fix whenever the antenna is shallower than ``max_depth`` (the caller
gives the antenna's depth below the local sea surface, waves included), with white errors
drawn in metres (north, east, up) and turned into latitude and longitude through the radii
of curvature. Time to first fix after surfacing and multipath are not modelled.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from uuvtwin.core._jit import jit
from uuvtwin.core.geodesy import radii

FIELDS: tuple[str, ...] = ("t", "valid", "lat", "lon", "h", "sigma_h")
"""GPS message: t (s), valid, latitude and longitude (rad), height above the ellipsoid (m),
the receiver's 1σ horizontal error per axis (m, as NMEA GST reports it). No fix: valid 0
and NaN in the other fields."""
T, VALID, LAT, LON, H, SIGMA_H = range(len(FIELDS))
SIZE = len(FIELDS)


class GpsSettings(BaseModel):
    """Error model and availability of the receiver."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    enabled: bool = Field(True, description="whether the receiver produces messages at all")
    rate: float = Field(
        1.0, gt=0.0, le=20.0, description="Hz, fix rate (1 Hz: the usual default of receivers)"
    )
    max_depth: float = Field(
        0.5,
        ge=0.0,
        description=(
            "m, deepest antenna depth below the local surface with a fix; the mast clears "
            "the water only when the vehicle is at the surface"
        ),
    )
    sigma_horizontal: float = Field(
        1.5,
        ge=0.0,
        description=(
            "m, 1σ error per horizontal axis; SBAS-aided single-frequency receivers give "
            "about 2 m CEP (u-blox M8 class), i.e. σ ≈ 1.7 m"
        ),
    )
    sigma_vertical: float = Field(
        3.0,
        ge=0.0,
        description="m, 1σ height error; about twice the horizontal, from satellite geometry",
    )


class GpsParams(NamedTuple):
    period: float
    """s, time between fixes, 1/rate."""
    max_depth: float
    sigma_h: float
    sigma_v: float


def compile_gps(settings: GpsSettings) -> GpsParams:
    return GpsParams(
        period=1.0 / settings.rate,
        max_depth=settings.max_depth,
        sigma_h=settings.sigma_horizontal,
        sigma_v=settings.sigma_vertical,
    )


@jit
def gps_measure(
    t: float,
    lat: float,
    lon: float,
    h: float,
    depth: float,
    params: GpsParams,
    rng: np.random.Generator,
    out: np.ndarray,
) -> None:
    """One fix of the antenna at (lat, lon, h) (rad, rad, m), depth (m, down) below the
    surface, into out (FIELDS). Draws 3 standard normals (north, east, up) whether or not
    there is a fix, so a run's noise does not depend on when the vehicle surfaces."""
    n_north = rng.standard_normal()
    n_east = rng.standard_normal()
    n_up = rng.standard_normal()
    out[T] = t
    if depth >= params.max_depth:
        out[VALID] = 0.0
        out[LAT] = math.nan
        out[LON] = math.nan
        out[H] = math.nan
        out[SIGMA_H] = math.nan
        return
    R_M, R_N = radii(lat)
    out[VALID] = 1.0
    out[LAT] = lat + params.sigma_h * n_north / (R_M + h)
    out[LON] = lon + params.sigma_h * n_east / ((R_N + h) * math.cos(lat))
    out[H] = h + params.sigma_v * n_up
    out[SIGMA_H] = params.sigma_h
