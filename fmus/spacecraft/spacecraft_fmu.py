"""Spacecraft FMU: body + gimbaled nozzle + two reaction wheels (paper Eq 1-2, 6-8).

A thin FMI 2.0 co-simulation wrapper around ``cosim.physics.spacecraft``: the 12-state vector
of ``spacecraft_rhs`` is integrated over each communication step with classical RK4
(``cosim.physics.integrators.rk4_substeps``), n = ceil(h / max_substep) equal substeps, the inputs held
(zero-order hold). The thrust is F_T for t < T_b and 0 after; a step that crosses T_b is split
there. The outputs have no direct feed-through. See docs/fmus/spacecraft.md.
"""

import math
import warnings
from dataclasses import replace

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from cosim.catalog.scenarios import paper_scenario
from cosim.fmi.interfaces import DEFAULT_STEP, SPACECRAFT_FMU, spacecraft_from, spacecraft_parameters
from cosim.fmi.slave import TvcSlave
from cosim.physics.integrators import rk4_substeps
from cosim.physics.params import ParameterError, Scenario
from cosim.physics.spacecraft import initial_state, outputs, spacecraft_rhs

# A step at most this many substeps longer than max_substep still takes ceil(h / max_substep)
# substeps without an extra one (communication step sizes carry rounding errors).
_SUBSTEP_SLACK = 1e-9
_MAX_SUBSTEP = ("max_substep", "s", 1e-3, "longest RK4 substep; a step h takes ceil(h / max_substep)")

_INPUTS = (
    ("M_ox", "N.m", "drive torque on the nozzle about +x (the body feels -M_ox)"),
    ("tau_rx", "N.m", "wheel torque on the body about x (dh_rx/dt = -tau_rx)"),
    ("tau_ry", "N.m", "wheel torque on the body about y (dh_ry/dt = -tau_ry)"),
)
_OUTPUTS = (
    ("phi", "rad", "3-2-1 Euler angle about x (Eq 6)"),
    ("theta", "rad", "3-2-1 Euler angle about y (Eq 6)"),
    ("psi", "rad", "3-2-1 Euler angle about z (Eq 6)"),
    ("omega_x", "rad/s", "body angular velocity, body x"),
    ("omega_y", "rad/s", "body angular velocity, body y"),
    ("omega_z", "rad/s", "body angular velocity (spin), body z"),
    ("beta", "rad", "gimbal angle, nozzle about body +x"),
    ("beta_dot", "rad/s", "gimbal rate"),
    ("h_rx", "N.m.s", "wheel momentum about body x"),
    ("h_ry", "N.m.s", "wheel momentum about body y"),
    ("delta_FT", "rad", "angle between the thrust axis and Z_I (Eq 7)"),
    ("dv_z", "m/s", "velocity gained along Z_I (Eq 7)"),
)


class Spacecraft(TvcSlave):
    """Spacecraft rotational dynamics; inputs gimbal and wheel torques, outputs attitude and rates."""

    author = "tvc-cosim"
    description = "Spin-stabilized spacecraft with a 1-DoF gimbaled nozzle and two reaction wheels"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=Scenario.T_b, step_size=DEFAULT_STEP)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = spacecraft_parameters(paper_scenario(catalog=self.catalog_path))
        self.register_real_parameters([*((p.name, p.unit, defaults[p.name], p.description)
                                         for p in SPACECRAFT_FMU), _MAX_SUBSTEP])
        self._burn, initial = spacecraft_from(defaults)
        self._coast = replace(self._burn, F_T=0.0)
        self._x = initial_state(initial)
        self.register_real_inputs(_INPUTS)
        self.register_real_outputs((*row, ()) for row in _OUTPUTS)    # no direct feed-through

    def validate_parameters(self):
        """SpacecraftParams.validate (its triangle-inequality warning is logged), T_b, max_substep."""
        problems = self.require_nonnegative("T_b") + self.require_positive("max_substep")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                spacecraft_from(vars(self))[0].validate()
            except ParameterError as err:
                problems.append(str(err))
        for warning in caught:
            self.log(str(warning.message), Fmi2Status.warning)
        return problems

    def initialize_state(self):
        self._burn, initial = spacecraft_from(vars(self))
        self._coast = replace(self._burn, F_T=0.0)
        self._x = initial_state(initial)

    def update_outputs(self):
        y = outputs(self._x)
        self.phi, self.theta, self.psi = y.phi, y.theta, y.psi
        self.omega_x, self.omega_y, self.omega_z = (float(w) for w in y.omega_BN_B)
        self.beta, self.beta_dot = y.beta, y.beta_dot
        self.h_rx, self.h_ry = y.h_rx, y.h_ry
        self.delta_FT, self.dv_z = y.delta_FT, y.dv_z

    def advance(self, current_time, step_size):
        end = current_time + step_size
        cutoff = min(max(self.T_b, current_time), end)
        for start, stop, params in ((current_time, cutoff, self._burn), (cutoff, end, self._coast)):
            if stop > start:
                n_sub = max(1, math.ceil((stop - start) / self.max_substep - _SUBSTEP_SLACK))
                self._x = rk4_substeps(spacecraft_rhs, start, self._x, stop - start, n_sub,
                                       self.M_ox, self.tau_rx, self.tau_ry, params)
        return True
