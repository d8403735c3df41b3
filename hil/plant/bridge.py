"""The rig as a bridge for `SpacecraftCAN.fmu`, the plant with its own CAN node (FMI-LS-BUS, network
abstraction): the FMU packs the sensor frames, checks what the flight computer sends and drives the wheels
itself; the bridge only carries CAN Transmit operations between its bus terminal and a python-can bus,
through fmpy's FMI 3.0 calls (event mode, clocks, binaries). A cycle is the plain rig's four phases:
`send_sensors` (the frames the FMU left on Tx_Data), `await_command` (every frame heard handed to Rx_Data as
it comes), `apply` (the event mode ends: the FMU's driver latches the command, or its watchdog the zero
volts) and `step` (the plant over one period; its RIG_STATUS goes out first, the next cycle's frames wait)."""

from __future__ import annotations

import time
import typing
from collections.abc import Callable, Mapping
from pathlib import Path

import can
import numpy as np

from hil.icd import lsbus
from hil.icd.database import RIG_STATUS, message, payload_signals
from hil.icd.database import signals as signals_of
from hil.icd.lsbus import TERMINAL
from hil.plant.build import unpacked
from hil.plant.plant import Plant, PlantError, PlantSample, _model_description, vector
from hil.plant.rig import Rig, RigSettings
from hil.scenario.messages import ScenarioError
from hil.scenario.schema import Scenario


def is_network_fmu(fmu: Path | bytes) -> bool:
    """Does the FMU have event mode (SpacecraftCAN.fmu), so that it takes the bridge, not the plain rig?"""
    description = _model_description(unpacked(fmu))  # the plant's own cached read
    return description.coSimulation is not None and description.coSimulation.hasEventMode


def check_bridgeable(s: Scenario, source: str) -> None:
    """The faults the plain rig injects on its own side (frames lost or corrupted, the star tracker's outage
    and outlier, a command delay line) are not in the network FMU: such a scenario is refused, not flown
    without them."""
    f = s.faults
    injected = [name for name, value in (("frame_loss", f.frame_loss), ("corrupt_every", f.corrupt_every),
                                          ("st_outage", f.st_outage), ("st_outlier", f.st_outlier),
                                          ("command_delay_cycles", f.command_delay_cycles)) if value]
    if injected:
        raise ScenarioError(f"{source}: faults.{injected[0]}: the plain rig injects it, the network FMU (--plant "
                            "lsbus) does not; fly this scenario with --plant fmu")
    if s.timeline:
        raise ScenarioError(f"{source}: timeline: the plain rig sends its telecommands and begins its faults, the "
                            "network FMU's bridge (--plant lsbus) does not yet; fly this scenario with --plant fmu")


class NetworkPlant(Plant):
    """One instance of SpacecraftCAN.fmu. After initialisation it is in event mode with the first cycle's
    frames waiting in `outbox`; `deliver` hands it frames, `latch` ends the event mode, `cycle` steps and
    enters the next one."""

    def __init__(self, fmu: Path | bytes, parameters: Mapping[str, float] | None = None, seed: int = 1,
                 step: float = 0.1, watchdog_cycles: int = 3) -> None:
        super().__init__(fmu, {**(parameters or {}), "control_period": step}, seed=seed, step=step,
                         integers={"watchdog_cycles": watchdog_cycles})
        terminal = {member: self.vr[f"{TERMINAL}.{member}"]
                    for member in ("Rx_Data", "Rx_Clock", "Tx_Data", "Tx_Clock")}
        self._rx_data, self._rx_clock = [terminal["Rx_Data"]], [terminal["Rx_Clock"]]
        self._tx_data, self._tx_clock = [terminal["Tx_Data"]], [terminal["Tx_Clock"]]
        self._torque_vr = [self.vr[n] for n in vector("T_ext")]
        self._voltage_vr = [self.vr[n] for n in vector("V")]
        self.outbox: list[can.Message] = []  # frames the FMU sent, not yet on the bus
        self.refused: list[bytes] = []  # operations the FMU answered with a Format Error
        self._collect()

    def _collect(self) -> None:
        """What Tx_Data holds, if Tx_Clock ticked: frames to the outbox, Format Errors to `refused`."""
        fmu = self._fmu.fmu
        if not typing.cast(list, self._call(fmu.getClock, self._tx_clock))[0]:
            return
        data = typing.cast(list, self._call(fmu.getBinary, self._tx_data))[0]
        for operation in lsbus.operations(data or b""):
            if operation.code == lsbus.CAN_TRANSMIT:
                self.outbox.append(lsbus.frame(operation))
            elif operation.code == lsbus.FORMAT_ERROR:
                self.refused.append(lsbus.refused(operation))
            else:
                raise PlantError(f"the network FMU sent operation 0x{operation.code:02X}, which it should not")

    def deliver(self, operations: bytes) -> None:
        """Operations (CAN Transmit, or anything the bus carries) into Rx_Data, read at once."""
        fmu = self._fmu.fmu
        self._call(fmu.setBinary, self._rx_data, [operations])
        self._call(fmu.setClock, self._rx_clock, [True])
        self._call(fmu.updateDiscreteStates)
        self._collect()

    def latch(self) -> np.ndarray:
        """End the cycle's event mode: the FMU's wheel driver takes the command or holds zero; the voltages
        it will apply over the step."""
        self._call(self._fmu.fmu.enterStepMode)
        return np.asarray(self._fmu.get_real(self._voltage_vr))

    def cycle(self, external_torque: np.ndarray) -> PlantSample:
        """One step on the voltages latched, then the next event mode, its frames collected."""
        self._call(self._fmu.set_real, self._torque_vr, [float(x) for x in external_torque])
        self._do_step()
        self._call(self._fmu.fmu.enterEventMode)
        self._collect()
        return self.sample()


class BusBridge(Rig):
    """The rig's cycle around a NetworkPlant: frames stamped as the plain rig stamps them, and the same
    report from what the flight computer says; the wheel driver and its watchdog are the FMU's, read back
    from its RIG_STATUS."""

    plant: NetworkPlant

    def __init__(self, bus: can.BusABC, plant: NetworkPlant, settings: RigSettings,
                 monitor: Callable[[can.Message], object] | None = None) -> None:
        if settings.command_delay_cycles:
            raise ValueError("the network FMU's wheel driver has no command delay line")
        super().__init__(bus, plant, settings, monitor=monitor)
        self._rig_status = message(RIG_STATUS)
        # the sensor frames the node sends at the limit when a reading is beyond the ICD's range: their readings
        self._limited = {m.frame_id: (m, [s for s in m.signals if s.name in payload_signals(m)])
                         for m in map(message, ("GYRO_1", "GYRO_2", "TACH_1", "TACH_2"))}

    def send_sensors(self, cycle: int) -> None:
        self._slot = 0
        frames, self.plant.outbox = self.plant.outbox, []
        for frame in frames[:-1]:
            self._stamped(frame)
        self._sync_time = time.perf_counter()
        self._stamped(frames[-1])  # SYNC
        at_limit = sorted(name for frame in frames for name in self._at_limit(frame))
        if at_limit:
            self._saturated(at_limit)

    def _at_limit(self, frame: can.Message) -> list[str]:
        """The readings of a sensor frame at the ICD's range limits: what the node clamped (a reading exactly
        at a limit is as good as beyond it)."""
        if frame.arbitration_id not in self._limited:
            return []
        definition, readings = self._limited[frame.arbitration_id]
        values = signals_of(definition, bytes(frame.data))
        return [s.name for s in readings if s.minimum is not None and s.maximum is not None
                and not s.minimum < values[s.name] < s.maximum]

    def _heard(self, message: can.Message) -> None:
        self.plant.deliver(lsbus.transmit(message))

    def apply(self, command: np.ndarray | None) -> None:
        self.voltages = self.plant.latch()

    def step(self) -> PlantSample:
        sample = self.plant.cycle(self.external_torque)
        status = self.plant.outbox.pop(0)  # this cycle's RIG_STATUS, ahead of the next cycle's frames
        if status.arbitration_id != self._rig_status.frame_id:
            raise PlantError(f"the network FMU's step began with frame 0x{status.arbitration_id:03X}, not RIG_STATUS")
        signals = signals_of(self._rig_status, bytes(status.data))
        self._missed = int(signals["missed_commands"])
        self._driver(int(signals["state"]))
        self._stamped(status)
        self.sample = sample
        self.report.cycles += 1
        return sample
