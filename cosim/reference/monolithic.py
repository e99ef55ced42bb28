"""The whole closed loop (spacecraft + DC motor + continuous-time controller) as one ODE.

The same ``cosim.physics`` functions as the FMUs, composed with instantaneous coupling: at every
right-hand-side evaluation the controller reads the current state, the motor the current
voltage command and gimbal rate. Integrated with scipy's DOP853 (explicit Runge-Kutta 8(5,3)),
rtol = 1e-10, atol = 1e-10 by default; ``success`` is checked. The sideways Delta-v dv_x, dv_y
feeds nothing back and stays out of the ODE (and its step control): it is integrated afterwards by
Gauss-Legendre quadrature of ``spacecraft.delta_v_rate`` over the solver's dense output.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp

from cosim.physics import controller, gimbal_motor, spacecraft
from cosim.physics.errors import CosimError
from cosim.physics.linear import paper_linear_model
from cosim.physics.params import Scenario
from cosim.reference.armature import ArmatureMotor
from cosim.reference.trajectory import SIGNALS, Trajectory

METHOD = "DOP853"
#: Gauss-Legendre nodes per interval between the solver's steps and the samples (exact to degree 9)
QUADRATURE_NODES = 5
RTOL = 1e-10
ATOL = 1e-10


class ReferenceIntegrationError(CosimError, RuntimeError):
    """The reference integration failed; the message carries scipy's."""


class _ClosedLoop:
    """Spacecraft + drive + controller at one state; the state is the spacecraft's, followed by
    the armature current (1) with an ``ArmatureMotor`` drive, and by the disturbance-observer state
    z (2) when the controller estimates the disturbance."""

    def __init__(self, scenario: Scenario, armature: ArmatureMotor | None = None):
        if scenario.motor is None:
            raise ValueError("the scenario has no motor")
        self.scenario, self.armature = scenario, armature
        self.z_start = spacecraft.N_STATES + (armature is not None)
        drive_inertia = (armature.reflected_inertia if armature
                         else gimbal_motor.reflected_inertia(scenario.motor, scenario.N_g))
        self.sc = replace(scenario.spacecraft, J_drive=drive_inertia)
        ctrl = scenario.controller
        self.estimated = ctrl.disturbance == "estimated"
        if self.estimated:
            self.model = paper_linear_model(scenario.spacecraft, scenario.motor, scenario.N_g, ctrl.spin)
            gimbal_torque = self.model.B[:, 0] / (scenario.motor.k2 * scenario.N_g)
            self.E = np.column_stack([self.model.D_x, self.model.D_y, gimbal_torque])
            self.L = controller.observer_gain(self.E, ctrl.observer_bandwidth)

    def initial_state(self) -> np.ndarray:
        x0 = spacecraft.initial_state(self.scenario.initial)
        if self.armature:
            x0 = np.append(x0, self.armature.i_a0)
        if not self.estimated:
            return x0
        y = spacecraft.outputs(x0, self.sc)
        X = np.array([y.phi, y.theta, y.omega_BN_B[0], y.omega_BN_B[1], y.beta, y.beta_dot])
        return np.concatenate([x0, -self.L @ X])     # disturbance estimate 0 at t = 0

    def evaluate(self, t: float, x: np.ndarray):
        """(dx/dt, spacecraft outputs, drive outputs, wheel torques, disturbance used by Eq 12)."""
        s, ctrl = self.scenario, self.scenario.controller
        xs = x[:spacecraft.N_STATES]
        y = spacecraft.outputs(xs, self.sc)
        X = np.array([y.phi, y.theta, y.omega_BN_B[0], y.omega_BN_B[1], y.beta, y.beta_dot])
        V_command = controller.voltage_command(X, ctrl)
        if self.armature:
            drive = self.armature.drive(x[spacecraft.N_STATES], V_command, y.beta_dot)
        else:
            drive = gimbal_motor.drive(V_command, y.beta_dot, s.motor, s.N_g)
        if self.estimated:
            z = x[self.z_start:]
            tau_d = controller.disturbance_estimate(z, X, self.L)[:2]
        else:
            tau_d = np.asarray(ctrl.tau_d)
        tau_rx, tau_ry = controller.wheel_torques(y.h_rx, y.h_ry, tau_d[0], tau_d[1], ctrl)
        dx = spacecraft.spacecraft_rhs(t, xs, drive.M_ox, tau_rx, tau_ry, self.sc)
        if self.armature:
            dx = np.append(dx, self.armature.current_rate(drive.current, V_command, y.beta_dot))
        if self.estimated:
            known = np.array([tau_rx + ctrl.spin * y.h_ry, tau_ry - ctrl.spin * y.h_rx, 0.0])
            dz = controller.disturbance_observer_rate(z, X, drive.V, known, self.model.A,
                                                      self.model.B, self.E, self.L)
            dx = np.concatenate([dx, dz])
        return dx, y, drive, (tau_rx, tau_ry), tau_d


def simulate_reference(scenario: Scenario, t_eval: np.ndarray | None = None,
                       rtol: float = RTOL, atol: float = ATOL, armature: ArmatureMotor | None = None) -> Trajectory:
    """Run the closed loop from 0 to T_b; sample on ``t_eval`` (default every 5 ms).

    With ``armature`` the drive is that L-R armature motor (the C vendor motor's equations) in
    place of the scenario's motor; its electrical time constant L/R (0.4 ms) is stiff, so the
    integrator is then LSODA (switching to BDF), at the same tolerances."""
    loop = _ClosedLoop(scenario, armature)
    if t_eval is None:
        t_eval = np.linspace(0.0, scenario.T_b, round(scenario.T_b / 5e-3) + 1)
    sol = solve_ivp(lambda t, x: loop.evaluate(t, x)[0], (0.0, scenario.T_b), loop.initial_state(),
                    method="LSODA" if armature else METHOD, t_eval=t_eval, rtol=rtol, atol=atol, dense_output=True)
    if not sol.success:
        raise ReferenceIntegrationError(f"reference integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
    if armature and np.max(np.abs(sol.y[spacecraft.N_STATES])) >= armature.i_max:
        raise ReferenceIntegrationError(f"the armature current reaches i_max = {armature.i_max:g} A, whose "
                                        "limiter the reference does not model")
    dv_x, dv_y = _sideways_delta_v(sol.sol, sol.t, loop.sc)
    rows = []
    for tk, x, *sideways in zip(sol.t, sol.y.T, dv_x, dv_y):
        dx, y, drive, (tau_rx, tau_ry), tau_d = loop.evaluate(tk, x)
        rows.append((y.phi, y.theta, y.psi, *y.omega_BN_B, y.beta, y.beta_dot, dx[8], y.h_rx, y.h_ry,
                     y.delta_FT, y.dv_z, *sideways, drive.V, drive.omega_em, drive.tau_em, drive.current,
                     drive.M_ox, tau_rx, tau_ry, *tau_d))
    signals = dict(zip(SIGNALS, np.array(rows).T))
    signals["psi"] = np.unwrap(signals["psi"])
    return Trajectory(sol.t, signals)


def _sideways_delta_v(dense, t: np.ndarray, sc) -> tuple[np.ndarray, np.ndarray]:
    """dv_x, dv_y [m/s] at the times ``t`` [s]: the integral from t[0] of the X_I, Y_I components of
    ``spacecraft.delta_v_rate`` along the dense output ``dense``, on every interval between its steps
    and the samples."""
    edges = np.union1d(dense.ts, t)
    nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    half = np.diff(edges)[:, None] / 2.0
    times = (edges[:-1, None] + half * (nodes + 1.0)).ravel()
    states = dense(times)
    # plain floats, not numpy scalars: the same IEEE arithmetic, ten times faster in Python
    rates = np.array([spacecraft.delta_v_rate(x[0:4], x[7], sc)[:2] for x in states.T.tolist()])
    per_interval = (rates.reshape(len(edges) - 1, QUADRATURE_NODES, 2) * weights[None, :, None]).sum(axis=1)
    accumulated = np.vstack([np.zeros(2), np.cumsum(per_interval * half, axis=0)])
    at_t = accumulated[np.searchsorted(edges, t)]
    return at_t[:, 0], at_t[:, 1]
