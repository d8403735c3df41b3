"""FMI-LS-BUS 1.0 CAN operations, the ICD carried in a co-simulation (network abstraction): python-can
frames as CAN Transmit operations for a network FMU's Rx_Data, and the operations its Tx_Data holds read
back. Little endian; an operation is its op code (u32), its total length (u32, header included), then its arguments."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import can

FORMAT_ERROR, CAN_TRANSMIT = 0x01, 0x10
HEADER = struct.Struct("<II")  # op code, total length
TRANSMIT = struct.Struct("<IIIBBH")  # + id, ide, rtr, data length, then the data

TERMINAL = "ACS"  # the attitude control system's CAN network: the bus terminal of every network FMU here
MIME_TYPE = 'application/org.fmi-standard.fmi-ls-bus.can; version="1.0.0"'
LS_BUS = "org.fmi-standard.fmi-ls-bus"
MANIFEST = f"extra/{LS_BUS}/fmi-ls-manifest.xml"
TERMINALS = "terminalsAndIcons/terminalsAndIcons.xml"
# The terminal's variables, the same value references in every network FMU: (member, vr, type, causality,
# the clock's value reference for a clocked binary)
TERMINAL_VARIABLES = (("Rx_Data", 1001, "Binary", "input", "1002"), ("Rx_Clock", 1002, "Clock", "input", None),
                      ("Tx_Data", 1003, "Binary", "output", "1004"), ("Tx_Clock", 1004, "Clock", "output", None))


class OperationError(ValueError):
    """Tx_Data that is not a sequence of well-formed operations."""


@dataclass(frozen=True)
class Operation:
    code: int
    body: bytes  # everything after the header


def transmit(message: can.Message) -> bytes:
    """A CAN Transmit operation carrying `message`."""
    data = bytes(message.data)
    return TRANSMIT.pack(CAN_TRANSMIT, TRANSMIT.size + len(data), message.arbitration_id, message.is_extended_id,
                         message.is_remote_frame, len(data)) + data


def operations(data: bytes) -> list[Operation]:
    """The operations of a binary, in order; raises OperationError on a length that does not frame one."""
    found, at = [], 0
    while at < len(data):
        if len(data) - at < HEADER.size:
            raise OperationError(f"{len(data) - at} bytes left at offset {at}: shorter than an operation header")
        code, length = HEADER.unpack_from(data, at)
        if not HEADER.size <= length <= len(data) - at:
            raise OperationError(f"operation 0x{code:02X} at offset {at} says {length} bytes, "
                                 f"{len(data) - at} are left")
        found.append(Operation(code, bytes(data[at + HEADER.size: at + length])))
        at += length
    return found


def frame(operation: Operation) -> can.Message:
    """The frame a CAN Transmit operation carries."""
    if operation.code != CAN_TRANSMIT or len(operation.body) < TRANSMIT.size - HEADER.size:
        raise OperationError(f"operation 0x{operation.code:02X} of {len(operation.body)} bytes is not a CAN Transmit")
    frame_id, ide, rtr, size = struct.unpack_from("<IBBH", operation.body)
    data = operation.body[TRANSMIT.size - HEADER.size:]
    if len(data) != size:
        raise OperationError(f"CAN Transmit 0x{frame_id:03X} says {size} data bytes and carries {len(data)}")
    return can.Message(arbitration_id=frame_id, is_extended_id=bool(ide), is_remote_frame=bool(rtr), data=data)


def refused(operation: Operation) -> bytes:
    """What a Format Error quotes: the bytes of the operation it refused."""
    if operation.code != FORMAT_ERROR:
        raise OperationError(f"operation 0x{operation.code:02X} is not a Format Error")
    (size,) = struct.unpack_from("<H", operation.body)
    return operation.body[2: 2 + size]


def terminal_variables(variables: ET.Element, structure: ET.Element) -> None:
    """A network FMU's bus terminal in its model description: the four variables (triggered clocks), the
    outputs among them listed ahead of the initial unknowns, and the output clock as an initial unknown."""
    for member, vr, kind, causality, clocks in TERMINAL_VARIABLES:
        attributes = {"name": f"{TERMINAL}.{member}", "valueReference": str(vr), "causality": causality,
                      "variability": "discrete"}
        if kind == "Clock":
            attributes["intervalVariability"] = "triggered"
        else:
            attributes.update(mimeType=MIME_TYPE, clocks=str(clocks))
            if causality == "output":
                attributes["initial"] = "calculated"
        variable = ET.SubElement(variables, kind, attributes)
        if kind == "Binary" and causality == "input":
            ET.SubElement(variable, "Start", {"value": ""})  # nothing received
    first_unknown = next((i for i, e in enumerate(structure) if e.tag != "Output"), len(structure))
    for offset, reference in enumerate(("1003", "1004")):
        structure.insert(first_unknown + offset, ET.Element("Output", {"valueReference": reference}))
    ET.SubElement(structure, "InitialUnknown", {"valueReference": "1004"})  # Tx_Data is clocked


def terminals() -> str:
    """terminalsAndIcons.xml: the one bus terminal."""
    root = ET.Element("fmiTerminalsAndIcons", {"fmiVersion": "3.0"})
    terminal = ET.SubElement(ET.SubElement(root, "Terminals"), "Terminal", {
        "terminalKind": "org.fmi-ls-bus.network-terminal", "matchingRule": "org.fmi-ls-bus.transceiver",
        "name": TERMINAL, "description": "the attitude control system's CAN bus: sensor frames out, WHEEL_CMD in"})
    for member, *_ in TERMINAL_VARIABLES:
        ET.SubElement(terminal, "TerminalMemberVariable", {
            "variableName": f"{TERMINAL}.{member}", "memberName": member, "variableKind": "signal"})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def manifest() -> str:
    """The layered standard's manifest: a network FMU, not a bus simulation."""
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiLayeredStandardManifest\n'
            '    xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"\n'
            f'    fmi-ls:fmi-ls-name="{LS_BUS}"\n    fmi-ls:fmi-ls-version="1.0.0"\n'
            '    fmi-ls:fmi-ls-description="Layered Standard for the simulation of bus communication on a Physical '
            'Signal Abstraction or Network Abstraction based level."\n    isBusSimulationFMU="false"/>\n')


def write_terminal(unzipdir: Path) -> None:
    """A network FMU's terminals file and layered-standard manifest, into its unpacked tree."""
    for name, content in ((TERMINALS, terminals()), (MANIFEST, manifest())):
        (unzipdir / name).parent.mkdir(parents=True, exist_ok=True)
        (unzipdir / name).write_text(content)
