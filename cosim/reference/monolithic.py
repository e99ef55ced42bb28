"""The whole closed loop (spacecraft + DC motor + continuous-time controller) as one ODE.

The same ``cosim.physics`` functions as the FMUs, composed with instantaneous coupling: at every
right-hand-side evaluation the controller reads the current state, the motor the current
voltage command and gimbal rate. Integrated with scipy's DOP853 (explicit Runge-Kutta 8(5,3)),
rtol = 1e-10, atol = 1e-10 by default; ``success`` is checked.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp

from cosim.physics import controller, gimbal_motor, spacecraft
from cosim.physics.params import Scenario
from cosim.trajectory import Trajectory

METHOD = "DOP853"
RTOL = 1e-10
ATOL = 1e-10


class ReferenceError(RuntimeError):
    """The reference integration failed; the message carries scipy's."""


def _feedback(x: np.ndarray, scenario: Scenario):
    """Controller and drive at state x: (spacecraft outputs, drive outputs, wheel torques)."""
    y = spacecraft.outputs(x)
    X = np.array([y.phi, y.theta, y.omega_BN_B[0], y.omega_BN_B[1], y.beta, y.beta_dot])
    V_command = controller.voltage_command(X, scenario.controller)
    drive = gimbal_motor.drive(V_command, y.beta_dot, scenario.motor, scenario.N_g)
    tau_dx, tau_dy = scenario.controller.tau_d
    tau_rw = controller.wheel_torques(y.h_rx, y.h_ry, tau_dx, tau_dy, scenario.controller)
    return y, drive, tau_rw


def simulate_reference(scenario: Scenario, t_eval: np.ndarray | None = None,
                       rtol: float = RTOL, atol: float = ATOL) -> Trajectory:
    """Run the closed loop from 0 to T_b; sample on ``t_eval`` (default every 5 ms)."""
    if scenario.motor is None:
        raise ValueError("the scenario has no motor")
    sc = replace(scenario.spacecraft, J_drive=gimbal_motor.reflected_inertia(scenario.motor, scenario.N_g))
    if t_eval is None:
        t_eval = np.linspace(0.0, scenario.T_b, int(round(scenario.T_b / 5e-3)) + 1)

    def rhs(t, x):
        y, drive, (tau_rx, tau_ry) = _feedback(x, scenario)
        return spacecraft.spacecraft_rhs(t, x, drive.M_ox, tau_rx, tau_ry, sc)

    x0 = spacecraft.initial_state(scenario.initial)
    sol = solve_ivp(rhs, (0.0, scenario.T_b), x0, method=METHOD, t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise ReferenceError(f"reference integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
    return _sample(sol.t, sol.y, rhs, scenario)


def _sample(t: np.ndarray, states: np.ndarray, rhs, scenario: Scenario) -> Trajectory:
    names = ("phi", "theta", "psi", "omega_x", "omega_y", "omega_z", "beta", "beta_dot",
             "beta_ddot", "h_rx", "h_ry", "delta_FT", "dv_z", "V", "omega_em", "tau_em", "current",
             "M_ox", "tau_rx", "tau_ry")
    rows = np.empty((len(t), len(names)))
    for k, (tk, x) in enumerate(zip(t, states.T)):
        y, drive, (tau_rx, tau_ry) = _feedback(x, scenario)
        beta_ddot = rhs(tk, x)[8]
        rows[k] = (y.phi, y.theta, y.psi, *y.omega_BN_B, y.beta, y.beta_dot, beta_ddot, y.h_rx, y.h_ry,
                   y.delta_FT, y.dv_z, drive.V, drive.omega_em, drive.tau_em, drive.current,
                   drive.M_ox, tau_rx, tau_ry)
    signals = {name: rows[:, j] for j, name in enumerate(names)}
    signals["psi"] = np.unwrap(signals["psi"])
    return Trajectory(t, signals)
