"""The FMI 3.0 model description, written from the FMI 2.0 one (fmu/modelDescription.xml stays the one
list of the model's variables): typed variables (Real as Float64, Integer as Int32, Boolean), the
independent variable `time` at value reference 0, the instantiation token where FMI 2.0 has its GUID,
the model structure by value reference instead of by index; and the build description fmpy and other
tools build an FMI 3.0 source FMU from."""

from __future__ import annotations

import xml.etree.ElementTree as ET

TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
COPIED = ("name", "valueReference", "description", "causality", "variability", "initial")
GLUE = "fmi3.c"  # the one FMI 3.0 glue, in place of the FMI 2.0 build's fmi2.c


def model_description(fmi2: str) -> str:
    """The FMI 3.0 co-simulation description of the model an FMI 2.0 description gives."""
    old = ET.fromstring(fmi2)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "instantiationToken": old.attrib["guid"],
        **{k: v for k, v in old.attrib.items() if k not in ("fmiVersion", "guid", "numberOfEventIndicators")}})
    cs = old.find("CoSimulation")
    assert cs is not None
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cs.attrib["modelIdentifier"], "canHandleVariableCommunicationStepSize": "true",
        "hasEventMode": "false", "canGetAndSetFMUState": "false", "canSerializeFMUState": "false",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false"})
    for section in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        element = old.find(section)
        if element is not None:
            root.append(element)
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": "0", "causality": "independent",
                                         "variability": "continuous", "description": "simulation time"})
    references = []  # FMI 2.0's indices (from 1) into ModelVariables, as value references
    for scalar in old.iter("ScalarVariable"):
        typed = next(iter(scalar))
        attributes = {k: scalar.attrib[k] for k in COPIED if k in scalar.attrib}
        attributes.update(typed.attrib)
        ET.SubElement(variables, TYPES[typed.tag], attributes)
        references.append(scalar.attrib["valueReference"])
    structure = ET.SubElement(root, "ModelStructure")
    for kind, tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in old.iterfind(f"ModelStructure/{kind}/Unknown"):
            attributes = {"valueReference": references[int(unknown.attrib["index"]) - 1]}
            if "dependencies" in unknown.attrib:
                attributes["dependencies"] = " ".join(references[int(i) - 1]
                                                      for i in unknown.attrib["dependencies"].split())
            ET.SubElement(structure, tag, attributes)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_description(fmi2: str, network: str | None = None) -> str:
    """sources/buildDescription.xml for the FMI 3.0 build of the model an FMI 2.0 description gives: its
    source files, with the one FMI 3.0 glue for fmi2.c and the plant as its model (plant3.c); `network`:
    the model identifier of the network build, whose model is the plant behind its CAN node (network3.c
    and the node's sources) instead."""
    from hil.plant.network_fmu import NETWORK_SOURCES
    from hil.source_fmu import build_description as source_build_description

    old = ET.fromstring(fmi2)
    cs = old.find("CoSimulation")
    assert cs is not None
    names = [GLUE if listed.attrib["name"] == "fmi2.c" else listed.attrib["name"]
             for listed in cs.iterfind("SourceFiles/File")]
    return source_build_description(network or cs.attrib["modelIdentifier"],
                                    [*names, *(("network3.c", *NETWORK_SOURCES) if network else ("plant3.c",))])
