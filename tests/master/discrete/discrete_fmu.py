"""Test-only FMU with Integer, Boolean and String variables: a step counter.

count: steps taken plus start_count (Integer output); even: count is even (Boolean output);
echo = gain (n_in + flag_in + x_in) (Real output, direct feed-through of the three inputs);
tag: the String parameter label (String output, not exchanged).
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, String

from cosim.fmi.slave import TvcSlave
from cosim.fmi.units import UnitReal


class Discrete(TvcSlave):
    """Counts its steps; echoes its Integer, Boolean and Real inputs."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.start_count, self.label, self.gain = 0, "counter", 1.0
        self.n_in, self.flag_in, self.x_in = 0, False, 0.0
        self.count, self.even, self.echo, self.tag = 0, True, 0.0, ""
        self._steps = 0
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Integer("start_count", **fixed))
        self.register_variable(String("label", **fixed))
        self.register_variable(UnitReal("gain", "1", **fixed))
        self.register_variable(Integer("n_in", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("flag_in", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete))
        self.register_variable(UnitReal("x_in", "1", causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous))
        discrete = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)
        self.register_variable(Integer("count", **discrete), depends_on=())
        self.register_variable(Boolean("even", **discrete), depends_on=())
        self.register_variable(String("tag", **discrete), depends_on=())
        self.register_variable(UnitReal("echo", "1", causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous),
                               depends_on=("n_in", "flag_in", "x_in"))

    def update_outputs(self):
        self.count = self.start_count + self._steps
        self.even = self.count % 2 == 0
        self.echo = self.gain * (self.n_in + int(self.flag_in) + self.x_in)
        self.tag = self.label

    def advance(self, current_time, step_size):
        self._steps += 1
        return True
