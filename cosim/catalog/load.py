"""Load the motor catalog (TOML, unit-suffixed keys) into SI ``MotorParams``.

This is the only place where catalog units are converted: g.cm2 -> kg.m2, mN.m -> N.m.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from cosim.physics.errors import CosimError
from cosim.physics.params import MotorParams

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

CATALOG_PATH = Path(__file__).with_name("motors.toml")
PAPER_MOTOR = "FAULHABER_3890_CR"   # the motor of the paper's Section 4
REQUIRED = ("mass_kg", "stall_torque_Nm", "no_load_speed_rad_s", "voltage_V")
OPTIONAL = ("stall_current_A", "rotor_inertia_gcm2", "friction_torque_mNm")
GCM2 = 1e-7   # [kg.m2 per g.cm2]
MNM = 1e-3    # [N.m per mN.m]


class CatalogError(CosimError, ValueError):
    """A catalog entry is missing, misnamed or out of range; lists every problem found."""


def _checked(name: str, entry: dict) -> list[str]:
    problems = [f"motor {name!r}: missing {key}" for key in REQUIRED if key not in entry]
    unknown = set(entry) - set(REQUIRED) - set(OPTIONAL) - {"model", "source", "gearmotor"}
    problems += [f"motor {name!r}: unknown field {key}" for key in sorted(unknown)]
    if not isinstance(entry.get("gearmotor", False), bool):
        problems.append(f"motor {name!r}: gearmotor = {entry['gearmotor']!r} must be true or false")
    for key in REQUIRED + OPTIONAL:
        value = entry.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            problems.append(f"motor {name!r}: {key} = {value!r} is not a number")
        elif value < 0 or (value == 0 and key != "friction_torque_mNm"):
            problems.append(f"motor {name!r}: {key} = {value!r} must be positive")
    return problems


def _to_si(name: str, entry: dict) -> MotorParams:
    friction = entry.get("friction_torque_mNm")
    inertia = entry.get("rotor_inertia_gcm2")
    return MotorParams(
        name=name,
        V_max=float(entry["voltage_V"]),
        tau_stall=float(entry["stall_torque_Nm"]),
        omega_max=float(entry["no_load_speed_rad_s"]),
        mass=float(entry["mass_kg"]),
        I_stall=None if "stall_current_A" not in entry else float(entry["stall_current_A"]),
        J_rotor=None if inertia is None else inertia * GCM2,
        c_f=None if friction is None else friction * MNM / entry["no_load_speed_rad_s"],
        source=str(entry.get("source", "")),
        model=str(entry.get("model", name)),
        gearmotor=entry.get("gearmotor", False),
    )


def read_toml(path: str | Path, what: str, error: type[Exception]) -> dict:
    """The parsed TOML file ``path``; a missing or malformed file raises ``error`` naming ``what``."""
    try:
        return tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except tomllib.TOMLDecodeError as err:
        raise error(f"{what} {path} is not valid TOML: {err}") from None


def load_catalog(path: str | Path = CATALOG_PATH) -> dict[str, MotorParams]:
    """All motors of a catalog file, by name, in SI. Raises CatalogError listing every problem."""
    path = Path(path)
    data = read_toml(path, "motor catalog", CatalogError)
    problems = [p for name, entry in data.items() for p in _checked(name, entry)]
    if problems:
        raise CatalogError(f"{path}: " + "; ".join(problems))
    return {name: _to_si(name, entry) for name, entry in data.items()}


def load_motor(name: str, path: str | Path = CATALOG_PATH) -> MotorParams:
    """One motor by catalog name, in SI."""
    catalog = load_catalog(path)
    if name not in catalog:
        raise CatalogError(f"no motor {name!r} in {path}; known: {', '.join(catalog)}")
    return catalog[name]
