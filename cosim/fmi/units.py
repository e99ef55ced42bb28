"""SI units of FMI variables: Modelica-style unit strings and their base-unit exponents.

Shipped inside every FMU; imports only pythonfmu and the standard library.
"""

from __future__ import annotations

import re
from typing import Any
from xml.etree.ElementTree import Element

from pythonfmu import Real

# SI base-unit exponents (FMI 2.0 <BaseUnit> attributes) of the accepted unit symbols.
_SYMBOLS: dict[str, dict[str, int]] = {
    "1": {},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "A": {"A": 1},
    "K": {"K": 1},
    "mol": {"mol": 1},
    "cd": {"cd": 1},
    "rad": {"rad": 1},
    "Hz": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "C": {"s": 1, "A": 1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "Wb": {"kg": 1, "m": 2, "s": -2, "A": -1},
    "T": {"kg": 1, "s": -2, "A": -1},
    "H": {"kg": 1, "m": 2, "s": -2, "A": -2},
}
_FACTOR = re.compile(r"([A-Za-z]+|1)(-?\d+)?")


def si_exponents(unit: str) -> dict[str, int]:
    """Return the SI base-unit exponents of a Modelica-style unit string.

    Parameters
    ----------
    unit : str
        Unit such as ``"N.m"``, ``"rad/s"``, ``"kg.m2"``, ``"m/s2"``, ``"1/(N.m.s)"`` or ``"1"``.

    Returns
    -------
    dict[str, int]
        Non-zero exponents keyed by FMI ``BaseUnit`` attribute (kg, m, s, A, K, mol, cd, rad).

    Raises
    ------
    ValueError
        If the string contains an unknown symbol or is malformed.
    """
    numerator, _, denominator = unit.partition("/")
    if denominator.startswith("(") and denominator.endswith(")"):
        denominator = denominator[1:-1]
    exponents: dict[str, int] = {}
    for sign, part in ((1, numerator), (-1, denominator)):
        if sign == -1 and not part:
            continue
        for factor in part.split("."):
            match = _FACTOR.fullmatch(factor)
            if match is None or match.group(1) not in _SYMBOLS:
                raise ValueError(f"unknown unit {unit!r}: cannot parse factor {factor!r}")
            power = sign * int(match.group(2) or 1)
            for base, exponent in _SYMBOLS[match.group(1)].items():
                exponents[base] = exponents.get(base, 0) + power * exponent
    return {base: exponent for base, exponent in exponents.items() if exponent}


class UnitReal(Real):
    """A pythonfmu ``Real`` variable that declares its SI unit.

    Parameters
    ----------
    name : str
        Variable name (also the attribute name on the slave, see pythonfmu).
    unit : str
        SI unit string, e.g. ``"N.m"``, ``"rad/s"``, ``"1"`` for dimensionless.
    start : float, optional
        Start value; pythonfmu fills it from the attribute when required.
    **kwargs
        ``causality``, ``variability``, ``initial``, ``description``, ``getter``, ``setter``.
    """

    def __init__(self, name: str, unit: str, start: float | None = None, **kwargs: Any):
        super().__init__(name, start=start, **kwargs)
        si_exponents(unit)
        self.unit = unit

    def to_xml(self) -> Element:
        """Return the ``<ScalarVariable>`` element with ``unit`` set on its ``<Real>`` child."""
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node
