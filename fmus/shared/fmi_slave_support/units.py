"""The units the FMUs use, with their SI base units for ``UnitDefinitions``."""

#: Exponents of the SI base units (and ``rad``, which FMI 2.0 counts as one) of each unit.
BASE_UNITS = {
    "1": {},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "rad2": {"rad": 2},
    "rad2/s2": {"rad": 2, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/m": {"m": -1},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg/m": {"kg": 1, "m": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m2": {"kg": 1, "m": 3, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
}


def base_unit_attributes(unit: str) -> dict[str, str]:
    """The ``BaseUnit`` attributes of ``unit`` (KeyError for a unit not in :data:`BASE_UNITS`)."""
    return {name: str(exponent) for name, exponent in BASE_UNITS[unit].items()}
