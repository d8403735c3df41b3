"""SpacecraftFlight.fmu, the flight computer as an FMI-LS-BUS CAN network FMU around the bench's Python
flight software: valid for both checkers; it refuses what it cannot do; and coupled to the plant's network
FMU by nothing but their bus terminals (the call sequence an LS-BUS importer makes each cycle, written
here in a few lines) it flies the paper's slew to the terminal error the whole bench reaches."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from hil import quaternion
from hil.flight.fmu import build_flight_fmu
from hil.icd import lsbus
from hil.plant.bridge import NetworkPlant
from hil.plant.build import build_fmu
from hil.plant.parameters import plant_parameters
from hil.running.runner import run_scenario
from tests.support.bench import PAPER_FILE

RX_DATA, RX_CLOCK, TX_DATA, TX_CLOCK = 1001, 1002, 1003, 1004


@pytest.fixture(scope="module")
def flight_fmu() -> Path:
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").exists():
        pytest.skip("no Python C headers on this machine: the flight computer's FMU cannot be built")
    return build_flight_fmu(PAPER_FILE)


class FlightComputer:
    """SpacecraftFlight.fmu through fmpy's FMU3Slave, with what it logged kept."""

    def __init__(self, fmu: Path, event_mode: bool = True) -> None:
        self.description = read_model_description(str(fmu))
        self._dir = tempfile.TemporaryDirectory()
        extract(str(fmu), self._dir.name)
        self.said: list[str] = []
        self.fmu = FMU3Slave(guid=self.description.instantiationToken, unzipDirectory=self._dir.name,
                             modelIdentifier="SpacecraftFlight", instanceName="flight")
        self.fmu.instantiate(eventModeUsed=event_mode,
                             logMessage=lambda _env, _status, _category, text: self.said.append(text.decode()))

    def close(self) -> None:
        self.fmu.freeInstance()
        self._dir.cleanup()


def test_the_flight_fmu_is_valid(flight_fmu):
    md = read_model_description(str(flight_fmu), validate=True)
    assert md.fmiVersion == "3.0" and md.coSimulation.hasEventMode
    assert {v.name for v in md.modelVariables} == {"time", "ACS.Rx_Data", "ACS.Rx_Clock", "ACS.Tx_Data",
                                                   "ACS.Tx_Clock"}
    run = subprocess.run([str(Path(sys.executable).with_name("fmutool")), "-input", str(flight_fmu), "-check"],
                         capture_output=True, text=True, timeout=120)
    said = run.stdout + run.stderr
    assert run.returncode == 0 and "seems to be compliant with FMI-3.0" in said and "ERROR" not in said, said


def test_the_flight_fmu_refuses_what_it_cannot_do(flight_fmu):
    with pytest.raises(Exception, match="Failed to instantiate"):  # fmpy raises a bare Exception here
        FlightComputer(flight_fmu, event_mode=False)
    computer = FlightComputer(flight_fmu)
    try:
        with pytest.raises(FMICallException):
            computer.fmu.doStep(0.0, 0.1)  # before initialization
        assert "illegal call sequence" in computer.said[-1]
    finally:
        computer.close()


def test_two_network_fmus_fly_the_papers_slew_over_their_bus_terminals(flight_fmu, paper, tmp_path):
    """Each cycle as an importer runs it: the plant's Tx_Data into the flight computer's Rx_Data, its answer
    into the plant's Rx_Data, both out of event mode, both stepped. No rig, no bus, no recorder."""
    computer = FlightComputer(flight_fmu)
    fc = computer.fmu
    try:
        fc.enterInitializationMode(startTime=0.0)
        fc.exitInitializationMode()
        with NetworkPlant(build_fmu(fmi=3, network=True), plant_parameters(paper), seed=paper.sensors.seed,
                          step=paper.period) as plant:
            for k in range(paper.cycles):
                operations = b"".join(plant_operations(plant))
                fc.setBinary([RX_DATA], [operations])
                fc.setClock([RX_CLOCK], [True])
                fc.updateDiscreteStates()
                assert fc.getClock([TX_CLOCK])[0], f"cycle {k}: no answer"
                plant.deliver(fc.getBinary([TX_DATA])[0])
                plant.latch()
                fc.enterStepMode()
                fc.doStep(k * paper.period, paper.period)
                plant.cycle(np.zeros(3))
                fc.enterEventMode()
            end = plant.sample()
    finally:
        computer.close()
    bench = run_scenario(paper, tmp_path, log="none").summary["terminal_attitude_error_rad"]
    error = float(quaternion.angle_to(end.beta, np.asarray(paper.target)))
    assert error == pytest.approx(bench, rel=1e-9) and error < 1e-6


def plant_operations(plant: NetworkPlant) -> list[bytes]:
    """The plant's frames of this cycle as CAN Transmit operations, taken from its outbox."""
    frames, plant.outbox = plant.outbox, []
    return [lsbus.transmit(frame) for frame in frames]
