"""Parameter sets, SI units throughout. Defaults are the paper's Section 4 values.

Geometry follows Eq 8 of the paper:
rho_so = [x_s, y_s, -z_s] is the vector from the body C.M. to the gimbal pivot o (body frame);
rho_no = [0, 0, z_n] is the vector from the nozzle C.M. to the pivot (nozzle frame), so the
nozzle C.M. sits z_n behind the pivot and the thrust F_T = [0, 0, F_T] (nozzle frame) pushes
towards +z_s. rho_nT (nozzle frame) is the thrust point relative to the nozzle C.M.; the paper
takes it as zero. thrust_dir_xy tilts the thrust from nozzle +z (a thrust-line angle error); the
paper's is zero.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

import numpy as np

from cosim.physics.elementwise import minimum
from cosim.physics.errors import CosimError

PAPER_DISTURBANCE_TORQUE = 12.64   # [N.m] Section 4: 4 cm thrust misalignment at 316 N
PAPER_SPIN = 6.0                   # [rad/s] Section 4: initial and nominal spin rate
ALPHA_COPPER = 0.00393             # [1/K] temperature coefficient of copper resistance near 20-25 deg C
T_REFERENCE = 298.15               # [K] temperature of datasheet resistances and constants (25 deg C)


class ParameterError(CosimError, ValueError):
    """A physical parameter is out of its valid range; the message names it and its value."""


class InertiaTriangleWarning(UserWarning):
    """An inertia tensor breaks the rigid-body triangle inequality (I_zz <= I_xx + I_yy)."""


#: ``quantity`` default of a field that has none (it must be given).
REQUIRED = MISSING


#: The ``dataclasses.field`` metadata key of a field's ``Quantity``.
QUANTITY = "quantity"


@dataclass(frozen=True)
class Quantity:
    """What a dataclass field declares (``quantity``): its unit, meaning and FMU variable name(s).

    For a tuple-valued field, ``fmi`` is a tuple of one name per element, and ``unit`` or
    ``description`` are such tuples where they differ per element. ``absent`` is the value an FMU
    parameter takes when an optional field is None.
    """

    unit: str | tuple[str, ...]
    description: str | tuple[str, ...]
    fmi: str | tuple[str, ...] | None = None
    absent: float | None = None

    def element(self, index: int | None) -> tuple[str, str, str]:
        """(FMU name, unit, description) of element ``index`` of a tuple field, or of a scalar (None)."""
        return tuple(value if isinstance(value, str) or index is None else value[index]
                     for value in (self.fmi, self.unit, self.description))

    def mismatches(self, default: Any) -> list[str]:
        """What does not fit a field whose default is ``default``: a tuple default needs one FMU name
        (and one unit and description, where these are tuples) per element, a scalar one names."""
        elements = len(default) if isinstance(default, tuple) else None
        problems = []
        for what in ("fmi", "unit", "description"):
            value = getattr(self, what)
            if isinstance(value, tuple) and elements is None:
                problems.append(f"{what} has {len(value)} entries but the default {default!r} is no tuple")
            elif isinstance(value, tuple) and len(value) != elements:
                problems.append(f"{what} has {len(value)} entries for the {elements} elements of {default!r}")
            elif what == "fmi" and isinstance(value, str) and elements is not None:
                problems.append(f"fmi is the one name {value!r} for the {elements} elements of {default!r}")
            elif not (isinstance(value, (str, tuple)) or (what == "fmi" and value is None)):
                problems.append(f"{what} = {value!r} is neither a str nor a tuple")
        return problems


def quantity(default, unit, description, fmi=None, absent=None):
    """A dataclass field that declares its unit and meaning, and its FMU variable name(s) (a
    ``Quantity``, checked against the default by ``checked_quantities``). ``cosim.fmi.interfaces``
    builds the FMUs' parameters from these declarations, so each name, unit and default is written
    here only.
    """
    return field(default=default, metadata={QUANTITY: Quantity(unit, description, fmi, absent)})


def checked_quantities(cls: type) -> type:
    """Class decorator above ``@dataclass``: TypeError naming the field whose ``quantity``
    declaration does not fit its default (``Quantity.mismatches``), when the class is defined."""
    for f in fields(cls):
        declared = f.metadata.get(QUANTITY)
        problems = [] if declared is None else declared.mismatches(f.default)
        if problems:
            raise TypeError(f"{cls.__name__}.{f.name}: " + "; ".join(problems))
    return cls


@checked_quantities
@dataclass(frozen=True)
class SpacecraftParams:
    """Body, nozzle and thruster (paper Section 4; "m_s = 8 kg" read as the nozzle mass m_n)."""

    m_s: float = quantity(150.0, "kg", "body mass", "m_s")
    m_n: float = quantity(8.0, "kg", "nozzle mass", "m_n")
    I_s1: float = quantity(24.0, "kg.m2", "body axial (spin) inertia about its C.M., 2.4 I_s2", "I_s1")
    I_s2: float = quantity(10.0, "kg.m2", "body transverse inertia about its C.M.", "I_s2")
    I_n1: float = quantity(0.5, "kg.m2", "nozzle axial inertia about its C.M., 0.5 I_n2", "I_n1")
    I_n2: float = quantity(1.0, "kg.m2", "nozzle transverse inertia about its C.M.", "I_n2")
    z_s: float = quantity(0.75, "m", "pivot behind the body C.M. along -z_s (Eq 8)", "z_s")
    z_n: float = quantity(0.2, "m", "nozzle C.M. behind the pivot along -z_n (Eq 8)", "z_n")
    x_s: float = quantity(0.0, "m", "x of rho_so, body C.M. offset (Eq 8)", "x_s")
    y_s: float = quantity(0.0, "m", "y of rho_so, body C.M. offset (Eq 8)", "y_s")
    F_T: float = quantity(316.0, "N", "thrust along nozzle +z while t < T_b", "F_T")
    rho_nT: tuple[float, float, float] = quantity(
        (0.0, 0.0, 0.0), "m", tuple(f"thrust point from the nozzle C.M., nozzle {a}" for a in "xyz"),
        ("rho_nT_x", "rho_nT_y", "rho_nT_z"))
    thrust_dir_xy: tuple[float, float] = quantity(
        (0.0, 0.0), "1", tuple(f"thrust direction, nozzle {a} component of its unit vector (thrust-line angle "
                               "error; z = sqrt(1 - x^2 - y^2))" for a in "xy"),
        ("thrust_dir_x", "thrust_dir_y"))
    tau_couple_B: tuple[float, float, float] = quantity(
        (0.0, 0.0, 0.0), "N.m", tuple(f"external couple on the body, body {a}" for a in "xyz"),
        ("tau_couple_x", "tau_couple_y", "tau_couple_z"))
    J_drive: float = quantity(0.0, "kg.m2", "drive inertia on the beta axis, J_em N_g^2: bind to the "
                              "motor's J_reflected", "J_drive")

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
        if not sum(c * c for c in self.thrust_dir_xy) < 1.0:
            problems.append(f"thrust_dir_xy = {self.thrust_dir_xy!r} must have x^2 + y^2 < 1")
        if problems:
            raise ParameterError("invalid spacecraft parameters: " + "; ".join(problems))
        for body, axial, transverse in (("body", self.I_s1, self.I_s2), ("nozzle", self.I_n1, self.I_n2)):
            if axial > 2 * transverse:
                message = (f"{body} inertia diag({transverse}, {transverse}, {axial}) kg.m2 breaks the "
                           f"rigid-body triangle inequality I_zz <= I_xx + I_yy")
                if strict:
                    raise ParameterError(message)
                warnings.warn(message, InertiaTriangleWarning, stacklevel=2)


@checked_quantities
@dataclass(frozen=True)
class SolidMotorParams:
    """The spacecraft's solid rocket motor, for the mass properties at burnout (not in the paper).

    The propellant burned is F_T T_b / (Isp g0); it is taken as a solid sphere of propellant on the
    spin axis, ``grain_offset`` aft of the body C.M. (towards the pivot), so that burning it moves
    the body C.M. forward and lowers its inertia. Isp is the issue's 285 s; the density is that
    of an AP/HTPB composite; the offset puts the grain's centre one grain radius and a case
    wall ahead of the pivot (0.75 m aft of the body C.M.).
    """

    Isp: float = quantity(285.0, "s", "specific impulse")
    propellant_density: float = quantity(1800.0, "kg/m3", "propellant density")
    grain_offset: float = quantity(0.65, "m", "propellant C.M. aft of the body C.M. along -z_s")


@checked_quantities
@dataclass(frozen=True)
class MotorParams:
    """DC motor datasheet values in SI (Table 1 and Section 4). Optional values may be None."""

    name: str
    V_max: float = quantity(REQUIRED, "V", "rated voltage; the applied voltage is limited to +-V_max", "V_max")
    tau_stall: float = quantity(REQUIRED, "N.m", "stall torque at V_max", "tau_stall")
    omega_max: float = quantity(REQUIRED, "rad/s", "no-load speed at V_max", "omega_max")
    mass: float = quantity(REQUIRED, "kg", "motor mass")
    I_stall: float | None = quantity(None, "A", "stall current at V_max", "I_stall")
    J_rotor: float | None = quantity(None, "kg.m2", "rotor inertia J_em", "J_rotor", absent=0.0)
    c_f: float | None = quantity(None, "N.m.s/rad", "viscous friction coefficient", "c_f", absent=0.0)
    source: str = ""
    model: str = ""              # manufacturer's designation
    gearmotor: bool = False      # torque and speed are given at the motor's own gearbox output

    #: The fields that name and cite the motor: no equation reads them
    LABELS = ("name", "source", "model")
    #: The optional values the equations read as 0 when None (and that may be 0)
    ZERO_IF_NONE = ("J_rotor", "c_f")

    def physical(self, name: str):
        """Field ``name`` as the equations read it: 0.0 for a None of ZERO_IF_NONE, else its value."""
        value = getattr(self, name)
        return 0.0 if value is None and name in self.ZERO_IF_NONE else value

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
            if f.name in (*self.LABELS, "gearmotor") or (value is None and f.default is None):
                continue
            if value is None or not math.isfinite(value) or value < 0 or (
                    value == 0 and f.name not in self.ZERO_IF_NONE):
                problems.append(f"{f.name} = {value!r}")
        if problems:
            raise ParameterError(f"motor {self.name!r}: invalid " + ", ".join(problems))


#: The DriveParams fields of the two-node thermal network (with R_ref: ``DriveParams.thermal``).
THERMAL_NETWORK = ("R_th1", "R_th2", "tau_w1", "tau_w2")


#: FMU value of an optional DriveParams field that is None: 0 (a limit, resistance or thermal value of 0 is none).
DRIVE_ABSENT = 0.0


@checked_quantities
@dataclass(frozen=True)
class DriveParams:
    """The drive and gearhead around the motor line (docs/physics.md "Drive in the loop").

    The defaults are the paper's model: no current limit, a lossless gear, constant R and k_t, no
    thermal network. With ``R_ref`` the motor constants follow the winding temperature T:
    R(T) = R_ref (1 + alpha_R (T - T_ref)), k_t(T) = k_t (1 + alpha_kt (T - T_ref)). With R_ref and
    the four thermal values (``thermal``) the winding and housing temperatures are states of the
    two-node network of ``cosim.physics.thermal``, both starting at T_start. With T_constants_max
    (e.g. the winding's allowed temperature) R and k_t follow T only up to it: beyond, the
    datasheet's coefficients say nothing (a linear k_t(T) reaches 0 at 1 / -alpha_kt above T_ref).
    """

    current_limit: float | None = quantity(None, "A", "drive current limit, |I| saturates here (0: no limit)",
                                           "current_limit", absent=DRIVE_ABSENT)
    efficiency_forward: float = quantity(1.0, "1", "gear efficiency, motor driving the load", "efficiency_forward")
    efficiency_back: float = quantity(1.0, "1", "gear efficiency, load back-driving the motor", "efficiency_back")
    R_ref: float | None = quantity(None, "Ohm", "winding resistance at T_ref (0: no temperature model)", "R_ref",
                                   absent=DRIVE_ABSENT)
    alpha_R: float = quantity(ALPHA_COPPER, "1/K", "temperature coefficient of the winding resistance", "alpha_R")
    alpha_kt: float = quantity(0.0, "1/K", "temperature coefficient of the torque constant", "alpha_kt")
    T_ref: float = quantity(T_REFERENCE, "K", "temperature of R_ref and of the motor line's k_t", "T_ref")
    R_th1: float | None = quantity(None, "K/W", "thermal resistance winding to housing (0: none)", "R_th1",
                                   absent=DRIVE_ABSENT)
    R_th2: float | None = quantity(None, "K/W", "thermal resistance housing to ambient (0: none)", "R_th2",
                                   absent=DRIVE_ABSENT)
    tau_w1: float | None = quantity(None, "s", "thermal time constant of the winding (0: none)", "tau_w1",
                                    absent=DRIVE_ABSENT)
    tau_w2: float | None = quantity(None, "s", "thermal time constant of the motor (0: none)", "tau_w2",
                                    absent=DRIVE_ABSENT)
    T_start: float = quantity(T_REFERENCE, "K", "winding and housing temperature at t = 0", "T_start")
    T_ambient: float = quantity(T_REFERENCE, "K", "ambient of the housing", "T_ambient")
    T_constants_max: float | None = quantity(
        None, "K", "winding temperature above which R and k_t stay at their values there (0: no such limit)",
        "T_constants_max", absent=DRIVE_ABSENT)

    @property
    def thermal(self) -> bool:
        """R_ref and the four thermal values R_th1, R_th2, tau_w1, tau_w2 are all given."""
        return all(getattr(self, name) is not None for name in ("R_ref",) + THERMAL_NETWORK)

    def validate(self) -> None:
        """Raise ParameterError naming every value out of range: a limit, resistance or thermal value
        not > 0, an efficiency outside (0, 1], a temperature not > 0, a coefficient not finite; then
        R or k_t not > 0 at T_start or T_constants_max (``temperature_problems``)."""
        problems = []
        for name in ("current_limit", "R_ref", "T_constants_max") + THERMAL_NETWORK:
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                problems.append(f"{name} = {value!r} must be > 0 (or absent)")
        for name in ("efficiency_forward", "efficiency_back"):
            if not 0 < getattr(self, name) <= 1:
                problems.append(f"{name} = {getattr(self, name)!r} must be in (0, 1]")
        for name in ("T_ref", "T_start", "T_ambient"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                problems.append(f"{name} = {getattr(self, name)!r} K must be > 0")
        for name in ("alpha_R", "alpha_kt"):
            if not math.isfinite(getattr(self, name)):
                problems.append(f"{name} = {getattr(self, name)!r} 1/K must be finite")
        problems = problems or self.temperature_problems()
        if problems:
            raise ParameterError("invalid drive parameters: " + "; ".join(problems))

    def constants_temperature(self, T_winding):
        """The winding temperature [K] that R and k_t follow: T_winding [K], held at T_constants_max
        above it (None: no hold); array-generic."""
        return T_winding if self.T_constants_max is None else minimum(T_winding, self.T_constants_max)

    def temperature_problems(self) -> list[str]:
        """What makes R or k_t not > 0 at the temperatures they follow first and last: at T_start
        and at T_constants_max (``constants_temperature``, ``constant_problems``)."""
        held = (self.T_start,) if self.T_constants_max is None else (self.T_start, self.T_constants_max)
        return [problem for T in dict.fromkeys(map(self.constants_temperature, held))
                for problem in self.constant_problems(T)]

    def constant_problems(self, T: float) -> list[str]:
        """What makes R(T) or k_t(T) not > 0 at winding temperature T [K] (only with R_ref: the
        temperature model); empty when both are positive."""
        if self.R_ref is None:
            return []
        return [f"{what} (1 + {name} (T - T_ref)) is not > 0 at T = {T!r} K ({name} = {alpha!r} 1/K, "
                f"T_ref = {self.T_ref!r} K)"
                for what, name, alpha in (("R(T) = R_ref", "alpha_R", self.alpha_R),
                                          ("k_t(T) = k_t", "alpha_kt", self.alpha_kt))
                if not 1.0 + alpha * (T - self.T_ref) > 0]


@checked_quantities
@dataclass(frozen=True)
class ControllerParams:
    """Voltage state feedback (Eq 11) and reaction-wheel feed-forward (Eq 12)."""

    K: tuple[float, ...] = quantity(
        (31.82, -131.44, -65.24, 18.32, 217.39, -0.37),
        ("V/rad", "V/rad", "V.s/rad", "V.s/rad", "V/rad", "V.s/rad"),
        tuple(f"Eq 11 gain on {x}" for x in ("phi", "theta", "omega_x", "omega_y", "beta", "beta_dot")),
        ("K_phi", "K_theta", "K_omega_x", "K_omega_y", "K_beta", "K_beta_dot"))
    tau_Rm: float = quantity(0.2, "N.m", "reaction-wheel torque limit (Eq 12)", "tau_Rm")
    gamma: float = quantity(10.0, "1/(N.m.s)", "tanh gain of Eq 12 (not given in the paper)", "gamma")
    spin: float = quantity(PAPER_SPIN, "rad/s", "nominal spin rate used by Eq 12", "spin")
    V_max: float = quantity(18.0, "V", "voltage command limit", "V_max")
    tau_d: tuple[float, float] = quantity(
        (0.0, 0.0), "N.m", tuple(f"known disturbance about body {a} used by Eq 12" for a in "xy"),
        ("tau_dx", "tau_dy"))
    disturbance: str = "known"   # "known": Eq 12 uses tau_d; "estimated": a disturbance observer
    observer_bandwidth: float = quantity(2.0, "rad/s", "convergence rate of the disturbance estimate")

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


@checked_quantities
@dataclass(frozen=True)
class InitialState:
    """Initial condition: attitude [rad], body rates [rad/s], gimbal [rad, rad/s], wheels [N.m.s]."""

    phi: float = quantity(0.0, "rad", "initial 3-2-1 Euler angle phi", "phi0")
    theta: float = quantity(0.0, "rad", "initial 3-2-1 Euler angle theta", "theta0")
    psi: float = quantity(0.0, "rad", "initial 3-2-1 Euler angle psi", "psi0")
    omega_BN_B: tuple[float, float, float] = quantity(
        (0.0, 0.0, PAPER_SPIN), "rad/s",
        ("initial body rate about x", "initial body rate about y", "initial spin rate about z"),
        ("omega_x0", "omega_y0", "omega_z0"))
    beta: float = quantity(0.0, "rad", "initial gimbal angle", "beta0")
    beta_dot: float = quantity(0.0, "rad/s", "initial gimbal rate", "beta_dot0")
    h_rw: tuple[float, float] = quantity(
        (0.0, 0.0), "N.m.s", tuple(f"initial wheel momentum about body {a}" for a in "xy"), ("h_rx0", "h_ry0"))


@checked_quantities
@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs."""

    spacecraft: SpacecraftParams = field(default_factory=SpacecraftParams)
    motor: MotorParams | None = None
    N_g: float = quantity(10.0, "1", "gear ratio, motor speed / gimbal rate", "N_g")
    controller: ControllerParams = field(default_factory=ControllerParams)
    initial: InitialState = field(default_factory=InitialState)
    T_b: float = quantity(50.0, "s", "burn time: thrust F_T for t < T_b, 0 after", "T_b")
    delta_v_d: float = quantity(100.0, "m/s", "desired velocity change")
    drive: DriveParams = field(default_factory=DriveParams)
