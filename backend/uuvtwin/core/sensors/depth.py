"""Pressure depth sensor: white noise, the output's resolution, and a rated range.

The caller gives the depth of the sensor below the surface the pressure refers to (the
local sea surface, waves included, if the water column above it is what it weighs). The
reading is depth + σ·n rounded to the resolution; outside the rated range the sensor
reports nothing valid. Noise may take a reading just below zero near the surface, as a
tared sensor does.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit

FIELDS: tuple[str, ...] = ("t", "valid", "depth")
"""Depth message: t (s), valid, depth (m, positive down; NaN when not valid)."""
T, VALID, DEPTH = range(len(FIELDS))
SIZE = len(FIELDS)


class DepthSettings(BaseModel):
    """Error model of the depth sensor. Defaults: a 300 m-rated piezoresistive sensor
    (Keller Series 33X class: 0.01 % of full scale, i.e. ~0.03 m, is its total error band)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    enabled: bool = Field(True, description="whether the sensor produces messages at all")
    rate: float = Field(10.0, gt=0.0, le=100.0, description="Hz, output rate")
    sigma: float = Field(0.02, ge=0.0, description="m, 1σ white noise of a reading")
    resolution: float = Field(
        0.01, ge=0.0, description="m, step of the reported value; 0 reports it unrounded"
    )
    range_min: float = Field(0.0, description="m, shallowest depth of the rated range")
    range_max: float = Field(300.0, description="m, deepest depth of the rated range")

    @model_validator(mode="after")
    def _check_range(self) -> "DepthSettings":
        if self.range_min >= self.range_max:
            raise ValueError(
                f"range_min ({self.range_min} m) must be below range_max ({self.range_max} m)"
            )
        return self


class DepthParams(NamedTuple):
    period: float
    """s, time between readings, 1/rate."""
    sigma: float
    resolution: float
    range_min: float
    range_max: float


def compile_depth(settings: DepthSettings) -> DepthParams:
    return DepthParams(
        period=1.0 / settings.rate,
        sigma=settings.sigma,
        resolution=settings.resolution,
        range_min=settings.range_min,
        range_max=settings.range_max,
    )


@jit
def depth_measure(
    t: float, z: float, params: DepthParams, rng: np.random.Generator, out: np.ndarray
) -> None:
    """One reading of a sensor at depth z (m, down) into out (FIELDS). Draws one standard
    normal whether or not the reading is valid."""
    n = rng.standard_normal()
    out[T] = t
    if not (params.range_min <= z <= params.range_max):
        out[VALID] = 0.0
        out[DEPTH] = math.nan
        return
    reading = z + params.sigma * n
    if params.resolution > 0.0:
        reading = math.floor(reading / params.resolution + 0.5) * params.resolution
    out[VALID] = 1.0
    out[DEPTH] = reading
