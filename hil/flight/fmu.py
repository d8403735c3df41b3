"""Build `SpacecraftFlight.fmu`, the flight computer as an FMI-LS-BUS CAN network FMU (FMI 3.0
co-simulation): `flight.c`, the bench's Python flight software as a model of the one FMI 3.0 glue,
configured for one scenario (shipped in its resources), with the same bus terminal as the plant's
network FMU. Cached by a hash of what it is made of."""

from __future__ import annotations

import hashlib
import sysconfig
import tempfile
import uuid
import xml.etree.ElementTree as ET
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path

from hil.cache import cache_dir
from hil.flight.network_node import SCENARIO
from hil.icd import lsbus
from hil.source_fmu import GLUE_SOURCES, FmuBuildError, build_description, compile_and_pack

MODEL_IDENTIFIER = "SpacecraftFlight"
MODEL = Path(__file__).with_name("flight.c")  # the flight computer as a model of the one FMI 3.0 glue


def build_flight_fmu(scenario: Path, force: bool = False, announce: Callable[[], None] | None = None) -> Path:
    """The flight computer's network FMU for the scenario file, built unless the same one is cached
    (`announce()` is called when it builds)."""
    text = scenario.read_text()
    digest = hashlib.sha256()
    for part in (*(path.read_bytes() for path in (MODEL, *GLUE_SOURCES)), Path(__file__).read_bytes(),
                 Path(lsbus.__file__).read_bytes(), text.encode()):
        digest.update(part + b"\0")
    key = digest.hexdigest()[:16]
    target = cache_dir() / f"flight-{key}" / f"{MODEL_IDENTIFIER}.fmu"
    if target.exists() and not force:
        return target
    if announce:
        announce()
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").exists():
        raise FmuBuildError(f"building {MODEL_IDENTIFIER}.fmu needs Python's C headers, and {include} has no "
                            "Python.h: install them (python3-dev, or the interpreter's own build)")
    target.parent.mkdir(parents=True, exist_ok=True)
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"spacecraft-hil/flight/{key}")) + "}"
    with tempfile.TemporaryDirectory(dir=target.parent) as work:
        unzipdir = Path(work).resolve() / "unzipped"
        for folder in ("sources", "resources"):
            (unzipdir / folder).mkdir(parents=True)
        (unzipdir / "modelDescription.xml").write_text(model_description(token))
        (unzipdir / "sources" / "buildDescription.xml").write_text(
            build_description(MODEL_IDENTIFIER, (MODEL.name, "fmi3.c", "lifecycle.c")))
        for path in (MODEL, *GLUE_SOURCES):
            (unzipdir / "sources" / path.name).write_bytes(path.read_bytes())
        (unzipdir / "sources" / "guid.h").write_text(f'/* Written by the build. */\n#define MODEL_GUID "{token}"\n')
        (unzipdir / "resources" / SCENARIO).write_text(text)
        lsbus.write_terminal(unzipdir)
        # Python's headers; its symbols come from the importing process, as an extension module's do
        compile_and_pack(unzipdir, Path(work), target, f"{MODEL_IDENTIFIER}.fmu",
                         c_flags=f"-I{include} -Wno-missing-field-initializers")
    return target


def model_description(token: str) -> str:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": MODEL_IDENTIFIER, "instantiationToken": token,
        "description": "The attitude control flight computer (the bench's flight software) as a CAN network FMU "
                       "(FMI-LS-BUS, low cut)",
        "generationTool": f"spacecraft-hil {version('spacecraft-hil')}", "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER, "canHandleVariableCommunicationStepSize": "true", "hasEventMode": "true",
        "canGetAndSetFMUState": "false", "canSerializeFMUState": "false", "providesIntermediateUpdate": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false", "needsExecutionTool": "true"})
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": "0", "causality": "independent",
                                         "variability": "continuous", "description": "simulation time"})
    lsbus.terminal_variables(variables, ET.SubElement(root, "ModelStructure"))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
