"""Simulated sensors: pure functions of (true state, environment, settings, generator).

Each sensor module defines its message layout once as ``FIELDS`` (``FIELDS[0] == "t"``, the
time the measurement refers to, s; ``FIELDS[1] == "valid"``, 1.0 or 0.0) with index
constants, a pydantic settings model, and ``compile_*`` turning the settings into the
NamedTuple that its numba kernel takes.
"""
