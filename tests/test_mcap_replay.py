"""MCAP recording and replay: nothing lost, python-can reads and writes our files, firmware regression
replay, and a recording that survives SIGKILL."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from hil.icd.bus import remote_virtual_bus
from hil.log.reader import LogError, read_run
from hil.log.replay import check_firmware
from hil.log.writer_process import RecorderError, RecorderProcess
from hil.runner import run_scenario
from hil.scenario import load_scenario

ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "vadali_junkins_100deg.toml"


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory, fmu_path):
    out = tmp_path_factory.mktemp("paper")
    summary = run_scenario(load_scenario(PAPER), out).summary
    return out / "run.mcap", summary


def test_every_frame_is_logged_once(paper_log):
    path, summary = paper_log
    log = read_run(path)
    assert log.complete
    assert len(log.frames) == summary["frames_sent"] == 16000
    assert log.topic_counts["/can/WHEEL_CMD"] == 1000
    assert log.topic_counts["/plant/state"] == 1001  # every cycle, and the state the run ends in
    assert set(log.attachments) == {"spacecraft.dbc", "modelDescription.xml", "scenario.toml"}
    assert len(log.metadata["fmu_sha256"]) == 64 and log.metadata["seed"] == "1"


def test_foxglove_reads_json_schemas(paper_log):
    with open(paper_log[0], "rb") as stream:
        summary = make_reader(stream).get_summary()
    encodings = {(c.message_encoding, summary.schemas[c.schema_id].encoding) for c in summary.channels.values()}
    assert encodings == {("json", "jsonschema")}
    assert summary.chunk_indexes and all(i.compression == "zstd" for i in summary.chunk_indexes)


def test_python_can_log_reader_reads_our_file(paper_log):
    messages = list(can.LogReader(str(paper_log[0])))
    assert len(messages) == 16000
    assert messages[0].arbitration_id == 0x020 and messages[-1].arbitration_id == 0x060  # RIG_STATUS closes each cycle


def test_check_firmware_passes_on_the_fresh_run(paper_log):
    compared, difference = check_firmware(read_run(paper_log[0]))
    assert difference is None and compared == 8000


def test_check_firmware_refuses_a_log_of_another_icd(paper_log):
    log = read_run(paper_log[0])
    icd = log.attachments["spacecraft.dbc"].decode()
    coarser = icd.replace("voltage_1 : 0|16@1- (0.001,0)", "voltage_1 : 0|16@1- (0.002,0)")
    assert coarser != icd
    log.attachments["spacecraft.dbc"] = coarser.encode()
    with pytest.raises(LogError, match="recorded with another ICD"):
        check_firmware(log)


def copy_with_one_byte_changed(source: Path, target: Path, frame_index: int) -> None:
    """Rewrite a log with byte 0 of the frame_index-th WHEEL_CMD frame changed."""
    with open(source, "rb") as src, open(target, "wb") as dst:
        reader = make_reader(src)
        writer = Writer(dst)
        writer.start()
        schemas, channels, seen = {}, {}, 0
        for schema, channel, message in reader.iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id])
            data = message.data
            if channel.topic == "/can/frames":
                frame = json.loads(data)
                if frame["arbitration_id"] == 0x030:
                    if seen == frame_index:
                        raw = bytearray.fromhex(frame["data"])
                        raw[0] ^= 0x01
                        frame["data"] = raw.hex()
                        data = json.dumps(frame).encode()
                    seen += 1
            writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        for attachment in reader.iter_attachments():
            writer.add_attachment(attachment.create_time, attachment.log_time, attachment.name,
                                  attachment.media_type, attachment.data)
        writer.finish()


def test_check_firmware_names_a_changed_command_byte(paper_log, tmp_path):
    tampered = tmp_path / "tampered.mcap"
    copy_with_one_byte_changed(paper_log[0], tampered, frame_index=500)
    run = subprocess.run([sys.executable, "-m", "hil.cli", "replay", str(tampered), "--check-firmware"],
                         capture_output=True, text=True)
    assert run.returncode == 1
    assert "WHEEL_CMD: voltage_1" in run.stdout and "t = " in run.stdout


class Counter(can.Listener):
    def __init__(self) -> None:
        self.count = 0

    def on_message_received(self, msg: can.Message) -> None:
        self.count += 1


def test_can_player_replays_our_file_onto_a_bus(paper_log):
    with remote_virtual_bus() as config:
        listener_bus = can.Bus(**config)
        counter = Counter()
        notifier = can.Notifier(listener_bus, [counter])
        subprocess.run([sys.executable, "-m", "can.player", "-i", "remote", "-c", config["channel"],
                        "--ignore-timestamps", str(paper_log[0])], check=True, capture_output=True, timeout=120)
        end = time.monotonic() + 20
        while counter.count < 16000 and time.monotonic() < end:
            time.sleep(0.05)
        notifier.stop()
        listener_bus.shutdown()
    assert counter.count == 16000


def test_can_logger_writes_mcap(tmp_path):
    out = tmp_path / "logged.mcap"
    with remote_virtual_bus() as config:
        logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "remote", "-c", config["channel"],
                                   "-f", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(3)
        sender = can.Bus(**config)
        for k in range(200):
            sender.send(can.Message(arbitration_id=0x123, data=bytes([k % 256] * 8), is_extended_id=False))
        time.sleep(1)
        logger.send_signal(signal.SIGINT)
        logger.wait(timeout=20)
        sender.shutdown()
    messages = list(can.LogReader(str(out)))
    assert [m.data[0] for m in messages] == [k % 256 for k in range(200)]


def test_writer_process_says_why_it_cannot_write(tmp_path):
    recorder = RecorderProcess(tmp_path / "no" / "such" / "dir" / "run.mcap")
    with pytest.raises(RecorderError, match="cannot write .*run.mcap"):
        recorder.wait_ready()
    recorder.stop()


def test_writer_process_loss_is_an_error_not_a_short_file(tmp_path):
    recorder = RecorderProcess(tmp_path / "run.mcap")
    recorder.wait_ready()
    for k in range(100):
        recorder.on_message_received(can.Message(arbitration_id=0x010, data=bytes([k] * 8), is_extended_id=False))
    recorder._process.kill()  # the writer dies with frames still to come
    recorder._process.wait()
    with pytest.raises(RecorderError, match="wrote None of 100 frames"):
        recorder.stop()


def test_ctrl_c_exits_130_and_leaves_a_finished_log(tmp_path, fmu_path):
    run = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", str(PAPER), "--pacing", "realtime", "--duration",
                            "30", "--out", str(tmp_path)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    log_file, end = tmp_path / "run.mcap", time.monotonic() + 30
    while not (log_file.exists() and len(read_run(log_file).frames) > 100) and time.monotonic() < end:
        time.sleep(0.2)  # interrupt a run that is going, however slowly this machine started it
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=30)
    assert run.returncode == 130 and "interrupted" in err and "Traceback" not in err
    log = read_run(tmp_path / "run.mcap")
    assert log.complete and len(log.frames) > 100
    assert log.topic_counts["/plant/state"] >= len(log.frames) // 16


def children(pid: int) -> list[int]:
    """Processes whose parent is pid (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError):
            if int(stat.read_text().rpartition(")")[2].split()[1]) == pid:
                found.append(int(stat.parent.name))
    return found


@pytest.mark.parametrize("with_writer", [False, True], ids=["rig-only", "rig-and-writer"])
def test_sigkill_half_way_loses_under_one_percent(tmp_path, fmu_path, with_writer):
    """The rig and autopilot as their own processes (`hil rig`, `hil autopilot`) on a server the test
    hosts; the test counts the frames on the bus, kills the rig with SIGKILL half-way and reads back.
    Killed alone, the rig leaves its MCAP writer process to finish the file; killed with its writer,
    the file ends at its last flushed chunk."""
    with remote_virtual_bus() as config:
        spec = f"remote:{config['channel']}"
        counter_bus = can.Bus(**config)
        counter = Counter()
        notifier = can.Notifier(counter_bus, [counter])
        autopilot = subprocess.Popen([sys.executable, "-m", "hil.cli", "autopilot", str(PAPER), "--bus", spec],
                                     stdout=subprocess.PIPE, text=True)
        assert autopilot.stdout.readline().strip() == "autopilot node ready"
        rig = subprocess.Popen([sys.executable, "-m", "hil.cli", "rig", str(PAPER), "--bus", spec, "--out",
                                str(tmp_path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while counter.count < 8000 and rig.poll() is None:
            time.sleep(0.001)
        writer = children(rig.pid)
        assert len(writer) == 1, "the rig runs one MCAP writer process"
        rig.send_signal(signal.SIGKILL)
        if with_writer:
            for pid in writer:
                os.kill(pid, signal.SIGKILL)
        rig.wait()
        time.sleep(0.5)
        sent_before_kill = counter.count
        notifier.stop()
        counter_bus.shutdown()
        autopilot.terminate()
        autopilot.communicate(timeout=10)
    assert 8000 <= sent_before_kill < 16000, "the rig must die half-way"
    log = read_run(tmp_path / "run.mcap")
    end = time.monotonic() + 10
    while not with_writer and not log.complete and time.monotonic() < end:  # the orphaned writer finishing
        time.sleep(0.1)
        log = read_run(tmp_path / "run.mcap")
    assert log.complete != with_writer
    assert len(log.frames) >= 0.99 * sent_before_kill


@pytest.mark.parametrize(("args", "said"), [
    (["replay", "missing.mcap", "--check-firmware"], "missing.mcap: no such file"),
    (["inspect", "{garbage}"], "not a run log"),
    (["run", str(PAPER), "--bus", "nosuch:chan"], "Unknown interface type"),
    (["replay", "{paper}"], "replay needs --bus"),
    (["run", str(PAPER), "--out", "{paper}"], "cannot write the run to"),
    (["replay", "{paper}", "--bus", "virtual", "--speed", "-1"], "--speed: must be a positive number"),
    (["export", "{paper}", "--format", "csv", "--out", "/nonexistent/dir/x.csv"],
     "No such file or directory: /nonexistent/dir/x.csv"),
])
def test_bad_cli_input_exits_2_with_one_line(tmp_path, paper_log, args, said):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    args = [a.format(garbage=garbage, paper=paper_log[0]) for a in args]
    run = subprocess.run([sys.executable, "-m", "hil.cli", *args], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 2
    assert said in run.stderr and "Traceback" not in run.stderr


def test_inspect_and_export(paper_log, tmp_path):
    run = subprocess.run([sys.executable, "-m", "hil.cli", "inspect", str(paper_log[0])], capture_output=True,
                         text=True, check=True)
    assert "/can/frames" in run.stdout and "16000" in run.stdout and "2.16 %" in run.stdout
    for fmt in ("csv", "asc", "blf"):
        out = tmp_path / f"run.{fmt}"
        subprocess.run([sys.executable, "-m", "hil.cli", "export", str(paper_log[0]), "--format", fmt, "--out",
                        str(out)], check=True, capture_output=True)
        assert len(list(can.LogReader(str(out)))) == 16000
