"""What makes a pythonfmu slave a clean FMI 2.0 co-simulation FMU. Shipped inside every FMU.

Modules
-------
units       SI unit strings, their base-unit exponents, ``UnitReal``
slave       ``TvcSlave``: the base class of the three FMUs
interfaces  the FMUs' parameters, generated from the physics dataclasses (names, units, defaults)
host_python which Python hosts can run the shipped code

Importing this package refuses, with one line, an interpreter the shipped code cannot run under:
every FMU script imports it before any other project module.
"""

from cosim.fmi.host_python import refuse_unsupported_python

refuse_unsupported_python()
