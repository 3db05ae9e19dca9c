"""Declaring and checking the cores' parameters (no pythonfmu).

A core's parameters are a frozen dataclass whose fields are made with :func:`parameter`:
the unit, description, declared range and tunability travel with the default, so an FMU
slave registers a whole group from the dataclass alone.  The checks return one message per
offending field.
"""

import dataclasses
import math


def parameter(default, unit: str | None, description: str, *, minimum=None, maximum=None,
              tunable: bool = False):
    """A dataclass field with its FMI unit (None for none) and description.

    Parameters
    ----------
    minimum, maximum : number, optional
        The range the checks enforce, declared as the variable's ``min``/``max`` (a check
        may be stricter: ``min = 0`` for a value that must be > 0).
    tunable : bool
        The core can take a new value between two steps (declared ``variability="tunable"``).
    """
    return dataclasses.field(default=default, metadata={
        "unit": unit, "description": description, "min": minimum, "max": maximum,
        "tunable": tunable})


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
