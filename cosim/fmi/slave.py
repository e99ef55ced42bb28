"""The base slave of the tvc-cosim FMUs: a thin :class:`pythonfmu.Fmi2Slave` that strict importers accept.

:class:`TvcSlave` writes a clean modelDescription.xml (UnitDefinitions, capability flags, true
output dependencies, InitialUnknowns, the ``build_hash`` stamp), saves/restores/serializes the
whole instance state, validates parameters at exitInitializationMode and keeps outputs
consistent with state and inputs at every read. Shipped inside every FMU.
"""

from __future__ import annotations

import copy
import json
import math
import pickle
from abc import abstractmethod
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import ScalarVariable

from cosim.catalog.load import CATALOG_PATH
from cosim.fmi.units import UnitReal, si_exponents

#: The stamp file ``cosim.tools.fmu_build`` writes into an FMU's staged package: JSON with the
#: ``build_hash`` (sha256 of everything that defines the FMU), the ``script`` it was built from
#: and the hash of every input file (``inputs``).
STAMP_FILE = "BUILD_STAMP.json"
#: Hash of a slave (or package) that does not run from a built FMU.
UNSTAMPED = "unstamped"

# Instance attributes that belong to pythonfmu/TvcSlave plumbing, not to the model state.
# ``log_queue`` in particular must stay the very list object the C wrapper holds.
_NOT_STATE = frozenset({
    "vars", "log_queue", "instance_name", "resources", "visible", "guid", "author",
    "license", "version", "copyright", "modelName", "description", "default_experiment",
    "build_hash", "package_dir", "_depends_on", "_initial_depends_on", "_real_input_variables",
})


#: The top-level package this code runs as: ``cosim`` on the host; inside a built FMU a name of
#: its own (``fmu_build`` renames the staged copy), so that no two FMUs share a module.
PACKAGE = __name__.split(".")[0]


class StepDiscarded(Exception):
    """Raised by :meth:`TvcSlave.advance` to discard a communication step (fmi2Discard); the message
    is the reason, logged with the step's time by :meth:`TvcSlave.do_step`."""


def read_stamp(package_dir: Path) -> dict[str, Any]:
    """The build stamp in the staged package folder ``package_dir``; empty if it has none."""
    try:
        return json.loads((package_dir / STAMP_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


class TvcSlave(Fmi2Slave):
    """Base class of the tvc-cosim co-simulation slaves.

    Subclasses register their variables with :meth:`register_variable`
    (every output declares ``depends_on``, its direct feed-through inputs)
    and implement :meth:`advance` and :meth:`update_outputs`; optionally
    :meth:`validate_parameters` and :meth:`initialize_state`.

    Data files are read from ``package_dir``, this instance's own copy of the shipped packages in
    its resources folder (the host deletes an extraction when it is done with it, so paths found
    at module import may point into the folder of an earlier instance).

    Every attribute in the instance ``__dict__`` except pythonfmu plumbing is
    FMU state: it is copied by fmi2GetFMUstate (numbers, strings and frozen
    dataclasses shared, numpy arrays copied, anything else deep-copied),
    restored by fmi2SetFMUstate and pickled by fmi2SerializeFMUstate. Keep such
    attributes picklable and never change a frozen dataclass's contents in
    place; keep functions and constant tables at class or module level.
    """

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self._depends_on: dict[str, tuple[str, ...]] = {}
        self._initial_depends_on: dict[str, tuple[str, ...]] = {}
        self._initialized = False
        self._outputs_stale = True
        own = None if self.resources is None else Path(self.resources) / PACKAGE
        self.package_dir: Path = own if own is not None and own.is_dir() else Path(__file__).resolve().parents[1]
        self.build_hash = read_stamp(self.package_dir).get("build_hash", UNSTAMPED)
        self.register_variable(String(
            "build_hash", causality=Fmi2Causality.local, variability=Fmi2Variability.constant,
            initial=Fmi2Initial.exact,
            description="sha256 of everything this FMU was built from: the shipped cosim packages, "
                        "its wrapper script and its C launcher"))

    @property
    def catalog_path(self) -> Path:
        """The motor catalog of this instance's own copy of the shipped packages."""
        return self.package_dir / "catalog" / CATALOG_PATH.name

    # ------------------------------------------------------------------ variables
    def register_variable(self, var: ScalarVariable, nested: bool = True, *,
                          depends_on: Sequence[str] | None = None,
                          initial_depends_on: Sequence[str] | None = None) -> None:
        """Register an FMI variable.

        Parameters
        ----------
        var : ScalarVariable
            The variable; Real variables must be :class:`UnitReal` and every
            variable must state its ``variability``.
        nested : bool
            As in pythonfmu: a dotted name addresses an attribute of a sub-object.
        depends_on : sequence of str, optional
            Required for outputs, forbidden otherwise: names of the inputs the
            output depends on directly (feed-through) during stepping; ``()``
            means no direct feed-through.
        initial_depends_on : sequence of str, optional
            Inputs the output depends on in Initialization Mode, if different
            from ``depends_on`` (all parameters are always listed as well).
        """
        if isinstance(var, Real) and not isinstance(var, UnitReal):
            raise TypeError(f"variable {var.name!r}: use UnitReal so that its unit is declared")
        if var.variability is None:
            raise ValueError(f"variable {var.name!r}: variability must be given explicitly")
        is_output = var.causality == Fmi2Causality.output
        if is_output != (depends_on is not None):
            raise ValueError(f"variable {var.name!r}: depends_on is required for outputs "
                             "and only allowed for outputs")
        if initial_depends_on is not None and not is_output:
            raise ValueError(f"variable {var.name!r}: initial_depends_on is only allowed for outputs")
        if is_output:
            self._depends_on[var.name] = tuple(depends_on)
            self._initial_depends_on[var.name] = tuple(
                depends_on if initial_depends_on is None else initial_depends_on)
        parents = var.name.split(".")[:-1] if nested else []

        def owner() -> Any:
            # resolved at every access, so that a restored (replaced) sub-object is used
            obj = self
            for name in parents:
                obj = getattr(obj, name)
            return obj

        if var.getter is None:
            var.getter = lambda: getattr(owner(), var.local_name)
        if (var.setter is None and var.variability != Fmi2Variability.constant
                and hasattr(owner(), var.local_name)):
            var.setter = lambda value: setattr(owner(), var.local_name, value)
        super().register_variable(var, nested)

    def register_real_parameters(self, table) -> None:
        """Register fixed Real parameters from (name, unit, start, description) rows."""
        for name, unit, start, description in table:
            setattr(self, name, float(start))
            self.register_variable(UnitReal(name, unit, description=description,
                                            causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.fixed))

    def register_real_inputs(self, table) -> None:
        """Register continuous Real inputs (start 0) from (name, unit, description) rows."""
        for name, unit, description in table:
            setattr(self, name, 0.0)
            self.register_variable(UnitReal(name, unit, description=description,
                                            causality=Fmi2Causality.input,
                                            variability=Fmi2Variability.continuous))

    def register_real_outputs(self, table) -> None:
        """Register continuous Real outputs from (name, unit, description, depends_on) rows."""
        for name, unit, description, depends_on in table:
            setattr(self, name, 0.0)
            self.register_variable(UnitReal(name, unit, description=description,
                                            causality=Fmi2Causality.output,
                                            variability=Fmi2Variability.continuous),
                                   depends_on=depends_on)

    # ------------------------------------------------------------------ modelDescription
    def to_xml(self, model_options: dict[str, Any] | None = None) -> Element:
        """Build modelDescription.xml that passes ``fmpy validate`` without problems."""
        root = super().to_xml(model_options or {})
        cosim = root.find("CoSimulation")
        cosim.set("needsExecutionTool", "false")
        cosim.set("canGetAndSetFMUstate", "true")
        cosim.set("canSerializeFMUstate", "true")

        units = sorted({v.unit for v in self.vars.values() if isinstance(v, UnitReal)})
        if units:
            definitions = Element("UnitDefinitions")
            for unit in units:
                SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit",
                           {k: str(e) for k, e in si_exponents(unit).items()})
            # FMI 2.0 schema order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
            root.insert(list(root).index(cosim) + 1, definitions)

        structure = root.find("ModelStructure")
        structure.clear()
        variables = list(self.vars.values())
        index = {v.name: i + 1 for i, v in enumerate(variables)}
        inputs = {v.name for v in variables if v.causality == Fmi2Causality.input}
        parameters = [index[v.name] for v in variables if v.causality == Fmi2Causality.parameter]

        def input_indices(output: str, names: Iterable[str]) -> list[int]:
            unknown = set(names) - inputs
            if unknown:
                raise ValueError(f"output {output!r} depends on {sorted(unknown)}, which are not inputs")
            return [index[name] for name in names]

        outputs = [v for v in variables if v.causality == Fmi2Causality.output]
        if outputs:
            node = SubElement(structure, "Outputs")
            for v in outputs:
                deps = sorted(input_indices(v.name, self._depends_on[v.name]))
                SubElement(node, "Unknown", index=str(index[v.name]),
                           dependencies=" ".join(map(str, deps)))
        initial_unknowns = []
        for v in variables:
            if v.causality == Fmi2Causality.calculatedParameter:
                initial_unknowns.append((v, parameters))
            elif v.causality == Fmi2Causality.output and _effective_initial(v) != Fmi2Initial.exact:
                deps = input_indices(v.name, self._initial_depends_on[v.name]) + parameters
                initial_unknowns.append((v, sorted(deps)))
        if initial_unknowns:
            node = SubElement(structure, "InitialUnknowns")
            for v, deps in initial_unknowns:
                SubElement(node, "Unknown", index=str(index[v.name]),
                           dependencies=" ".join(map(str, deps)))
        return root

    # ------------------------------------------------------------------ hooks
    def validate_parameters(self) -> list[str]:
        """Return one message per invalid parameter (name, value, unit, rule); empty if valid.

        Called at exitInitializationMode after all Real parameters were
        checked to be finite. The default accepts everything.
        """
        return []

    def initialize_state(self) -> None:
        """Set the internal state from the (validated) parameters at exitInitializationMode."""

    @abstractmethod
    def update_outputs(self) -> None:
        """Compute every output attribute from the current state and inputs.

        Called at exitInitializationMode and before any variable read that
        follows a doStep or a variable write, so it must be a pure function of
        the state and inputs (it may run any number of times).
        """

    @abstractmethod
    def advance(self, current_time: float, step_size: float) -> bool:
        """Advance the internal state from ``current_time`` by ``step_size`` [s].

        Returns
        -------
        bool
            ``True`` if the step was completed. To discard it (fmi2Discard), raise
            :class:`StepDiscarded` with the reason (cause and state); a bare ``False`` is
            logged as a discard without a reason.
        """

    def require_positive(self, *names: str) -> list[str]:
        """Return a problem message for each named parameter that is not > 0."""
        return self._require(names, lambda value: value > 0, "> 0")

    def require_nonnegative(self, *names: str) -> list[str]:
        """Return a problem message for each named parameter that is not >= 0."""
        return self._require(names, lambda value: value >= 0, ">= 0")

    def _require(self, names: Iterable[str], holds: Callable[[float], bool], rule: str) -> list[str]:
        """Return ``parameter 'name' = value unit: must be <rule>`` for each name failing ``holds``."""
        return [f"parameter {name!r} = {getattr(self, name)!r} {self._unit_of(name)}: must be {rule}"
                for name in names if not holds(getattr(self, name))]

    # ------------------------------------------------------------------ FMI calls
    def exit_initialization_mode(self) -> None:
        """Validate parameters, initialize the state and compute the outputs.

        Invalid parameters are logged with fmi2Error status (delivered when
        logging is on) and then raised as ``ValueError``: pythonfmu 0.7 turns
        any exception into fmi2Fatal.
        """
        problems = [
            f"parameter {v.name!r} = {v.getter()!r} {v.unit}: must be finite"
            for v in self.vars.values()
            if isinstance(v, UnitReal) and v.causality == Fmi2Causality.parameter
            and not math.isfinite(v.getter())
        ] or list(self.validate_parameters())
        if problems:
            for problem in problems:
                self.log(problem, Fmi2Status.error)
            raise ValueError("; ".join(problems))
        self.initialize_state()
        self._initialized = True
        self._outputs_stale = True
        self._refresh_outputs()

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: :meth:`advance`, then mark outputs for recomputation. A discarded step is
        logged with fmi2Discard status: ``doStep from t = ... s by ... s discarded: <reason>``.

        A step with a Real input that is not finite is discarded before :meth:`advance`, so the
        state stays that before the call (fmi2Discard, not fmi2Error: pythonfmu 0.7 cannot return
        fmi2Error)."""
        try:
            not_finite = self._non_finite_inputs()
            if not_finite:
                many = len(not_finite) > 1
                raise StepDiscarded(f"the input{'s' * many} {', '.join(not_finite)} {'are' if many else 'is'} "
                                    "not finite; nothing was integrated")
            completed = self.advance(current_time, step_size)
            reason = "advance gave no reason"
        except StepDiscarded as discarded:
            completed, reason = False, str(discarded)
        if not completed:
            self.log(f"doStep from t = {current_time!r} s by {step_size!r} s discarded: {reason}", Fmi2Status.discard)
        self._outputs_stale = True
        return completed

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal, after recomputing stale outputs."""
        self._refresh_outputs()
        return super().get_real(vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:
        """fmi2GetInteger, after recomputing stale outputs."""
        self._refresh_outputs()
        return super().get_integer(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """fmi2GetBoolean, after recomputing stale outputs."""
        self._refresh_outputs()
        return super().get_boolean(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        """fmi2GetString, after recomputing stale outputs."""
        self._refresh_outputs()
        return super().get_string(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal; outputs are recomputed at the next read."""
        super().set_real(vrs, values)
        self._outputs_stale = True

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """fmi2SetInteger; outputs are recomputed at the next read."""
        super().set_integer(vrs, values)
        self._outputs_stale = True

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """fmi2SetBoolean; outputs are recomputed at the next read."""
        super().set_boolean(vrs, values)
        self._outputs_stale = True

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """fmi2SetString; outputs are recomputed at the next read."""
        super().set_string(vrs, values)
        self._outputs_stale = True

    def _get_fmu_state(self) -> dict[str, Any]:
        """fmi2GetFMUstate: a copy of every non-plumbing instance attribute (``_snapshot``)."""
        return {k: _snapshot(v) for k, v in self.__dict__.items() if k not in _NOT_STATE}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """fmi2SetFMUstate: restore a copy of ``state`` (which stays reusable)."""
        self.__dict__.update({k: _snapshot(v) for k, v in state.items()})

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        """fmi2SerializeFMUstate payload (pickle)."""
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        """fmi2DeSerializeFMUstate: inverse of :meth:`_fmu_state_to_bytes`; trusted bytes only."""
        return pickle.loads(data)

    # ------------------------------------------------------------------ internals
    def _refresh_outputs(self) -> None:
        """Run :meth:`update_outputs` once after initialization if inputs or state changed; an output
        that declares a direct dependency on an input that is not finite reads NaN."""
        if self._initialized and self._outputs_stale:
            self.update_outputs()
            not_finite = {name for name, value in self._real_inputs() if not math.isfinite(value)}
            for v in self.vars.values() if not_finite else ():
                if isinstance(v, UnitReal) and not_finite.intersection(self._depends_on.get(v.name, ())):
                    v.setter(math.nan)
            self._outputs_stale = False

    def _real_inputs(self) -> list[tuple[str, float]]:
        """(name, value) of every Real input (the variables found once, at the first call: every
        variable is registered by then; a scan of all of them at each step and read cost 30 us)."""
        if "_real_input_variables" not in self.__dict__:
            self._real_input_variables = tuple(v for v in self.vars.values()
                                               if isinstance(v, UnitReal) and v.causality == Fmi2Causality.input)
        return [(v.name, v.getter()) for v in self._real_input_variables]

    def _non_finite_inputs(self) -> list[str]:
        """``name = value unit`` of every Real input that is not finite."""
        return [f"{name} = {value!r} {self._unit_of(name)}" for name, value in self._real_inputs()
                if not math.isfinite(value)]

    def _unit_of(self, name: str) -> str:
        """Return the unit of the UnitReal variable ``name``, or ``""``."""
        for v in self.vars.values():
            if v.name == name and isinstance(v, UnitReal):
                return v.unit
        return ""


#: Values a state snapshot shares instead of copying: they cannot change in place.
_IMMUTABLE = (int, float, complex, str, bytes, bool, type(None))


def _snapshot(value: Any) -> Any:
    """An independent copy of one state attribute: immutable values and frozen dataclasses (the
    parameter sets) are shared, numpy arrays copied, anything else deep-copied."""
    if isinstance(value, _IMMUTABLE) or getattr(getattr(value, "__dataclass_params__", None), "frozen", False):
        return value
    if isinstance(value, np.ndarray):
        return value.copy()
    return copy.deepcopy(value)


def _effective_initial(var: ScalarVariable) -> Fmi2Initial:
    """Return ``initial`` of an output, applying the FMI 2.0 default when unset."""
    if var.initial is not None:
        return var.initial
    if var.variability == Fmi2Variability.constant:
        return Fmi2Initial.exact
    return Fmi2Initial.calculated
