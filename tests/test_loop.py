"""The HIL loop over CAN: frame accounting derived from the ICD, determinism, every bus mode giving the same
frames, faults, and a flight side that sees only the bus."""

import json
import subprocess
import sys
import threading

import can
import numpy as np
import pytest
from mcap.reader import make_reader

from hil.flight.config import autopilot_config
from hil.flight.hosts import ExternalHost
from hil.flight.node import AutopilotNode
from hil.icd.bus import PROCESSES, VIRTUAL, BusChoice, drain, virtual_config
from hil.icd.codec import Codec
from hil.icd.database import AUTOPILOT, frame_ids, machine_frame_ids
from hil.icd.time_tag import TAG
from hil.log.reader import read_run
from hil.plant.bridge import BusBridge, NetworkPlant
from hil.plant.build import build_fmu
from hil.plant.parameters import plant_parameters
from hil.plant.plant import Plant
from hil.plant.rig import Rig, RigSettings
from hil.running.outdir import PARTIAL_LOG
from hil.running.runner import run_scenario
from hil.scenario.library import library, load_scenario
from tests.support.bench import ROOT, autopilot_frames, rig_frames, short
from tests.support.processes import alive, descendants, frames_so_far, wait_until


def frames(path):
    """A run's frames, ids and bytes, but for those that measure the machine (the execution-time monitor's:
    the same run's step times differ run to run; they are compared in test_execution_time)."""
    machine = machine_frame_ids()
    return [(f.arbitration_id, bytes(f.data)) for f in read_run(path).frames if f.arbitration_id not in machine]


def topic(path, name):
    with open(path, "rb") as stream:
        return [json.loads(m.data) for _, _, m in make_reader(stream).iter_messages(topics=[name])]


def test_a_short_run_accounts_for_every_frame(paper, fmu_path, tmp_path):
    s = short(paper, 10.0)
    summary = run_scenario(s, tmp_path).summary
    assert summary["frames_sent"] == summary["frames_logged"] == rig_frames(100) + autopilot_frames(100)
    assert summary["frames_received_by_autopilot"] == rig_frames(100)
    assert summary["frames_received_by_rig"] == summary["frames_from_autopilot"] == autopilot_frames(100)
    assert summary["frames_foreign"] == 0 and summary["cycles"] == 100
    assert all(f.startswith("terminal_") for f in summary["failures"])  # 10 s of a 100 s slew: only not arrived


def test_lock_step_is_deterministic_to_the_bit(paper, fmu_path, tmp_path):
    s = short(paper, 5.0)
    runs = [run_scenario(s, tmp_path / name) for name in "ab"]
    logs = [read_run(tmp_path / name / "run.mcap") for name in "ab"]
    assert frames(tmp_path / "a" / "run.mcap") == frames(tmp_path / "b" / "run.mcap")
    assert [f.arbitration_id for f in logs[0].frames] == [f.arbitration_id for f in logs[1].frames]
    epochs = [int(log.metadata["epoch_ns"]) * 1e-9 for log in logs]
    offsets = [np.array([f.timestamp - e for f in log.frames]) for log, e in zip(logs, epochs)]
    assert np.allclose(offsets[0], offsets[1], rtol=0, atol=5e-7)  # simulated times too, to a float's grain at 2026
    assert runs[0].summary["terminal_attitude_error_rad"] == runs[1].summary["terminal_attitude_error_rad"]


def test_frames_from_another_node_are_logged_and_reported_apart(paper, fmu_path, tmp_path):
    """A real bus has other nodes: the bench accounts for its own frames exactly and counts the rest."""
    channel = "shared-with-a-stranger"
    stranger = can.Bus(**virtual_config(channel))

    def chatter(cycle: int, cycles: int) -> None:  # another node speaks while the run goes on
        if cycle == 10:
            for k in range(50):
                stranger.send(can.Message(arbitration_id=0x555, data=bytes([k] * 8), is_extended_id=False))

    summary = run_scenario(short(paper, 3.0), tmp_path, bus=BusChoice(VIRTUAL, {"channel": channel}),
                           progress=chatter).summary
    stranger.shutdown()
    assert summary["frames_foreign"] == 50 and summary["frames_logged"] == summary["frames_sent"] + 50
    assert all(f.startswith("terminal_") for f in summary["failures"])  # no accounting failure


@pytest.mark.slow
def test_injected_bad_frames_are_rejected_counted_and_kept_off_the_decoded_topics(fmu_path, tmp_path):
    from hil.scenario.library import load_scenario

    s = load_scenario(ROOT / "scenarios" / "faults.toml").with_values({"faults.frame_loss": 0.0})
    result = run_scenario(s, tmp_path)
    injections = len(range(25, 500, 25))  # every 25th cycle until the autopilot crashes at 50 s
    assert result.summary["rejected_by_reason"] == {"bad CRC": injections, "wrong length 5": injections,
                                                    "unknown id": injections, "repeated counter": injections}
    assert result.summary["sim_time_s"] == pytest.approx(60.0)
    log = tmp_path / "run.mcap"
    rejected = topic(log, "/can/rejected")
    assert len(rejected) == 3 * len(range(25, 600, 25))  # the recorder's own E2E check: CRC, length, counter
    assert {r["reason"] for r in rejected} == {"bad CRC", "wrong length 5", "repeated counter"}
    gyro = topic(log, "/can/GYRO_1")
    assert len(gyro) == 600  # one valid frame a cycle: no rejected frame on the decoded topic


@pytest.mark.slow
def test_a_crashed_autopilot_trips_the_watchdog_and_is_no_failure_of_honesty(fmu_path, tmp_path):
    from hil.scenario.library import load_scenario

    s = load_scenario(ROOT / "scenarios" / "faults.toml").with_values({"faults.frame_loss": 0.0, "duration": 55.0})
    result = run_scenario(s, tmp_path)
    states = topic(tmp_path / "run.mcap", "/plant/state")
    crash = next(k for k, state in enumerate(states) if state["time"] >= 50.0)
    assert any(abs(v) > 1e-3 for state in states[crash - 10:crash] for v in state["voltage_command"])
    assert all(v == 0.0 for state in states[crash + 3:] for v in state["voltage_command"])
    assert result.summary["watchdog_trips"] == 1 and result.summary["autopilot_died"] is None
    assert any("wheel voltages zeroed" in text for _, _, text in result.events)


@pytest.mark.parametrize("network", [False, True], ids=["rig", "lsbus-bridge"])
def test_a_rate_beyond_the_gyro_range_goes_out_at_the_limit_and_is_reported(paper, fmu_path, tmp_path, network):
    tumbling = short(paper, 1.0, initial__omega=[1.0, 0.0, 0.0])
    result = run_scenario(tumbling, tmp_path, fmu=build_fmu(fmi=3, network=True) if network else fmu_path)
    assert result.summary["sensor_saturated_cycles"] == 10  # every cycle of the run
    assert any("beyond the ICD range" in text and "rate_x" in text for _, _, text in result.events)
    gyro_x = [int.from_bytes(d[:3], "little", signed=True) for i, d in frames(tmp_path / "run.mcap") if i == 0x020]
    assert gyro_x == [2**23 - 1] * 10  # the largest count the ICD's 24-bit signal holds


def test_command_delay_applies_each_command_that_many_cycles_late(paper, fmu_path, tmp_path):
    run_scenario(short(paper, 3.0, faults__command_delay_cycles=2), tmp_path)
    commands = [[c[f"voltage_{i}"] for i in (1, 2, 3)] for c in topic(tmp_path / "run.mcap", "/can/WHEEL_CMD")]
    applied = [state["voltage_command"] for state in topic(tmp_path / "run.mcap", "/plant/state")][:30]
    assert len(commands) == len(applied) == 30
    assert applied[:2] == [[0.0, 0.0, 0.0]] * 2
    assert np.allclose(applied[2:], commands[:-2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("network", [False, True], ids=["rig", "lsbus-bridge"])
def test_frames_an_interface_echoes_back_are_not_taken_for_the_other_nodes(paper, fmu_path, network):
    """Some interfaces (udp_multicast) hand a node its own frames back: neither side counts or uses them (nor,
    behind the LS-BUS bridge, the network FMU's own node)."""
    rig_bus, node_bus = (can.Bus(interface="virtual", channel="echoing", receive_own_messages=True) for _ in range(2))
    node = AutopilotNode(node_bus, autopilot_config(paper))
    plant_type, rig_type = (NetworkPlant, BusBridge) if network else (Plant, Rig)
    fmu = build_fmu(fmi=3, network=True) if network else fmu_path
    with plant_type(fmu, plant_parameters(paper), step=paper.period) as plant:
        rig = rig_type(rig_bus, plant, RigSettings(period=paper.period))
        for k in range(20):
            rig.send_sensors(k)
            drain(node_bus, node.handle)
            rig.apply(rig.await_command(k))
            rig.step()
    drain(node_bus, node.handle)
    rig_bus.shutdown()
    node_bus.shutdown()
    assert rig.report.frames_received == node.sent == autopilot_frames(20)
    assert node.received == rig.report.frames_sent == rig_frames(20)
    assert rig.codec.rejected.total == node.codec.rejected.total == 0 and rig.report.watchdog_trips == 0
    assert not network or plant.refused == []


@pytest.mark.parametrize("name", ["vadali_junkins_100deg", "faults"])
def test_the_log_is_the_bus_as_a_monitor_of_its_own_hears_it(fmu_path, tmp_path, name):
    """The recorder listens on the rig's interface: the rig's frames as they go out (Tx: is_rx False), the
    others' as the rig reads them. A python-can monitor of the test's own on the run's virtual channel hears
    the same frames (the fault injector's bad ones too), in the same order, at the same timestamps."""
    channel = f"monitored-{name}"
    monitor = can.Bus(**virtual_config(channel))
    try:
        s = short(load_scenario(library()[name]), 3.0)
        summary = run_scenario(s, tmp_path, bus=BusChoice(VIRTUAL, {"channel": channel})).summary
        heard = []
        while (message := monitor.recv(timeout=0)) is not None:
            heard.append(message)
    finally:
        monitor.shutdown()
    logged = read_run(tmp_path / "run.mcap").frames
    assert summary["frames_logged"] == summary["frames_sent"] == len(heard) == len(logged)
    assert [(f.arbitration_id, bytes(f.data), f.dlc, f.timestamp) for f in logged] == \
        [(m.arbitration_id, bytes(m.data), m.dlc, m.timestamp) for m in heard]
    from_the_flight_side = frame_ids(AUTOPILOT)
    assert all(f.is_rx == (f.arbitration_id in from_the_flight_side) for f in logged)
    assert name != "faults" or any(f.arbitration_id == 0x7FF for f in logged)  # its unknown frame, sent and logged


def test_what_came_after_the_deadline_is_logged_before_the_rigs_next_burst_and_handled_once(paper, fmu_path):
    """An answer read late (after its cycle's deadline) is taken off the bus before the rig's next frames
    go out, so the log keeps the bus's order; the next await_command handles it, once."""
    config = virtual_config("late-answer")
    rig_bus, node_bus = can.Bus(**config), can.Bus(**config)
    heard: list[can.Message] = []
    try:
        node = AutopilotNode(node_bus, autopilot_config(paper))
        with Plant(fmu_path, plant_parameters(paper), step=paper.period) as plant:
            rig = Rig(rig_bus, plant, RigSettings(period=paper.period), monitor=heard.append)
            rig.send_sensors(0)
            drain(node_bus, node.handle)  # the flight computer answers cycle 0; the rig has not read it yet
            assert rig.collect() == autopilot_frames(1)
            rig.send_sensors(1)
            command = rig.await_command(0)
    finally:
        rig_bus.shutdown()
        node_bus.shutdown()
    burst = rig_frames(1) - 1  # RIG_STATUS goes with apply, not with the sensors
    assert [m.is_rx for m in heard] == [False] * burst + [True] * autopilot_frames(1) + [False] * burst
    assert command is not None and rig.report.frames_received == autopilot_frames(1)


@pytest.mark.parametrize("network", [False, True], ids=["rig", "lsbus-bridge"])
def test_frames_an_interface_echoes_back_are_logged_once(paper, fmu_path, network):
    """An interface that hands the rig its own frames back (python-can marks them is_rx False): the monitor
    has each frame once, as it went out."""
    rig_bus, node_bus = (can.Bus(interface="virtual", channel="echoing-log", receive_own_messages=True)
                         for _ in range(2))
    heard: list[can.Message] = []
    node = AutopilotNode(node_bus, autopilot_config(paper))
    plant_type, rig_type = (NetworkPlant, BusBridge) if network else (Plant, Rig)
    fmu = build_fmu(fmi=3, network=True) if network else fmu_path
    with plant_type(fmu, plant_parameters(paper), step=paper.period) as plant:
        rig = rig_type(rig_bus, plant, RigSettings(period=paper.period), monitor=heard.append)
        for k in range(5):
            rig.collect()
            rig.send_sensors(k)
            drain(node_bus, node.handle)
            rig.apply(rig.await_command(k))
            rig.step()
    rig.collect()
    rig_bus.shutdown()
    node_bus.shutdown()
    assert len(heard) == rig_frames(5) + autopilot_frames(5) == len({id(m) for m in heard})
    assert sum(not m.is_rx for m in heard) == rig_frames(5)


def test_an_external_flight_computers_frames_are_counted_where_the_rig_hears_them(paper, fmu_path, tmp_path):
    """`hil rig`: the flight computer's frames are counted as the rig's interface heard them (the log's), none
    taken for foreign; the bench's own listener of it (a client of its own on a bus server) may hear the
    last cycle's later than the rig, which has them by its WHEEL_CMD, so it counts none."""
    s, channel = short(paper, 3.0), "external-flight-computer"
    node_bus = can.Bus(**virtual_config(channel))
    node = AutopilotNode(node_bus, autopilot_config(s))
    serving = threading.Thread(target=node.run, daemon=True)
    serving.start()
    try:
        summary = run_scenario(s, tmp_path, bus=BusChoice(VIRTUAL, {"channel": channel}), external=True).summary
    finally:
        node.stop()
        serving.join(5)
        node_bus.shutdown()
    logged = read_run(tmp_path / "run.mcap").frames
    from_the_flight_side = sum(f.arbitration_id in frame_ids(AUTOPILOT) for f in logged)
    assert summary["frames_from_autopilot"] == from_the_flight_side == node.sent == autopilot_frames(30)
    assert summary["frames_foreign"] == 0
    assert ExternalHost(s, virtual_config(), True, 0.0).finish(0).sent is None  # the rig's interface counts


def test_flight_side_imports_nothing_of_the_plant():
    code = ("import sys, hil.flight.hosts, hil.flight.node, hil.flight.process, firmware_model.autopilot; "
            "print([m for m in sys.modules if m.startswith(('fmpy', 'hil.plant'))])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def cycles_by_hand(paper, tags: list[dict[str, float] | None], time_tagged: bool = True
                   ) -> tuple[AutopilotNode, dict]:
    """Sensor frames typed in by hand, a cycle for each of `tags`: a fix with that tag (None: without its
    ATTITUDE_TAG), no FMU anywhere: the node and its last WHEEL_CMD's signals."""
    config = virtual_config("node-only")
    node_bus, tester = can.Bus(**config), can.Bus(**config)
    s = paper.with_values({"estimator.time_tagged": time_tagged})
    node = AutopilotNode(node_bus, autopilot_config(s))
    codec = Codec()
    q = [0.64278761, 0.44227597, 0.44227597, 0.44227597]
    for cycle, tag in enumerate(tags):
        for name, signals in [("GYRO_1", {"rate_x": 0.01, "rate_y": 0.005}), ("GYRO_2", {"rate_z": 0.001}),
                              ("TACH_1", {"speed_1": 0.0, "speed_2": 0.0}), ("TACH_2", {"speed_3": 0.0}),
                              ("ATTITUDE_1", {"q0": q[0], "q1": q[1]}), ("ATTITUDE_2", {"q2": q[2], "q3": q[3]}),
                              *([(TAG, tag)] if tag is not None else []),
                              ("SYNC", {"cycle": cycle, "period_us": 100000})]:
            tester.send(codec.encode(name, signals))
        drain(node_bus, node.handle)
    replies = [codec.decode(tester.recv(timeout=1)) for _ in range(node.sent)]
    node_bus.shutdown()
    tester.shutdown()
    assert replies[-1].name == "WHEEL_CMD" and replies[-1].signals["sync_echo"] == len(tags) - 1
    return node, replies[-1].signals


def one_cycle_by_hand(paper, tag: dict[str, float] | None, time_tagged: bool = True) -> tuple[AutopilotNode, dict]:
    return cycles_by_hand(paper, [tag], time_tagged)


def test_autopilot_node_runs_with_only_a_bus(paper):
    """The node answers a hand-typed cycle with a command."""
    _, command = one_cycle_by_hand(paper, {"exposure_cycle": 0, "exposure_offset": 0.0})
    assert np.max(np.abs([command[f"voltage_{i}"] for i in (1, 2, 3)])) > 0.1


def test_a_fix_without_its_time_tag_is_not_used_unless_the_firmware_ignores_tags(paper):
    """A fix whose time is unknown is not taken (an event; no estimate, zero volts); a firmware set to
    ignore tags takes it as of its cycle."""
    node, command = one_cycle_by_hand(paper, None)
    assert any("star-tracker fix without its time tag (ATTITUDE_TAG): not used" in e for e in node.events)
    assert node.firmware.estimator.filter.attitude is None
    assert [command[f"voltage_{i}"] for i in (1, 2, 3)] == [0.0, 0.0, 0.0]
    _, ignoring = one_cycle_by_hand(paper, None, time_tagged=False)
    assert np.max(np.abs([ignoring[f"voltage_{i}"] for i in (1, 2, 3)])) > 0.1


def test_fixes_without_their_time_tag_in_a_row_are_one_event_and_their_count(paper):
    """Three fixes without their tag, then one with it: one event at the first, none for the next two,
    and their number as the tagged one comes (a tag frame lost fix after fix is not an event a fix)."""
    node, _ = cycles_by_hand(paper, [None, None, None, {"exposure_cycle": 3, "exposure_offset": 0.0}])
    untagged = [e for e in node.events if "time tag" in e]
    assert untagged == ["t=0.000 s star-tracker fix without its time tag (ATTITUDE_TAG): not used",
                        "t=0.300 s 3 star-tracker fixes in a row since t=0.000 s without their time tag "
                        "(ATTITUDE_TAG): not used"]


@pytest.mark.slow
def test_real_time_pacing_reports_latency_and_jitter(fmu_path, tmp_path):
    from hil.scenario.library import load_scenario

    s = load_scenario(ROOT / "scenarios" / "rest_to_rest.toml").with_values({"duration": 2.0,
                                                                               "bus.pacing": "realtime"})
    summary = run_scenario(s, tmp_path).summary
    assert summary["frames_logged"] == summary["frames_sent"] == rig_frames(20) + autopilot_frames(20)
    assert len(summary["cycle_jitter_ms_p50_p99_max"]) == 3 and "deadline_misses" in summary
    p50, p99, worst = summary["command_latency_ms_p50_p99_max"]
    assert 0 < p50 <= p99 <= worst


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory, fmu_path):
    from hil.scenario.library import load_scenario

    scenario = load_scenario(ROOT / "scenarios" / "vadali_junkins_100deg.toml")
    return {mode: (run_scenario(scenario, out := tmp_path_factory.mktemp(mode), bus=BusChoice(mode)).summary, out)
            for mode in (VIRTUAL, PROCESSES)}


@pytest.mark.slow
@pytest.mark.parametrize("mode", [VIRTUAL, PROCESSES])
def test_paper_scenario_through_the_loop(paper_runs, mode):
    summary, _ = paper_runs[mode]
    assert summary["terminal_attitude_error_rad"] == pytest.approx(3.2e-8, rel=0.05)  # docs/results.md, README
    assert summary["terminal_rate_error_rad_s"] == pytest.approx(9.6e-9, rel=0.05)
    assert summary["frames_received_by_autopilot"] == rig_frames(1000)
    assert summary["frames_received_by_rig"] == autopilot_frames(1000)
    assert summary["frames_logged"] == summary["frames_sent"] == rig_frames(1000) + autopilot_frames(1000)


@pytest.mark.slow
def test_lockstep_frames_are_identical_in_every_bus_mode(paper_runs):
    virtual, processes = (frames(paper_runs[m][1] / "run.mcap") for m in (VIRTUAL, PROCESSES))
    assert len(virtual) == rig_frames(1000) + autopilot_frames(1000) - 1000 * len(machine_frame_ids())
    assert virtual == processes


@pytest.mark.slow
def test_the_log_is_on_simulated_time(paper_runs):
    log = read_run(paper_runs[VIRTUAL][1] / "run.mcap")
    assert log.metadata["time_base"] == "simulated"
    assert log.span(log.log_times) == pytest.approx(100.0, rel=0.01)  # the slew's 100 s, not its wall time
    assert log.span(log.publish_times) < 10.0


@pytest.mark.slow
def test_wheels_end_holding_all_the_momentum(paper_runs):
    """At rest at the target the wheels carry h^I: Omega(tf) = h^I / IA (Eqs. 1, 13), about 2000 times
    omega(0), not "comparable to" it as the paper's Appendix D says."""
    summary, out = paper_runs[VIRTUAL]
    final = topic(out / "run.mcap", "/plant/state")[-1]
    assert np.allclose(final["Omega"], np.array(summary["h_inertial"]) / 0.05, rtol=1e-5)
    assert np.allclose(final["Omega"], [4.41, 18.18, 5.61], atol=0.005)  # docs/results.md
    assert np.min(np.abs(final["Omega"])) > 400 * np.max(np.abs([0.01, 0.005, 0.001]))


@pytest.mark.skipif(not __import__("pathlib").Path("/sys/class/net/vcan0").exists(), reason="no vcan0 here")
def test_socketcan_vcan0(paper, tmp_path, fmu_path):
    from hil.icd.bus import parse_bus

    summary = run_scenario(paper, tmp_path, bus=parse_bus("socketcan:vcan0")).summary
    assert summary["terminal_attitude_error_rad"] <= 1e-6


@pytest.mark.slow
def test_a_flight_computer_that_dies_is_never_a_pass(paper, fmu_path, tmp_path, monkeypatch):
    """The firmware raising mid-run (a crash the scenario did not ask for): the rig's watchdog takes over,
    the run goes to its end, and the verdict says the flight computer died."""
    from firmware_model.autopilot import Autopilot

    step = Autopilot.step

    def crashing(self, m):
        if m.time >= 1.0:
            raise ZeroDivisionError("the flight software fell over")
        return step(self, m)

    monkeypatch.setattr(Autopilot, "step", crashing)
    summary = run_scenario(short(paper, 2.0, criteria__terminal_attitude_error_rad=None), tmp_path).summary
    assert summary["status"] == "fail" and "ZeroDivisionError" in summary["autopilot_died"]
    assert summary["failures"][0].startswith("the flight computer died") and summary["watchdog_trips"] == 1


def test_a_rig_facing_no_flight_computer_is_never_a_pass(paper, fmu_path, tmp_path):
    s = short(paper, 0.5, bus__command_timeout=0.05, criteria__terminal_attitude_error_rad=None,
              criteria__terminal_rate_error_rad_s=None, criteria__max_wheel_torque_nm=None,
              criteria__max_bus_load_percent=None)
    summary = run_scenario(s, tmp_path, bus=BusChoice(VIRTUAL, {"channel": "nobody-there"}), external=True).summary
    assert summary["status"] == "fail" and "the flight computer sent no frame" in summary["failures"]


@pytest.mark.slow
def test_a_killed_run_leaves_nothing_in_the_temp_dir(tmp_path, fmu_path):
    import os
    import signal

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    run = subprocess.Popen([sys.executable, "-m", "hil", "run", "vadali_junkins_100deg", "--pacing", "realtime",
                            "--out", str(tmp_path / "out")], env={**os.environ, "TMPDIR": str(scratch)},
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert wait_until(lambda: frames_so_far(tmp_path / "out" / PARTIAL_LOG) > 200, 60)  # a run that is going
    processes = [run.pid, *descendants(run.pid)]
    run.send_signal(signal.SIGKILL)
    run.wait()
    assert wait_until(lambda: not any(alive(pid) for pid in processes), 30)  # nothing left that could clean up
    assert list(scratch.iterdir()) == []
