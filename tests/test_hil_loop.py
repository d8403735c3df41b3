"""The HIL loop over CAN: both bus modes, determinism, a killed autopilot, and a flight side that sees
only the bus."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest
from mcap.reader import make_reader

from hil.flight.node import AutopilotNode, autopilot_config
from hil.icd.codec import Codec
from hil.plant.plant import Plant
from hil.plant.rig import Rig
from hil.runner import plant_parameters, run_scenario
from hil.scenario import load_scenario

ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "vadali_junkins_100deg.toml"


def frames(path: Path) -> list[tuple[int, str]]:
    with open(path, "rb") as stream:
        return [(m["arbitration_id"], m["data"]) for m in
                (json.loads(msg.data) for _, _, msg in make_reader(stream).iter_messages(topics=["/can/frames"]))]


def truth(path: Path) -> list[dict]:
    with open(path, "rb") as stream:
        return [json.loads(msg.data) for _, _, msg in make_reader(stream).iter_messages(topics=["/plant/state"])]


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory, fmu_path):
    scenario = load_scenario(PAPER)
    return {mode: (run_scenario(scenario, out := tmp_path_factory.mktemp(mode), bus_mode=mode).summary, out)
            for mode in ("virtual", "processes")}


@pytest.mark.parametrize("mode", ["virtual", "processes"])
def test_paper_scenario_through_the_loop(paper_runs, mode):
    summary, _ = paper_runs[mode]
    assert summary["terminal_attitude_error_rad"] <= 1e-6
    assert summary["terminal_rate_error_rad_s"] <= 1e-6
    rig_sent = 8 * 1000  # SYNC, 2 gyro, 2 tach, 2 attitude, RIG_STATUS per cycle
    assert summary["frames_received_by_autopilot"] == rig_sent
    assert summary["frames_received_by_rig"] == summary["frames_sent"] - rig_sent
    assert summary["frames_logged"] == summary["frames_sent"]


def test_lockstep_frames_are_identical_in_every_bus_mode(paper_runs):
    virtual, processes = (frames(paper_runs[m][1] / "run.mcap") for m in ("virtual", "processes"))
    assert len(virtual) == 16000
    assert virtual == processes


def test_killed_autopilot_process_zeroes_the_wheels_within_three_cycles(tmp_path, fmu_path):
    scenario = dataclasses.replace(load_scenario(ROOT / "scenarios" / "faults.toml"), duration=55.0)
    scenario = dataclasses.replace(scenario, faults=dataclasses.replace(scenario.faults, frame_loss=0.0))
    result = run_scenario(scenario, tmp_path, bus_mode="processes")
    states = truth(tmp_path / "run.mcap")
    crash = next(k for k, s in enumerate(states) if s["time"] >= 50.0)
    assert any(abs(v) > 1e-3 for s in states[crash - 10:crash] for v in s["voltage_command"])
    assert all(v == 0.0 for s in states[crash + 3:] for v in s["voltage_command"])
    assert result.summary["watchdog_trips"] == 1
    assert any("wheel voltages zeroed" in e for e in result.events)


def test_injected_bad_frames_are_rejected_and_the_run_goes_on(tmp_path, fmu_path):
    scenario = load_scenario(ROOT / "scenarios" / "faults.toml")
    scenario = dataclasses.replace(scenario, faults=dataclasses.replace(scenario.faults, frame_loss=0.0))
    result = run_scenario(scenario, tmp_path)
    injections = len(range(25, 500, 25))  # every 25th cycle until the autopilot crashes at 50 s
    assert result.summary["rejected_by_reason"] == {"bad CRC": injections, "wrong length 5": injections,
                                                    "unknown id": injections, "repeated counter": injections}
    assert result.summary["sim_time_s"] == pytest.approx(60.0)


def test_a_rate_beyond_the_gyro_range_goes_out_at_the_limit_and_is_reported(tmp_path, fmu_path):
    paper = load_scenario(PAPER)
    tumbling = dataclasses.replace(paper, duration=1.0,
                                   initial=dataclasses.replace(paper.initial, omega=[1.0, 0.0, 0.0]),
                                   autopilot=dataclasses.replace(paper.autopilot, fallback=True))
    result = run_scenario(tumbling, tmp_path)
    assert result.summary["sensor_saturated_cycles"] == 10  # every cycle of the run
    assert any("beyond the ICD range" in e and "rate_x" in e for e in result.events)
    gyro_x = [int.from_bytes(bytes.fromhex(d)[:3], "little", signed=True) for i, d in frames(tmp_path / "run.mcap")
              if i == 0x020]
    assert gyro_x == [2**23 - 1] * 10  # the largest count the ICD's 24-bit signal holds


def test_command_delay_applies_each_command_that_many_cycles_late(tmp_path, fmu_path):
    paper = load_scenario(PAPER)
    delayed = dataclasses.replace(paper, duration=3.0, faults=dataclasses.replace(paper.faults, command_delay_cycles=2))
    run_scenario(delayed, tmp_path)
    with open(tmp_path / "run.mcap", "rb") as stream:
        commands = [[json.loads(m.data)[f"voltage_{i}"] for i in (1, 2, 3)]
                    for _, _, m in make_reader(stream).iter_messages(topics=["/can/WHEEL_CMD"])]
    applied = [state["voltage_command"] for state in truth(tmp_path / "run.mcap")][:30]
    assert len(commands) == len(applied) == 30
    assert applied[:2] == [[0.0, 0.0, 0.0]] * 2
    assert np.allclose(applied[2:], commands[:-2], rtol=0, atol=1e-12)


def test_frames_an_interface_echoes_back_are_not_taken_for_the_other_nodes(fmu_path):
    """Some interfaces (udp_multicast) hand a node its own frames back: neither side counts or uses them."""
    scenario = load_scenario(PAPER)
    rig_bus, node_bus = (can.Bus(interface="virtual", channel="echoing", receive_own_messages=True) for _ in range(2))
    node = AutopilotNode(node_bus, autopilot_config(scenario))

    def pump():
        while (message := node_bus.recv(timeout=0)) is not None:
            node.handle(message)

    with Plant(fmu_path, plant_parameters(scenario), step=scenario.period) as plant:
        rig = Rig(rig_bus, plant, scenario.period, pump=pump)
        report = rig.run(20)
    pump()
    rig_bus.shutdown()
    node_bus.shutdown()
    assert report.frames_received == node.sent == 20 * 8
    assert node.received == report.frames_sent == 20 * 8
    assert rig.codec.rejected.total == node.codec.rejected.total == 0 and report.watchdog_trips == 0


def test_flight_side_imports_nothing_of_the_plant():
    code = ("import sys, hil.flight.hosts, hil.flight.node, firmware_model.autopilot; "
            "bad = [m for m in sys.modules if m.startswith(('fmpy', 'hil.plant'))]; "
            "print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_autopilot_node_runs_with_only_a_bus():
    """Sensor frames typed in by hand, no FMU anywhere: the node answers with a command."""
    channel = "node-only"
    node_bus, tester = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual", channel=channel)
    node = AutopilotNode(node_bus, autopilot_config(load_scenario(PAPER)))
    codec = Codec()
    q = [0.64278761, 0.44227597, 0.44227597, 0.44227597]
    for name, signals in [("GYRO_1", {"rate_x": 0.01, "rate_y": 0.005}), ("GYRO_2", {"rate_z": 0.001}),
                          ("TACH_1", {"speed_1": 0.0, "speed_2": 0.0}), ("TACH_2", {"speed_3": 0.0}),
                          ("ATTITUDE_1", {"q0": q[0], "q1": q[1]}), ("ATTITUDE_2", {"q2": q[2], "q3": q[3]}),
                          ("SYNC", {"cycle": 0, "period_us": 100000})]:
        tester.send(codec.encode(name, signals))
    for _ in range(7):
        node.handle(node_bus.recv(timeout=1))
    replies = [codec.decode(tester.recv(timeout=1)) for _ in range(node.sent)]
    command = replies[-1]
    assert command.name == "WHEEL_CMD" and command.signals["sync_echo"] == 0
    assert np.max(np.abs([command.signals[f"voltage_{i}"] for i in (1, 2, 3)])) > 0.1
    node_bus.shutdown()
    tester.shutdown()


def test_wheels_end_holding_all_the_momentum(paper_runs):
    """At rest at the target the wheels carry h^I: Omega(tf) = h^I / IA (Eqs. 1, 13), about 2000 times
    omega(0), not "comparable to" it as the paper's Appendix D says."""
    summary, out = paper_runs["virtual"]
    final = truth(out / "run.mcap")[-1]
    expected = np.array(summary["h_inertial"]) / 0.05
    assert np.allclose(final["Omega"], expected, rtol=1e-5)
    assert np.min(np.abs(final["Omega"])) > 400 * np.max(np.abs([0.01, 0.005, 0.001]))


def test_real_time_pacing_reports_latency_and_jitter(tmp_path, fmu_path):
    scenario = load_scenario(ROOT / "scenarios" / "rest_to_rest.toml")
    scenario = dataclasses.replace(scenario, duration=2.0, bus=dataclasses.replace(scenario.bus, pacing="realtime"))
    summary = run_scenario(scenario, tmp_path).summary
    assert summary["frames_logged"] == summary["frames_sent"] > 0
    assert len(summary["cycle_jitter_ms_p50_p99_max"]) == 3 and "deadline_misses" in summary
    p50, p99, worst = summary["command_latency_ms_p50_p99_max"]
    assert 0 < p50 <= p99 <= worst


@pytest.mark.skipif(not Path("/sys/class/net/vcan0").exists(), reason="no vcan0 on this machine")
def test_socketcan_vcan0(tmp_path, fmu_path):
    summary = run_scenario(load_scenario(PAPER), tmp_path, bus_mode="socketcan:vcan0").summary
    assert summary["terminal_attitude_error_rad"] <= 1e-6
