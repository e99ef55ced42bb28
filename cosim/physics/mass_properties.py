"""Mass properties of the body as the solid motor burns (SI units): the ignition and burnout corners.

The body (mass m_s, inertia diag(I_s2, I_s2, I_s1) about its C.M., pivot z_s aft of it) contains
the propellant, a solid sphere of radius r on the spin axis at ``grain_offset`` d aft of the body
C.M. Burning the mass dm leaves the dry body m = m_s - dm, whose C.M. lies delta = dm d / m
forward, so the pivot moves aft (z_s + delta), and whose inertia about its own C.M. is

    I_s2' = I_s2 - (2/5) dm r^2 - dm d^2 - m delta^2,    I_s1' = I_s1 - (2/5) dm r^2.

A lateral body C.M. offset (x_s, y_s) belongs to the dry structure (the grain is on the axis), so
it grows as m_s / m. Thrust, nozzle and the thrust point are unchanged.
"""

from __future__ import annotations

import math
from dataclasses import replace

from cosim.physics.params import ParameterError, SolidMotorParams, SpacecraftParams

G0 = 9.80665   # [m/s^2] standard gravity (definition of Isp in s)


def propellant_burned(F_T: float, T_b: float, Isp: float) -> float:
    """Propellant mass [kg] a constant thrust F_T [N] burns in T_b [s] at specific impulse Isp [s]."""
    return F_T * T_b / (Isp * G0)


def grain_radius(mass: float, density: float) -> float:
    """Radius [m] of a solid sphere of ``mass`` [kg] at ``density`` [kg/m3]."""
    return (3.0 * mass / (4.0 * math.pi * density)) ** (1.0 / 3.0)


def after_burn(sc: SpacecraftParams, burned: float, srm: SolidMotorParams) -> SpacecraftParams:
    """The spacecraft with ``burned`` [kg] of propellant gone (module docstring)."""
    if not 0.0 <= burned < sc.m_s:
        raise ParameterError(f"burned propellant {burned!r} kg must be >= 0 and below the body mass {sc.m_s} kg")
    r, d = grain_radius(burned, srm.propellant_density), srm.grain_offset
    dry = sc.m_s - burned
    shift = burned * d / dry
    own = 0.4 * burned * r * r
    I_s2 = sc.I_s2 - own - burned * d * d - dry * shift * shift
    if not I_s2 > 0:
        raise ParameterError(f"body transverse inertia after the burn {I_s2!r} kg.m2 must be > 0 "
                             f"(grain offset {d} m too large for I_s2 = {sc.I_s2} kg.m2)")
    grow = sc.m_s / dry
    return replace(sc, m_s=dry, I_s2=I_s2, I_s1=sc.I_s1 - own, z_s=sc.z_s + shift,
                   x_s=sc.x_s * grow, y_s=sc.y_s * grow)
