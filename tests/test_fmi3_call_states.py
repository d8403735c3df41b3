"""Every FMU here with a bus terminal (SpacecraftCAN.fmu, the plant's network FMU, and SpacecraftFlight.fmu,
the flight computer's) takes the calls on its clocks and clocked binaries that the FMI 3.0 standard
allows in each state and refuses the ones it forbids, call by call. The table is the standard's
(fmi-standard.org/docs/3.0, its section named in each row): an FMU stricter than the standard is refused
by importers the standard permits (fmusim sets Rx_Data in Initialization Mode), one laxer takes calls
an importer must not make."""

from __future__ import annotations

import sysconfig
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from hil.plant.build import build_fmu
from tests.support.bench import PAPER_FILE

INSTANTIATED, INITIALIZATION, EVENT, STEP, TERMINATED = "Instantiated", "Initialization Mode", "Event Mode", \
    "Step Mode", "Terminated"
# (state, call, allowed, the standard's section)
TABLE = [
    (INSTANTIATED, "setBinary", True, "2.3.2: fmi3Set{VariableType} for start values of variables not constant"),
    (INSTANTIATED, "getClock", False, "2.3.2: not among Instantiated's calls"),
    (INSTANTIATED, "setClock", False, "2.3.2: not among Instantiated's calls"),
    (INITIALIZATION, "setBinary", True, "2.3.3: set the inputs u(t_start)"),
    (INITIALIZATION, "getBinary", True, "2.3.3: fmi3Get{VariableType}"),
    (INITIALIZATION, "getClock", False, "2.3.3: not among Initialization Mode's calls (clocks: 2.3.5)"),
    (INITIALIZATION, "setClock", False, "2.3.3: not among Initialization Mode's calls (clocks: 2.3.5)"),
    (EVENT, "setBinary", True, "2.3.5: fmi3Set{VariableType} for inputs"),
    (EVENT, "getBinary", True, "2.3.5: fmi3Get{VariableType}"),
    (EVENT, "setClock", True, "2.3.5: fmi3SetClock for input clocks"),
    (EVENT, "getClock", True, "2.3.5: fmi3GetClock"),
    (STEP, "setBinary", False, "4.2.1: clocked variables can not be set or got in Step Mode"),
    (STEP, "getBinary", False, "4.2.1: clocked variables can not be set or got in Step Mode"),
    (STEP, "setClock", False, "4.2.1: clocks are only active in Event Mode"),
    (STEP, "getClock", False, "4.2.1: clocks are only active in Event Mode"),
    (TERMINATED, "getBinary", True, "2.3.10: fmi3Get{VariableType}, the final values"),
    (TERMINATED, "setBinary", False, "2.3.10: only getters"),
    (TERMINATED, "setClock", False, "2.3.10: only getters"),
]


def network_fmu() -> tuple[Path, str]:
    return build_fmu(fmi=3, network=True), "SpacecraftCAN"


def flight_fmu() -> tuple[Path, str]:
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").exists():
        pytest.skip("no Python C headers on this machine: the flight computer's FMU cannot be built")
    from hil.flight.fmu import build_flight_fmu

    return build_flight_fmu(PAPER_FILE), "SpacecraftFlight"


def instance_in(fmu: Path, identifier: str, state: str, folder: str) -> tuple[FMU3Slave, dict[str, int]]:
    """An instance brought to `state` by the standard's own sequence, and its terminal's value references."""
    md = read_model_description(str(fmu))
    extract(str(fmu), folder)
    slave = FMU3Slave(guid=md.instantiationToken, unzipDirectory=folder, modelIdentifier=identifier,
                      instanceName="probe")
    slave.instantiate(eventModeUsed=True)
    refs = {v.name.rsplit(".", 1)[-1]: v.valueReference for v in md.modelVariables
            if v.name.endswith(("Rx_Data", "Rx_Clock", "Tx_Data", "Tx_Clock"))}
    if state != INSTANTIATED:
        slave.enterInitializationMode(startTime=0.0)
    if state in (EVENT, STEP, TERMINATED):
        slave.exitInitializationMode()  # Event Mode: an importer that uses it enters it first (4.2.1's figure)
    if state == STEP:
        slave.enterStepMode()
    if state == TERMINATED:
        slave.terminate()
    return slave, refs


CALLS: dict[str, Callable[[FMU3Slave, dict[str, int]], object]] = {
    "setBinary": lambda s, r: s.setBinary([r["Rx_Data"]], [b""]),
    "getBinary": lambda s, r: s.getBinary([r["Tx_Data"]]),
    "setClock": lambda s, r: s.setClock([r["Rx_Clock"]], [False]),
    "getClock": lambda s, r: s.getClock([r["Tx_Clock"]]),
}


@pytest.mark.parametrize("build", [network_fmu, flight_fmu], ids=["SpacecraftCAN", "SpacecraftFlight"])
@pytest.mark.parametrize(("state", "call", "allowed", "section"), TABLE,
                         ids=[f"{state}-{call}" for state, call, _, _ in TABLE])
def test_each_call_on_the_terminal_is_taken_or_refused_as_the_standard_says(build, state, call, allowed, section):
    fmu, identifier = build()
    with tempfile.TemporaryDirectory() as folder:
        slave, refs = instance_in(fmu, identifier, state, folder)
        try:
            if allowed:
                CALLS[call](slave, refs)  # raises FMICallException on anything but OK
            else:
                with pytest.raises(FMICallException):
                    CALLS[call](slave, refs)
        finally:
            slave.freeInstance()
