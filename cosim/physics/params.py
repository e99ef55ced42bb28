"""Parameter sets, SI units throughout. Defaults are the paper's Section 4 values.

Geometry follows Eq 8 of the paper:
rho_so = [x_s, y_s, -z_s] is the vector from the body C.M. to the gimbal pivot o (body frame);
rho_no = [0, 0, z_n] is the vector from the nozzle C.M. to the pivot (nozzle frame), so the
nozzle C.M. sits z_n behind the pivot and the thrust F_T = [0, 0, F_T] (nozzle frame) pushes
towards +z_s. rho_nT (nozzle frame) is the thrust point relative to the nozzle C.M.; the paper
takes it as zero.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np


PAPER_DISTURBANCE_TORQUE = 12.64   # [N.m] Section 4: 4 cm thrust misalignment at 316 N


class ParameterError(ValueError):
    """A physical parameter is out of its valid range; the message names it and its value."""


class InertiaTriangleWarning(UserWarning):
    """An inertia tensor breaks the rigid-body triangle inequality (I_zz <= I_xx + I_yy)."""


@dataclass(frozen=True)
class SpacecraftParams:
    """Body, nozzle and thruster (paper Section 4; "m_s = 8 kg" read as the nozzle mass m_n)."""

    m_s: float = 150.0          # [kg] body mass
    m_n: float = 8.0            # [kg] nozzle mass
    I_s2: float = 10.0          # [kg.m2] body transverse inertia about its C.M.
    I_s1: float = 24.0          # [kg.m2] body axial (spin) inertia, 2.4 I_s2
    I_n2: float = 1.0           # [kg.m2] nozzle transverse inertia about its C.M.
    I_n1: float = 0.5           # [kg.m2] nozzle axial inertia, 0.5 I_n2
    z_s: float = 0.75           # [m] pivot o behind the body C.M. along -z_s
    z_n: float = 0.2            # [m] nozzle C.M. behind the pivot along -z_n
    x_s: float = 0.0            # [m] x of rho_so (body C.M. offset, Eq 8)
    y_s: float = 0.0            # [m] y of rho_so (body C.M. offset, Eq 8)
    F_T: float = 316.0          # [N] constant thrust along nozzle +z
    rho_nT: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] thrust point from nozzle C.M., nozzle frame
    tau_couple_B: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [N.m] external couple on the body, body frame
    J_drive: float = 0.0        # [kg.m2] drive inertia reflected to the beta axis, J_em N_g^2

    @property
    def m_total(self) -> float:
        """Total mass m_s + m_n [kg]."""
        return self.m_s + self.m_n

    @property
    def M(self) -> float:
        """Reduced mass m_s m_n / (m_s + m_n) [kg]; the paper's undefined M (see docs/paper-notes.md)."""
        return self.m_s * self.m_n / (self.m_s + self.m_n)

    @property
    def a_max(self) -> float:
        """Thrust acceleration F_T / (m_s + m_n) [m/s^2] (Eq 7)."""
        return self.F_T / self.m_total

    def validate(self, strict: bool = False) -> None:
        """Raise ParameterError for a non-physical value; warn (or raise if strict) on Eq 8 inertia.

        The published body inertia diag(10, 10, 24) breaks I_s1 <= 2 I_s2; it is accepted with an
        InertiaTriangleWarning unless ``strict``.
        """
        problems = [f"{f.name} = {getattr(self, f.name)!r}" for f in fields(self)
                    if not np.all(np.isfinite(getattr(self, f.name)))]
        for name in ("m_s", "m_n", "I_s2", "I_s1", "I_n2", "I_n1"):
            if getattr(self, name) <= 0:
                problems.append(f"{name} = {getattr(self, name)!r} must be > 0")
        for name in ("z_s", "z_n", "F_T", "J_drive"):
            if getattr(self, name) < 0:
                problems.append(f"{name} = {getattr(self, name)!r} must be >= 0")
        if problems:
            raise ParameterError("invalid spacecraft parameters: " + "; ".join(problems))
        for body, axial, transverse in (("body", self.I_s1, self.I_s2), ("nozzle", self.I_n1, self.I_n2)):
            if axial > 2 * transverse:
                message = (f"{body} inertia diag({transverse}, {transverse}, {axial}) kg.m2 breaks the "
                           f"rigid-body triangle inequality I_zz <= I_xx + I_yy")
                if strict:
                    raise ParameterError(message)
                warnings.warn(message, InertiaTriangleWarning, stacklevel=2)


@dataclass(frozen=True)
class MotorParams:
    """DC motor datasheet values in SI (Table 1 and Section 4). Optional values may be None."""

    name: str
    V_max: float                 # [V] rated (maximum) terminal voltage
    tau_stall: float             # [N.m] stall torque at V_max
    omega_max: float             # [rad/s] no-load speed at V_max
    mass: float                  # [kg]
    I_stall: float | None = None  # [A] stall current at V_max
    J_rotor: float | None = None  # [kg.m2] rotor inertia
    c_f: float | None = None     # [N.m.s/rad] viscous friction coefficient
    source: str = ""
    model: str = ""              # manufacturer's designation
    gearmotor: bool = False      # torque and speed are given at the motor's own gearbox output

    @property
    def k1(self) -> float:
        """Back-EMF constant V_max / omega_max [V.s/rad] (Eq 4)."""
        return self.V_max / self.omega_max

    @property
    def k2(self) -> float:
        """Torque per volt at stall, tau_stall / V_max [N.m/V] (Eq 4)."""
        return self.tau_stall / self.V_max

    @property
    def k_t(self) -> float | None:
        """Torque constant tau_stall / I_stall [N.m/A], None without a stall current."""
        return None if self.I_stall is None else self.tau_stall / self.I_stall

    def validate(self) -> None:
        """Raise ParameterError naming the motor and every non-positive or non-finite value."""
        problems = []
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("name", "source", "model", "gearmotor") or (value is None and f.default is None):
                continue
            if value is None or not math.isfinite(value) or value < 0 or (
                    value == 0 and f.name not in ("c_f", "J_rotor")):
                problems.append(f"{f.name} = {value!r}")
        if problems:
            raise ParameterError(f"motor {self.name!r}: invalid " + ", ".join(problems))


@dataclass(frozen=True)
class ControllerParams:
    """Voltage state feedback (Eq 11) and reaction-wheel feed-forward (Eq 12)."""

    K: tuple[float, ...] = (31.82, -131.44, -65.24, 18.32, 217.39, -0.37)  # [V/rad, V.s/rad] on X
    tau_Rm: float = 0.2          # [N.m] reaction-wheel torque limit
    gamma: float = 10.0          # [1/(N.m.s)] tanh gain of Eq 12 (not given in the paper)
    spin: float = 6.0            # [rad/s] nominal spin rate omega_bar_s used by Eq 12
    V_max: float = 18.0          # [V] command limit
    tau_d: tuple[float, float] = (0.0, 0.0)  # [N.m] known disturbance (tau_dx, tau_dy) for Eq 12
    disturbance: str = "known"   # "known": Eq 12 uses tau_d; "estimated": a disturbance observer
    observer_bandwidth: float = 2.0  # [rad/s] convergence rate of the disturbance estimate

    def validate(self) -> None:
        """Raise ParameterError on a non-finite gain or a non-positive limit."""
        problems = [f"K = {self.K!r}"] if len(self.K) != 6 or not np.all(np.isfinite(self.K)) else []
        for name in ("tau_Rm", "gamma", "spin", "V_max"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                problems.append(f"{name} = {value!r} must be > 0")
        if not np.all(np.isfinite(self.tau_d)):
            problems.append(f"tau_d = {self.tau_d!r}")
        if self.disturbance not in ("known", "estimated"):
            problems.append(f"disturbance = {self.disturbance!r} must be 'known' or 'estimated'")
        if not math.isfinite(self.observer_bandwidth) or self.observer_bandwidth <= 0:
            problems.append(f"observer_bandwidth = {self.observer_bandwidth!r} must be > 0")
        if problems:
            raise ParameterError("invalid controller parameters: " + "; ".join(problems))


@dataclass(frozen=True)
class InitialState:
    """Initial condition: attitude [rad], body rates [rad/s], gimbal [rad, rad/s], wheels [N.m.s]."""

    phi: float = 0.0
    theta: float = 0.0
    psi: float = 0.0
    omega_BN_B: tuple[float, float, float] = (0.0, 0.0, 6.0)
    beta: float = 0.0
    beta_dot: float = 0.0
    h_rw: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs."""

    spacecraft: SpacecraftParams = field(default_factory=SpacecraftParams)
    motor: MotorParams | None = None
    N_g: float = 10.0            # [-] gear ratio, motor speed / gimbal rate
    controller: ControllerParams = field(default_factory=ControllerParams)
    initial: InitialState = field(default_factory=InitialState)
    T_b: float = 50.0            # [s] burn time (run length)
    delta_v_d: float = 100.0     # [m/s] desired velocity change
