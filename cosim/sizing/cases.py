"""Motor sizing cases: the paper burn with each motor and gear ratio under a misalignment, judged
against the motor's datasheet and the drive.

A case (``SizingCase``) is a disturbance kind, its direction (or the worst, searched by
``envelope``), a mass corner, a burn length and a gain design method; ``case_scenario`` builds the
run of one motor, gear ratio N_g, case and direction; ``severity`` orders the judged runs.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from cosim.catalog.scenarios import CORNERS, DISTURBANCES, mass_corner, misalignment, paper_scenario
from cosim.physics.params import ControllerParams, DriveParams, MotorParams, Scenario
from cosim.physics.spacecraft import offset_disturbance
from cosim.reference.trajectory import Trajectory
from cosim.sizing.design import design_gains

GAINS = ("design", "paper")
#: The grid of the search for the worst direction [deg, body x-y, 0 = +x_s], refined at its local
#: peaks (``envelope.DirectionSearch``). A rotation by 180 deg about the spin axis maps the vehicle
#: onto itself with the gimbal axis reversed (beta -> -beta, V -> -V), so direction a + 180 gives the
#: same magnitudes as a (tested), and 0-170 deg covers all.
DIRECTIONS_DEG = tuple(float(d) for d in range(0, 180, 10))
PAPER_BURN_S = Scenario().T_b     # [s] the burn whose propellant is gone at burnout


@dataclass(frozen=True)
class SizingCase:
    """What a motor is sized for: the misalignment, its direction (None: the worst, searched from
    DIRECTIONS_DEG), the mass properties, the burn length [s] (None: the paper's; the thrust stays
    316 N) and the gain design method."""

    disturbance: str = "couple"
    direction_deg: float | None = None
    corner: str = "ignition"
    burn_time: float | None = None
    method: str = "place"

    def validate(self) -> None:
        """Raise ValueError naming a bad field."""
        if self.disturbance not in DISTURBANCES:
            raise ValueError(f"unknown disturbance {self.disturbance!r}; choose one of {', '.join(DISTURBANCES)}")
        if self.corner not in CORNERS:
            raise ValueError(f"unknown mass corner {self.corner!r}; choose one of {', '.join(CORNERS)}")
        if self.burn_time is not None and not self.burn_time > 0:
            raise ValueError(f"burn time {self.burn_time!r} s must be > 0")


@dataclass
class SizingRun:
    """One sizing case: the JSON-ready ``result``, the trajectory of its worst direction and the
    winding temperature over it [K] (None if the run failed or no transient model applies)."""

    result: dict
    trajectory: Trajectory | None
    winding_temperature: np.ndarray | None = None


def motor_scenario(base: Scenario, motor: MotorParams, N_g: float, gains: str | tuple = "design",
                   method: str = "place") -> Scenario:
    """``base`` with the motor, gear ratio N_g [-], gains and the motor's V_max [V] as voltage limit.

    ``gains``: "design" (``design_gains`` for this motor and gear at the controller's spin, with
    ``method``), "paper" (ControllerParams().K) or six numbers [V/rad, V.s/rad].
    """
    if gains == "design":
        K = design_gains(base.spacecraft, motor, N_g, base.controller.spin, method).K
    elif gains == "paper":
        K = ControllerParams().K
    elif isinstance(gains, str):
        raise ValueError(f"unknown gains {gains!r}; choose one of {', '.join(GAINS)} or give six numbers")
    else:
        K = tuple(float(k) for k in gains)
    return replace(base, motor=motor, N_g=float(N_g),
                   controller=replace(base.controller, K=K, V_max=motor.V_max))


def paper_burn(reading: str = "couple-x", burn_time: float | None = None) -> Scenario:
    """The paper scenario for ``reading``; ``burn_time`` [s] shortens the run only (thrust stays 316 N)."""
    base = paper_scenario(reading)
    if burn_time is None:
        return base
    if not burn_time > 0:
        raise ValueError(f"burn time {burn_time!r} s must be > 0")
    return replace(base, T_b=float(burn_time))


def case_scenario(motor: MotorParams, N_g: float, case: SizingCase, direction_deg: float,
                  K: tuple | None = None, drive: DriveParams | None = None) -> Scenario:
    """The scenario of one case and direction [deg]: the misalignment set at ignition geometry, then
    the mass corner; K [V/rad, V.s/rad] (default: designed for the motor and gear at the ignition
    properties) held; Eq 12 fed with the true disturbance of the run's geometry; ``drive`` simulated
    (default: the paper's, all off)."""
    base = paper_burn(burn_time=case.burn_time)
    if K is None:
        K = design_gains(base.spacecraft, motor, N_g, base.controller.spin, case.method).K
    sc = misalignment(base.spacecraft, case.disturbance, direction_deg)
    sc = mass_corner(sc, case.corner, PAPER_BURN_S)
    base = replace(base, spacecraft=sc, controller=replace(base.controller, tau_d=offset_disturbance(sc)),
                   drive=drive or DriveParams())
    return motor_scenario(base, motor, N_g, K)


def check(scenario: Scenario) -> list[str]:
    """Validate the scenario's parameters (ParameterError naming the bad ones); returns warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario.spacecraft.validate()
    scenario.motor.validate()
    scenario.controller.validate()
    return [str(w.message) for w in caught]


def severity(result: dict) -> tuple:
    """Sort key, larger = worse: failed first, then the smallest margin of the checks that ran."""
    known = [m for m in result["margins"].values() if m is not None]
    return (result["verdict"] == "fail", -min(known, default=float("inf")))
