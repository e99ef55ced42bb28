"""Gimbal motor FMU: DC motor with gearbox driving the gimbal (paper Eq 3-5).

A thin FMI 2.0 co-simulation wrapper around ``cosim.physics.gimbal_motor.drive``: voltage
command and gimbal rate in, gimbal torque out (direct feed-through). The rotor inertia is not in
the torque (a speed-in/torque-out model has no beta_ddot); it is published as the calculated
parameter ``J_reflected`` = J_rotor N_g^2, which the spacecraft carries as J_drive. The drive
parameters (``DriveParams``: current limit, gear efficiency, R and k_t at the winding
temperature) default to off; with the thermal network the winding and housing temperatures are
states, advanced exactly over each step with the loss held (``thermal.thermal_step``).
Defaults: the paper scenario's motor (FAULHABER 3890 CR) from the shipped motor catalog.
See docs/fmus/gimbal_motor.md.
"""

from pythonfmu import Fmi2Causality, Fmi2Variability, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

import cosim.fmi  # noqa: F401  first: refuses, in one line, a Python this code cannot run under
from cosim.catalog.load import load_catalog
from cosim.catalog.scenarios import paper_scenario
from cosim.fmi.interfaces import (
    DEFAULT_STEP,
    GIMBAL_MOTOR_FMU,
    MOTOR,
    drive_from,
    motor_from,
    motor_parameters,
    parameter_values,
)
from cosim.fmi.slave import StepDiscarded, TvcSlave
from cosim.fmi.units import UnitReal
from cosim.physics.gimbal_motor import drive, reflected_inertia, with_stall_current
from cosim.physics.params import THERMAL_NETWORK, Scenario
from cosim.physics.thermal import thermal_step

_INPUTS = (
    ("V_cmd", "V", "voltage command (limited to +-V_max)"),
    ("beta_dot", "rad/s", "gimbal rate"),
    ("beta", "rad", "gimbal angle; unused by this rigid model, present for models with compliance"),
)
# name, unit, description, direct feed-through inputs
_OUTPUTS = (
    ("M_ox", "N.m", "torque on the gimbal axis after the gearbox, N_g tau_em through the gear efficiency (Eq 5)",
     ("V_cmd", "beta_dot")),
    ("current", "A", "armature current tau_m / k_t(T): current_demand within +-current_limit", ("V_cmd", "beta_dot")),
    ("omega_em", "rad/s", "motor speed N_g beta_dot (Eq 5)", ("beta_dot",)),
    ("tau_em", "N.m", "motor torque into the gearbox (Eq 3 without the J_em term)", ("V_cmd", "beta_dot")),
    ("V", "V", "terminal voltage: the command limited to +-V_max, lower at the current limit", ("V_cmd", "beta_dot")),
    ("current_demand", "A", "current the motor line asks, before the drive's current limit", ("V_cmd", "beta_dot")),
    ("loss", "W", "copper loss R(T) I^2 in the winding", ("V_cmd", "beta_dot")),
    ("T_winding", "K", "winding temperature (T_start without the thermal network)", ()),
)


class GimbalMotor(TvcSlave):
    """DC motor + drive + gearbox; inputs voltage command and gimbal rate, output gimbal torque; the
    winding and housing temperatures as states with the thermal network."""

    author = "tvc-cosim"
    description = "DC motor with gearbox driving the gimbal (speed in, torque out)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=Scenario.T_b, step_size=DEFAULT_STEP)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = motor_parameters(paper_scenario(catalog=self.catalog_path))
        self.register_real_parameters((p.name, p.unit, defaults[p.name], p.description)
                                      for p in GIMBAL_MOTOR_FMU)
        self._motor = motor_from(defaults)
        self.motor_name = ""
        self.register_variable(String(
            "motor_name", description="catalog motor overriding the numeric parameters at "
            "initialization; empty: use the numeric parameters",
            causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.J_reflected = reflected_inertia(self._motor, self.N_g)
        self.register_variable(UnitReal(
            "J_reflected", "kg.m2", causality=Fmi2Causality.calculatedParameter,
            variability=Fmi2Variability.fixed,
            description="rotor inertia on the gimbal axis J_rotor N_g^2: bind the spacecraft's J_drive"))
        self.register_real_inputs(_INPUTS)
        self.register_real_outputs(_OUTPUTS)
        self._drive = drive_from(defaults)
        self._T_housing = self.T_winding = self.T_start

    def validate_parameters(self):
        """N_g > 0; the drive's (``_drive_problems``); a known motor_name, or V_max, tau_stall, I_stall,
        omega_max > 0, J_rotor, c_f >= 0."""
        problems = self.require_positive("N_g") + self._drive_problems()
        if self.motor_name:
            catalog = load_catalog(self.catalog_path)
            if self.motor_name not in catalog:
                problems.append(f"parameter 'motor_name' = {self.motor_name!r}: unknown motor; "
                                f"known: {', '.join(catalog)}")
            return problems
        return (problems + self.require_positive("V_max", "tau_stall", "I_stall", "omega_max")
                + self.require_nonnegative("J_rotor", "c_f"))

    def initialize_state(self):
        if self.motor_name:
            entry = load_catalog(self.catalog_path)[self.motor_name]
            self._motor = with_stall_current(entry)
            for name, value in parameter_values(self._motor, MOTOR).items():
                setattr(self, name, value)
            missing = [p.name for p in MOTOR if getattr(entry, p.field) is None]
            if missing:
                basis = (" (I_stall = tau_stall / k1: the torque constant is the back-EMF constant "
                         "k1 = V_max / omega_max)" if "I_stall" in missing else "")
                self.log(f"motor {self.motor_name!r} has no {', '.join(missing)} in the catalog: taken as "
                         + ", ".join(f"{name} = {getattr(self, name):.6g}" for name in missing) + basis,
                         Fmi2Status.warning)
        else:
            self._motor = motor_from(vars(self))
        self.J_reflected = reflected_inertia(self._motor, self.N_g)
        self._drive = drive_from(vars(self))
        self._T_housing = self.T_winding = self.T_start

    def _drive_problems(self):
        """Efficiencies in (0, 1]; temperatures > 0; the limit, R_ref and thermal values >= 0 (0: none),
        the thermal values all four or none, and with R_ref; then R and k_t > 0 at T_start and at
        T_constants_max."""
        problems = self._require(("efficiency_forward", "efficiency_back"), lambda value: 0 < value <= 1, "in (0, 1]")
        problems += self.require_positive("T_ref", "T_start", "T_ambient")
        problems += self.require_nonnegative("current_limit", "R_ref", "T_constants_max", *THERMAL_NETWORK)
        given = [name for name in THERMAL_NETWORK if getattr(self, name) > 0]
        if given and (len(given) < len(THERMAL_NETWORK) or not self.R_ref > 0):
            missing = [name for name in ("R_ref", *THERMAL_NETWORK) if not getattr(self, name) > 0]
            problems.append(f"parameters {', '.join(given)} give a thermal network without {', '.join(missing)}: "
                            "give R_ref and all of R_th1, R_th2, tau_w1, tau_w2 > 0, or set them all to 0")
        return problems or [f"parameters: {problem}" for problem in drive_from(vars(self)).temperature_problems()]

    def _outputs_now(self):
        """The drive at the present inputs and winding temperature."""
        return drive(self.V_cmd, self.beta_dot, self._motor, self.N_g, self._drive, self.T_winding)

    def update_outputs(self):
        y = self._outputs_now()
        self.M_ox, self.current, self.omega_em, self.tau_em, self.V, self.current_demand, self.loss = (
            y.M_ox, y.current, y.omega_em, y.tau_em, y.V, y.current_demand, y.loss)

    def advance(self, current_time, step_size):
        """The thermal network over the step with the loss of the step's start held (exact)."""
        if self._drive.thermal:
            T_winding, T_housing = thermal_step(self.T_winding, self._T_housing, self._outputs_now().loss, step_size,
                                                self._drive)
            problems = self._drive.constant_problems(self._drive.constants_temperature(T_winding))
            if problems:
                raise StepDiscarded(f"the winding would reach T_winding = {T_winding!r} K, where "
                                    + "; ".join(problems) + "; nothing was integrated")
            self.T_winding, self._T_housing = T_winding, T_housing
        return True
