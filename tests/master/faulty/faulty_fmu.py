"""Test-only FMU that fails on demand: NaN output, step discarded, or an exception (fatal).

y_lag: first-order lag of u + bias (no direct feed-through); y_direct = gain u (direct feed-through).
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Variability

from cosim.fmi.slave import TvcSlave
from cosim.fmi.units import UnitReal


class Faulty(TvcSlave):
    """u -> (y_lag, y_direct), failing at the times given as parameters [s]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain, self.bias, self.t_nan, self.t_discard, self.t_fatal = 1.0, 0.0, 1e9, 1e9, 1e9
        self.u, self.y_lag, self.y_direct = 0.0, 0.0, 0.0
        self._lag = 0.0
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(UnitReal("gain", "1", **fixed))
        self.register_variable(UnitReal("bias", "N.m", **fixed))
        for name in ("t_nan", "t_discard", "t_fatal"):
            self.register_variable(UnitReal(name, "s", **fixed))
        self.register_variable(UnitReal("u", "N.m", causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous))
        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous)
        self.register_variable(UnitReal("y_lag", "N.m", **out), depends_on=())
        self.register_variable(UnitReal("y_direct", "N.m", **out), depends_on=("u",))

    def update_outputs(self):
        self.y_lag = self._lag
        self.y_direct = self.gain * self.u

    def advance(self, current_time, step_size):
        end = current_time + step_size
        if end > self.t_fatal:
            raise RuntimeError(f"faulty: deliberate exception at t = {end}")
        if end > self.t_discard:
            self.log(f"faulty: deliberate discard at t = {end}")
            return False
        self._lag = math.nan if end > self.t_nan else self._lag + step_size * (self.u + self.bias - self._lag)
        return True
