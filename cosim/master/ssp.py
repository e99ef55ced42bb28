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
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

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


def _tag(element: ET.Element) -> str:
    return element.tag.split("}")[-1]


def _units(node: ET.Element | None) -> dict[str, UnitDefinition]:
    """The ``ssc:Unit`` definitions under ``node`` (ssd:Units or ssv:Units)."""
    units = {}
    for unit in ([] if node is None else node.iterfind("ssc:Unit", NS)):
        base = unit.find("ssc:BaseUnit", NS)
        attrs = {} if base is None else base.attrib
        units[unit.get("name")] = UnitDefinition(tuple(int(attrs.get(b, 0)) for b in BASE_UNITS),
                                                 float(attrs.get("factor", 1.0)), float(attrs.get("offset", 0.0)))
    return units


def _parameter_set(node: ET.Element, where: str, units: dict | None = None) -> dict:
    """name -> value of an ssv:ParameterSet; a Real's unit attribute goes into ``units``."""
    values = {}
    for parameter in node.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = parameter.get("name")
        (typed,) = list(parameter) or [None]
        if name is None or typed is None or typed.get("value") is None:
            raise SystemValidationError([f"{where}: malformed ssv:Parameter {name!r}"])
        text, kind = typed.get("value"), _tag(typed)
        try:
            values[name] = {"Real": float, "Integer": int, "String": str,
                            "Boolean": lambda s: s.lower() in ("true", "1")}[kind](text)
        except (KeyError, ValueError):
            raise SystemValidationError([f"{where}: parameter {name!r}: bad {kind} value {text!r}"]) from None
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
            definitions.update(_units(root.find("ssv:Units", NS)))
            values.update(_parameter_set(root, f"{ssv}", value_units))
        else:
            for pset in binding.iterfind("ssd:ParameterValues/ssv:ParameterSet", NS):
                definitions.update(_units(pset.find("ssv:Units", NS)))
                values.update(_parameter_set(pset, where, value_units))
    return values, value_units, definitions


def _parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except FileNotFoundError:
        raise SystemValidationError([f"file not found: {path}"]) from None
    except ET.ParseError as err:
        raise SystemValidationError([f"malformed XML in {path}: {err}"]) from None


def read_ssd(path: str | Path) -> System:
    """Parse an ``.ssd`` file; FMU sources and ``.ssv`` files are relative to its folder."""
    path = Path(path)
    root = _parse_xml(path)
    if root.tag != f"{{{SSD}}}SystemStructureDescription":
        raise SystemValidationError([f"{path}: root element is {root.tag}, not ssd:SystemStructureDescription"])
    system_node = root.find("ssd:System", NS)
    if system_node is None:
        raise SystemValidationError([f"{path}: no ssd:System"])
    components, problems = {}, []
    units = _units(root.find("ssd:Units", NS))
    for node in system_node.iterfind("ssd:Elements/ssd:Component", NS):
        name, source = node.get("name"), node.get("source")
        if name in components:
            problems.append(f"component {name!r} is defined twice")
            continue
        component = Component(name, path.parent / (source or ""))
        for c in node.iterfind("ssd:Connectors/ssd:Connector", NS):
            typed = next(iter(c), None)
            component.connectors[c.get("name")] = Connector(
                c.get("name"), c.get("kind"), _tag(typed) if typed is not None else "Real",
                typed.get("unit") if typed is not None else None)
        component.parameters, component.parameter_units, defined = _bindings(node, path, f"{path}: component {name!r}")
        units.update(defined)
        components[name] = component
    # system-level bindings name "component.parameter"; a component's own binding takes precedence
    values, value_units, defined = _bindings(system_node, path, f"{path}: system {system_node.get('name')!r}")
    units.update(defined)
    for key, value in values.items():
        element, _, parameter = key.partition(".")
        if element not in components or not parameter:
            problems.append(f"system parameter binding {key!r}: no component {element!r}")
        elif parameter not in components[element].parameters:
            components[element].parameters[parameter] = value
            if key in value_units:
                components[element].parameter_units[parameter] = value_units[key]
    connections = [Connection(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                              c.get("endConnector"))
                   for c in system_node.iterfind("ssd:Connections/ssd:Connection", NS)]
    system = System(root.get("name", path.stem), path, components, connections, units=units, problems=problems)
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        system.start_time = float(experiment.get("startTime", 0.0))
        stop = experiment.get("stopTime")
        system.stop_time = float(stop) if stop is not None else None
        fixed = experiment.find(".//osp:FixedStepAlgorithm", NS)
        if fixed is not None:
            system.step_size = float(fixed.get("baseStepSize"))
    annotation = f"ssd:Annotations/ssc:Annotation[@type='{TVC_ANNOTATION}']"
    for signal in root.iterfind(f"{annotation}/tvc:Annotations/tvc:Signal", NS):
        system.signals[signal.get("role")] = signal.get("variable")
    for sampled in root.iterfind(f"{annotation}/tvc:Annotations/tvc:SamplePeriod", NS):
        system.sample_periods[sampled.get("component")] = sampled.get("parameter")
    for link in root.iterfind(f"{annotation}/tvc:Annotations/tvc:ParameterLink", NS):
        (start, start_var), (end, end_var) = (link.get(k, "").split(".", 1) if "." in link.get(k, "") else
                                              (link.get(k, ""), "") for k in ("source", "target"))
        system.parameter_links.append(Connection(start, start_var, end, end_var))
    return system


def read_system(path: str | Path, extract_dir: str | Path | None = None) -> System:
    """Read an ``.ssp`` archive (extracted to ``extract_dir`` or a temporary folder) or an ``.ssd``."""
    path = Path(path)
    if not path.exists():
        raise SystemValidationError([f"system file not found: {path}"])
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
        raise SystemValidationError([f"{path} is not an SSP (zip) archive"]) from None
    ssd = target / "SystemStructure.ssd"
    if not ssd.exists():
        raise SystemValidationError([f"{path} has no SystemStructure.ssd"])
    system = read_ssd(ssd)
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
