"""The flight computer inside `SpacecraftFlight.fmu`, its FMI-LS-BUS network FMU (hil.flight.fmu): the
autopilot node fed the CAN Transmit operations of the FMU's Rx_Data, its answers handed back as operations
for Tx_Data. The FMU's C glue calls this in the importing process's own Python interpreter."""

from __future__ import annotations

from pathlib import Path

import can

from hil.flight.config import autopilot_config
from hil.flight.node import AutopilotNode
from hil.icd import lsbus
from hil.scenario.library import load_scenario

SCENARIO = "scenario.toml"  # in the FMU's resources: the mission its flight software is configured for


class _Outbox(can.BusABC):
    """python-can's bus interface for the node, holding what it sends until the FMU hands it out."""

    def __init__(self) -> None:
        super().__init__(channel="lsbus")
        self.sent: list[can.Message] = []

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[None, bool]:
        return None, False


class FlightNetworkNode:
    """The autopilot node for the scenario in `resources`, as a network FMU's body."""

    def __init__(self, resources: str) -> None:
        scenario = load_scenario(Path(resources) / SCENARIO)
        self._outbox = _Outbox()
        self.node = AutopilotNode(self._outbox, autopilot_config(scenario))

    def receive(self, data: bytes) -> bytes:
        """The operations of one Rx_Data binary: the frames they carry handled (on SYNC, a control step);
        what the node sent meanwhile, as CAN Transmit operations."""
        for operation in lsbus.operations(data):
            if operation.code == lsbus.CAN_TRANSMIT:
                self.node.handle(lsbus.frame(operation))
        sent, self._outbox.sent = self._outbox.sent, []
        return b"".join(lsbus.transmit(message) for message in sent)

    def close(self) -> None:
        self._outbox.shutdown()
