"""The whole loop inside a co-simulation tool we did not write (issue 40): fmu-manipulation-toolbox's
fmucontainer builds a container of SpacecraftCAN.fmu and SpacecraftFlight.fmu linked by nothing but their
ACS bus terminals, fmpy runs it, and it flies the paper's slew to the bench's terminal error with the
bench's frames on the terminals - with the flight computer listed first. Listed second, the toolbox's
event iteration drops every frame the plant sends: the blocker issue 23 met, its symptom checked here
(docs/plant.md gives the call trace). The same with two plain CAN nodes of our own written to the
FMI-LS-BUS guide's demo node's contract (the toolbox's node-to-node case): in the container only the node
listed first hears the other; coupled by a plain importer, both do."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave

from hil import quaternion
from hil.flight import network_node
from hil.flight.fmu import build_flight_fmu
from hil.icd import lsbus
from hil.icd.database import AUTOPILOT, RIG, machine_frame_ids, sender_of
from hil.log.reader import frames
from hil.plant.build import build_fmu
from hil.plant.parameters import plant_parameters
from hil.running.runner import run_scenario
from tests.support.bench import PAPER_FILE
from tests.support.can_node import IDENTIFIER, build_can_node

FMUCONTAINER = shutil.which("fmucontainer", path=str(Path(sys.executable).parent))
PLANT, FLIGHT = "SpacecraftCAN.fmu", "SpacecraftFlight.fmu"
pytestmark = pytest.mark.skipif(FMUCONTAINER is None, reason="fmu-manipulation-toolbox is not installed")


def container(directory: Path, order: tuple[str, str], paper) -> Path:
    """The container of the two network FMUs in `order`, the plant's parameters as start values, its ACS
    terminal linked to the flight computer's (the toolbox's transceiver rule), a step of one cycle."""
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").exists():
        pytest.skip("no Python C headers on this machine: the flight computer's FMU cannot be built")
    shutil.copy(build_fmu(fmi=3, network=True), directory / PLANT)
    shutil.copy(build_flight_fmu(PAPER_FILE), directory / FLIGHT)
    description = {"name": "loop.fmu", "fmu": list(order), "link": [[PLANT, "ACS", FLIGHT, "ACS"]],
                   "start": [[PLANT, name, repr(value)] for name, value in plant_parameters(paper).items()],
                   "step_size": paper.period}
    (directory / "loop.json").write_text(json.dumps(description))
    built = subprocess.run([FMUCONTAINER, "-container", "loop.json", "-fmi", "3"], cwd=directory,
                           capture_output=True, text=True, timeout=120)
    assert built.returncode == 0 and (directory / "loop.fmu").is_file(), built.stdout + built.stderr
    return directory / "loop.fmu"


def fly(loop: Path, paper, monkeypatch) -> tuple[np.ndarray, list[tuple[int, bytes]], list[tuple[int, bytes]]]:
    """The container through fmpy for the paper's duration: the plant's attitude at the end, and the frames
    the flight computer (the bench's Python node, in this process) received and sent, in order."""
    heard: list[tuple[int, bytes]] = []
    said: list[tuple[int, bytes]] = []
    receive = network_node.FlightNetworkNode.receive

    def recording(self, data: bytes) -> bytes:
        answer = receive(self, data)
        for into, chunk in ((heard, data), (said, answer)):
            into.extend((m.arbitration_id, bytes(m.data)) for m in map(lsbus.frame, lsbus.operations(chunk)))
        return answer

    monkeypatch.setattr(network_node.FlightNetworkNode, "receive", recording)
    names = ["beta0", "beta[1]", "beta[2]", "beta[3]"]
    result = simulate_fmu(str(loop), stop_time=paper.duration, step_size=paper.period, output=names)
    return np.array([result[name][-1] for name in names]), heard, said


def test_the_paper_slew_flies_inside_fmucontainer_to_the_benchs_error_with_the_benchs_frames(
        paper, tmp_path, monkeypatch):
    """The flight computer first: the paper's slew to the bench's terminal attitude error (1e-9 relative),
    and the frames on the terminals those of the bench's lock-step run, byte for byte and in order, both
    ways, over the bench's 1000 cycles (the execution-time monitor's AP_TIMING aside: it measures the
    machine)."""
    loop = container(tmp_path, (FLIGHT, PLANT), paper)
    beta, heard, said = fly(loop, paper, monkeypatch)
    bench = run_scenario(paper, tmp_path / "bench", log="all")
    error = float(quaternion.angle_to(beta, np.asarray(paper.target)))
    assert error == pytest.approx(bench.summary["terminal_attitude_error_rad"], rel=1e-9) and error < 3.2e-8
    machine = machine_frame_ids()
    logged = [(m.arbitration_id, bytes(m.data)) for m in frames(tmp_path / "bench" / "run.mcap")
              if m.arbitration_id not in machine]
    to_flight = [f for f in logged if sender_of(f[0]) == RIG]
    from_flight = [f for f in logged if sender_of(f[0]) == AUTOPILOT]
    said = [f for f in said if f[0] not in machine]
    assert len(to_flight) > 8 * paper.cycles and heard[:len(to_flight)] == to_flight
    assert said[:len(from_flight)] == from_flight
    # beyond them, one cycle more: the container's event at the stop time, where the bench stops before
    assert len(heard) - len(to_flight) <= 8 and len(said) - len(from_flight) <= 13


def test_listed_after_the_plant_the_flight_computer_hears_no_frame_in_fmucontainer(paper, tmp_path, monkeypatch):
    """The toolbox's blocker, its exact symptom: with the plant first, the container activates the flight
    computer's Rx_Clock (fmi3SetClock) but never sets the Rx_Data it clocks, so the flight computer's node
    is given no operation, sends no command, and the body tumbles on untouched."""
    loop = container(tmp_path, (PLANT, FLIGHT), paper)
    beta, heard, said = fly(loop, paper, monkeypatch)
    assert heard == [] and said == []
    assert float(quaternion.angle_to(beta, np.asarray(paper.target))) > 0.5


def test_in_fmucontainer_only_the_can_node_listed_first_hears_the_other(tmp_path):
    """Two of our own CAN nodes (a frame every 0.3 s each, Tx_Clock active once per activation, as the
    guide's demo node) linked terminal to terminal, 3 s: the first hears all 10 of the second's frames,
    the second (the same FMU, listed after it) none of the first's."""
    for name in ("node1.fmu", "node2.fmu"):
        shutil.copy(build_can_node(), tmp_path / name)
    description = {"name": "nodes.fmu", "fmu": ["node1.fmu", "node2.fmu"], "step_size": 0.1,
                   "link": [["node1.fmu", "ACS", "node2.fmu", "ACS"]]}
    (tmp_path / "nodes.json").write_text(json.dumps(description))
    built = subprocess.run([FMUCONTAINER, "-container", "nodes.json", "-fmi", "3"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)
    assert built.returncode == 0, built.stdout + built.stderr
    result = simulate_fmu(str(tmp_path / "nodes.fmu"), stop_time=3.0, step_size=0.1)
    assert (result["received"][-1], result["node2.received"][-1]) == (10, 0)


def test_coupled_by_a_plain_importer_both_can_nodes_hear_each_other(tmp_path):
    """The same two nodes in a loop written here: after each step, each node's Tx_Clock and Tx_Data read
    once, both given to the other with its Rx_Clock, then both updated: 10 frames heard each way."""
    fmu = build_can_node()
    token = read_model_description(str(fmu)).instantiationToken
    nodes = []
    for k in range(2):
        unzipped = extract(str(fmu), str(tmp_path / f"node{k}"))
        node = FMU3Slave(guid=token, unzipDirectory=unzipped, modelIdentifier=IDENTIFIER, instanceName=f"n{k}")
        node.instantiate(eventModeUsed=True)
        node.enterInitializationMode(startTime=0.0)
        node.exitInitializationMode()
        node.enterStepMode()
        nodes.append(node)
    for step in range(30):
        for node in nodes:
            node.doStep(step * 0.1, 0.1)
            node.enterEventMode()
        sent = [node.getBinary([1003])[0] if node.getClock([1004])[0] else None for node in nodes]
        for node, heard in zip(nodes, reversed(sent)):
            if heard is not None:
                node.setClock([1002], [True])
                node.setBinary([1001], [heard])
            node.updateDiscreteStates()
            node.enterStepMode()
    assert [node.getInt32([1])[0] for node in nodes] == [10, 10]
    for node in nodes:
        node.terminate()
        node.freeInstance()
