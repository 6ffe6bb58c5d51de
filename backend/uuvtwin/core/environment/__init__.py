"""The water around the vehicle: a random current, Gerstner waves and the seabed (paper 3.1.2).

Each part is a pydantic settings model that operators edit as JSON, a constructor that takes
the settings and a seeded ``numpy.random.Generator``, and numba kernels for the inner loop.
All in NED (x north, y east, z down), SI units and radians.
"""

from uuvtwin.core.environment.current import CurrentProcess, CurrentSettings
from uuvtwin.core.environment.seabed import (
    Seabed,
    SeabedSettings,
    load_heightmap,
    ray_intersect,
    seabed_depth,
    seabed_from_settings,
    synthetic_seabed,
)
from uuvtwin.core.environment.waves import (
    WaveField,
    WaveSettings,
    orbital_velocity,
    surface_elevation,
    surface_height_at,
    surface_point,
    wave_field,
    wave_field_dict,
    wave_field_from_dict,
)

__all__ = [
    "CurrentProcess",
    "CurrentSettings",
    "Seabed",
    "SeabedSettings",
    "WaveField",
    "WaveSettings",
    "load_heightmap",
    "orbital_velocity",
    "ray_intersect",
    "seabed_depth",
    "seabed_from_settings",
    "surface_elevation",
    "surface_height_at",
    "surface_point",
    "synthetic_seabed",
    "wave_field",
    "wave_field_dict",
    "wave_field_from_dict",
]
