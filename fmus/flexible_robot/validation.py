"""Parameter checks shared by the cores: each returns one message per offending field."""

import math


def positive(parameters, names) -> list[str]:
    """Messages for the fields of ``parameters`` named in ``names`` that are not finite and > 0."""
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
