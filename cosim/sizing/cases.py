"""Motor sizing cases: the paper burn with each motor and gear ratio under a misalignment, judged
against the motor's datasheet and the drive.

For one motor and gear ratio N_g: complete the Table 1 motor from its datasheet
(``completed_motor``), design K for it at the ignition mass properties (``design``), run the
paper's Section 4 burn with the misalignment applied as ``SizingCase.disturbance`` in each
direction of ``DIRECTIONS_DEG`` (or the one given) at the ignition or burnout mass properties
(``engines``), judge every run (``assessment``) and keep the worst direction.
"""

from __future__ import annotations

import time
import traceback
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cosim.catalog.load import ZERO_CELSIUS, Datasheet, completed_motor
from cosim.catalog.scenarios import CORNERS, DISTURBANCES, mass_corner, misalignment, paper_scenario
from cosim.physics.params import ControllerParams, MotorParams, Scenario
from cosim.physics.spacecraft import offset_disturbance
from cosim.reference.trajectory import Trajectory
from cosim.sizing.assessment import CHECKS, PEAKS, Conditions, assess, failed_result, motor_notes
from cosim.sizing.design import design_gains
from cosim.sizing.engines import ENGINES, fmu_dir, run

GAINS = ("design", "paper")
#: Directions searched for the worst one [deg, body x-y, 0 = +x_s]. A rotation by 180 deg about
#: the spin axis maps the vehicle onto itself with the gimbal axis reversed (beta -> -beta, V -> -V),
#: so direction a + 180 gives the same magnitudes as a (tested), and 0-150 deg covers all.
DIRECTIONS_DEG = (0.0, 30.0, 60.0, 90.0, 120.0, 150.0)
PAPER_BURN_S = Scenario().T_b     # [s] the burn whose propellant is gone at burnout


@dataclass(frozen=True)
class SizingCase:
    """What a motor is sized for: the misalignment, its direction (None: the worst of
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


def case_scenario(motor: MotorParams, N_g: float, case: SizingCase, direction_deg: float) -> Scenario:
    """The scenario of one case and direction: the misalignment set at ignition geometry, then the
    mass corner; K designed for the motor and gear at the ignition properties and held; Eq 12 fed
    with the true disturbance of the run's geometry."""
    base = paper_burn(burn_time=case.burn_time)
    K = design_gains(base.spacecraft, motor, N_g, base.controller.spin, case.method).K
    sc = misalignment(base.spacecraft, case.disturbance, direction_deg)
    sc = mass_corner(sc, case.corner, PAPER_BURN_S)
    base = replace(base, spacecraft=sc, controller=replace(base.controller, tau_d=offset_disturbance(sc)))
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


def _one_direction(motor: MotorParams, sheet: Datasheet, N_g: float, case: SizingCase, direction: float,
                   conditions: Conditions, engine: str, fmus: Path | None) -> tuple[dict, Trajectory | None]:
    head, tr = {}, None
    try:
        scenario = case_scenario(motor, N_g, case, direction)
        head["K"] = list(scenario.controller.K)
        head["warnings"] = check(scenario)
        tr = run(scenario, engine, fmus)
        body = assess(tr, scenario, sheet, conditions)
        head["burn_time_s"] = scenario.T_b
    except Exception as err:  # noqa: BLE001 - every failure of a case is reported, never raised
        body = failed_result(f"{type(err).__name__}: {err}")
        body["traceback"] = traceback.format_exc(limit=3)
    return {**head, **body}, tr


def size_one(motor: MotorParams, N_g: float, case: SizingCase | None = None, sheet: Datasheet | None = None,
             conditions: Conditions | None = None, engine: str = "reference", fmus: Path | None = None) -> SizingRun:
    """Complete, design, run and assess one motor at gear ratio N_g in the case's worst direction.

    A failure of any step is a "fail" result naming it, never an exception.
    """
    start = time.perf_counter()
    case, sheet, conditions = case or SizingCase(), sheet or Datasheet(), conditions or Conditions()
    case.validate()
    conditions.validate()
    completed, filled = completed_motor(motor, sheet)
    directions = DIRECTIONS_DEG if case.direction_deg is None else (float(case.direction_deg),)
    searched = [(d, *_one_direction(completed, sheet, N_g, case, d, conditions, engine, fmus)) for d in directions]
    direction, body, tr = max(searched, key=lambda item: severity(item[1]))
    design = design_gains(paper_burn().spacecraft, completed, N_g, Scenario().controller.spin, case.method) \
        if body.get("K") else None
    winding = body.pop("_winding_temperature")
    for _, other, _ in searched:
        other.pop("_winding_temperature", None)
    result = {
        "motor": motor.name, "mass_kg": motor.mass, "gear_ratio": float(N_g), "engine": engine,
        "disturbance": case.disturbance, "direction_deg": direction, "corner": case.corner,
        "direction_search": [{"direction_deg": d, "verdict": r["verdict"],
                              "smallest_margin": min((m for m in r["margins"].values() if m is not None),
                                                     default=None)} for d, r, _ in searched],
        "design": {"method": case.method,
                   "poles": None if design is None else [[float(p.real), float(p.imag)] for p in design.poles]},
        "conditions": {"current_limit_A": conditions.current_limit,
                       "ambient_C": conditions.T_ambient - ZERO_CELSIUS,
                       "winding_limit_C": None if conditions.T_winding_max is None
                       else conditions.T_winding_max - ZERO_CELSIUS},
        **body, "units": {**{q: u for q, (_, u) in PEAKS.items()}, **{f"check {c}": u for c, u in CHECKS.items()}},
        "notes": motor_notes(completed, sheet, filled), "elapsed_s": time.perf_counter() - start}
    return SizingRun(result, tr, winding)


def size(motors: list[MotorParams], gears: list[float], sheets: dict[str, Datasheet] | None = None,
         case: SizingCase | None = None, conditions: Conditions | None = None, engine: str = "reference",
         progress=None) -> list[SizingRun]:
    """``size_one`` for every motor and gear (FMUs built once for the cosim engine).

    ``sheets`` maps motor names to datasheets (missing: none). ``progress``, if given, is called
    with each finished SizingRun.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    fmus = fmu_dir() if engine == "cosim" else None
    runs = []
    for motor in motors:
        for N_g in gears:
            runs.append(size_one(motor, N_g, case, (sheets or {}).get(motor.name), conditions, engine, fmus))
            if progress:
                progress(runs[-1])
    return runs
