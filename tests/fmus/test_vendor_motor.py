"""Tests of the C gearmotor FMU (fmus/vendor_motor_c, built by cosim.tools.vendor_build).

The FMU is native code, so it runs in this process through fmpy (no interpreter isolation is
needed, unlike the pythonfmu FMUs). It is built once per module.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import zipfile
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CoSimulation,
    fmi2Error,
    fmi2OK,
    fmi2Warning,
    free,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

from cosim.catalog.load import load_motor
from cosim.fmi.units import si_exponents
from cosim.physics.gimbal_motor import drive, reflected_inertia
from cosim.tools.sources import Sources
from cosim.tools.vendor_build import VendorBuildError, build_vendor_motor, compile_binary, read_identity
from tests.master.vendor_variants import build_zero_inductance_motor

SOURCE_DIR = Sources().vendor_dir
pytestmark = pytest.mark.integration

# Vendor defaults (FAULHABER 3890 CR 18 V class), as in vendor_motor_model.c.
DEFAULTS = {
    "R_a": 18 / 79, "L_a": 1e-4, "k_t": 2.65 / 79, "k_e": 18 / 540, "J_m": 1.64e-5, "b_v": 0.01 / 540,
    "T_c": 5e-3, "w_eps": 0.5, "eta": 0.9, "n_gear": 10.0, "i_max": 40.0, "u_max": 18.0, "i_a0": 0.0,
}
OUTPUTS = ("T_out", "i_a", "w_m", "T_m", "u_term")


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory) -> Path:
    return build_vendor_motor(tmp_path_factory.mktemp("vendor_motor"))


@pytest.fixture(scope="module")
def unzipped(fmu_path, tmp_path_factory) -> Path:
    return Path(extract(fmu_path, unzipdir=tmp_path_factory.mktemp("vendor_motor_x")))


class Motor:
    """One FMU instance with a capturing logger; ``init`` runs up to step mode."""

    def __init__(self, unzipped: Path, params: dict | None = None, inputs: dict | None = None,
                 init: bool = True, logging: bool = False, name: str = "motor"):
        self.md = read_model_description(unzipped)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []

        def logger(env, instance, status, category, message):
            self.messages.append((int(status), (category or b"").decode(), message.decode()))

        self._logger = logger
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzipped),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging)
        self.time = 0.0
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}))
        self.set(**(inputs or {}))
        if init:
            self.fmu.exitInitializationMode()

    def set(self, **values):
        if values:
            self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def get(self, *names):
        values = self.fmu.getReal([self.vr[k] for k in names])
        return values[0] if len(names) == 1 else dict(zip(names, values))

    def step(self, h: float, n: int = 1) -> int:
        status = fmi2OK
        for _ in range(n):
            status = max(status, self.fmu.fmi2DoStep(self.fmu.component, self.time, h, 1))
            self.time += h
        return status

    def free(self):
        self.fmu.freeInstance()


@pytest.fixture
def motor_factory(unzipped):
    made = []

    def make(**kwargs) -> Motor:
        motor = Motor(unzipped, **kwargs)
        made.append(motor)
        return motor

    yield make
    for motor in made:
        motor.free()


def steady_current(p, u, w_out):
    u_term = min(p["u_max"], max(-p["u_max"], u))
    return (u_term - p["k_e"] * p["n_gear"] * w_out) / p["R_a"]


def output_torque(p, i, w_out):
    """Closed form T_out = n T_sh eta^s, s = sign(T_sh) tanh(w_m / w_eps)."""
    w_m = p["n_gear"] * w_out
    blend = math.tanh(w_m / p["w_eps"])
    t_sh = p["k_t"] * i - p["b_v"] * w_m - p["T_c"] * blend
    return p["n_gear"] * t_sh * p["eta"] ** (np.sign(t_sh) * blend)


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


# ---------------------------------------------------------------------------------- the FMU file

def test_fmpy_validation_reports_nothing(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_fmu_layout_and_identity(fmu_path):
    with zipfile.ZipFile(fmu_path) as archive:
        names = set(archive.namelist())
    assert {"modelDescription.xml", "binaries/linux64/vendor_motor.so", "sources/vendor_motor_fmi2.c",
            "sources/vendor_motor_model.c", "sources/vendor_motor_model.h"} <= names
    identifier, guid, sources = read_identity()
    md = read_model_description(str(fmu_path))
    assert (md.coSimulation.modelIdentifier, md.guid) == (identifier, guid) == ("vendor_motor", guid)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert not md.coSimulation.providesDirectionalDerivative
    assert sources == ["vendor_motor_fmi2.c", "vendor_motor_model.c"]


def test_units_declared_and_consistent(fmu_path):
    md = read_model_description(str(fmu_path))
    defined = {u.name: u for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.type == "Real" and v.unit in defined, v.name
    bases = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
    for name, unit in defined.items():
        exponents = {b: getattr(unit.baseUnit, b) for b in bases if getattr(unit.baseUnit, b)}
        assert exponents == si_exponents(name), name


def test_declared_dependencies(fmu_path):
    md = read_model_description(str(fmu_path))
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps == {"T_out": ["w_out"], "i_a": [], "w_m": ["w_out"], "T_m": [], "u_term": ["u_cmd", "w_out"]}


def test_compiles_without_warnings_and_exports_the_fmi_api(tmp_path):
    binary = tmp_path / "vendor_motor.so"
    assert compile_binary(SOURCE_DIR, binary, strict=True) == ""
    lib = ctypes.CDLL(str(binary))
    for name in ("GetTypesPlatform", "GetVersion", "SetDebugLogging", "Instantiate", "FreeInstance",
                 "SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "Terminate",
                 "Reset", "GetReal", "GetInteger", "GetBoolean", "GetString", "SetReal", "SetInteger",
                 "SetBoolean", "SetString", "GetFMUstate", "SetFMUstate", "FreeFMUstate",
                 "SerializedFMUstateSize", "SerializeFMUstate", "DeSerializeFMUstate",
                 "GetDirectionalDerivative", "SetRealInputDerivatives", "GetRealOutputDerivatives",
                 "DoStep", "CancelStep", "GetStatus", "GetRealStatus", "GetIntegerStatus",
                 "GetBooleanStatus", "GetStringStatus"):
        assert hasattr(lib, "fmi2" + name), name
    assert not hasattr(lib, "vm_step_current")  # model internals stay hidden


def test_guid_mismatch_is_caught_at_build(tmp_path):
    src = tmp_path / "src"
    (src / "sources").mkdir(parents=True)
    for path in (SOURCE_DIR / "sources").iterdir():
        (src / "sources" / path.name).write_bytes(path.read_bytes())
    xml = (SOURCE_DIR / "modelDescription.xml").read_text().replace("{8c5b7e9e", "{00000000")
    (src / "modelDescription.xml").write_text(xml)
    with pytest.raises(VendorBuildError, match="GUID mismatch"):
        build_vendor_motor(tmp_path / "out", source_dir=src)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_fmpy_cmake_route_builds_the_same_model(tmp_path, fmu_path):
    cmake_fmu = build_vendor_motor(tmp_path / "cmake", method="cmake")
    assert validate_fmu(str(cmake_fmu)) == []
    results = []
    for path in (fmu_path, cmake_fmu):
        motor = Motor(Path(extract(path, unzipdir=tmp_path / path.parent.name)),
                      inputs={"u_cmd": 5.0, "w_out": 2.0})
        try:
            motor.step(1e-3, 10)
            results.append(motor.get(*OUTPUTS))
        finally:
            motor.free()
    assert results[0] == pytest.approx(results[1], rel=1e-14)


def test_start_values_equal_the_c_defaults(motor_factory):
    motor = motor_factory(init=False)
    for v in motor.md.modelVariables:
        if v.causality in ("parameter", "input"):
            assert motor.get(v.name) == float(v.start), v.name
    assert {k: motor.get(k) for k in DEFAULTS} == DEFAULTS


# -------------------------------------------------------------------------------------- physics

def test_outputs_valid_right_after_initialization(motor_factory):
    p = dict(DEFAULTS, i_a0=3.0)
    motor = motor_factory(params={"i_a0": 3.0}, inputs={"u_cmd": 4.0, "w_out": 1.5})
    out = motor.get(*OUTPUTS, "J_out")
    assert out["i_a"] == 3.0
    assert out["w_m"] == 15.0
    assert out["T_m"] == pytest.approx(p["k_t"] * 3.0, rel=1e-15)
    assert out["u_term"] == 4.0
    assert out["T_out"] == pytest.approx(output_torque(p, 3.0, 1.5), rel=1e-14)
    assert out["J_out"] == pytest.approx(1.64e-5 * 100, rel=1e-15)


@pytest.mark.parametrize("u, w_out", [(5.0, 2.0), (-7.0, -1.5), (-5.0, 2.0), (6.0, -0.8),
                                      (1.0, 0.02), (0.0, 0.0), (30.0, 30.0)])
def test_steady_state_closed_form(motor_factory, u, w_out):
    """Held u_cmd, w_out: i -> (u - k_e w_m)/R_a, T_out -> n T_sh eta^s (eta n T_sh when driving)."""
    p = DEFAULTS
    motor = motor_factory(inputs={"u_cmd": u, "w_out": w_out})
    motor.step(1e-3, 200)
    i_ss = steady_current(p, u, w_out)
    assert abs(i_ss) < p["i_max"]
    out = motor.get(*OUTPUTS)
    assert rel(out["i_a"], i_ss) < 1e-9 or abs(out["i_a"]) < 1e-12
    torque = output_torque(p, i_ss, w_out)
    assert rel(out["T_out"], torque) < 1e-9 or abs(out["T_out"]) < 1e-12
    w_m = p["n_gear"] * w_out
    t_sh = p["k_t"] * i_ss - p["b_v"] * w_m - p["T_c"] * math.tanh(w_m / p["w_eps"])
    if t_sh * w_m > 0 and abs(w_m) > 20 * p["w_eps"]:   # motor drives the load
        assert rel(out["T_out"], p["eta"] * p["n_gear"] * t_sh) < 1e-9
    elif t_sh * w_m < 0 and abs(w_m) > 20 * p["w_eps"]:  # load drives the motor
        assert rel(out["T_out"], p["n_gear"] * t_sh / p["eta"]) < 1e-9
    assert out["u_term"] == min(18.0, max(-18.0, u))


@pytest.mark.parametrize("h", [1e-5, 1e-4, 1e-3, 1e-2])
def test_one_step_is_the_exact_exponential(motor_factory, h):
    p = dict(DEFAULTS, i_a0=-6.0)
    u, w_out = 8.0, 1.0                     # i_ss = 33.6 A, inside the current limit
    motor = motor_factory(params={"i_a0": -6.0}, inputs={"u_cmd": u, "w_out": w_out})
    motor.step(h)
    i_ss = steady_current(p, u, w_out)
    expected = i_ss + (-6.0 - i_ss) * math.exp(-h * p["R_a"] / p["L_a"])
    assert rel(motor.get("i_a"), expected) < 1e-12
    # exact: two half steps give the same current as one full step
    half = motor_factory(params={"i_a0": -6.0}, inputs={"u_cmd": u, "w_out": w_out})
    half.step(h / 2, 2)
    assert rel(half.get("i_a"), expected) < 1e-12


def test_stable_with_steps_much_longer_than_the_electrical_time_constant(motor_factory):
    p = DEFAULTS
    assert 20 * p["L_a"] / p["R_a"] < 10e-3   # h = 10 ms is ~23 electrical time constants
    motor = motor_factory(params={"i_a0": 30.0}, inputs={"u_cmd": -3.0, "w_out": 0.7})
    i_ss = steady_current(p, -3.0, 0.7)
    decay = math.exp(-10e-3 * p["R_a"] / p["L_a"])
    previous = 30.0
    for _ in range(50):
        motor.step(10e-3)
        current = motor.get("i_a")
        assert rel(current, i_ss + (previous - i_ss) * decay) < 1e-12
        assert (current - i_ss) * (30.0 - i_ss) >= 0     # approaches from one side: no oscillation
        previous = current
    assert rel(current, i_ss) < 1e-12


def test_current_limit_holds_and_reports_its_voltage(motor_factory):
    p = DEFAULTS
    for u, w_out in ((18.0, 0.0), (-18.0, 0.5), (25.0, -3.0), (-40.0, 1.0)):
        motor = motor_factory(inputs={"u_cmd": u, "w_out": w_out})
        s = math.copysign(1.0, steady_current(p, u, w_out))
        assert abs(steady_current(p, u, w_out)) > p["i_max"]
        for _ in range(20):
            motor.step(1e-3)
            out = motor.get(*OUTPUTS)
            assert abs(out["i_a"]) <= p["i_max"]
        assert out["i_a"] == s * p["i_max"]
        u_hold = s * p["R_a"] * p["i_max"] + p["k_e"] * p["n_gear"] * w_out
        assert out["u_term"] == pytest.approx(u_hold, rel=1e-14)   # voltage that holds di/dt = 0
        assert abs(out["u_term"]) <= p["u_max"]
        assert out["T_m"] == pytest.approx(s * p["k_t"] * p["i_max"], rel=1e-15)


def test_current_limit_is_exact_below_the_limit(motor_factory):
    """A short step that stays below the limit is not touched by the limiter."""
    p = DEFAULTS
    motor = motor_factory(inputs={"u_cmd": 18.0, "w_out": 0.0})
    motor.step(1e-5)
    expected = 79.0 * (1.0 - math.exp(-1e-5 * p["R_a"] / p["L_a"]))
    assert rel(motor.get("i_a"), expected) < 1e-12 and expected < p["i_max"]


def test_voltage_limit_holds(motor_factory):
    p = DEFAULTS
    for u, w_out in ((50.0, 50.0), (-50.0, -50.0), (1e6, 53.0)):
        motor = motor_factory(inputs={"u_cmd": u, "w_out": w_out})
        motor.step(1e-3, 100)
        out = motor.get(*OUTPUTS)
        assert out["u_term"] == math.copysign(p["u_max"], u)
        assert rel(out["i_a"], steady_current(p, u, w_out)) < 1e-9


def test_limits_hold_over_a_sweep_within_the_drive_authority(motor_factory):
    p = DEFAULTS
    rng = np.random.default_rng(7)
    motor = motor_factory()
    w_limit = (p["u_max"] + p["R_a"] * p["i_max"]) / (p["k_e"] * p["n_gear"])   # ~81 rad/s at the output
    for _ in range(2000):
        motor.set(u_cmd=rng.uniform(-40, 40), w_out=rng.uniform(-0.95, 0.95) * w_limit)
        assert motor.step(rng.choice([1e-5, 1e-4, 1e-3, 5e-3])) == fmi2OK
        out = motor.get(*OUTPUTS)
        assert abs(out["i_a"]) <= p["i_max"] and abs(out["u_term"]) <= p["u_max"]


def test_back_driven_beyond_the_drive_authority_warns(motor_factory):
    """w_m = -1000 rad/s: even -u_max cannot hold +i_max; the current exceeds it, with a warning."""
    p = DEFAULTS
    motor = motor_factory(inputs={"u_cmd": 18.0, "w_out": -100.0})
    assert motor.step(1e-3, 50) == fmi2Warning
    out = motor.get(*OUTPUTS)
    assert out["u_term"] == -p["u_max"]
    assert rel(out["i_a"], steady_current(p, -18.0, -100.0)) < 1e-9 and out["i_a"] > p["i_max"]
    warnings = [m for m in motor.messages if m[0] == fmi2Warning]
    assert len(warnings) == 1 and "beyond the drive's authority" in warnings[0][2]


# --------------------------------------------------------------------------- zero inductance

def test_zero_inductance_current_follows_the_present_inputs(motor_factory):
    """L_a = 0: the current is algebraic, so the outputs follow an input set without a step, in
    initialization mode and in step mode, and a step of any length leaves them unchanged."""
    p = dict(DEFAULTS, L_a=0.0)
    motor = motor_factory(params={"L_a": 0.0}, inputs={"u_cmd": 6.0, "w_out": 0.4}, init=False)
    assert rel(motor.get("i_a"), steady_current(p, 6.0, 0.4)) < 1e-12
    motor.fmu.exitInitializationMode()
    for u, w_out in ((6.0, 0.4), (-3.5, 0.4), (-3.5, -1.2), (9.0, 2.0)):
        motor.set(u_cmd=u, w_out=w_out)
        out = motor.get(*OUTPUTS)
        i_ss = steady_current(p, u, w_out)
        assert rel(out["i_a"], i_ss) < 1e-12 and rel(out["T_m"], p["k_t"] * i_ss) < 1e-12 and out["u_term"] == u
        assert rel(out["T_out"], output_torque(p, i_ss, w_out)) < 1e-12
        for h in (0.0, 1e-8, 1e-3, 1e-2):
            assert motor.step(h) == fmi2OK
            assert motor.get(*OUTPUTS) == out


def test_zero_inductance_limits(motor_factory):
    p = DEFAULTS
    motor = motor_factory(params={"L_a": 0.0}, inputs={"u_cmd": 18.0, "w_out": 0.5})
    out = motor.get(*OUTPUTS)      # current limit: i_ss = 58 A, held at 40 A without a step
    assert out["i_a"] == p["i_max"]
    assert out["u_term"] == pytest.approx(p["R_a"] * p["i_max"] + p["k_e"] * p["n_gear"] * 0.5, rel=1e-14)
    motor.set(u_cmd=50.0, w_out=50.0)          # voltage limit
    assert motor.get("u_term") == p["u_max"]
    assert rel(motor.get("i_a"), steady_current(p, 50.0, 50.0)) < 1e-12
    motor.set(u_cmd=18.0, w_out=-100.0)        # back-driven beyond the drive's authority
    assert motor.step(1e-3) == fmi2Warning
    out = motor.get(*OUTPUTS)
    assert out["u_term"] == -p["u_max"] and out["i_a"] > p["i_max"]
    assert rel(out["i_a"], steady_current(p, -18.0, -100.0)) < 1e-12
    warnings = [m for m in motor.messages if m[0] == fmi2Warning]
    assert len(warnings) == 1 and "beyond the drive's authority" in warnings[0][2]


def test_zero_inductance_state_round_trip(motor_factory):
    motor = motor_factory(params={"L_a": 0.0})
    _trajectory(motor, 5)
    state = motor.fmu.getFMUstate()
    t0, first = motor.time, _trajectory(motor)
    motor.fmu.setFMUstate(state)
    motor.time = t0
    assert _trajectory(motor) == first
    motor.fmu.freeFMUstate(state)


@pytest.fixture(scope="module")
def zero_inductance_fmu(tmp_path_factory) -> Path:
    return build_zero_inductance_motor(tmp_path_factory.mktemp("vendor_motor_l0"))


def test_zero_inductance_test_fmu_validates_and_declares_only_the_speed_dependency(zero_inductance_fmu):
    assert zero_inductance_fmu.name == "vendor_motor_l0.fmu"
    assert validate_fmu(str(zero_inductance_fmu)) == []
    md = read_model_description(str(zero_inductance_fmu))
    assert md.guid != read_identity()[1]
    assert {v.name: v.start for v in md.modelVariables}["L_a"] == "0"
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["T_out"] == ["w_out"]       # the u_cmd dependency is left undeclared


def test_zero_inductance_test_fmu_torque_feeds_through_from_the_voltage(zero_inductance_fmu, tmp_path):
    """Only u_cmd changes and no step is taken: T_out changes (the undeclared feed-through)."""
    motor = Motor(Path(extract(zero_inductance_fmu, unzipdir=tmp_path)), inputs={"u_cmd": 2.0, "w_out": 0.3})
    try:
        assert motor.get("L_a") == 0.0
        before = motor.get("T_out")
        motor.set(u_cmd=5.0)
        after = motor.get("T_out")
        p = dict(DEFAULTS, L_a=0.0)
        assert rel(before, output_torque(p, steady_current(p, 2.0, 0.3), 0.3)) < 1e-12
        assert rel(after, output_torque(p, steady_current(p, 5.0, 0.3), 0.3)) < 1e-12
        assert after - before > 1.0     # N.m: 3 V more is 13 A, 0.4 N.m at the motor, x 9 at the output
    finally:
        motor.free()


# ------------------------------------------------------------------------------------ FMU state

def _trajectory(motor: Motor, n: int = 30) -> bytes:
    rows = []
    for k in range(n):
        motor.set(u_cmd=18.0 * math.sin(0.3 * k), w_out=2.0 * math.cos(0.2 * k))
        motor.step(1e-3)
        rows.append(list(motor.get(*OUTPUTS).values()))
    return np.array(rows).tobytes()


def test_get_set_state_round_trip_bit_for_bit(motor_factory):
    motor = motor_factory(params={"T_c": 0.01, "i_max": 30.0})
    _trajectory(motor, 17)
    state = motor.fmu.getFMUstate()
    t0 = motor.time
    first = _trajectory(motor)
    motor.fmu.setFMUstate(state)
    motor.time = t0
    assert _trajectory(motor) == first
    # serialized state into a fresh instance (parameters travel with the state)
    blob = motor.fmu.serializeFMUstate(state)
    other = motor_factory(name="other")
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    other.time = t0
    assert _trajectory(other) == first
    assert other.fmu.serializeFMUstate(restored) == blob
    assert other.get("i_max") == 30.0
    other.fmu.freeFMUstate(restored)
    motor.fmu.freeFMUstate(state)


def test_corrupt_serialized_state_is_rejected(motor_factory):
    motor = motor_factory()
    state = motor.fmu.getFMUstate()
    blob = bytearray(motor.fmu.serializeFMUstate(state))
    blob[0] ^= 0xFF
    with pytest.raises(FMICallException):
        motor.fmu.deSerializeFMUstate(bytes(blob))
    assert any("not a serialized VendorMotor state" in m[2] for m in motor.messages)
    motor.fmu.freeFMUstate(state)


# ------------------------------------------------------------------------------ FMI robustness

@pytest.mark.parametrize("name, value", [
    ("R_a", -0.1), ("L_a", -1e-4), ("k_t", 0.0), ("k_e", -1e-3), ("n_gear", 0.0), ("i_max", -5.0),
    ("u_max", 0.0), ("eta", 0.0), ("eta", 1.2), ("J_m", -1e-6), ("b_v", -1e-6), ("T_c", -1e-3),
    ("T_c", float("nan")), ("w_eps", 0.0), ("R_a", float("inf")), ("i_a0", 50.0),
])
def test_bad_parameter_fails_initialization_naming_it(motor_factory, name, value):
    motor = motor_factory(params={name: value}, init=False)
    with pytest.raises(FMICallException) as info:
        motor.fmu.exitInitializationMode()
    assert info.value.status == fmi2Error
    errors = [m for m in motor.messages if m[0] == fmi2Error]
    assert len(errors) == 1 and errors[0][1] == "logStatusError"
    text = errors[0][2]
    assert "invalid parameters" in text and f"{name} = " in text
    if math.isfinite(value):
        assert f"{name} = {value:.17g} (" in text
    else:
        assert f"{name} = {value}" in text.replace("-nan", "nan")
    with pytest.raises(FMICallException):   # the instance is in the error state
        motor.fmu.doStep(0.0, 1e-3)


def test_all_bad_parameters_are_listed(motor_factory):
    motor = motor_factory(params={"R_a": -1.0, "eta": 2.0}, init=False)
    with pytest.raises(FMICallException):
        motor.fmu.exitInitializationMode()
    message = motor.messages[-1][2]
    assert "R_a = -1 (must be > 0)" in message and "eta = 2 (must be in (0, 1])" in message


def test_instantiate_checks_guid_and_type(unzipped):
    motor = Motor(unzipped, init=False)
    try:
        lib = ctypes.CDLL(str(unzipped / "binaries" / "linux64" / "vendor_motor.so"))
        instantiate = lib.fmi2Instantiate
        instantiate.restype = ctypes.c_void_p
        instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
        uri = unzipped.as_uri().encode()
        assert instantiate(b"bad", fmi2CoSimulation, b"{wrong}", uri, ctypes.addressof(motor.callbacks), 0, 0) is None
        assert instantiate(b"me", 0, motor.md.guid.encode(), uri, ctypes.addressof(motor.callbacks), 0, 0) is None
        texts = [m[2] for m in motor.messages]
        assert any("wrong GUID {wrong}" in t for t in texts)
        assert any("only Co-Simulation" in t for t in texts)
    finally:
        motor.free()


def test_unsupported_and_illegal_calls_return_error(motor_factory):
    motor = motor_factory()
    vr = motor.vr
    with pytest.raises(FMICallException):
        motor.fmu.getDirectionalDerivative([vr["T_out"]], [vr["w_out"]], [1.0])
    with pytest.raises(FMICallException):
        motor.fmu.setRealInputDerivatives([vr["u_cmd"]], [1], [0.0])
    with pytest.raises(FMICallException):
        motor.fmu.getRealOutputDerivatives([vr["T_out"]], [1])
    with pytest.raises(FMICallException):
        motor.fmu.setReal([vr["T_out"]], [1.0])            # an output
    with pytest.raises(FMICallException):
        motor.fmu.setReal([vr["R_a"]], [1.0])              # fixed after initialization
    with pytest.raises(FMICallException):
        motor.fmu.getReal([999])
    with pytest.raises(FMICallException):
        motor.fmu.getInteger([0])
    assert motor.fmu.getBooleanStatus(3) == 0              # fmi2Terminated: false
    motor.step(1e-3)
    assert motor.fmu.getRealStatus(2) == pytest.approx(1e-3)   # fmi2LastSuccessfulTime


def test_reset_restores_defaults(motor_factory):
    motor = motor_factory(params={"R_a": 1.0}, inputs={"u_cmd": 5.0})
    motor.step(1e-3, 3)
    motor.fmu.reset()
    motor.fmu.setupExperiment(startTime=0.0)
    motor.fmu.enterInitializationMode()
    assert motor.get("R_a") == DEFAULTS["R_a"] and motor.get("u_cmd") == 0.0
    motor.fmu.exitInitializationMode()
    assert motor.get("i_a") == 0.0


def test_debug_logging_reports_the_limiter(motor_factory):
    motor = motor_factory(logging=True, inputs={"u_cmd": 18.0})
    motor.step(1e-3)
    motor.set(u_cmd=1.0)
    motor.step(1e-3)
    limiter = [m[2] for m in motor.messages if m[1] == "logLimiter"]
    assert len(limiter) == 2 and "engaged" in limiter[0] and "released" in limiter[1]
    motor.fmu.setDebugLogging(False, [])
    count = len(motor.messages)
    motor.step(1e-3)
    assert len(motor.messages) == count
    with pytest.raises(FMICallException):
        motor.fmu.setDebugLogging(True, ["noSuchCategory"])


# ----------------------------------------------------------------- stand-in for the project motor

def _project_equivalent(motor, N_g: float) -> dict:
    """Vendor parameters from the project's datasheet numbers (the SSP parameter mapping)."""
    return {"R_a": motor.V_max / motor.I_stall, "k_t": motor.k_t, "k_e": motor.k1, "b_v": motor.c_f,
            "J_m": motor.J_rotor, "n_gear": N_g, "u_max": motor.V_max,
            "L_a": 1e-6, "T_c": 0.0, "eta": 1.0, "i_max": 1e6}


OPERATING_POINTS = [(V, b) for V in (-18.0, -9.0, 4.0, 12.0, 18.0, 25.0) for b in (-2.0, -0.5, 0.0, 0.3, 1.0, 2.0)]


def test_stands_in_for_the_project_motor(motor_factory):
    """Same datasheet numbers: steady T_out equals gimbal_motor.drive(...).M_ox (well within 1 %).

    With R_a = V_max/I_stall, k_t = tau_stall/I_stall and k_e = k1 = V_max/omega_max the vendor's
    steady torque k_t (V - k_e w_m)/R_a - b_v w_m is algebraically the paper's
    k2 (V - k1 w_m) - c_f w_m (k_t/R_a = k2); only rounding remains.
    """
    project = load_motor("FAULHABER_3890_CR")
    N_g = 10.0
    params = _project_equivalent(project, N_g)
    for V, beta_dot in OPERATING_POINTS:
        motor = motor_factory(params=params, inputs={"u_cmd": V, "w_out": beta_dot})
        motor.step(1e-3, 20)
        reference = drive(V, beta_dot, project, N_g)
        out = motor.get("T_out", "i_a", "w_m", "u_term", "J_out")
        assert rel(out["T_out"], reference.M_ox) < 1e-9
        assert rel(out["T_out"], reference.M_ox) < 0.01
        assert rel(out["i_a"], reference.current) < 1e-9
        assert out["w_m"] == reference.omega_em and out["u_term"] == reference.V
        assert rel(out["J_out"], reflected_inertia(project, N_g)) < 1e-15


def test_single_motor_constant_residual_is_the_datasheet_kt_ke_mismatch(motor_factory):
    """A physically consistent motor has k_e = k_t (SI). The datasheet gives k_t = 0.03354 N.m/A
    but k1 = 0.03333 V.s/rad (0.63 % apart); using k_e = k_t changes the back-EMF term by that
    amount, so the steady torque differs by (k_t/R_a)(k_t - k1) w_m N_g, under 1 % at gimbal rates."""
    project = load_motor("FAULHABER_3890_CR")
    N_g = 10.0
    params = dict(_project_equivalent(project, N_g), k_e=project.k_t)
    assert 0.006 < (project.k_t - project.k1) / project.k1 < 0.0065
    for V, beta_dot in OPERATING_POINTS:
        motor = motor_factory(params=params, inputs={"u_cmd": V, "w_out": beta_dot})
        motor.step(1e-3, 20)
        reference = drive(V, beta_dot, project, N_g)
        residual = N_g * (project.k_t / params["R_a"]) * (project.k_t - project.k1) * N_g * beta_dot
        T_out = motor.get("T_out")
        assert T_out == pytest.approx(reference.M_ox - residual, rel=1e-9, abs=1e-12)
        assert rel(T_out, reference.M_ox) < 0.01
