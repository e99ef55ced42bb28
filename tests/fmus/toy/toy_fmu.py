"""Toy co-simulation slave used only by the tests of cosim.fmi.slave.

A mass-spring-damper ``m x'' + c x' + k x = F_held``: the force input is
sampled and held every ``HOLD_STEPS`` communication steps (internal
sample-and-hold state and step counter, not FMI variables), the state is
integrated with RK4 substeps. ``position`` has no direct feed-through;
``accel_demand = (force - c v - k x) / m`` is the acceleration the current
force input would cause, a direct feed-through of ``force``.
"""

from collections.abc import Callable
from typing import Any

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Variability

from cosim.fmi.slave import TvcSlave
from cosim.fmi.units import UnitReal

HOLD_STEPS = 3
N_SUB = 4


def rk4_substeps(rhs: Callable[..., np.ndarray], t: float, x: np.ndarray, h: float,
                 n_sub: int, *args: Any) -> np.ndarray:
    """Integrate ``dx/dt = rhs(t, x, *args)`` over ``[t, t + h]`` with classical RK4.

    Parameters
    ----------
    rhs : callable
        Right-hand side ``rhs(t, x, *args) -> dx/dt`` (state units per s).
    t : float
        Start time [s].
    x : numpy.ndarray
        State at ``t``; not modified.
    h : float
        Interval length [s].
    n_sub : int
        Number of equal RK4 substeps, ``dt = h / n_sub``.
    *args
        Extra arguments passed to ``rhs`` (held inputs, parameters).

    Returns
    -------
    numpy.ndarray
        State at ``t + h``. Local error O(dt**5) per substep, global error
        O(dt**4) over the interval, for smooth ``rhs`` with inputs held constant.
    """
    dt = h / n_sub
    x = np.asarray(x, dtype=float)
    for i in range(n_sub):
        ti = t + i * dt
        k1 = rhs(ti, x, *args)
        k2 = rhs(ti + 0.5 * dt, x + 0.5 * dt * k1, *args)
        k3 = rhs(ti + 0.5 * dt, x + 0.5 * dt * k2, *args)
        k4 = rhs(ti + dt, x + dt * k3, *args)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _rhs(t, x, force, mass, damping, stiffness):
    """Return d[x, v]/dt [m/s, m/s2] of the mass-spring-damper."""
    return np.array([x[1], (force - damping * x[1] - stiffness * x[0]) / mass])


class Toy(TvcSlave):
    """Mass-spring-damper with a sample-and-hold force input."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass = 2.0
        self.damping = 0.3
        self.stiffness = 5.0
        self.x0 = 0.1
        self.v0 = -0.2
        self.force = 0.0
        self.position = 0.0
        self.accel_demand = 0.0
        self._x = np.zeros(2)
        self._force_held = 0.0
        self._steps = 0
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(UnitReal("mass", "kg", **par))
        self.register_variable(UnitReal("damping", "N.s/m", **par))
        self.register_variable(UnitReal("stiffness", "N/m", **par))
        self.register_variable(UnitReal("x0", "m", **par))
        self.register_variable(UnitReal("v0", "m/s", **par))
        self.register_variable(UnitReal("force", "N", causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous))
        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous)
        self.register_variable(UnitReal("position", "m", **out), depends_on=())
        self.register_variable(UnitReal("accel_demand", "m/s2", **out), depends_on=("force",))

    def validate_parameters(self):
        return self.require_positive("mass")

    def initialize_state(self):
        self._x = np.array([self.x0, self.v0])

    def update_outputs(self):
        self.position = float(self._x[0])
        self.accel_demand = float(
            (self.force - self.damping * self._x[1] - self.stiffness * self._x[0]) / self.mass)

    def advance(self, current_time, step_size):
        if self._steps % HOLD_STEPS == 0:
            self._force_held = self.force
        self._x = rk4_substeps(_rhs, current_time, self._x, step_size, N_SUB,
                               self._force_held, self.mass, self.damping, self.stiffness)
        self._steps += 1
        return True
