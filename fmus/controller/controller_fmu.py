"""Controller FMU: voltage state feedback (paper Eq 11) and reaction-wheel law (Eq 12).

A thin FMI 2.0 co-simulation wrapper around ``cosim.physics.controller.voltage_command`` and
``wheel_torques``, with a known disturbance (tau_dx, tau_dy). With sample_period = 0 the outputs
follow the inputs at every communication point (direct feed-through); with sample_period > 0
they are recomputed only at the sample instants k * sample_period and held in between.
See docs/fmus/controller.md.
"""

import math

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

import cosim.fmi  # noqa: F401  first: refuses, in one line, a Python this code cannot run under
from cosim.catalog.scenarios import paper_scenario
from cosim.fmi.interfaces import CONTROLLER_FMU, DEFAULT_STEP, controller_from, controller_parameters
from cosim.fmi.slave import TvcSlave
from cosim.physics.controller import voltage_command, wheel_torques
from cosim.physics.params import ParameterError, Scenario

# A communication time within this fraction of a sample period after k * sample_period counts
# as the sample instant k (communication times carry rounding errors).
_SAMPLE_TOL = 1e-6
_SAMPLE_PERIOD = ("sample_period", "s", 0.0, "0: outputs follow the inputs; > 0: sample-and-hold period")

_INPUTS = (
    ("phi", "rad", "3-2-1 Euler angle about x"),
    ("theta", "rad", "3-2-1 Euler angle about y"),
    ("omega_x", "rad/s", "body angular velocity, body x"),
    ("omega_y", "rad/s", "body angular velocity, body y"),
    ("beta", "rad", "gimbal angle"),
    ("beta_dot", "rad/s", "gimbal rate"),
    ("h_rx", "N.m.s", "wheel momentum about body x"),
    ("h_ry", "N.m.s", "wheel momentum about body y"),
)
_X = ("phi", "theta", "omega_x", "omega_y", "beta", "beta_dot")
# name, unit, description, direct feed-through inputs
_OUTPUTS = (
    ("V_cmd", "V", "voltage command V = -K X limited to +-V_max (Eq 11)", _X),
    ("tau_rx", "N.m", "wheel torque on the body about x (Eq 12)", ("h_rx",)),
    ("tau_ry", "N.m", "wheel torque on the body about y (Eq 12)", ("h_ry",)),
)


class Controller(TvcSlave):
    """Eq 11 voltage feedback and Eq 12 wheel torques, optionally sampled and held."""

    author = "tvc-cosim"
    description = "Gimbal voltage state feedback (Eq 11) and reaction-wheel torques (Eq 12)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=Scenario.T_b, step_size=DEFAULT_STEP)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = controller_parameters(paper_scenario(catalog=self.catalog_path))
        self.register_real_parameters([*((p.name, p.unit, defaults[p.name], p.description)
                                         for p in CONTROLLER_FMU), _SAMPLE_PERIOD])
        self._ctrl = controller_from(defaults)
        self._time = 0.0           # [s] current communication time
        self._last_sample = None   # index k of the last sample taken, None before the first
        self._held = (0.0, 0.0, 0.0)
        self.register_real_inputs(_INPUTS)
        self.register_real_outputs(_OUTPUTS)

    def validate_parameters(self):
        """ControllerParams.validate (tau_Rm, gamma, V_max, spin > 0) and sample_period >= 0."""
        problems = self.require_nonnegative("sample_period")
        try:
            controller_from(vars(self)).validate()
        except ParameterError as err:
            problems.append(str(err))
        return problems

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: the communication time starts at ``start_time`` [s]."""
        self._time = start_time

    def initialize_state(self):
        self._ctrl = controller_from(vars(self))
        self._last_sample = None

    def _law(self) -> tuple[float, float, float]:
        """(V_cmd [V], tau_rx [N.m], tau_ry [N.m]) of the current inputs."""
        X = np.array([getattr(self, name) for name in _X])
        return (voltage_command(X, self._ctrl),
                *wheel_torques(self.h_rx, self.h_ry, *self._ctrl.tau_d, self._ctrl))

    def _sample_index(self, t: float) -> int:
        """Index k of the latest sample instant k * sample_period at or before ``t`` [s]."""
        return math.floor(t / self.sample_period + _SAMPLE_TOL)

    def _sample_due(self, t: float) -> bool:
        """True if the outputs at communication time ``t`` [s] follow the inputs."""
        return (self.sample_period == 0 or self._last_sample is None
                or self._sample_index(t) > self._last_sample)

    def update_outputs(self):
        self.V_cmd, self.tau_rx, self.tau_ry = self._law() if self._sample_due(self._time) else self._held

    def advance(self, current_time, step_size):
        if self.sample_period > 0 and self._sample_due(current_time):
            self._held = self._law()
            self._last_sample = self._sample_index(current_time)
        self._time = current_time + step_size
        return True
