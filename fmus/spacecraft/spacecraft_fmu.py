"""Spacecraft FMU: body + gimbaled nozzle + two reaction wheels (paper Eq 1-2, 6-8).

A thin FMI 2.0 co-simulation wrapper around ``cosim.physics.spacecraft``: the 12-state vector
of ``spacecraft_rhs``, with the sideways Delta-v dv_x, dv_y appended as quadratures outside the
error test, is integrated over each communication step with the error-controlled
Dormand-Prince 5(4) pair (``cosim.physics.integrators.integrate_controlled``, relative and
absolute tolerance ``tolerance``), the inputs held (zero-order hold). The internal step is carried
from one communication step to the next and is part of the FMU state, so that a rolled-back step
repeats exactly. The thrust is F_T for t < T_b and 0 after; a step that crosses T_b is split
there. The outputs have no direct feed-through. See docs/fmus/spacecraft.md.
"""

import warnings
from dataclasses import replace

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Variability, Integer
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

import cosim.fmi  # noqa: F401  first: refuses, in one line, a Python this code cannot run under
from cosim.catalog.scenarios import paper_scenario
from cosim.fmi.interfaces import DEFAULT_STEP, SPACECRAFT_FMU, spacecraft_from, spacecraft_parameters
from cosim.fmi.slave import StepDiscarded, TvcSlave
from cosim.physics.integrators import integrate_controlled
from cosim.physics.params import ParameterError, Scenario
from cosim.physics.spacecraft import N_STATES, SIDEWAYS_STATES, STATE_NAMES, initial_state, outputs, spacecraft_rhs

_INTEGRATION = (
    ("tolerance", "1", 1e-6, "relative and absolute error tolerance of each internal step"),
    ("max_internal_step", "s", 0.1, "longest internal step"),
)
#: [s] the first internal step tried (later ones follow the error estimate)
_FIRST_STEP = 1e-3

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
    ("delta_FT", "rad", "angle between the thrust vector and Z_I (Eq 7)"),
    ("dv_z", "m/s", "velocity gained along Z_I (Eq 7, along the thrust vector)"),
    ("dv_x", "m/s", "velocity gained along X_I (sideways, along the thrust vector)"),
    ("dv_y", "m/s", "velocity gained along Y_I (sideways, along the thrust vector)"),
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
                                         for p in SPACECRAFT_FMU), *_INTEGRATION])
        self._burn, initial = spacecraft_from(defaults)
        self._coast = replace(self._burn, F_T=0.0)
        self._x = _with_sideways(initial_state(initial))
        self._next_step = _FIRST_STEP
        self.rhs_evaluations, self.rejected_steps = 0, 0
        for name, description in (("rhs_evaluations", "right-hand-side evaluations since initialization"),
                                  ("rejected_steps", "internal steps rejected by the error test")):
            self.register_variable(Integer(name, description=description, causality=Fmi2Causality.local,
                                           variability=Fmi2Variability.discrete))
        self.register_real_inputs(_INPUTS)
        self.register_real_outputs((*row, ()) for row in _OUTPUTS)    # no direct feed-through

    def validate_parameters(self):
        """SpacecraftParams.validate (its triangle-inequality warning is logged), T_b, tolerance and
        max_internal_step."""
        problems = self.require_nonnegative("T_b") + self.require_positive("tolerance", "max_internal_step")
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
        self._x = _with_sideways(initial_state(initial))
        self._next_step = min(_FIRST_STEP, self.max_internal_step)
        self.rhs_evaluations, self.rejected_steps = 0, 0

    def update_outputs(self):
        y = outputs(self._x, self._burn)
        self.phi, self.theta, self.psi = y.phi, y.theta, y.psi
        self.omega_x, self.omega_y, self.omega_z = (float(w) for w in y.omega_BN_B)
        self.beta, self.beta_dot = y.beta, y.beta_dot
        self.h_rx, self.h_ry = y.h_rx, y.h_ry
        self.delta_FT, self.dv_z = y.delta_FT, y.dv_z
        self.dv_x, self.dv_y = (float(v) for v in self._x[N_STATES:])

    def advance(self, current_time, step_size):
        end = current_time + step_size
        cutoff = min(max(self.T_b, current_time), end)
        for start, stop, params in ((current_time, cutoff, self._burn), (cutoff, end, self._coast)):
            if stop > start:
                try:
                    record = integrate_controlled(spacecraft_rhs, start, self._x, stop, self._next_step,
                                                  self.tolerance, self.tolerance, self.max_internal_step,
                                                  self.M_ox, self.tau_rx, self.tau_ry, params,
                                                  controlled=N_STATES)
                except ValueError as err:
                    names = STATE_NAMES + SIDEWAYS_STATES
                    state = ", ".join(f"{name} = {value:.9g}" for name, value in zip(names, self._x))
                    raise StepDiscarded(f"the internal integration over [{start!r}, {stop!r}] s failed: {err}; "
                                        f"state at t = {start!r} s: {state}") from None
                self._x, self._next_step = record.x, record.next_step
                self.rhs_evaluations += record.evaluations
                self.rejected_steps += record.rejected
        return True


def _with_sideways(x):
    """The state ``x`` with the sideways Delta-v dv_x = dv_y = 0 appended."""
    return np.concatenate([x, np.zeros(len(SIDEWAYS_STATES))])
