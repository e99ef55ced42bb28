"""The whole closed loop (spacecraft + DC motor + continuous-time controller) as one ODE.

The same ``cosim.physics`` functions as the FMUs, composed with instantaneous coupling: at every
right-hand-side evaluation the controller reads the current state, the motor the current
voltage command and gimbal rate. Integrated with scipy's DOP853 (explicit Runge-Kutta 8(5,3)),
rtol = 1e-10, atol = 1e-10 by default; ``success`` is checked. The sideways Delta-v dv_x, dv_y
feeds nothing back and stays out of the ODE (and its step control): it is integrated afterwards by
Gauss-Legendre quadrature of ``spacecraft.delta_v_rate`` over the solver's dense output. With a
thermal drive model (``DriveParams.thermal``) the winding and housing temperatures are states too.

The closed loop is array-generic: the samples of a run are evaluated in one vectorized call (the
sample axis last), and ``cosim.reference.batch`` integrates many runs in one ODE the same way.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from cosim.physics import controller, gimbal_motor, spacecraft, thermal
from cosim.physics.errors import CosimError
from cosim.physics.linear import paper_linear_model
from cosim.physics.params import Scenario
from cosim.reference.armature import ArmatureDrive, ArmatureMotor
from cosim.reference.trajectory import SIGNALS, Trajectory

METHOD = "DOP853"
#: Gauss-Legendre nodes per interval between the solver's steps and the samples (exact to degree 9)
QUADRATURE_NODES = 5
#: Intervals of the quadrature evaluated at once (bounds the memory of a batch's dense output)
QUADRATURE_CHUNK = 2000
RTOL = 1e-10
ATOL = 1e-10


class ReferenceIntegrationError(CosimError, RuntimeError):
    """The reference integration failed; the message carries scipy's."""


class LoopPoint(NamedTuple):
    """The closed loop at one state (floats) or at many (arrays, the last axis the runs or samples)."""

    rates: np.ndarray                          # dx/dt, the shape of the state
    outputs: spacecraft.SpacecraftOutputs
    V_command: float                           # [V] the controller's command before the drive's limit
    drive: gimbal_motor.DriveOutputs | ArmatureDrive
    wheel_torques: tuple[float, float]         # [N.m] tau_rx, tau_ry
    tau_d: np.ndarray                          # [N.m] disturbance used by Eq 12 (known or estimated)
    T_winding: float                           # [K] winding temperature (T_start without a thermal model)


class ClosedLoop:
    """Spacecraft + drive + controller; the state is the spacecraft's, followed by the armature
    current (1) with an ``ArmatureMotor`` drive, by the winding and housing temperatures T_w, T_h
    [K] (2) with a thermal drive model, by the disturbance-observer state z (3) when the
    controller estimates the disturbance, and with ``sideways`` by the sideways Delta-v dv_x, dv_y
    [m/s] (2; ``sideways_delta_v`` integrates them otherwise).

    Array-generic: a state of shape (n, B) gives B points at once, the samples of one run or, for
    a scenario whose parameters are stacked arrays of shape (B,) (``cosim.reference.batch``), B runs.
    """

    def __init__(self, scenario: Scenario, armature: ArmatureMotor | None = None, sideways: bool = False):
        if scenario.motor is None:
            raise ValueError("the scenario has no motor")
        self.scenario, self.armature, self.sideways = scenario, armature, sideways
        self.thermal = armature is None and scenario.drive.thermal
        self.T_start = spacecraft.N_STATES + (armature is not None)
        self.z_start = self.T_start + 2 * self.thermal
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
        if self.thermal:
            x0 = np.append(x0, [self.scenario.drive.T_start] * 2)
        if self.estimated:
            y = spacecraft.outputs(x0, self.sc)
            X = np.array([y.phi, y.theta, y.omega_BN_B[0], y.omega_BN_B[1], y.beta, y.beta_dot])
            x0 = np.concatenate([x0, -self.L @ X])     # disturbance estimate 0 at t = 0
        return np.append(x0, [0.0, 0.0]) if self.sideways else x0

    def delta_ft(self, x: np.ndarray):
        """The thrust deviation delta_FT [rad] of state ``x``, (n,) or (n, B)."""
        return spacecraft.outputs(x[:spacecraft.N_STATES], self.sc).delta_FT

    def evaluate(self, t, x: np.ndarray) -> LoopPoint:
        """The loop at state ``x``, (n,) or (n, B), at time(s) ``t`` [s]."""
        s, ctrl = self.scenario, self.scenario.controller
        xs = x[:spacecraft.N_STATES]
        y = spacecraft.outputs(xs, self.sc)
        X = (y.phi, y.theta, y.omega_BN_B[0], y.omega_BN_B[1], y.beta, y.beta_dot)
        V_command = controller.voltage_command(X, ctrl)
        T_winding = x[self.T_start] if self.thermal else s.drive.T_start
        if self.armature:
            drive = self.armature.drive(x[spacecraft.N_STATES], V_command, y.beta_dot)
        else:
            drive = gimbal_motor.drive(V_command, y.beta_dot, s.motor, s.N_g, s.drive, T_winding)
        if self.estimated:
            z = x[self.z_start:self.z_start + len(self.L)]
            tau_d = controller.disturbance_estimate(z, np.array(X), self.L)[:2]
        else:
            tau_d = np.asarray(ctrl.tau_d)
        tau_rx, tau_ry = controller.wheel_torques(y.h_rx, y.h_ry, tau_d[0], tau_d[1], ctrl)
        motion = spacecraft.spacecraft_rhs(t, np.concatenate([xs, x[-2:]]) if self.sideways else xs,
                                           drive.M_ox, tau_rx, tau_ry, self.sc)
        rates = [motion[:spacecraft.N_STATES]]
        if self.armature:
            rates.append([self.armature.current_rate(drive.current, V_command, y.beta_dot)])
        if self.thermal:
            rates.append(thermal.thermal_rates(T_winding, x[self.T_start + 1], drive.loss, s.drive))
        if self.estimated:
            known = spacecraft.stack_rows([tau_rx + ctrl.spin * y.h_ry, tau_ry - ctrl.spin * y.h_rx, 0.0],
                                          x.shape[1:])
            rates.append(controller.disturbance_observer_rate(z, np.array(X), drive.V, known, self.model.A,
                                                              self.model.B, self.E, self.L))
        if self.sideways:
            rates.append(motion[spacecraft.N_STATES:])
        if len(rates) > 1:
            rates = [np.concatenate([spacecraft.stack_rows(part, x.shape[1:]) for part in rates])]
        return LoopPoint(rates[0], y, V_command, drive, (tau_rx, tau_ry), tau_d, T_winding)

    def constants_failure(self, t: np.ndarray, states: np.ndarray) -> str | None:
        """Where the winding temperature of the samples ``states`` (n, len(t)) at ``t`` [s] first makes
        R or k_t not > 0 (a temperature model without a hold, T_constants_max, below their zero: the
        motor's torque would turn around), as a message; None where both stay positive."""
        d = self.scenario.drive
        if not self.thermal:
            return None
        T = d.constants_temperature(states[self.T_start])
        if not (d.constant_problems(float(T.min())) or d.constant_problems(float(T.max()))):
            return None                     # R(T), k_t(T) are linear in T: positive between the extremes too
        first, problems = next((k, p) for k, T_k in enumerate(T) if (p := d.constant_problems(float(T_k))))
        return (f"the winding reaches {T[first]:.6g} K at t = {t[first]:.6g} s, where "
                f"{'; '.join(problems)}: hold R and k_t below it (T_constants_max)")

    def trajectory(self, t: np.ndarray, states: np.ndarray, dv_x: np.ndarray, dv_y: np.ndarray) -> Trajectory:
        """The run's signals (SIGNALS) at the samples ``t`` [s] of its ``states`` (n, len(t)), with the
        sideways Delta-v dv_x, dv_y [m/s] there; evaluated in one vectorized call."""
        point = self.evaluate(t, states)
        y, drive = point.outputs, point.drive
        values = {
            "phi": y.phi, "theta": y.theta, "psi": np.unwrap(y.psi), "omega_x": y.omega_BN_B[0],
            "omega_y": y.omega_BN_B[1], "omega_z": y.omega_BN_B[2], "beta": y.beta, "beta_dot": y.beta_dot,
            "beta_ddot": point.rates[8], "h_rx": y.h_rx, "h_ry": y.h_ry, "delta_FT": y.delta_FT, "dv_z": y.dv_z,
            "dv_x": dv_x, "dv_y": dv_y, "V": drive.V, "omega_em": drive.omega_em, "tau_em": drive.tau_em,
            "current": drive.current, "M_ox": drive.M_ox, "tau_rx": point.wheel_torques[0],
            "tau_ry": point.wheel_torques[1], "tau_dx_rw": point.tau_d[0], "tau_dy_rw": point.tau_d[1],
            "V_command": point.V_command, "T_winding": point.T_winding, "current_demand": drive.current_demand}
        return Trajectory(t, {name: np.array(np.broadcast_to(values[name], t.shape), dtype=float)
                              for name in SIGNALS})


def default_samples(T_b: float) -> np.ndarray:
    """The default sample times [s]: every 5 ms from 0 to the burn time T_b [s]."""
    return np.linspace(0.0, T_b, round(T_b / 5e-3) + 1)


def simulate_reference(scenario: Scenario, t_eval: np.ndarray | None = None, rtol: float = RTOL, atol: float = ATOL,
                       armature: ArmatureMotor | None = None, stop_delta_ft: float | None = None) -> Trajectory:
    """Run the closed loop from 0 to T_b; sample on ``t_eval`` (default every 5 ms).

    ``stop_delta_ft`` [rad]: end the run where the thrust deviation delta_FT first exceeds it (a
    lost vehicle, whose rest of the burn says nothing more): the samples before and that point
    (an event of the solver), ``Trajectory.stopped_at``; None: to T_b. A run whose winding makes R or
    k_t not > 0 (``ClosedLoop.constants_failure``) raises ReferenceIntegrationError naming where, as
    the gimbal motor FMU refuses such a step.

    With ``armature`` the drive is that L-R armature motor (the C vendor motor's equations) in
    place of the scenario's motor; its electrical time constant L/R (0.4 ms) is stiff, so the
    integrator is then LSODA (switching to BDF), at the same tolerances."""
    loop = ClosedLoop(scenario, armature)
    if t_eval is None:
        t_eval = default_samples(scenario.T_b)
    events = stop_events(loop, stop_delta_ft)
    sol = solve_ivp(lambda t, x: loop.evaluate(t, x).rates, (0.0, scenario.T_b), loop.initial_state(),
                    method="LSODA" if armature else METHOD, t_eval=t_eval, rtol=rtol, atol=atol, dense_output=True,
                    events=events)
    if not sol.success:
        raise ReferenceIntegrationError(f"reference integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
    if armature and np.max(np.abs(sol.y[spacecraft.N_STATES])) >= armature.i_max:
        raise ReferenceIntegrationError(f"the armature current reaches i_max = {armature.i_max:g} A, whose "
                                        "limiter the reference does not model")
    t, states, stopped_at = sol.t, sol.y, None
    if events and sol.status == 1:              # stopped by the event: its point is the last sample
        stopped_at = float(sol.t_events[0][0])
        t, states = np.append(t, stopped_at), np.column_stack([states, sol.y_events[0][0]])
    if invalid := loop.constants_failure(t, states):
        raise ReferenceIntegrationError(invalid)
    dv_x, dv_y = sideways_delta_v(sol.sol, t, loop.sc, 1)
    tr = loop.trajectory(t, states, dv_x[:, 0], dv_y[:, 0])
    tr.stopped_at = stopped_at
    return tr


def stop_events(loop: ClosedLoop, stop_delta_ft: float | None) -> list | None:
    """solve_ivp's terminal event where delta_FT rises through ``stop_delta_ft`` [rad]; None without one."""
    if stop_delta_ft is None:
        return None

    def lost(t, x):
        return loop.delta_ft(x) - stop_delta_ft
    lost.terminal, lost.direction = True, 1.0
    return [lost]


def sideways_delta_v(dense, t: np.ndarray, sc, runs: int) -> tuple[np.ndarray, np.ndarray]:
    """dv_x, dv_y [m/s], each (len(t), runs), at the times ``t`` [s]: the integral from t[0] of the
    X_I, Y_I components of ``spacecraft.delta_v_rate`` along the dense output ``dense`` of ``runs``
    runs (their states stacked run by run in each row, parameters ``sc`` stacked alike), on every
    interval between its steps and the samples; vectorized, QUADRATURE_CHUNK intervals at a time."""
    edges = np.union1d(dense.ts, t)
    nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    half = np.diff(edges)[:, None] / 2.0
    times = (edges[:-1, None] + half * (nodes + 1.0)).ravel()
    per_interval = []
    for first in range(0, len(edges) - 1, QUADRATURE_CHUNK):
        chunk = times[first * QUADRATURE_NODES:(first + QUADRATURE_CHUNK) * QUADRATURE_NODES]
        states = dense(chunk).reshape(-1, runs, len(chunk)).transpose(0, 2, 1)    # (n, nodes, runs)
        rates = np.stack(spacecraft.delta_v_rate(states[0:4], states[7], sc)[:2], axis=-1)
        per_interval.append((rates.reshape(-1, QUADRATURE_NODES, runs, 2) * weights[None, :, None, None]).sum(axis=1))
    integrals = np.concatenate(per_interval) * half[:, :, None]
    accumulated = np.concatenate([np.zeros((1, runs, 2)), np.cumsum(integrals, axis=0)])
    at_t = accumulated[np.searchsorted(edges, t)]
    return at_t[..., 0], at_t[..., 1]
