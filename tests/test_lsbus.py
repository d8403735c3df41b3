"""SpacecraftCAN.fmu, the plant as an FMI-LS-BUS CAN network FMU: valid for two independent checkers with
its terminal and manifest; its C node packs every frame as hil.icd.codec does (cantools, the independent
side) and checks what it hears the same way; its wheel driver and watchdog act as the Python rig's; its
Rx_Data reader survives any binary, answering each malformed operation with a Format Error; and through
`--plant lsbus` the paper's case puts the Python rig's frames on the bus, bit for bit, with the same verdict."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import can
import numpy as np
import pytest
from fmpy import read_model_description
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hil.icd import lsbus
from hil.icd.codec import Codec
from hil.icd.database import AUTOPILOT, RIG, WHEEL_CMD
from hil.icd.lsbus import MANIFEST, MIME_TYPE, TERMINALS
from hil.icd.time_tag import TAG, time_tag
from hil.log.reader import read_run
from hil.plant.bridge import NetworkPlant
from hil.plant.build import build_fmu
from hil.reviewing.comparison import first_frame_difference
from hil.running.runner import run_scenario
from hil.summary import UNCOMPARED
from tests.support.bench import LIBRARY, hil, short

VOLTS = (1.0, -0.5, 0.25)


@pytest.fixture(scope="module")
def network_fmu() -> Path:
    return build_fmu(fmi=3, network=True)


def test_the_network_fmu_is_valid_with_its_terminal_and_manifest(network_fmu):
    md = read_model_description(str(network_fmu), validate=True)  # fmpy: the FMI 3.0 schema and its rules
    assert md.fmiVersion == "3.0" and md.coSimulation.hasEventMode
    terminal = {v.name: v for v in md.modelVariables if v.name.startswith("ACS.")}
    assert {name: (v.type, v.causality) for name, v in terminal.items()} == {
        "ACS.Rx_Data": ("Binary", "input"), "ACS.Rx_Clock": ("Clock", "input"),
        "ACS.Tx_Data": ("Binary", "output"), "ACS.Tx_Clock": ("Clock", "output")}
    assert all(v.intervalVariability == "triggered" for v in terminal.values() if v.type == "Clock")
    assert all(v.causality != "input" for v in md.modelVariables if v.name.startswith("V["))
    with zipfile.ZipFile(network_fmu) as archive:
        terminals = ET.fromstring(archive.read(TERMINALS))
        manifest = ET.fromstring(archive.read(MANIFEST))
        description = ET.fromstring(archive.read("modelDescription.xml"))
    assert {v.get("mimeType") for v in description.iter("Binary")} == {MIME_TYPE}
    (bus,) = terminals.iter("Terminal")
    assert (bus.get("terminalKind"), bus.get("matchingRule")) == ("org.fmi-ls-bus.network-terminal",
                                                                 "org.fmi-ls-bus.transceiver")
    assert {m.get("memberName"): m.get("variableName") for m in bus} == {
        member: f"ACS.{member}" for member in ("Rx_Data", "Rx_Clock", "Tx_Data", "Tx_Clock")}
    assert manifest.get("isBusSimulationFMU") == "false"
    run = subprocess.run([str(Path(sys.executable).with_name("fmutool")), "-input", str(network_fmu), "-check"],
                         capture_output=True, text=True, timeout=120)
    said = run.stdout + run.stderr
    assert run.returncode == 0 and "seems to be compliant with FMI-3.0" in said and "ERROR" not in said, said


def wheel_command(flight: Codec, cycle: int, volts: tuple[float, float, float] = VOLTS) -> can.Message:
    return flight.encode(WHEEL_CMD, {"voltage_1": volts[0], "voltage_2": volts[1], "voltage_3": volts[2],
                                     "sync_echo": cycle % 16})


def rig_status(plant: NetworkPlant) -> dict[str, float]:
    """The RIG_STATUS the FMU sent last, decoded; the rest of its outbox (the next cycle's frames) left."""
    status = plant.outbox.pop(0)
    decoded = Codec(AUTOPILOT).decode(status)
    assert decoded is not None and decoded.name == "RIG_STATUS"
    return decoded.signals


def test_the_c_node_packs_every_frame_as_the_python_codec_does(network_fmu):
    """A tumble past the gyro's ICD range (sent at the limit), star-tracker fixes, wheels turning: each frame
    the FMU packs is the one cantools packs from the same sample, counter and CRC included."""
    flight, rig = Codec(AUTOPILOT), Codec(RIG)
    with NetworkPlant(network_fmu, {"omega_init[1]": 0.9, "omega_init[3]": -0.05}) as plant:
        fixes = 0
        for k in range(40):
            s = plant.sample()
            expected = [rig.encode("GYRO_1", {"rate_x": s.gyro[0], "rate_y": s.gyro[1]}, clamp=True),
                        rig.encode("GYRO_2", {"rate_z": s.gyro[2]}, clamp=True),
                        rig.encode("TACH_1", {"speed_1": s.tach[0], "speed_2": s.tach[1]}, clamp=True),
                        rig.encode("TACH_2", {"speed_3": s.tach[2]}, clamp=True)]
            if s.st_valid:
                fixes += 1
                expected += [rig.encode("ATTITUDE_1", {"q0": s.st_beta[0], "q1": s.st_beta[1]}),
                             rig.encode("ATTITUDE_2", {"q2": s.st_beta[2], "q3": s.st_beta[3]}),
                             rig.encode(TAG, time_tag(s.st_time, 0.1))]
            expected.append(rig.encode("SYNC", {"cycle": k, "period_us": 100000}))
            assert [(m.arbitration_id, bytes(m.data)) for m in plant.outbox] == \
                [(m.arbitration_id, bytes(m.data)) for m in expected], f"cycle {k}"
            plant.outbox.clear()
            command = wheel_command(flight, k, (VOLTS[0] * np.cos(k), VOLTS[1], VOLTS[2]))
            plant.deliver(lsbus.transmit(command))
            applied = plant.latch()
            decoded = flight.explain(command)
            assert not isinstance(decoded, str)
            assert applied.tolist() == [decoded.signals[f"voltage_{i}"] for i in (1, 2, 3)]
            plant.cycle(np.zeros(3))
            status = plant.outbox[0]
            assert bytes(status.data) == bytes(rig.encode("RIG_STATUS", {"state": 0, "missed_commands": 0,
                                                                        "rig_rejected": 0}).data)
            plant.outbox.pop(0)
        assert rig.clamped["rate_x"] == 40 and fixes >= 3


def test_the_watchdog_holds_then_zeroes_then_releases_as_the_python_rig(network_fmu):
    flight = Codec(AUTOPILOT)
    with NetworkPlant(network_fmu, watchdog_cycles=3) as plant:
        states = []
        for k in range(8):
            plant.outbox.clear()
            if k in (0, 6, 7):
                plant.deliver(lsbus.transmit(wheel_command(flight, k)))
            volts = plant.latch()
            plant.cycle(np.zeros(3))
            status = rig_status(plant)
            states.append((int(status["state"]), int(status["missed_commands"]), volts.tolist()))
    held, zero = [1.0, -0.5, 0.25], [0.0, 0.0, 0.0]
    assert states == [(0, 0, held), (0, 1, held), (0, 2, held), (1, 3, zero), (1, 4, zero), (1, 5, zero),
                      (0, 0, held), (0, 0, held)]


def test_the_node_refuses_what_the_python_rig_refuses_and_counts_it(network_fmu):
    """Bad CRC, an unknown id, an extended id, a remote frame, seven bytes, a repeated counter: refused and
    counted in RIG_STATUS.rig_rejected as the Python rig's codec counts them; a valid command answering
    another SYNC is ignored, not counted; the plant's own frames echoed back are neither."""
    flight = Codec(AUTOPILOT)
    good = wheel_command(flight, 0)
    bad_crc = can.Message(arbitration_id=good.arbitration_id, data=bytes(good.data[:7]) + bytes([good.data[7] ^ 1]),
                          is_extended_id=False)
    frames = [wheel_command(flight, 5), bad_crc, can.Message(arbitration_id=0x123, data=bytes(8), is_extended_id=False),
              can.Message(arbitration_id=good.arbitration_id, data=bytes(good.data), is_extended_id=True),
              can.Message(arbitration_id=good.arbitration_id, is_remote_frame=True, dlc=8, is_extended_id=False),
              can.Message(arbitration_id=good.arbitration_id, data=bytes(good.data[:7]), is_extended_id=False)]
    rig = Codec(RIG)
    with NetworkPlant(network_fmu) as plant:
        own = plant.outbox[0]  # GYRO_1, as if the bus looped it back
        expected = sum(rig.decode(m) is None for m in frames)
        for m in [own, *frames]:
            plant.deliver(lsbus.transmit(m))
        assert plant.latch().tolist() == [0.0, 0.0, 0.0]  # nothing valid for cycle 0: the driver holds zero
        plant.cycle(np.zeros(3))
        plant.outbox.clear()
        command = wheel_command(flight, 1)
        expected += sum(rig.decode(command) is None for _ in range(2))  # the second: a repeated counter
        for _ in range(2):
            plant.deliver(lsbus.transmit(command))
        assert plant.latch().tolist() == [1.0, -0.5, 0.25]
        plant.cycle(np.zeros(3))
        assert rig_status(plant)["rig_rejected"] == expected == 6
    assert plant.refused == []


def operation(code: int, body: bytes, length: int | None = None) -> bytes:
    return struct.pack("<II", code, len(body) + 8 if length is None else length) + body


def transmit_body(frame_id: int, data: bytes, ide: int = 0, rtr: int = 0, size: int | None = None) -> bytes:
    return struct.pack("<IBBH", frame_id, ide, rtr, len(data) if size is None else size) + data


# Operations whose length frames them but whose content is wrong: each answered with one Format Error.
MALFORMED = st.one_of(
    st.binary(min_size=9, max_size=64).map(lambda d: operation(0x10, transmit_body(0x100, d))),  # > 8 bytes
    st.integers(2, 255).map(lambda ide: operation(0x10, transmit_body(0x100, bytes(8), ide=ide))),
    st.integers(2, 255).map(lambda rtr: operation(0x10, transmit_body(0x100, bytes(8), rtr=rtr))),
    st.integers(0, 7).map(lambda n: operation(0x10, transmit_body(0x100, bytes(4), size=n + 5))),  # says more
    st.binary(max_size=7).map(lambda d: operation(0x10, d)),  # shorter than a Transmit's fields
    st.binary(max_size=8).filter(lambda d: len(d) != 4).map(lambda d: operation(0x20, d)),  # a Confirm is 12
    st.tuples(st.integers(0x43, 0xFFFFFFFF), st.binary(max_size=16)).map(lambda c: operation(*c)),  # unknown code
)
# Well-formed operations the node reads and moves past (frames it then checks, a Confirm, a bus simulation's).
WELL_FORMED = st.one_of(
    st.tuples(st.integers(0, 0x7FF).filter(lambda i: i != 0x30), st.binary(max_size=8)).map(
        lambda f: operation(0x10, transmit_body(*f))),
    st.integers(0, 0x7FF).map(lambda i: operation(0x20, struct.pack("<I", i))),
    st.sampled_from([0x30, 0x31, 0x40, 0x41, 0x42]).map(lambda c: operation(c, bytes(4))),
)
# The binary's last bytes, with a length that cannot be trusted: one Format Error for them, nothing read
# past the binary's end.
BREAKING = st.one_of(
    st.binary(min_size=1, max_size=7),  # a header cut short
    st.tuples(st.integers(0, 0xFF), st.integers(0, 7), st.binary(max_size=32)).map(
        lambda c: struct.pack("<II", c[0], c[1]) + c[2]),  # a length below the header's own 8 bytes
    st.integers(1, 1000).map(lambda extra: struct.pack("<II", 0x10, 24 + extra) + bytes(16)),  # beyond the end
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(before=st.lists(st.one_of(MALFORMED, WELL_FORMED), max_size=6), command_first=st.booleans(),
       breaking=st.one_of(st.none(), BREAKING))
def test_any_rx_binary_is_read_safely_each_malformed_operation_refused(network_fmu, before, command_first, breaking):
    command = lsbus.transmit(wheel_command(Codec(AUTOPILOT), 0))
    binary = b"".join([command, *before] if command_first else [*before, command]) + (breaking or b"")
    malformed = sum(lsbus_is_malformed(p) for p in before)
    with NetworkPlant(network_fmu) as plant:
        plant.deliver(binary)
        assert len(plant.refused) == malformed + (breaking is not None)
        assert plant.latch().tolist() == list(VOLTS)  # the valid command, read before any bad length, applied
        plant.cycle(np.zeros(3))  # and the node steps on


def lsbus_is_malformed(piece: bytes) -> bool:
    """The oracle, from the specification: a Transmit needs 16 bytes of fields, at most 8 of data, as much as
    it says, Ide and Rtr 0 or 1; a Confirm is 12 bytes; op codes beyond the CAN ones are unknown."""
    code, length = struct.unpack_from("<II", piece)
    if code == 0x10:
        if length < 16:
            return True
        _, ide, rtr, size = struct.unpack_from("<IBBH", piece, 8)
        return size > 8 or length != 16 + size or ide > 1 or rtr > 1
    if code == 0x20:
        return length != 12
    return code not in (0x01, 0x11, 0x12, 0x30, 0x31, 0x40, 0x41, 0x42)


def test_a_step_other_than_the_control_period_and_voltages_from_outside_are_refused(network_fmu):
    with NetworkPlant(network_fmu, step=0.1) as plant:
        plant.latch()
        with pytest.raises(Exception, match="V\\[1\\] is not an input of the network FMU"):
            plant.set_real("V[1]", 1.0)
        plant.step_size = 0.05
        with pytest.raises(Exception, match="is not the control period"):
            plant.cycle(np.zeros(3))


@pytest.mark.slow
def test_the_papers_case_puts_the_python_rigs_frames_on_the_bus_bit_for_bit(network_fmu, fmu_path, paper, tmp_path):
    runs = {kind: run_scenario(paper, tmp_path / kind, fmu=path, log="all")
            for kind, path in (("rig", fmu_path), ("lsbus", network_fmu))}
    logs = {kind: read_run(tmp_path / kind / "run.mcap") for kind in runs}
    assert logs["rig"].frame_count == logs["lsbus"].frame_count > 20000
    assert first_frame_difference(logs["rig"], logs["lsbus"]) is None  # ids, bytes, counters, CRCs
    stamps = [[m.timestamp - log.frames[0].timestamp for m in log.frames] for log in logs.values()]
    assert np.allclose(*stamps, rtol=0, atol=1e-6)  # the same slots in simulated time
    a, b = runs["rig"].summary, runs["lsbus"].summary
    assert a["passed"] and b["passed"] and a["terminal_attitude_error_rad"] == b["terminal_attitude_error_rad"]
    assert {k for k in a if a[k] != b[k]} <= UNCOMPARED


def test_hil_run_flies_the_network_fmu_and_refuses_what_it_cannot(tmp_path):
    runs = {plant: hil("run", "rest_to_rest", "--plant", plant, "--duration", "5", "--out", str(tmp_path / plant))
            for plant in ("fmu", "lsbus")}
    assert runs["fmu"].returncode == runs["lsbus"].returncode == 1, runs["lsbus"].stderr  # 5 s: not arrived yet
    summaries = {plant: json.loads((tmp_path / plant / "summary.json").read_text()) for plant in runs}
    assert summaries["lsbus"]["frames_sent"] > 0
    assert {k for k in summaries["fmu"] if summaries["fmu"][k] != summaries["lsbus"][k]} <= UNCOMPARED
    refused = hil("run", "faults", "--plant", "lsbus", "--out", str(tmp_path / "f"))
    assert refused.returncode == 2 and "--plant fmu" in refused.stderr, refused.stderr
    assert not (tmp_path / "f").exists()
    wrong = hil("run", "rest_to_rest", "--plant", "lsbus", "--fmi", "2", "--out", str(tmp_path / "w"))
    assert wrong.returncode == 2 and "FMI 3.0" in wrong.stderr, wrong.stderr


def test_a_suite_on_the_network_fmu_flies_what_it_can_and_gives_the_rest_their_reason(tmp_path):
    """`hil suite --plant lsbus`: a scenario the bridge can fly flies; one with rig-side faults is that
    scenario's error verdict, naming --plant fmu; the suite goes on and exits 1 (README's table)."""
    folder = tmp_path / "scenarios"
    folder.mkdir()
    slew = LIBRARY["rest_to_rest"].read_text()
    (folder / "a_slew.toml").write_text(slew.replace("duration = 80.0", "duration = 2.0"))
    (folder / "b_faults.toml").write_text(LIBRARY["faults"].read_text())
    junit = tmp_path / "suite.xml"
    run = hil("suite", folder, "--plant", "lsbus", "--out", tmp_path / "runs", "--junit", junit)
    assert run.returncode == 1, run.stderr
    cases = {c.get("name"): c for c in ET.parse(junit).getroot().iter("testcase")}
    assert cases["a_slew"].find("error") is None and (tmp_path / "runs" / "a_slew" / "run.mcap").exists()
    assert "--plant fmu" in cases["b_faults"].find("error").get("message")
    summary = json.loads((tmp_path / "runs" / "a_slew" / "summary.json").read_text())
    assert summary["frames_sent"] > 0 and summary["cycles"] == 20


def test_the_watchdog_of_a_bridged_run_is_reported_as_the_rigs(paper, tmp_path, network_fmu):
    """A flight computer that crashes mid-run: the FMU's watchdog zeroes the wheels, and the bridge reports the
    trip from the FMU's RIG_STATUS, as the plain rig reports its own."""
    s = short(paper, 4.0, faults__autopilot_crash_at=2.0)
    result = run_scenario(s, tmp_path, fmu=network_fmu, log="none")
    assert result.rig.watchdog_trips == 1
    assert any("wheel voltages zeroed" in text for _, text in result.rig.events)


def test_a_bridged_run_across_processes_sends_the_frames_of_a_plain_run(tmp_path):
    """The flight computer in a process of its own (`--bus processes`): the same frames as the plain rig's."""
    for plant in ("fmu", "lsbus"):
        done = hil("run", "rest_to_rest", "--plant", plant, "--bus", "processes", "--duration", "3",
                   "--out", str(tmp_path / plant))
        assert done.returncode == 1, done.stderr  # 3 s: not arrived
    logs = [read_run(tmp_path / plant / "run.mcap") for plant in ("fmu", "lsbus")]
    assert logs[0].frame_count == logs[1].frame_count > 0 and first_frame_difference(*logs) is None
