"""The drive of a sizing run, from the motor's datasheet and the sizing conditions (docs/sizing.md
"Thermal start and duty")."""

from __future__ import annotations

from cosim.catalog.load import Datasheet
from cosim.physics.params import DriveParams, MotorParams
from cosim.sizing.assessment import (
    THERMAL_KEYS,
    Conditions,
    allowed_winding_temperature,
    drive_current_limit,
    winding_resistance,
)


def sizing_drive(motor: MotorParams, sheet: Datasheet, conditions: Conditions) -> DriveParams:
    """The DriveParams of a sizing run [SI]: the drive's current limit (``drive_current_limit``), the
    gear efficiencies of the datasheet (1 where absent), the winding resistance at 25 C
    (``winding_resistance``) with copper's coefficient and the magnet's alpha_kt (0 where absent),
    the datasheet's thermal network, and the conditions' start and ambient temperatures; R and k_t
    follow the winding up to its allowed temperature (``allowed_winding_temperature``), where the
    winding check fails the run."""
    def value(name: str, absent: float | None = None) -> float | None:
        return absent if sheet.get(name) is None else sheet.get(name)

    return DriveParams(current_limit=drive_current_limit(motor, sheet, conditions)[0],
                       efficiency_forward=value("gear_efficiency_forward", 1.0),
                       efficiency_back=value("gear_efficiency_back", 1.0),
                       R_ref=winding_resistance(motor, sheet)[0], alpha_kt=value("alpha_kt", 0.0),
                       **{key: value(key) for key in THERMAL_KEYS},
                       T_start=conditions.T_start, T_ambient=conditions.T_ambient,
                       T_constants_max=allowed_winding_temperature(sheet, conditions)[0])
