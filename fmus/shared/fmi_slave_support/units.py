"""The units the FMUs use, with their SI base units, and how both FMI versions' model
descriptions declare them (``UnitDefinitions`` and the ``unit``/``min``/``max`` attributes
are alike in FMI 2.0 and 3.0)."""

from xml.etree.ElementTree import Element, SubElement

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


def insert_unit_definitions(root: Element, after: Element, units):
    """Insert ``UnitDefinitions`` of ``units`` (names) into ``root`` after ``after``."""
    units = sorted(set(units))
    if not units:
        return
    definitions = Element("UnitDefinitions")
    for unit in units:
        SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit",
                   base_unit_attributes(unit))
    root.insert(list(root).index(after) + 1, definitions)


def declare_unit_and_range(element: Element, unit, minimum, maximum):
    """Set ``unit``, ``min`` and ``max`` on a variable's type element (those not None)."""
    for attribute, value in (("unit", unit), ("min", minimum), ("max", maximum)):
        if value is not None:
            element.set(attribute, value if attribute == "unit" else repr(value))
