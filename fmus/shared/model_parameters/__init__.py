"""Declaring and checking the cores' parameters (no pythonfmu).

A core's parameters are a frozen dataclass whose fields are made with :func:`parameter`:
the unit and description travel with the default, so an FMU slave registers a whole group
from the dataclass alone.  The checks return one message per offending field.
"""

import dataclasses
import math


def parameter(default, unit: str | None, description: str):
    """A dataclass field with its FMI unit (None for none) and description."""
    return dataclasses.field(default=default, metadata={"unit": unit, "description": description})


def positive(parameters, names) -> list[str]:
    """Messages for the named fields of ``parameters`` that are not finite and > 0."""
    return [f"{name} = {getattr(parameters, name)!r} must be finite and > 0" for name in names
            if not (math.isfinite(getattr(parameters, name)) and getattr(parameters, name) > 0.0)]


def non_negative(parameters, names) -> list[str]:
    """Messages for the named fields that are not finite and >= 0."""
    return [f"{name} = {getattr(parameters, name)!r} must be finite and >= 0" for name in names
            if not (math.isfinite(getattr(parameters, name)) and getattr(parameters, name) >= 0.0)]


def finite(parameters, names) -> list[str]:
    """Messages for the named fields that are not finite."""
    return [f"{name} = {getattr(parameters, name)!r} must be finite" for name in names
            if not math.isfinite(getattr(parameters, name))]
