"""SSP 1.0 reading and writing: an ``.ssp`` archive, or an ``.ssd`` beside its FMUs.

Only what the master uses is modelled: components with FMU sources, connectors, connections,
parameter bindings (inline ``ssd:ParameterValues`` or ``.ssv`` files, parameter names relative
to their component), the default experiment (start and stop time [s], and libcosim's
``osp:FixedStepAlgorithm`` step size [s]), and a ``tvc-cosim`` annotation holding one
``tvc:Annotations`` element (SSP 1.0 allows one element per ``ssc:Annotation``) with

- ``tvc:Signal role=... variable=comp.var``: which variable plays which role in the paper's tables;
- ``tvc:ParameterLink source=comp.calculatedParameter target=comp.parameter``: a parameter taken
  from another FMU at initialization (the motor's reflected rotor inertia into the spacecraft's
  drive inertia). SSP connections may only end at inputs for libcosim, hence an annotation; other
  masters ignore it and use the parameter's bound value;
- ``tvc:SamplePeriod component=... parameter=...``: the parameter holding a component's sample
  period [s] (0: continuous), whose instants k * period the adaptive algorithm meets.
"""

from __future__ import annotations

import atexit
import math
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
import zlib
from pathlib import Path

from cosim.master.checks import Problem
from cosim.master.errors import SystemValidationError
from cosim.master.system import (
    BASE_UNITS,
    NS,
    OSP,
    OSP_ANNOTATION,
    SSC,
    SSD,
    SSV,
    TVC,
    TVC_ANNOTATION,
    Component,
    Connection,
    Connector,
    System,
    UnitDefinition,
)

#: The connector kinds of SSP 1.0.
CONNECTOR_KINDS = ("input", "output", "inout", "parameter", "calculatedParameter")
#: What our annotation may hold, and the attributes each element needs.
TVC_ELEMENTS = {"Signal": ("role", "variable"), "ParameterLink": ("source", "target"),
                "SamplePeriod": ("component", "parameter")}


def _tag(element: ET.Element) -> str:
    return element.tag.split("}")[-1]


def _malformed(where: str, message: str) -> SystemValidationError:
    return SystemValidationError([Problem("ssd", f"{where}: {message}")])


def _number(element: ET.Element, attribute: str, where: str, default: float | None = None, convert=float):
    """The attribute as a finite number (``default`` if absent); SystemValidationError naming it otherwise."""
    text = element.get(attribute)
    if text is None:
        return default
    try:
        value = convert(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise _malformed(where, f"{_tag(element)} {attribute}={text!r} is not a finite number")
    return value


def _units(node: ET.Element | None, where: str) -> dict[str, UnitDefinition]:
    """The ``ssc:Unit`` definitions under ``node`` (ssd:Units or ssv:Units)."""
    units = {}
    for unit in ([] if node is None else node.iterfind("ssc:Unit", NS)):
        name = unit.get("name")
        if not name:
            raise _malformed(where, "an ssc:Unit has no name")
        base = unit.find("ssc:BaseUnit", NS)
        base = ET.Element("BaseUnit") if base is None else base
        at = f"{where}: unit {name!r}"
        units[name] = UnitDefinition(tuple(_number(base, b, at, 0, int) for b in BASE_UNITS),
                                     _number(base, "factor", at, 1.0), _number(base, "offset", at, 0.0))
        if units[name].factor == 0:
            raise _malformed(at, "BaseUnit factor='0': a unit needs a factor other than 0")
    return units


def _boolean(text: str) -> bool:
    """An xs:boolean: true, false, 1 or 0."""
    if text not in ("true", "false", "1", "0"):
        raise ValueError(text)
    return text in ("true", "1")


def _parameter_set(node: ET.Element, where: str, units: dict | None = None) -> dict:
    """name -> value of an ssv:ParameterSet; a Real's unit attribute goes into ``units``."""
    values = {}
    for parameter in node.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = parameter.get("name")
        given = [child for child in parameter if _tag(child) != "Annotations"]
        if len(given) > 1:
            raise _malformed(where, f"parameter {name!r} has {len(given)} values "
                                    f"({', '.join(_tag(t) for t in given)}); give one")
        if name is None or not given or given[0].get("value") is None:
            raise _malformed(where, f"malformed ssv:Parameter {name!r}")
        if name in values:
            raise _malformed(where, f"parameter {name!r} is given twice in one parameter set")
        (typed,) = given
        text, kind = typed.get("value"), _tag(typed)
        if kind not in ("Real", "Integer", "String", "Boolean"):
            raise _malformed(where, f"parameter {name!r}: ssv:{kind} values are not supported "
                                    "(Real, Integer, Boolean and String are)")
        try:
            values[name] = {"Real": float, "Integer": int, "String": str, "Boolean": _boolean}[kind](text)
        except ValueError:
            raise _malformed(where, f"parameter {name!r}: bad {kind} value {text!r}") from None
        if units is not None and typed.get("unit"):
            units[name] = typed.get("unit")
    return values


def _bindings(node: ET.Element, path: Path, where: str) -> tuple[dict, dict, dict]:
    """(values, units of values, unit definitions) of the ssd:ParameterBindings of ``node``, in
    document order (a later binding overrides an earlier one); ``.ssv`` files relative to ``path``."""
    values, value_units, definitions = {}, {}, {}
    for binding in node.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if binding.get("source"):
            ssv = path.parent / binding.get("source")
            root = _parse_xml(ssv)
            if root.tag != f"{{{SSV}}}ParameterSet":
                raise _malformed(str(ssv), f"root element is {root.tag}, not ssv:ParameterSet")
            definitions.update(_units(root.find("ssv:Units", NS), str(ssv)))
            values.update(_parameter_set(root, f"{ssv}", value_units))
        else:
            for pset in binding.iterfind("ssd:ParameterValues/ssv:ParameterSet", NS):
                definitions.update(_units(pset.find("ssv:Units", NS), where))
                values.update(_parameter_set(pset, where, value_units))
    return values, value_units, definitions


def _parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except FileNotFoundError:
        raise SystemValidationError([Problem("ssd", f"file not found: {path}")]) from None
    except ET.ParseError as err:
        raise SystemValidationError([Problem("ssd", f"malformed XML in {path}: {err}")]) from None
    except OSError as err:
        raise SystemValidationError([Problem("ssd", f"cannot read {path}: {err.strerror or err}")]) from None


def _connector(node: ET.Element, where: str) -> Connector:
    """An ssd:Connector: name, kind, and the type and unit of its ssc: type element (default Real)."""
    name, kind = node.get("name"), node.get("kind")
    if not name or kind not in CONNECTOR_KINDS:
        raise _malformed(where, f"connector {name!r} of kind {kind!r}: a connector needs a name and a kind "
                                f"of {', '.join(CONNECTOR_KINDS)}")
    typed = next((child for child in node if child.tag.startswith(f"{{{SSC}}}")), None)
    if typed is not None and _tag(typed) not in ("Real", "Integer", "Boolean", "String"):
        raise _malformed(where, f"connector {name!r}: ssc:{_tag(typed)} connectors are not supported "
                                "(Real, Integer, Boolean and String are)")
    return Connector(name, kind, _tag(typed) if typed is not None else "Real",
                     typed.get("unit") if typed is not None else None)


def _connection(node: ET.Element, where: str) -> Connection:
    ends = [node.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector")]
    if not all(ends):
        raise _malformed(where, "an ssd:Connection needs startElement, startConnector, endElement and endConnector; "
                                f"got {dict(node.attrib)}")
    return Connection(*ends)


def _experiment(root: ET.Element, system: System, where: str) -> None:
    """Start and stop time [s] and the fixed step [s] of the ssd:DefaultExperiment, into ``system``."""
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is None:
        return
    system.start_time = _number(experiment, "startTime", where, 0.0)
    system.stop_time = _number(experiment, "stopTime", where)
    fixed = experiment.find(".//osp:FixedStepAlgorithm", NS)
    if fixed is not None:
        if fixed.get("baseStepSize") is None:
            raise _malformed(where, "osp:FixedStepAlgorithm has no baseStepSize [s]")
        system.step_size = _number(fixed, "baseStepSize", where)


def _annotations(root: ET.Element, system: System, where: str) -> None:
    """Our annotation (signals, parameter links, sample periods) into ``system``. An element of our
    namespace or an annotation of our type anywhere else, an unknown element, a missing attribute
    or a name given twice is refused: it would be dropped silently."""
    read = [node for annotation in root.iterfind(f"ssd:Annotations/ssc:Annotation[@type='{TVC_ANNOTATION}']", NS)
            for node in annotation.iterfind("tvc:Annotations", NS)]
    expected = (f"expected ssd:Annotations/ssc:Annotation type={TVC_ANNOTATION!r}/tvc:Annotations/"
                f"tvc:{{{','.join(TVC_ELEMENTS)}}} under the root")
    placed = {id(node) for node in read} | {id(child) for node in read for child in node}
    for parent in root.iter():
        for child in parent:
            ours = child.tag.startswith(f"{{{TVC}}}") or child.get("type") == TVC_ANNOTATION
            if ours and id(child) not in placed and not (_tag(child) == "Annotation" and
                                                         any(id(node) in placed for node in child)):
                raise _malformed(where, f"{_tag(parent)}/{_tag(child)} is not read by this master ({expected})")
    for node in read:
        for element in node:
            kind = _tag(element)
            if not element.tag.startswith(f"{{{TVC}}}") or kind not in TVC_ELEMENTS:
                raise _malformed(where, f"tvc:Annotations holds {element.tag}, which this master does not read "
                                        f"({expected})")
            missing = [a for a in TVC_ELEMENTS[kind] if not element.get(a)]
            if missing:
                raise _malformed(where, f"tvc:{kind} {dict(element.attrib)} has no {', '.join(missing)}")
            if kind == "Signal":
                if element.get("role") in system.signals:
                    raise _malformed(where, f"tvc:Signal role {element.get('role')!r} is given twice")
                system.signals[element.get("role")] = element.get("variable")
            elif kind == "SamplePeriod":
                if element.get("component") in system.sample_periods:
                    raise _malformed(where, f"tvc:SamplePeriod of {element.get('component')!r} is given twice")
                system.sample_periods[element.get("component")] = element.get("parameter")
            else:
                ends = [element.get(k).split(".", 1) for k in ("source", "target")]
                if not all(len(end) == 2 and all(end) for end in ends):
                    raise _malformed(where, f"tvc:ParameterLink {dict(element.attrib)}: source and target are "
                                            "component.variable")
                system.parameter_links.append(Connection(*ends[0], *ends[1]))


def read_ssd(path: str | Path) -> System:
    """Parse an ``.ssd`` file; FMU sources and ``.ssv`` files are relative to its folder.

    A malformed file, attribute or value raises SystemValidationError; names that do not resolve
    (a component defined twice, a system binding of no component) go to ``System.problems``."""
    path = Path(path)
    root = _parse_xml(path)
    if root.tag != f"{{{SSD}}}SystemStructureDescription":
        raise _malformed(str(path), f"root element is {root.tag}, not ssd:SystemStructureDescription")
    system_node = root.find("ssd:System", NS)
    if system_node is None:
        raise _malformed(str(path), "no ssd:System")
    if system_node.find("ssd:Elements/ssd:System", NS) is not None:
        raise _malformed(str(path), "nested ssd:System elements are not supported: give one flat system")
    components, problems = {}, []
    units = _units(root.find("ssd:Units", NS), str(path))
    for node in system_node.iterfind("ssd:Elements/ssd:Component", NS):
        name, source = node.get("name"), node.get("source")
        if not name or not source:
            raise _malformed(str(path), f"ssd:Component {dict(node.attrib)} needs a name and a source (the FMU)")
        if name in components:
            problems.append(Problem("ssd", f"component {name!r} is defined twice"))
            continue
        where = f"{path}: component {name!r}"
        component = Component(name, path.parent / source)
        for c in node.iterfind("ssd:Connectors/ssd:Connector", NS):
            connector = _connector(c, where)
            if connector.name in component.connectors:
                raise _malformed(where, f"connector {connector.name!r} is defined twice")
            component.connectors[connector.name] = connector
        component.parameters, component.parameter_units, defined = _bindings(node, path, where)
        units.update(defined)
        components[name] = component
    # system-level bindings name "component.parameter"; a component's own binding takes precedence
    values, value_units, defined = _bindings(system_node, path, f"{path}: system {system_node.get('name')!r}")
    units.update(defined)
    for key, value in values.items():
        element, _, parameter = key.partition(".")
        if element not in components or not parameter:
            problems.append(Problem("unknown-component", f"system parameter binding {key!r}: no component "
                                                         f"{element!r}"))
        elif parameter not in components[element].parameters:
            components[element].parameters[parameter] = value
            if key in value_units:
                components[element].parameter_units[parameter] = value_units[key]
    connections = [_connection(c, str(path)) for c in system_node.iterfind("ssd:Connections/ssd:Connection", NS)]
    system = System(root.get("name", path.stem), path, components, connections, units=units, problems=problems)
    _experiment(root, system, f"{path}: ssd:DefaultExperiment")
    _annotations(root, system, str(path))
    return system


def read_system(path: str | Path, extract_dir: str | Path | None = None) -> System:
    """Read an ``.ssp`` archive (extracted to ``extract_dir`` or a temporary folder) or an ``.ssd``."""
    path = Path(path)
    if not path.exists():
        raise SystemValidationError([Problem("ssd", f"system file not found: {path}")])
    if path.is_dir():
        raise SystemValidationError([Problem("ssd", f"{path} is a folder, not an .ssp archive or .ssd file")])
    if path.suffix.lower() != ".ssp":
        return read_ssd(path)
    if extract_dir:
        target = Path(extract_dir)
    else:
        target = Path(tempfile.mkdtemp(prefix="tvc_ssp_"))
        atexit.register(shutil.rmtree, target, True)
    try:
        with zipfile.ZipFile(path) as archive:
            archive.extractall(target)
    except zipfile.BadZipFile:
        raise SystemValidationError([Problem("ssd", f"{path} is not an SSP (zip) archive")]) from None
    except (zlib.error, EOFError, OSError) as err:
        raise SystemValidationError([Problem("ssd", f"{path}: damaged SSP archive, cannot extract it to {target}: "
                                                    f"{err}")]) from None
    ssd = target / "SystemStructure.ssd"
    if not ssd.is_file():
        raise SystemValidationError([Problem("ssd", f"{path} has no SystemStructure.ssd")])
    try:
        system = read_ssd(ssd)
    except SystemValidationError as err:       # named after the archive, not the extraction
        raise SystemValidationError([Problem(kind, message.replace(str(target), str(path))) for kind, message
                                     in zip(err.kinds, err.problems)]) from None
    system.path = path          # messages name the archive, not the extraction
    return system


def write_ssd(system: System, path: str | Path) -> Path:
    """Write ``system`` as an SSP 1.0 ``.ssd`` (literal ssd/ssc/ssv/osp prefixes, as libcosim
    requires; parameters inline per component, names relative to the component; FMU sources
    relative to the file's folder)."""
    path = Path(path)
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", name=system.name, version="1.0")
    system_node = ET.SubElement(root, f"{{{SSD}}}System", name=system.name)
    elements = ET.SubElement(system_node, f"{{{SSD}}}Elements")
    for component in system.components.values():
        node = ET.SubElement(elements, f"{{{SSD}}}Component", name=component.name,
                             type="application/x-fmu-sharedlibrary", source=Path(component.source).name)
        connectors = ET.SubElement(node, f"{{{SSD}}}Connectors")
        for c in component.connectors.values():
            conn = ET.SubElement(connectors, f"{{{SSD}}}Connector", name=c.name, kind=c.kind)
            typed = ET.SubElement(conn, f"{{{SSC}}}{c.type}")
            if c.unit:
                typed.set("unit", c.unit)
        if component.parameters:
            bindings = ET.SubElement(node, f"{{{SSD}}}ParameterBindings")
            values = ET.SubElement(ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding"), f"{{{SSD}}}ParameterValues")
            pset = ET.SubElement(values, f"{{{SSV}}}ParameterSet", version="1.0", name=f"{component.name}_parameters")
            params = ET.SubElement(pset, f"{{{SSV}}}Parameters")
            for name, value in component.parameters.items():
                kind = ("Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int)
                        else "Real" if isinstance(value, float) else "String")
                text = str(value).lower() if isinstance(value, bool) else repr(value) if kind == "Real" else str(value)
                ET.SubElement(ET.SubElement(params, f"{{{SSV}}}Parameter", name=name), f"{{{SSV}}}{kind}", value=text)
    connections = ET.SubElement(system_node, f"{{{SSD}}}Connections")
    for c in system.connections:
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement=c.start_element,
                      startConnector=c.start_connector, endElement=c.end_element, endConnector=c.end_connector)
    experiment = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime=repr(system.start_time))
    if system.stop_time is not None:
        experiment.set("stopTime", repr(system.stop_time))
    if system.step_size is not None:
        annotation = ET.SubElement(ET.SubElement(experiment, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                                   type=OSP_ANNOTATION)
        ET.SubElement(ET.SubElement(annotation, f"{{{OSP}}}Algorithm"), f"{{{OSP}}}FixedStepAlgorithm",
                      baseStepSize=repr(system.step_size), numWorkerThreads="0")
    if system.signals or system.parameter_links or system.sample_periods:
        annotation = ET.SubElement(ET.SubElement(ET.SubElement(root, f"{{{SSD}}}Annotations"),
                                                 f"{{{SSC}}}Annotation", type=TVC_ANNOTATION),
                                   f"{{{TVC}}}Annotations")
        for role, variable in system.signals.items():
            ET.SubElement(annotation, f"{{{TVC}}}Signal", role=role, variable=variable)
        for component, parameter in system.sample_periods.items():
            ET.SubElement(annotation, f"{{{TVC}}}SamplePeriod", component=component, parameter=parameter)
        for link in system.parameter_links:
            ET.SubElement(annotation, f"{{{TVC}}}ParameterLink", source=f"{link.start_element}.{link.start_connector}",
                          target=f"{link.end_element}.{link.end_connector}")
    ET.indent(root)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="UTF-8")
    return path


def write_ssp(system: System, path: str | Path) -> Path:
    """Write an ``.ssp`` archive: SystemStructure.ssd plus the components' FMUs."""
    path = Path(path)
    with tempfile.TemporaryDirectory() as tmp:
        ssd = write_ssd(system, Path(tmp) / "SystemStructure.ssd")
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.write(ssd, "SystemStructure.ssd")
            for fmu in sorted({Path(c.source) for c in system.components.values()}):
                archive.write(fmu, fmu.name)
    return path
