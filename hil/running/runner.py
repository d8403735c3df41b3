"""Runs a scenario through the whole bench: plant FMU, rig, CAN bus, autopilot node, MCAP recorder."""

from __future__ import annotations

import contextlib
import hashlib
import json
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from hil import quaternion
from hil.flight.config import check_flyable, firmware_record
from hil.flight.node import NodeSummary
from hil.icd.bus import BusChoice, close_bus, open_bus
from hil.icd.database import AUTOPILOT, DBC_PATH, bus_load_percent, frame_seconds
from hil.judging.estimation import estimation_error, estimation_summary
from hil.judging.requirements import Flight as RequirementFlight
from hil.judging.requirements import Sent, WindowWatch, judge_all, manoeuvres_in_force, series
from hil.judging.score import (
    ARRIVAL_DEFAULT,
    History,
    arrival_lower_bound,
    arrival_time,
    failed_criteria,
    honest,
    peak,
)
from hil.log.record import ESTIMATE, ESTIMATION_ERROR, REQUIREMENT_WINDOWS
from hil.log.writer_process import RecorderProcess
from hil.plant.bridge import BusBridge, NetworkPlant, check_bridgeable, is_network_fmu
from hil.plant.build import build_fmu, unpacked
from hil.plant.faults import FaultInjector, crash_time
from hil.plant.ground import Ground
from hil.plant.parameters import plant_parameters
from hil.plant.plant import Plant, PlantSample
from hil.plant.rig import Rig, RigReport, RigSettings
from hil.reporting.files import write_atomically
from hil.running.provenance import provenance
from hil.running.scheduler import Pacing, Schedule
from hil.running.topology import bus_config, flight_host
from hil.scenario.run_length import check_run_length
from hil.scenario.schema import LOCKSTEP, Scenario
from hil.summary import NOT_MEASURED

if TYPE_CHECKING:
    from hil.log.memory import MemoryRecorder



@dataclass
class RunResult:
    summary: dict
    history: History
    events: list[tuple[float, str, str]]  # (simulated time, source, text)
    rig: RigReport
    pacing: Pacing
    log: bytes | None = None  # the MCAP log, when it was kept in memory and the policy kept it
    requirement_series: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # for the plot

def truth_payload(sample: PlantSample, voltages: np.ndarray, external_torque: np.ndarray,
                  target: np.ndarray) -> dict:
    """The /plant/state record of one communication point; `gamma` is the attitude's reduced parameters
    relative to the target (Eq. 11), what Fig. D1 plots."""
    payload: dict = {"time": sample.time, "saturated": list(sample.saturated),
                     "voltage_command": voltages.tolist(), "external_torque": external_torque.tolist(),
                     "gamma": quaternion.error(sample.beta, target)[1:].tolist()}
    for name in ("beta", "omega", "Omega", "tau", "i_motor", "h_body", "h_inertial", "V_applied", "gyro_bias"):
        payload[name] = getattr(sample, name).tolist()
    return payload


def _metadata(s: Scenario, fmu: bytes, choice: BusChoice, epoch: float, plant: Plant) -> dict[str, dict[str, str]]:
    """The log's metadata records: the run; the plant's parameters as the FMU holds them (read back, not
    as asked); the firmware's configuration as the flight software was loaded with it."""
    run = {"scenario": s.name, "seed": str(s.sensors.seed), "bus": str(choice), "pacing": s.bus.pacing,
           "time_base": "simulated" if s.bus.pacing == LOCKSTEP else "wall", "epoch_ns": str(round(epoch * 1e9)),
           "bitrate": str(s.bus.bitrate), "period_s": repr(s.period), "fmu_sha256": hashlib.sha256(fmu).hexdigest()}
    run.update(provenance())
    names = list(plant_parameters(s))
    return {"run": run, "plant": {n: repr(v) for n, v in zip(names, plant.read(names))},
            "firmware": firmware_record(s)}


def _attachments(s: Scenario, source: Path | None, fmu: bytes) -> dict[str, bytes]:
    """The ICD, the FMU's interface and the scenario as flown (and as written, when it came from a file)."""
    files = {"spacecraft.dbc": DBC_PATH.read_bytes(),
             "modelDescription.xml": (unpacked(fmu) / "modelDescription.xml").read_bytes(),
             "scenario.json": s.model_dump_json(indent=2).encode()}
    if source is not None:
        files["scenario.toml"] = source.read_bytes()
    return files


STREAM, ALL, FAILURES, NONE = "stream", "all", "failures", "none"  # what becomes of a run's log
Recorder: TypeAlias = "RecorderProcess | MemoryRecorder"


def _recorder(log: str, path: Path, metadata: dict, attachments: dict, live: tuple[str, int] | None) -> Recorder:
    """`stream`: written as the run goes, by a writer process (a killed run keeps what it recorded), which
    serves it `live` too when given. The others keep the frames in memory and write the log after the
    verdict: always (`all`), if the run did not pass (`failures`), or never (`none`)."""
    if log not in (STREAM, ALL, FAILURES, NONE):
        raise ValueError(f"log must be one of stream, all, failures, none, not {log!r}")
    if log == STREAM:
        return RecorderProcess(path, metadata, attachments, live=live)
    if live is not None:
        raise ValueError("a live view is served from a streamed log")
    from hil.log.memory import MemoryRecorder  # the MCAP and foxglove libraries, only where this process writes

    return MemoryRecorder(metadata, attachments)


def run_scenario(s: Scenario, out_dir: Path | None, bus: BusChoice | None = None, external: bool = False,
                 progress: Callable[[int, int], None] | None = None, fmu: Path | bytes | None = None,
                 source: Path | None = None, log: str = STREAM, log_path: Path | None = None,
                 live: tuple[str, int] | None = None, speed: float = 1.0) -> RunResult:
    """Run `s` through the bench, recording it to out_dir/run.mcap. `bus`: where the frames go (default the
    scenario's bus.mode); `external`: the flight computer is whatever answers on that bus (`hil rig`);
    `fmu`: the plant (default: built from the sources); `source`: the scenario file, attached to the log;
    `log`: stream (default), all, failures or none (see _recorder); only `stream` needs an out_dir, the
    others write run.mcap there if they have one, and hand the log back in the result; `log_path`: where
    a streamed log goes (default out_dir/run.mcap); `live`: (host, port) to serve the log on as it is
    written (hil.log.live), a lock-step run then paced to `speed` times real time, to be watched."""
    where = str(source or s.name)
    check_run_length(s, where)
    check_flyable(s, where)
    if log == STREAM and out_dir is None:
        raise ValueError("a streamed log needs an out_dir")
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    choice = bus or s.bus.choice
    lockstep = s.bus.pacing == LOCKSTEP
    epoch, spacing = time.time(), frame_seconds(s.bus.bitrate)
    with contextlib.ExitStack() as stack:
        config = stack.enter_context(bus_config(choice))
        rig_bus = open_bus(config)  # first: a bus that cannot open starts nothing
        stack.callback(close_bus, rig_bus)
        plant_fmu = fmu if isinstance(fmu, bytes) else Path(fmu or build_fmu()).read_bytes()
        network = is_network_fmu(plant_fmu)
        if network:
            check_bridgeable(s, where)
        plant = stack.enter_context(NetworkPlant(plant_fmu, plant_parameters(s), seed=s.sensors.seed, step=s.period,
                                                 watchdog_cycles=s.bus.watchdog_cycles) if network else
                                    Plant(plant_fmu, plant_parameters(s), seed=s.sensors.seed, step=s.period))
        recorder = _recorder(log, log_path or (out_dir or Path()) / "run.mcap",
                             _metadata(s, plant_fmu, choice, epoch, plant), _attachments(s, source, plant_fmu), live)
        stack.callback(_quietly, recorder.stop)
        host = flight_host(choice, s.bus.pacing, external)(s, config, lockstep, spacing)
        finish = stack.enter_context(_finishing(host))
        settings = RigSettings.for_scenario(s, epoch, spacing)
        # the recorder hears the bus on the rig's interface: what the rig sends as it goes out, the rest as it is read
        monitor = recorder.on_message_received
        rig = BusBridge(rig_bus, plant, settings, monitor) if isinstance(plant, NetworkPlant) else \
            Rig(rig_bus, plant, settings, FaultInjector.for_scenario(s), Ground.for_scenario(s), monitor)
        history = History()
        observe = _observer(history, recorder, s, epoch, rig)
        paced = s.period / speed if lockstep and live is not None else None if lockstep else s.period
        schedule = Schedule(rig, host, Pacing(paced, scored=not lockstep), observe, crash_time(s),
                            stop_after_hold=s.stop_after_hold_s)
        recorder.wait_ready()
        started = time.perf_counter()
        schedule.run(s.cycles, progress=(lambda k: progress(k, s.cycles)) if progress else None)
        node = finish(rig.report.frames_sent)
        node_sent = node.sent if node.sent is not None else recorder.by_sender[AUTOPILOT]
        _drain(recorder, rig.report.frames_sent + node_sent, rig.collect)
        events = _events(rig.report, node, schedule, s)
        for t, who, text in events:
            recorder.write_event(epoch + t if lockstep else time.time(), "warning" if who == "bench" else "info", who,
                                 text)
        recorder.stop()  # the file is finished, every frame written, before the clock stops
        wall = time.perf_counter() - started
    flight = _flight(s, history, rig)  # what the requirements are judged on, now that the run is over
    summary = _summary(s, history, rig, node, node_sent, recorder, schedule, wall, flight)
    judged = dict.fromkeys(r.quantity for r in s.requirement if r.quantity not in ("answer", "answer_latency"))
    plotted = {quantity: series(quantity, s, flight) for quantity in judged}
    kept = None
    if not isinstance(recorder, RecorderProcess) and (log == ALL or (log == FAILURES and not summary["passed"])):
        kept = recorder.log()
        if out_dir is not None:
            write_atomically(out_dir / "run.mcap", kept)
    return RunResult(summary, history, events, rig.report, schedule.pacing, kept, plotted)


def _observer(history: History, recorder: Recorder, s: Scenario, epoch: float, rig: Rig):
    """What the scheduler calls at each communication point: the history for the report, truth for the log,
    and what the flight computer estimated this cycle with its error against the truth."""
    lockstep = s.bus.pacing == LOCKSTEP

    flight = _flight(s, history, rig)
    watch = WindowWatch(s, flight, s.cycles * s.period) if s.requirement else None
    ground = getattr(rig, "ground", None)

    def observe(sample: PlantSample, voltages: np.ndarray, torque: np.ndarray) -> None:
        history.add(sample, voltages)
        stamp = epoch + sample.time if lockstep else time.time()
        recorder.write_truth(stamp, truth_payload(sample, voltages, torque, s.target))
        if watch is not None:
            flight.planned_arrival = rig.report.planned_arrival
            if ground is not None and len(flight.sent) != len(ground.sent) + 1:
                flight.sent = _sent(s, rig)  # the commands the ground sent this cycle
            for window in watch.update(sample.time):
                recorder.write_record(stamp, REQUIREMENT_WINDOWS, window)
        e = rig.estimate
        if e is None or abs(e.time - sample.time) > 1e-6:  # scored against the truth of its own instant only
            return
        rig.estimate = None  # once: the end of the run observes the last state again
        recorder.write_record(stamp, ESTIMATE, {
            "time": e.time, "attitude": e.attitude.tolist(), "bias": e.bias.tolist(),
            "attitude_3sigma": e.attitude_3sigma.tolist(), "bias_3sigma": e.bias_3sigma.tolist(),
            "fixes_rejected": e.fixes_rejected})
        error = estimation_error(sample.time, sample.beta, sample.gyro_bias, e.attitude, e.bias, e.attitude_3sigma,
                                 e.bias_3sigma)
        history.estimation.append(error)
        recorder.write_record(stamp, ESTIMATION_ERROR, error)

    return observe


@contextlib.contextmanager
def _finishing(host) -> Iterator[Callable[[int], NodeSummary]]:
    """`finish(frames_sent)`, which also runs, once, if the run ends early, so no node outlives it."""
    done: list[NodeSummary] = []

    def finish(frames_sent: int) -> NodeSummary:
        if not done:
            done.append(host.finish(frames_sent))
        return done[0]

    try:
        yield finish
    finally:
        if not done:
            _quietly(finish, 0)


def _quietly(function: Callable, *args: object) -> None:
    """Cleanup on the way out of a failed run: its own failure must not hide the one that ended the run."""
    with contextlib.suppress(Exception):
        function(*args)


def _drain(recorder: Recorder, expected: int, feed: Callable[[], object], timeout: float = 10.0) -> None:
    """Wait, feeding the recorder, until it has every frame the nodes sent (some may still be in flight)."""
    end = time.monotonic() + timeout
    while True:
        feed()
        if recorder.frames >= expected or time.monotonic() > end:
            return
        time.sleep(0.005)


def _events(rig: RigReport, node: NodeSummary, schedule: Schedule, s: Scenario) -> list[tuple[float, str, str]]:
    """Everything that happened, in time order: the rig's, the firmware's, the bench's own observations."""
    events = [(t, "rig", text) for t, text in rig.events]
    for text in node.events:
        stamp, _, rest = text.partition(" s ")
        try:
            events.append((float(stamp.removeprefix("t=")), "autopilot", rest))
        except ValueError:
            events.append((0.0, "autopilot", text))
    if schedule.crashed_at is not None:
        events.append((schedule.crashed_at, "bench", "the scenario crashed the flight computer"))
    if schedule.died_at is not None:
        events.append((schedule.died_at, "bench", f"the flight computer died: {node.died or 'it stopped answering'}"))
    return sorted(events, key=lambda e: e[0])


def _summary(s: Scenario, history: History, rig: Rig, node: NodeSummary, node_sent: int, recorder: Recorder,
             schedule: Schedule, wall: float, flight: RequirementFlight) -> dict:
    report, pacing = rig.report, schedule.pacing
    sent = report.frames_sent + node_sent
    sim_time = history.time[-1] if history.time else 0.0
    manoeuvres = manoeuvres_in_force(s, flight)
    _, target, asked = manoeuvres[-1]  # the target in force at the end and the arrival asked for it
    threshold = s.criteria.terminal_attitude_error_rad or ARRIVAL_DEFAULT
    died = node.died
    if died is None and schedule.died_at is not None:
        died = f"it stopped answering at t = {schedule.died_at:.3f} s"
    summary: dict[str, Any] = {
        "scenario": s.name,
        "passed": None,
        "status": None,
        "terminal_attitude_error_rad": float(history.attitude_errors(target)[-1]) if history.beta else float("nan"),
        "terminal_rate_error_rad_s": float(np.linalg.norm(history.omega[-1])) if history.omega else float("nan"),
        "max_wheel_torque_nm": peak(history.tau),
        "max_wheel_speed_rad_s": peak(history.Omega),
        "max_wheel_voltage_v": peak(history.voltage),
        "arrival_time_s": arrival_time(history, target, threshold) if history.time else None,
        "planned_arrival_s": report.planned_arrival,
        "arrival_lower_bound_s": arrival_lower_bound(s),
        "detumble_time_s": report.detumble_cycles * s.period if report.detumble_cycles else None,
        "h_inertial": node.h_inertial,
        "gamma_dot_0": [report.first_x2.get(f"x2_{i}") for i in (1, 2, 3)],
        "saturation_events": sum("saturated:" in e for e in node.events),
        "replans": node.replans,
        "final_mode": node.mode,
        "t_final_s": node.t_final,
        "cycles": report.cycles,
        "frames_sent": sent,
        "frames_logged": recorder.frames,
        "frames_foreign": max(0, recorder.frames - sent),
        "frames_from_autopilot": node_sent,
        "frames_received_by_autopilot": node.received,
        "frames_received_by_rig": report.frames_received,
        "frames_rejected": node.rejected + rig.codec.rejected.total,
        "rejected_by_reason": dict(node.rejected_by_reason),
        "watchdog_trips": report.watchdog_trips,
        "sensor_saturated_cycles": report.sensor_saturated_cycles,
        "autopilot_died": died,  # unplanned: a scenario's injected crash is autopilot_crashed_at_s
        "autopilot_crashed_at_s": schedule.crashed_at,
        "bus_load_percent": bus_load_percent(sent, max(sim_time, s.period), s.bus.bitrate),
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else None,
    }
    steps = np.array(report.firmware_steps).reshape(-1, 2)
    summary["firmware_step_ms"] = _percentiles(steps[:, 0] * 1e-3) if steps.size else None  # thread CPU time
    summary["firmware_step_wall_ms"] = _percentiles(steps[:, 1] * 1e-3) if steps.size else None
    summary["firmware_step_budget_ms"] = report.firmware_budget
    summary["firmware_overruns"] = report.firmware_overruns
    summary.update(estimation_summary(history.estimation, report.holding_since))
    summary["fixes_rejected"] = report.fixes_rejected
    if report.latencies:
        summary["command_latency_ms_p50_p99_max"] = _percentiles(report.latencies)
    if pacing.jitter:
        summary["cycle_jitter_ms_p50_p99_max"] = _percentiles(pacing.jitter)
        summary["deadline_misses"] = pacing.deadline_misses
    arrived = summary["arrival_time_s"]
    if len(manoeuvres) == 1:  # the [manoeuvre]'s: late against the later of its t_final and the bound
        asked = max(asked, summary["arrival_lower_bound_s"])
    summary["arrival_ratio"] = None if arrived is None else arrived / asked
    if node.unmeasured:
        summary[NOT_MEASURED] = list(node.unmeasured)  # None there is "cannot say", not a value
    verdicts = judge_all(s, flight, sim_time)
    summary["requirements"] = verdicts
    summary["requirement_verdicts"] = {v["id"]: v["verdict"] for v in verdicts}
    summary["failures"] = honest(summary) + failed_criteria(s, summary) + [
        f"requirement {v['id']}: {v['verdict']}: {v['why']}" for v in verdicts if not v["passed"]]
    summary["passed"] = not summary["failures"]
    summary["status"] = "pass" if summary["passed"] else "fail"
    return json.loads(json.dumps(summary, default=float))  # plain JSON types: what summary.json will hold


def _flight(s: Scenario, history: History, rig: Rig) -> RequirementFlight:
    """What the requirements are judged on: the truth, the modes and answers heard, the commands sent (the
    [manoeuvre] as command 0, at t = 0), when the timeline's faults began."""
    report = rig.report
    faults = [e.at for e in s.timeline if not e.is_command]
    return RequirementFlight(history, report.modes, report.answers, _sent(s, rig), report.planned_arrival, faults,
                             s.period)


def _sent(s: Scenario, rig: Rig) -> list[Sent]:
    """The commands sent so far: the [manoeuvre] as command 0, then the ground's."""
    ground = getattr(rig, "ground", None)  # a bridge to the network FMU sends no telecommand
    return [Sent(0, 0.0, "SLEW", tuple(s.target)), *(ground.sent if ground is not None else [])]


def _percentiles(seconds: list[float] | np.ndarray) -> list[float]:
    """p50, p99 and max, in ms."""
    return [float(v) for v in np.percentile(np.array(seconds) * 1e3, (50, 99, 100))]


def run(scenario: Scenario | str | Path, out: str | Path, *, bus: BusChoice | str | None = None, plots: bool = True,
        progress: Callable[[int, int], None] | None = None, fmu: Path | bytes | None = None) -> RunResult:
    """The bench as a library: run a scenario (an object, a file, or a library name) into `out` (locked for
    the run; its results replace an earlier run's only once it has its verdict) and write its report.
    Raises BadInputError for input the bench cannot use and BenchError when it cannot finish; a run that
    finishes returns its result, whose summary says whether it passed."""
    from hil.icd.bus import parse_bus
    from hil.reporting.plots import write_report
    from hil.running.outdir import claimed
    from hil.scenario.library import find_scenario, load_scenario

    source = None
    if not isinstance(scenario, Scenario):
        source = find_scenario(str(scenario))
        scenario = load_scenario(source)
    choice = parse_bus(bus) if isinstance(bus, str) else bus
    with claimed(Path(out)) as run_dir:
        result = run_scenario(scenario, run_dir.staging, bus=choice, progress=progress, fmu=fmu, source=source,
                              log_path=run_dir.partial_log)
        write_report(result, scenario, run_dir.staging, plots=plots)
        run_dir.commit()
    return result
