"""What makes a pythonfmu slave a clean FMI 2.0 co-simulation FMU. Shipped inside every FMU.

Modules
-------
units       SI unit strings, their base-unit exponents, ``UnitReal``
slave       ``TvcSlave``: the base class of the three FMUs
interfaces  the FMUs' parameters, generated from the physics dataclasses (names, units, defaults)
"""
