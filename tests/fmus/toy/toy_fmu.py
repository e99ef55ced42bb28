"""Toy co-simulation slave used only by the tests of cosim.fmi.slave.

A mass-spring-damper ``m x'' + c x' + k x = F_held``: the force input is
sampled and held every ``HOLD_STEPS`` communication steps (internal
sample-and-hold state and step counter, not FMI variables), the state is
integrated with RK4 substeps. ``position`` has no direct feed-through;
``accel_demand = (force - c v - k x) / m`` is the acceleration the current
force input would cause, a direct feed-through of ``force``.
"""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Variability

from cosim.fmi.slave import TvcSlave
from cosim.fmi.units import UnitReal
from cosim.physics.integrators import rk4_substeps

HOLD_STEPS = 3
N_SUB = 4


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
