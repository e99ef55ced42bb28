"""One FMU instance driven through fmpy's ``FMU2Slave``, its log captured: the ``Slave`` of an FMU.

It is called in the order ``cosim.master.slave.Slave`` documents. ``close`` is safe on every exit
path; after an fmi2Fatal the instance is not called again (FMI 2.0, section 2.1.3). The reader,
writer and stepper call the FMU's C functions directly (no per-call fmpy wrapper).
"""

from __future__ import annotations

import ctypes
import functools
import shutil
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy

from cosim.master.errors import FMI_STATUS, FmuCallError, FmuTerminated

WARNING, DISCARD, FATAL = 1, 2, 4
#: The FMI value kind of each variable type the coupling exchanges, its C type and conversion.
_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}
_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
_TO_C = {"Real": float, "Integer": round, "Boolean": lambda v: int(bool(v))}
FMI2_TERMINATED = 3        # fmi2StatusKind fmi2Terminated


def variable_unit(variable) -> str | None:
    """The unit of an fmpy model variable: its own, else its declared type's (None if neither has one)."""
    return variable.unit or getattr(getattr(variable, "declaredType", None), "unit", None)


class FmuSlave:
    """An FMU instance; variables are addressed by name, values are floats.

    ``outputs`` are its Real, Integer and Boolean outputs in model-description order (String
    outputs are not exchanged or recorded), ``units`` their units ("" for none).
    """

    def __init__(self, name: str, fmu_path: str | Path, model_description=None):
        self.name = name
        self.path = Path(fmu_path)
        self.md = model_description or read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output" and v.type in _KIND]
        self.units = {name: variable_unit(self.variables[name]) or "" for name in self.outputs}
        self.log: list[str] = []
        self._unzipped = Path(tempfile.mkdtemp(prefix=f"tvc_{name}_"))
        extract(str(self.path), str(self._unzipped))
        self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self._unzipped),
                              modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self._instantiated = False
        self._pydll = None
        self._fatal = False
        self._initialized = False
        self.can_get_set_state = bool(self.md.coSimulation.canGetAndSetFMUstate)
        self.can_vary_step = bool(self.md.coSimulation.canHandleVariableCommunicationStepSize)
        has_inputs = any(v.causality == "input" for v in self.md.modelVariables)
        self.has_feedthrough = has_inputs and any(
            o.dependencies is None or any(d.causality == "input" for d in o.dependencies) for o in self.md.outputs)

    # -- logging -------------------------------------------------------------------------
    def _logger(self, env, instance, status, category, message):
        """One message, already formatted with its printf arguments by fmpy's logger proxy."""
        text = message.decode("utf-8", "replace") if message else ""
        label = FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status)
        where = f"{category.decode('utf-8', 'replace')}: " if category else ""
        self.log.append(f"[{label}] {where}{text}")

    def _call(self, function: str, *args):
        try:
            return getattr(self._fmu, function)(*args)
        except FMICallException as err:
            self._fatal = self._fatal or err.status >= FATAL
            raise FmuCallError(err.function, err.status, self.name, self.log) from None

    # -- lifecycle -----------------------------------------------------------------------
    def instantiate(self, start_time: float, stop_time: float | None) -> None:
        """fmi2Instantiate (logging on, messages captured in ``log``) and fmi2SetupExperiment."""
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(ctypes.byref(self._callbacks))     # FMI loggers are printf-style: format them
        try:
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:   # noqa: BLE001 - fmpy raises a plain Exception when fmi2Instantiate returns NULL
            raise FmuCallError("fmi2Instantiate", FATAL, self.name, self.log) from None
        self._instantiated = True
        self._call("setupExperiment", None, start_time, stop_time)

    def set_start_values(self, values: dict) -> None:
        """Set parameters and start values by name (Real, Integer, Boolean, String)."""
        for name, value in values.items():
            v = self.variables[name]
            setter, convert = {"Real": ("setReal", float), "Integer": ("setInteger", int),
                               "Boolean": ("setBoolean", bool), "String": ("setString", str),
                               "Enumeration": ("setInteger", int)}[v.type]
            self._call(setter, [v.valueReference], [convert(value)])

    def enter_initialization(self) -> None:
        self._call("enterInitializationMode")

    def exit_initialization(self) -> None:
        self._call("exitInitializationMode")
        self._initialized = True

    def close(self) -> None:
        """fmi2Terminate and fmi2FreeInstance unless the instance is dead; remove the extraction."""
        try:
            if self._instantiated and not self._fatal:
                try:
                    if self._initialized:
                        self._fmu.terminate()
                except FMICallException:
                    pass
                self._fmu.freeInstance()
        finally:
            self._instantiated = False
            shutil.rmtree(self._unzipped, ignore_errors=True)

    # -- values --------------------------------------------------------------------------
    def references(self, names) -> list[int]:
        return [self.variables[n].valueReference for n in names]

    def _raw(self, function: str):
        """The FMU's C function itself, for hot loops: no fmpy wrapper (its status is checked by
        ``fail``), no per-call argument conversion (callers pass ctypes objects), and loaded
        through ``ctypes.PyDLL`` so that it keeps the GIL a Python FMU would take back."""
        if self._pydll is None:
            self._pydll = ctypes.PyDLL(self._fmu.dll._name)
        raw = getattr(self._pydll, function)
        raw.restype = ctypes.c_int
        return raw

    def fail(self, function: str, status: int) -> None:
        """Raise for the C call ``function`` that returned ``status`` (above fmi2Warning):
        FmuTerminated for a discarded fmi2DoStep after which the FMU reports fmi2Terminated
        (fmi2GetBooleanStatus; the FMU ends the simulation, FMI 2.0 section 4.2.3), else FmuCallError."""
        if function == "fmi2DoStep" and status == DISCARD and self.terminated():
            raise FmuTerminated(function, status, self.name, self.log)
        self._fatal = self._fatal or status >= FATAL
        raise FmuCallError(function, status, self.name, self.log)

    def _groups(self, names) -> dict[str, list[tuple[int, str]]]:
        """FMI value kind (Real, Integer, Boolean) -> (position, name) of ``names``."""
        groups: dict[str, list[tuple[int, str]]] = {}
        for position, name in enumerate(names):
            groups.setdefault(_KIND[self.variables[name].type], []).append((position, name))
        return groups

    def _accessor(self, direction: str, kind: str, names):
        """A preallocated fmi2Get<kind> / fmi2Set<kind> on ``names``, bound in C (no Python frame
        per call): (the call, returning its fmi2Status; its C vector of values)."""
        n = len(names)
        vr, values = (ctypes.c_uint * n)(*self.references(names)), (_CTYPE[kind] * n)()
        raw = self._raw(f"fmi2{direction}{kind}")
        return functools.partial(raw, ctypes.c_void_p(self._fmu.component), vr, ctypes.c_size_t(n), values), values

    def make_reader(self, names):
        """A function returning the values of ``names`` as a list of floats (Integer and Boolean
        values as whole numbers); each call is one preallocated FMI call per value kind."""
        groups, fail = self._groups(names), self.fail
        if list(groups) in ([], ["Real"]):              # the hot path: one call, no conversion
            get, values = self._accessor("Get", "Real", names)

            def read() -> list[float]:
                status = get()
                if status > WARNING:
                    fail("fmi2GetReal", status)
                return values[:]
            return read
        parts = [(positions, kind, *self._accessor("Get", kind, [n for _, n in items]))
                 for kind, items in groups.items() for positions in [[p for p, _ in items]]]

        def read_mixed() -> list[float]:
            out = [0.0] * len(names)
            for positions, kind, get, values in parts:
                status = get()
                if status > WARNING:
                    fail(f"fmi2Get{kind}", status)
                for position, value in zip(positions, values):
                    out[position] = float(value)
            return out
        return read_mixed

    def make_writer(self, names):
        """A function setting ``names`` from a sequence of numbers (rounded for an Integer, nonzero
        is true for a Boolean)."""
        groups, fail = self._groups(names), self.fail
        if list(groups) in ([], ["Real"]):
            set_, values = self._accessor("Set", "Real", names)

            def write(data) -> None:
                values[:] = data
                status = set_()
                if status > WARNING:
                    fail("fmi2SetReal", status)
            return write
        parts = [(positions, kind, *self._accessor("Set", kind, [n for _, n in items]), _TO_C[kind])
                 for kind, items in groups.items() for positions in [[p for p, _ in items]]]

        def write_mixed(data) -> None:
            for positions, kind, set_, values, convert in parts:
                values[:] = [convert(data[p]) for p in positions]
                status = set_()
                if status > WARNING:
                    fail(f"fmi2Set{kind}", status)
        return write_mixed

    def make_stepper(self):
        """A function doing fmi2DoStep(t, h) [s] (noSetFMUStatePriorToCurrentPoint false); a
        failure raises as ``fail`` says."""
        raw = self._raw("fmi2DoStep")
        raw.argtypes = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)   # floats converted in C
        step, fail = functools.partial(raw, self._fmu.component), self.fail

        def do_step(t: float, h: float) -> None:
            status = step(t, h, 0)
            if status > WARNING:
                fail("fmi2DoStep", status)
        return do_step

    def terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated): the FMU wants the simulation to end."""
        value = ctypes.c_int(0)
        status = self._raw("fmi2GetBooleanStatus")(ctypes.c_void_p(self._fmu.component), FMI2_TERMINATED,
                                                    ctypes.byref(value))
        return status <= WARNING and bool(value.value)

    def get_real(self, names) -> list[float]:
        return self._call("getReal", self.references(names))

    def get_state(self):
        return self._call("getFMUstate")

    def set_state(self, state) -> None:
        self._call("setFMUstate", state)

    def free_state(self, state) -> None:
        self._call("freeFMUstate", state)
