"""The closed loop on the paper's linear model (Eq 10), which only the tests compare with the reference."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from cosim.physics import controller, gimbal_motor
from cosim.physics.linear import paper_linear_model
from cosim.physics.params import Scenario
from cosim.reference.monolithic import ATOL, METHOD, RTOL, ReferenceIntegrationError
from cosim.reference.trajectory import Trajectory


def simulate_linear(scenario: Scenario, t_eval: np.ndarray | None = None) -> Trajectory:
    """The same closed loop on the paper's linear model (Eq 10), for the pure-couple reading.

    States [X (6), h_rx, h_ry, dv_z]; D(t) carries (tau_d + tau_r + spin x h) as in Eq 10, with
    tau_d the body couple. Outputs (delta_FT, drive quantities) use the same functions as the
    nonlinear run.
    """
    sc, ctrl = scenario.spacecraft, scenario.controller
    spin = scenario.initial.omega_BN_B[2]
    model = paper_linear_model(sc, scenario.motor, scenario.N_g, spin)
    tau_cx, tau_cy, _ = sc.tau_couple_B
    if t_eval is None:
        t_eval = np.linspace(0.0, scenario.T_b, round(scenario.T_b / 5e-3) + 1)

    def loop(x):
        X, h_rx, h_ry = x[:6], x[6], x[7]
        V = gimbal_motor.applied_voltage(controller.voltage_command(X, ctrl), scenario.motor.V_max)
        tau_rx, tau_ry = controller.wheel_torques(h_rx, h_ry, *ctrl.tau_d, ctrl)
        X_dot = (model.A @ X + model.B[:, 0] * V + model.D_x * (tau_cx + tau_rx + spin * h_ry)
                 + model.D_y * (tau_cy + tau_ry - spin * h_rx))
        return X_dot, V, tau_rx, tau_ry

    def rhs(t, x):
        X_dot, _, tau_rx, tau_ry = loop(x)
        phi, theta, beta = x[0], x[1], x[4]
        return np.concatenate([X_dot, [-tau_rx, -tau_ry, sc.a_max * np.cos(theta) * np.cos(phi + beta)]])

    x0 = np.zeros(9)
    sol = solve_ivp(rhs, (0.0, scenario.T_b), x0, method=METHOD, t_eval=t_eval, rtol=RTOL, atol=ATOL)
    if not sol.success:
        raise ReferenceIntegrationError(f"linear integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
    rows = []
    for x in sol.y.T:
        X_dot, V, tau_rx, tau_ry = loop(x)
        d = gimbal_motor.drive(V, x[5], scenario.motor, scenario.N_g)
        rows.append(dict(phi=x[0], theta=x[1], omega_x=x[2], omega_y=x[3], beta=x[4], beta_dot=x[5],
                         beta_ddot=X_dot[5], h_rx=x[6], h_ry=x[7], dv_z=x[8],
                         delta_FT=np.arccos(np.clip(np.cos(x[1]) * np.cos(x[0] + x[4]), -1, 1)),
                         V=d.V, omega_em=d.omega_em, tau_em=d.tau_em, current=d.current, M_ox=d.M_ox,
                         tau_rx=tau_rx, tau_ry=tau_ry, tau_dx_rw=ctrl.tau_d[0], tau_dy_rw=ctrl.tau_d[1]))
    signals = {name: np.array([row[name] for row in rows]) for name in rows[0]}
    return Trajectory(sol.t, signals)
