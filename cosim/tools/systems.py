"""The shipped system descriptions: the paper scenario as an SSP of the three FMUs, and the
same system with the C vendor motor swapped in (a different FMU and different connections,
nothing else)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from cosim.master.system import Component, Connection, Connector, System, write_ssp
from cosim.physics.gimbal_motor import reflected_inertia
from cosim.physics.params import Scenario
from cosim.catalog.scenarios import paper_scenario
from cosim.reference.trajectory import Trajectory

SPACECRAFT_OUTPUTS = {"phi": "rad", "theta": "rad", "psi": "rad", "omega_x": "rad/s", "omega_y": "rad/s",
                      "omega_z": "rad/s", "beta": "rad", "beta_dot": "rad/s", "h_rx": "N.m.s",
                      "h_ry": "N.m.s", "delta_FT": "rad", "dv_z": "m/s"}
CONTROLLER_INPUTS = ("phi", "theta", "omega_x", "omega_y", "beta", "beta_dot", "h_rx", "h_ry")
STEP_SIZE = 1e-3   # [s] default macro step of the shipped system


def spacecraft_parameters(scenario: Scenario) -> dict[str, float]:
    """The spacecraft FMU's parameters for a scenario (drive inertia from the motor and gear)."""
    sc, init = scenario.spacecraft, scenario.initial
    return {
        "m_s": sc.m_s, "m_n": sc.m_n, "I_s1": sc.I_s1, "I_s2": sc.I_s2, "I_n1": sc.I_n1, "I_n2": sc.I_n2,
        "z_s": sc.z_s, "z_n": sc.z_n, "x_s": sc.x_s, "y_s": sc.y_s, "F_T": sc.F_T,
        "rho_nT_x": sc.rho_nT[0], "rho_nT_y": sc.rho_nT[1], "rho_nT_z": sc.rho_nT[2],
        "tau_couple_x": sc.tau_couple_B[0], "tau_couple_y": sc.tau_couple_B[1],
        "tau_couple_z": sc.tau_couple_B[2],
        "J_drive": reflected_inertia(scenario.motor, scenario.N_g), "T_b": scenario.T_b,
        "phi0": init.phi, "theta0": init.theta, "psi0": init.psi,
        "omega_x0": init.omega_BN_B[0], "omega_y0": init.omega_BN_B[1], "omega_z0": init.omega_BN_B[2],
        "beta0": init.beta, "beta_dot0": init.beta_dot, "h_rx0": init.h_rw[0], "h_ry0": init.h_rw[1],
    }


def motor_parameters(scenario: Scenario) -> dict[str, float]:
    """The gimbal_motor FMU's datasheet parameters."""
    m = scenario.motor
    return {"V_max": m.V_max, "tau_stall": m.tau_stall, "I_stall": m.I_stall, "omega_max": m.omega_max,
            "J_rotor": m.J_rotor or 0.0, "c_f": m.c_f or 0.0, "N_g": float(scenario.N_g)}


def controller_parameters(scenario: Scenario) -> dict[str, float]:
    """The controller FMU's parameters (Eq 11 gains, Eq 12 law, known disturbance)."""
    c = scenario.controller
    if c.disturbance != "known":
        raise ValueError("the controller FMU uses a known disturbance; the observer runs on the reference only")
    gains = dict(zip(("K_phi", "K_theta", "K_omega_x", "K_omega_y", "K_beta", "K_beta_dot"), c.K))
    return {**gains, "tau_Rm": c.tau_Rm, "gamma": c.gamma, "V_max": c.V_max, "spin": c.spin,
            "tau_dx": c.tau_d[0], "tau_dy": c.tau_d[1], "sample_period": 0.0}


def _connectors(names_units: dict[str, str], kind: str) -> dict[str, Connector]:
    return {n: Connector(n, kind, "Real", u) for n, u in names_units.items()}


def paper_system(fmu_dir: str | Path, scenario: Scenario | None = None) -> System:
    """The three FMUs wired as in the paper (Figure 1 loop), with the scenario's parameters."""
    fmu_dir = Path(fmu_dir)
    scenario = scenario or paper_scenario()
    spacecraft = Component("spacecraft", fmu_dir / "spacecraft.fmu", parameters=spacecraft_parameters(scenario))
    spacecraft.connectors = {**_connectors({"M_ox": "N.m", "tau_rx": "N.m", "tau_ry": "N.m"}, "input"),
                             **_connectors(SPACECRAFT_OUTPUTS, "output"),
                             **_connectors({"J_drive": "kg.m2"}, "parameter")}
    motor = Component("gimbal_motor", fmu_dir / "gimbal_motor.fmu", parameters=motor_parameters(scenario))
    motor.connectors = {**_connectors({"V_cmd": "V", "beta_dot": "rad/s", "beta": "rad"}, "input"),
                        **_connectors({"M_ox": "N.m", "current": "A", "omega_em": "rad/s", "tau_em": "N.m",
                                       "V": "V"}, "output"),
                        **_connectors({"J_reflected": "kg.m2"}, "calculatedParameter")}
    controller = Component("controller", fmu_dir / "controller.fmu", parameters=controller_parameters(scenario))
    controller.connectors = {**_connectors({n: SPACECRAFT_OUTPUTS[n] for n in CONTROLLER_INPUTS}, "input"),
                             **_connectors({"V_cmd": "V", "tau_rx": "N.m", "tau_ry": "N.m"}, "output")}
    connections = [Connection("spacecraft", n, "controller", n) for n in CONTROLLER_INPUTS]
    connections += [
        Connection("controller", "V_cmd", "gimbal_motor", "V_cmd"),
        Connection("spacecraft", "beta_dot", "gimbal_motor", "beta_dot"),
        Connection("spacecraft", "beta", "gimbal_motor", "beta"),
        Connection("gimbal_motor", "M_ox", "spacecraft", "M_ox"),
        Connection("controller", "tau_rx", "spacecraft", "tau_rx"),
        Connection("controller", "tau_ry", "spacecraft", "tau_ry"),
    ]
    signals = {name: f"spacecraft.{name}" for name in SPACECRAFT_OUTPUTS}
    signals.update({"V": "gimbal_motor.V", "omega_em": "gimbal_motor.omega_em", "tau_em": "gimbal_motor.tau_em",
                    "current": "gimbal_motor.current", "M_ox": "gimbal_motor.M_ox",
                    "tau_rx": "controller.tau_rx", "tau_ry": "controller.tau_ry"})
    return System("tvc_paper", fmu_dir / "SystemStructure.ssd",
                  {c.name: c for c in (spacecraft, motor, controller)}, connections,
                  start_time=0.0, stop_time=scenario.T_b, step_size=STEP_SIZE, signals=signals,
                  parameter_links=[Connection("gimbal_motor", "J_reflected", "spacecraft", "J_drive")])


def write_paper_ssp(fmu_dir: str | Path, path: str | Path | None = None) -> Path:
    """Write ``tvc_paper.ssp`` (the three FMUs inside) next to the FMUs."""
    fmu_dir = Path(fmu_dir)
    return write_ssp(paper_system(fmu_dir), path or fmu_dir / "tvc_paper.ssp")


def trajectory(result, signals: dict[str, str]) -> Trajectory:
    """A co-simulation Result as a Trajectory (roles from the system's signal map); beta_ddot is
    the central difference of beta_dot on the communication grid."""
    values = {role: result[variable] for role, variable in signals.items() if variable in result.values}
    if "beta_dot" in values and len(result.t) > 2:
        values["beta_ddot"] = np.gradient(values["beta_dot"], result.t)
    return Trajectory(result.t, values)


#: How the vendor motor's own variable names map onto the paper system's motor interface.
VENDOR_CONNECTIONS = {"V_cmd": "u_cmd", "beta_dot": "w_out", "beta": "phi_out", "M_ox": "T_out"}
VENDOR_SIGNALS = {"V": "u_term", "omega_em": "w_m", "tau_em": "T_m", "current": "i_a", "M_ox": "T_out"}


def vendor_motor_system(paper: System, vendor_fmu: str | Path) -> System:
    """The paper system with the C vendor motor in place of ours: only the description changes
    (the component's FMU and connectors, the connections and links to it, the signal map)."""
    system = copy.deepcopy(paper)
    system.name = "tvc_vendor_motor"
    motor = Component("gimbal_motor", Path(vendor_fmu))
    motor.connectors = {**_connectors({"u_cmd": "V", "w_out": "rad/s", "phi_out": "rad"}, "input"),
                        **_connectors({"T_out": "N.m", "i_a": "A", "w_m": "rad/s", "T_m": "N.m",
                                       "u_term": "V"}, "output"),
                        **_connectors({"J_out": "kg.m2"}, "calculatedParameter")}
    system.components["gimbal_motor"] = motor

    def rename(c: Connection) -> Connection:
        start = VENDOR_CONNECTIONS.get(c.start_connector, c.start_connector) \
            if c.start_element == "gimbal_motor" else c.start_connector
        end = VENDOR_CONNECTIONS.get(c.end_connector, c.end_connector) \
            if c.end_element == "gimbal_motor" else c.end_connector
        return Connection(c.start_element, start, c.end_element, end)

    system.connections = [rename(c) for c in paper.connections]
    system.parameter_links = [Connection("gimbal_motor", "J_out", "spacecraft", "J_drive")]
    system.signals.update({role: f"gimbal_motor.{name}" for role, name in VENDOR_SIGNALS.items()})
    return system


def write_vendor_ssp(fmu_dir: str | Path, path: str | Path | None = None) -> Path:
    """Write ``tvc_vendor_motor.ssp``: the paper system with ``vendor_motor.fmu`` swapped in."""
    fmu_dir = Path(fmu_dir)
    system = vendor_motor_system(paper_system(fmu_dir), fmu_dir / "vendor_motor.fmu")
    return write_ssp(system, path or fmu_dir / "tvc_vendor_motor.ssp")
