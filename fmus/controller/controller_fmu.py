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

from cosim.fmi.slave import TvcSlave
from cosim.physics.controller import voltage_command, wheel_torques
from cosim.physics.params import PAPER_DISTURBANCE_TORQUE, ControllerParams, ParameterError, Scenario
# A communication time within this fraction of a sample period after k * sample_period counts
# as the sample instant k (communication times carry rounding errors).
_SAMPLE_TOL = 1e-6

_CTRL = ControllerParams()
_GAINS = ("K_phi", "K_theta", "K_omega_x", "K_omega_y", "K_beta", "K_beta_dot")

# name, unit, start, description (fixed parameters)
_PARAMETERS = (
    ("K_phi", "V/rad", _CTRL.K[0], "Eq 11 gain on phi"),
    ("K_theta", "V/rad", _CTRL.K[1], "Eq 11 gain on theta"),
    ("K_omega_x", "V.s/rad", _CTRL.K[2], "Eq 11 gain on omega_x"),
    ("K_omega_y", "V.s/rad", _CTRL.K[3], "Eq 11 gain on omega_y"),
    ("K_beta", "V/rad", _CTRL.K[4], "Eq 11 gain on beta"),
    ("K_beta_dot", "V.s/rad", _CTRL.K[5], "Eq 11 gain on beta_dot"),
    ("tau_Rm", "N.m", _CTRL.tau_Rm, "reaction-wheel torque limit (Eq 12)"),
    ("gamma", "1/(N.m.s)", _CTRL.gamma, "tanh gain of Eq 12"),
    ("V_max", "V", _CTRL.V_max, "voltage command limit"),
    ("spin", "rad/s", _CTRL.spin, "nominal spin rate used by Eq 12"),
    ("tau_dx", "N.m", PAPER_DISTURBANCE_TORQUE, "known disturbance about body x used by Eq 12"),
    ("tau_dy", "N.m", _CTRL.tau_d[1], "known disturbance about body y used by Eq 12"),
    ("sample_period", "s", 0.0, "0: outputs follow the inputs; > 0: sample-and-hold period"),
)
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
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=Scenario.T_b, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._ctrl = _CTRL
        self._time = 0.0           # [s] current communication time
        self._last_sample = None   # index k of the last sample taken, None before the first
        self._held = (0.0, 0.0, 0.0)
        self.register_real_parameters(_PARAMETERS)
        self.register_real_inputs(_INPUTS)
        self.register_real_outputs(_OUTPUTS)

    def _params(self) -> ControllerParams:
        """ControllerParams from the parameter variables (known disturbance)."""
        return ControllerParams(K=tuple(getattr(self, name) for name in _GAINS), tau_Rm=self.tau_Rm,
                                gamma=self.gamma, spin=self.spin, V_max=self.V_max,
                                tau_d=(self.tau_dx, self.tau_dy))

    def validate_parameters(self):
        """ControllerParams.validate (tau_Rm, gamma, V_max, spin > 0) and sample_period >= 0."""
        problems = self.require_nonnegative("sample_period")
        try:
            self._params().validate()
        except ParameterError as err:
            problems.append(str(err))
        return problems

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: the communication time starts at ``start_time`` [s]."""
        self._time = start_time

    def initialize_state(self):
        self._ctrl = self._params()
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
