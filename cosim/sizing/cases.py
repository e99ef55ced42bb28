"""Motor sizing cases: the paper burn with each motor and gear ratio, judged against its datasheet.

For one motor and gear ratio N_g: design K for that motor (``design``), run the paper's Section 4
burn (``paper_scenario``) with the motor, gear and K replaced and the voltage limit set to the
motor's V_max (``engines``), then judge it (``assessment``).
"""

from __future__ import annotations

import time
import traceback
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

from cosim.catalog.scenarios import paper_scenario
from cosim.physics.params import ControllerParams, MotorParams, Scenario
from cosim.reference.trajectory import Trajectory
from cosim.sizing.assessment import QUANTITIES, assess, failed_result, motor_notes
from cosim.sizing.design import design_gains
from cosim.sizing.engines import ENGINES, fmu_dir, run

GAINS = ("design", "paper")


@dataclass
class SizingRun:
    """One sizing case: the JSON-ready ``result`` and the run's trajectory (None if it failed)."""

    result: dict
    trajectory: Trajectory | None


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


def check(scenario: Scenario) -> list[str]:
    """Validate the scenario's parameters (ParameterError naming the bad ones); returns warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario.spacecraft.validate()
    scenario.motor.validate()
    scenario.controller.validate()
    return [str(w.message) for w in caught]


def size_one(motor: MotorParams, N_g: float, engine: str = "reference", reading: str = "couple-x",
             burn_time: float | None = None, method: str = "place", fmus: Path | None = None) -> SizingRun:
    """Design, run and assess one motor at gear ratio N_g; a failure of any step becomes a fail."""
    start = time.perf_counter()
    head = {"motor": motor.name, "gear_ratio": float(N_g), "engine": engine, "disturbance": reading}
    tr, K, poles = None, None, None
    try:
        base = paper_burn(reading, burn_time)
        design = design_gains(base.spacecraft, motor, N_g, base.controller.spin, method)
        K, poles = list(design.K), [[float(p.real), float(p.imag)] for p in design.poles]
        scenario = motor_scenario(base, motor, N_g, design.K)
        head["warnings"] = check(scenario)
        tr = run(scenario, engine, fmus)
        body = assess(tr, scenario)
        head["burn_time_s"] = scenario.T_b
    except Exception as err:  # noqa: BLE001 - every failure of a case is reported, never raised
        body = failed_result(motor, f"{type(err).__name__}: {err}")
        body["traceback"] = traceback.format_exc(limit=3)
    units = {q: unit for q, (_, _, unit) in QUANTITIES.items()}
    return SizingRun({**head, "K": K, "design": {"method": method, "poles": poles}, **body, "units": units,
                      "notes": motor_notes(motor), "elapsed_s": time.perf_counter() - start}, tr)


def size(motors: list[MotorParams], gears: list[float], engine: str = "reference", reading: str = "couple-x",
         burn_time: float | None = None, method: str = "place", progress=None) -> list[SizingRun]:
    """``size_one`` for every motor and gear (FMUs built once for the cosim engine).

    ``progress``, if given, is called with each finished SizingRun.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    fmus = fmu_dir() if engine == "cosim" else None
    runs = []
    for motor in motors:
        for N_g in gears:
            runs.append(size_one(motor, N_g, engine, reading, burn_time, method, fmus))
            if progress:
                progress(runs[-1])
    return runs
