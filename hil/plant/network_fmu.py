"""What the build writes for `SpacecraftCAN.fmu`, the plant as an FMI-LS-BUS CAN network FMU (FMI 3.0
co-simulation, network abstraction): the ICD's frame table in C (icd.h, icd.c) from the one DBC, and the
model description with its node's parameters (hil.icd.lsbus writes the bus terminal, its terminals file
and the layered standard's manifest, as for every network FMU here). The C side (can_node.c, lsbus.c,
canframe.c) is the plant's own CAN node; network3.c makes the plant behind it a model of the one FMI 3.0
glue (hil/fmi/fmi3.c)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from hil.icd.database import E2E_SUFFIXES, RIG, database, frame_ids
from hil.icd.lsbus import terminal_variables

MODEL_IDENTIFIER = "SpacecraftCAN"
NETWORK_SOURCES = ("icd.c", "canframe.c", "lsbus.c", "can_node.c")  # beside network3.c and the FMI 3.0 glue
COUNTER_START, CRC_START = 52, 56  # where every frame of the ICD keeps its E2E counter and CRC
HEADER = "/* Written by the build from hil/icd/spacecraft.dbc (the one ICD): do not edit. */\n"


def icd_sources() -> tuple[str, str]:
    """icd.h (frame indices, signal positions within their frame) and icd.c (the table canframe.c reads)."""
    rig = frame_ids(RIG)
    enums: list[str] = []
    frames: list[str] = []
    rows: list[str] = []
    for index, m in enumerate(database().messages):
        e2e = {s.name[len(m.name) + 1:]: s.start for s in m.signals if s.name.endswith(E2E_SUFFIXES)}
        if e2e != {"counter": COUNTER_START, "crc": CRC_START}:
            raise ValueError(f"{m.name}: the network FMU expects its counter at bit 52 and its CRC at bit 56")
        payload = [s for s in m.signals if not s.name.endswith(E2E_SUFFIXES)]
        if any(s.byte_order != "little_endian" for s in payload):
            raise ValueError(f"{m.name}: the network FMU packs little-endian signals only")
        enums.append(f"    ICD_{m.name} = {index},")
        enums += [f"    ICD_{m.name}__{s.name} = {k}," for k, s in enumerate(payload)]
        frames.append(f"    {{0x{m.frame_id:03X}, {len(rows)}, {len(payload)}, {str(m.frame_id in rig).lower()}}},"
                      f"  /* {m.name} */")
        rows += [f"    {{{s.start}, {s.length}, {str(s.is_signed).lower()}, {float(s.scale)!r}, {float(s.offset)!r}, "
                 f"{float(s.minimum or 0)!r}, {float(s.maximum or 0)!r}}},  /* {m.name}.{s.name} */" for s in payload]
    header = (HEADER + "#ifndef SPACECRAFT_ICD_H\n#define SPACECRAFT_ICD_H\n\n#include \"canframe.h\"\n\n"
              f"#define ICD_N_FRAMES {len(frames)}\n\nenum {{\n" + "\n".join(enums) + "\n};\n\n"
              "extern const IcdFrame ICD_FRAMES[ICD_N_FRAMES];\nextern const IcdSignal ICD_SIGNALS[];\n\n#endif\n")
    source = (HEADER + "#include \"icd.h\"\n\nconst IcdFrame ICD_FRAMES[ICD_N_FRAMES] = {\n" + "\n".join(frames)
              + "\n};\n\nconst IcdSignal ICD_SIGNALS[] = {\n" + "\n".join(rows) + "\n};\n")
    return header, source


def model_description(fmi3: str, token: str) -> str:
    """The network FMU's description from the plain FMI 3.0 one: event mode, its own token and identifier,
    the voltages no longer inputs (the wheel driver sets them from WHEEL_CMD), the node's parameters, and
    the bus terminal's variables."""
    root = ET.fromstring(fmi3)
    root.set("modelName", MODEL_IDENTIFIER)
    root.set("instantiationToken", token)
    root.set("description", root.get("description", "") + ", as a CAN network FMU (FMI-LS-BUS, low cut)")
    cs = root.find("CoSimulation")
    assert cs is not None
    cs.set("modelIdentifier", MODEL_IDENTIFIER)
    cs.set("hasEventMode", "true")
    cs.set("canHandleVariableCommunicationStepSize", "false")  # one step is one control cycle
    variables = root.find("ModelVariables")
    assert variables is not None
    for v in variables:
        if v.get("name", "").startswith("V["):
            v.set("causality", "local")
            v.set("initial", "exact")
            v.set("description", "wheel motor voltage the driver applies (from WHEEL_CMD, or zero on watchdog)")
    ET.SubElement(variables, "Float64", {
        "name": "control_period", "valueReference": "400", "causality": "parameter", "variability": "fixed",
        "unit": "s", "start": "0.1", "description": "one control cycle: SYNC's period, and every communication step"})
    ET.SubElement(variables, "Int32", {
        "name": "watchdog_cycles", "valueReference": "401", "causality": "parameter", "variability": "fixed",
        "start": "3", "description": "cycles without a valid command after which the wheels are held at zero volts"})
    structure = root.find("ModelStructure")
    assert structure is not None
    terminal_variables(variables, structure)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
