"""Spacecraft FMU: body + gimbaled nozzle + two reaction wheels (paper Eq 1-2, 6-8).

A thin FMI 2.0 co-simulation wrapper around ``cosim.physics.spacecraft``: the 12-state vector
of ``spacecraft_rhs`` is integrated over each communication step with classical RK4
(``cosim.fmi.slave.rk4_substeps``), n = ceil(h / max_substep) equal substeps, the inputs held
(zero-order hold). The thrust is F_T for t < T_b and 0 after; a step that crosses T_b is split
there. The outputs have no direct feed-through. See docs/fmus/spacecraft.md.
"""

import math
import warnings
from dataclasses import replace

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from cosim.catalog.load import PAPER_MOTOR, load_motor
from cosim.fmi.slave import TvcSlave, rk4_substeps
from cosim.physics.gimbal_motor import reflected_inertia
from cosim.physics.params import InitialState, ParameterError, Scenario, SpacecraftParams
from cosim.physics.spacecraft import initial_state, outputs, spacecraft_rhs

# A step at most this many substeps longer than max_substep still takes ceil(h / max_substep)
# substeps without an extra one (communication step sizes carry rounding errors).
_SUBSTEP_SLACK = 1e-9

_SC = SpacecraftParams()
_INIT = InitialState()

# name, unit, start, description (fixed parameters)
_PARAMETERS = (
    ("m_s", "kg", _SC.m_s, "body mass"),
    ("m_n", "kg", _SC.m_n, "nozzle mass"),
    ("I_s1", "kg.m2", _SC.I_s1, "body axial (spin) inertia about its C.M."),
    ("I_s2", "kg.m2", _SC.I_s2, "body transverse inertia about its C.M."),
    ("I_n1", "kg.m2", _SC.I_n1, "nozzle axial inertia about its C.M."),
    ("I_n2", "kg.m2", _SC.I_n2, "nozzle transverse inertia about its C.M."),
    ("z_s", "m", _SC.z_s, "pivot behind the body C.M. along -z_s (Eq 8)"),
    ("z_n", "m", _SC.z_n, "nozzle C.M. behind the pivot along -z_n (Eq 8)"),
    ("x_s", "m", _SC.x_s, "x of rho_so, body C.M. offset (Eq 8)"),
    ("y_s", "m", _SC.y_s, "y of rho_so, body C.M. offset (Eq 8)"),
    ("F_T", "N", _SC.F_T, "thrust along nozzle +z while t < T_b"),
    ("rho_nT_x", "m", _SC.rho_nT[0], "thrust point from the nozzle C.M., nozzle x"),
    ("rho_nT_y", "m", _SC.rho_nT[1], "thrust point from the nozzle C.M., nozzle y"),
    ("rho_nT_z", "m", _SC.rho_nT[2], "thrust point from the nozzle C.M., nozzle z"),
    ("tau_couple_x", "N.m", _SC.tau_couple_B[0], "external couple on the body, body x"),
    ("tau_couple_y", "N.m", _SC.tau_couple_B[1], "external couple on the body, body y"),
    ("tau_couple_z", "N.m", _SC.tau_couple_B[2], "external couple on the body, body z"),
    ("J_drive", "kg.m2", reflected_inertia(load_motor(PAPER_MOTOR), Scenario.N_g),
     "drive inertia on the beta axis, J_em N_g^2: bind to the motor's J_reflected"),
    ("T_b", "s", Scenario.T_b, "burn time: thrust F_T for t < T_b, 0 after"),
    ("phi0", "rad", _INIT.phi, "initial 3-2-1 Euler angle phi"),
    ("theta0", "rad", _INIT.theta, "initial 3-2-1 Euler angle theta"),
    ("psi0", "rad", _INIT.psi, "initial 3-2-1 Euler angle psi"),
    ("omega_x0", "rad/s", _INIT.omega_BN_B[0], "initial body rate about x"),
    ("omega_y0", "rad/s", _INIT.omega_BN_B[1], "initial body rate about y"),
    ("omega_z0", "rad/s", _INIT.omega_BN_B[2], "initial spin rate about z"),
    ("beta0", "rad", _INIT.beta, "initial gimbal angle"),
    ("beta_dot0", "rad/s", _INIT.beta_dot, "initial gimbal rate"),
    ("h_rx0", "N.m.s", _INIT.h_rw[0], "initial wheel momentum about body x"),
    ("h_ry0", "N.m.s", _INIT.h_rw[1], "initial wheel momentum about body y"),
    ("max_substep", "s", 1e-3, "longest RK4 substep; a step h takes ceil(h / max_substep)"),
)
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
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=Scenario.T_b, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._x = initial_state(_INIT)
        self._burn = self._coast = _SC
        self.register_real_parameters(_PARAMETERS)
        self.register_real_inputs(_INPUTS)
        self.register_real_outputs((*row, ()) for row in _OUTPUTS)    # no direct feed-through

    def _params(self) -> SpacecraftParams:
        """SpacecraftParams from the parameter variables (thrust on)."""
        return SpacecraftParams(
            m_s=self.m_s, m_n=self.m_n, I_s2=self.I_s2, I_s1=self.I_s1, I_n2=self.I_n2,
            I_n1=self.I_n1, z_s=self.z_s, z_n=self.z_n, x_s=self.x_s, y_s=self.y_s, F_T=self.F_T,
            rho_nT=(self.rho_nT_x, self.rho_nT_y, self.rho_nT_z),
            tau_couple_B=(self.tau_couple_x, self.tau_couple_y, self.tau_couple_z),
            J_drive=self.J_drive)

    def validate_parameters(self):
        """SpacecraftParams.validate (its triangle-inequality warning is logged), T_b, max_substep."""
        problems = self.require_nonnegative("T_b") + self.require_positive("max_substep")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                self._params().validate()
            except ParameterError as err:
                problems.append(str(err))
        for warning in caught:
            self.log(str(warning.message), Fmi2Status.warning)
        return problems

    def initialize_state(self):
        self._burn = self._params()
        self._coast = replace(self._burn, F_T=0.0)
        self._x = initial_state(InitialState(
            phi=self.phi0, theta=self.theta0, psi=self.psi0,
            omega_BN_B=(self.omega_x0, self.omega_y0, self.omega_z0),
            beta=self.beta0, beta_dot=self.beta_dot0, h_rw=(self.h_rx0, self.h_ry0)))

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
