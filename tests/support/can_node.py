"""Build TestCanNode.fmu (tests/support/can_node.c around the one FMI 3.0 glue): a CAN node to the
contract of the FMI-LS-BUS guide's demo node, for running fmu-manipulation-toolbox's node-to-node case
with nodes of our own. Cached by a hash of its sources, as the bench's FMUs are."""

from __future__ import annotations

import hashlib
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

from hil.cache import cache_dir
from hil.icd import lsbus
from hil.plant.build import FMU_SOURCE_DIR
from hil.source_fmu import GLUE_SOURCES, build_description, compile_and_pack

IDENTIFIER = "TestCanNode"
MODEL = Path(__file__).with_name("can_node.c")
SOURCES = (MODEL, *GLUE_SOURCES, FMU_SOURCE_DIR / "sources" / "lsbus.c", FMU_SOURCE_DIR / "sources" / "lsbus.h")


def build_can_node() -> Path:
    digest = hashlib.sha256(b"".join(path.read_bytes() + b"\0" for path in (*SOURCES, Path(__file__))))
    key = digest.hexdigest()[:16]
    target = cache_dir() / f"can-node-{key}" / f"{IDENTIFIER}.fmu"
    if target.exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"spacecraft-hil/tests/can-node/{key}")) + "}"
    with tempfile.TemporaryDirectory(dir=target.parent) as work:
        unzipdir = Path(work).resolve() / "unzipped"
        (unzipdir / "sources").mkdir(parents=True)
        (unzipdir / "modelDescription.xml").write_text(_model_description(token))
        (unzipdir / "sources" / "buildDescription.xml").write_text(
            build_description(IDENTIFIER, (MODEL.name, "fmi3.c", "lifecycle.c", "lsbus.c")))
        for path in SOURCES:
            (unzipdir / "sources" / path.name).write_bytes(path.read_bytes())
        (unzipdir / "sources" / "guid.h").write_text(f'#define MODEL_GUID "{token}"\n')
        lsbus.write_terminal(unzipdir)
        compile_and_pack(unzipdir, Path(work), target, f"{IDENTIFIER}.fmu")
    return target


def _model_description(token: str) -> str:
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", "modelName": IDENTIFIER,
                                              "instantiationToken": token, "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": IDENTIFIER, "hasEventMode": "true",
                                         "canHandleVariableCommunicationStepSize": "true"})
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": "0", "causality": "independent",
                                         "variability": "continuous"})
    ET.SubElement(variables, "Int32", {"name": "received", "valueReference": "1", "causality": "output",
                                       "variability": "discrete", "initial": "exact", "start": "0",
                                       "description": "CAN frames heard so far"})
    structure = ET.SubElement(root, "ModelStructure")
    ET.SubElement(structure, "Output", {"valueReference": "1"})
    lsbus.terminal_variables(variables, structure)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
