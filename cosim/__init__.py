"""tvc-cosim: FMI co-simulation of gimbaled thrust-vector control for a spin-stabilized spacecraft.

This package is shipped inside every FMU, so it imports nothing heavy at top level.
"""

__version__ = "0.1.0"
