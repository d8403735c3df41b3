"""The run log: every frame once, on simulated time in lock-step; Foxglove's conventions (JSON schemas,
foxglove.Log, foxglove.FrameTransform, base64, integers); python-can reads it; the firmware regression
check; and a writer that says when it cannot do its job."""

import base64
import json
import os
import signal
import time

import can
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_protobuf.decoder import DecoderFactory

from hil.flight.regression import check_firmware
from hil.icd.bus import virtual_config
from hil.icd.database import machine_frame_ids
from hil.log.reader import read_run
from hil.log.record import LogError
from hil.log.replay import play
from hil.log.writer_process import RecorderError, RecorderProcess
from hil.running.runner import run_scenario
from tests.support.bench import PAPER_FILE, autopilot_frames, hil, rig_frames, short
from tests.support.processes import alive, children, command_line, wait_until


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory, fmu_path):
    """The first 20 s of the paper's slew: every kind of record, at a fifth of the cost."""
    from hil.scenario.library import load_scenario

    out = tmp_path_factory.mktemp("paper")
    result = run_scenario(short(load_scenario(PAPER_FILE), 20.0), out, source=PAPER_FILE)
    return out / "run.mcap", result.summary


def messages(path, topic, decoders=()):
    with open(path, "rb") as stream:
        return list(make_reader(stream, decoder_factories=list(decoders)).iter_decoded_messages(topics=[topic])
                    if decoders else make_reader(stream).iter_messages(topics=[topic]))


def test_every_frame_is_logged_once(paper_log):
    path, summary = paper_log
    log = read_run(path)
    assert log.complete
    assert log.frame_count == summary["frames_sent"] == rig_frames(200) + autopilot_frames(200)
    assert log.topic_counts["/can/WHEEL_CMD"] == 200
    assert log.topic_counts["/plant/state"] == log.topic_counts["/plant/attitude"] == 201  # each cycle and the end
    assert log.media_types == {"spacecraft.dbc": "text/x-dbc", "modelDescription.xml": "application/xml",
                               "scenario.json": "application/json", "scenario.toml": "application/toml"}
    assert len(log.metadata["fmu_sha256"]) == 64 and log.metadata["seed"] == "1"
    assert b'guid="{' in log.attachments["modelDescription.xml"]  # the FMU's own, with its GUID


def test_lock_step_frames_are_stamped_in_simulated_time(paper_log):
    path, summary = paper_log
    log = read_run(path)
    epoch = int(log.metadata["epoch_ns"]) * 1e-9
    syncs = [f for f in log.frames if f.arbitration_id == 0x010]
    assert [round(f.timestamp - epoch, 6) for f in syncs[:3]] == pytest.approx([0.000945, 0.100945, 0.200945],
                                                                               abs=1e-6)  # slot 8 of each cycle
    assert log.span(log.log_times) == pytest.approx(20.0, rel=0.01)
    assert 0 < log.span(log.publish_times) <= summary["wall_time_s"]  # the wall clock, while the run ran


def test_foxglove_reads_schemas_it_knows(paper_log):
    with open(paper_log[0], "rb") as stream:
        summary = make_reader(stream).get_summary()
    kinds = {c.topic: (c.message_encoding, summary.schemas[c.schema_id].encoding, summary.schemas[c.schema_id].name)
             for c in summary.channels.values()}
    assert kinds["/plant/attitude"] == ("protobuf", "protobuf", "foxglove.FrameTransform")
    assert kinds["/events"] == ("protobuf", "protobuf", "foxglove.Log")
    assert kinds["/can/frames"] == ("json", "jsonschema", "can.Frame")
    assert all(kind[:2] == ("json", "jsonschema") for topic, kind in kinds.items() if topic.startswith("/can/"))
    assert summary.chunk_indexes and all(i.compression == "zstd" for i in summary.chunk_indexes)


def test_the_attitude_is_a_frame_transform_of_the_truth(paper_log):
    truth = [json.loads(m.data) for _, _, m in messages(paper_log[0], "/plant/state")]
    transforms = [decoded for _, _, _, decoded in messages(paper_log[0], "/plant/attitude", [DecoderFactory()])]
    assert len(transforms) == len(truth)
    for state, transform in zip(truth[::40], transforms[::40]):
        q = transform.rotation
        assert [q.w, q.x, q.y, q.z] == state["beta"]
        assert (transform.parent_frame_id, transform.child_frame_id) == ("inertial", "body")


def test_events_are_foxglove_logs(paper_log):
    events = [decoded for _, _, _, decoded in messages(paper_log[0], "/events", [DecoderFactory()])]
    assert events and events[0].name == "autopilot" and "ACQUIRE -> SLEW" in events[0].message


def test_raw_bytes_are_base64_and_integer_signals_are_integers(paper_log):
    log = read_run(paper_log[0])
    first = json.loads(messages(paper_log[0], "/can/frames")[0][2].data)
    assert base64.b64decode(first["data"]) == bytes(log.frames[0].data)
    status = json.loads(messages(paper_log[0], "/can/AP_STATUS")[0][2].data)
    assert type(status["mode"]) is int and type(status["replans"]) is int and type(status["t_final"]) is float


def test_python_can_log_reader_reads_our_file(paper_log):
    ours = read_run(paper_log[0]).frames
    theirs = list(can.LogReader(str(paper_log[0])))
    assert len(theirs) == len(ours) and all(a.equals(b, timestamp_delta=0.0, check_channel=True)
                                            for a, b in zip(ours, theirs))


def test_replay_keeps_the_recorded_spacing_divided_by_the_speed(paper_log):
    """can.player's pacing (MessageSync): 20 s of lock-step frames played at 40x take 0.5 s."""
    log = read_run(paper_log[0])
    config = virtual_config()
    sender, receiver = can.Bus(**config), can.Bus(**config)
    start = time.perf_counter()
    sent = play(log.frames, sender, speed=40.0)
    took = time.perf_counter() - start
    received = sum(1 for _ in iter(lambda: receiver.recv(timeout=0), None))
    sender.shutdown()
    receiver.shutdown()
    assert sent == received == log.frame_count
    assert took == pytest.approx(log.span(log.log_times) / 40.0, rel=0.25)


def test_check_firmware_passes_on_the_fresh_run(paper_log):
    compared, difference = check_firmware(read_run(paper_log[0]))
    assert difference is None and compared == autopilot_frames(200) - 200 * len(machine_frame_ids())  # timing apart


def test_check_firmware_refuses_a_log_of_another_icd(paper_log):
    log = read_run(paper_log[0])
    icd = log.attachments["spacecraft.dbc"].decode()
    coarser = icd.replace("voltage_1 : 0|16@1- (0.001,0)", "voltage_1 : 0|16@1- (0.002,0)")
    assert coarser != icd
    log.attachments["spacecraft.dbc"] = coarser.encode()
    with pytest.raises(LogError, match="recorded with another ICD"):
        check_firmware(log)


def test_check_firmware_takes_a_log_of_an_icd_that_has_only_gained_frames_since(paper_log):
    """A log recorded before the telecommands (its DBC without the GROUND frames and TC_ACK) is still checked:
    every frame it holds means on the wire what it meant."""
    import re

    log = read_run(paper_log[0])
    icd = log.attachments["spacecraft.dbc"].decode()
    older = re.sub(r"BO_ (8|9|10|72) TC_\w+: 8 \w+\n( SG_ [^\n]*\n)+\n", "", icd)
    older = "\n".join(line for line in older.split("\n")  # and what the DBC says of those frames
                      if not re.match(r"(CM_ (BO_|SG_)|BA_ \"\w+\" BO_|VAL_) (8|9|10|72) ", line))
    assert "TC_ACK" not in older.split("CM_")[0] and older != icd
    log.attachments["spacecraft.dbc"] = older.encode()
    compared, difference = check_firmware(log)
    assert difference is None and compared > 0


def test_check_firmware_refuses_a_log_with_no_autopilot_frames(paper_log):
    log = read_run(paper_log[0])
    log.frames = [f for f in log.frames if f.arbitration_id < 0x30]
    with pytest.raises(LogError, match="holds no autopilot frames"):
        check_firmware(log)


def copy_with_one_byte_changed(source, target, frame_index):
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
                        raw = bytearray(base64.b64decode(frame["data"]))
                        raw[0] ^= 0x01
                        frame["data"] = base64.b64encode(raw).decode()
                        data = json.dumps(frame).encode()
                    seen += 1
            writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        for attachment in reader.iter_attachments():
            writer.add_attachment(attachment.create_time, attachment.log_time, attachment.name,
                                  attachment.media_type, attachment.data)
        writer.finish()


def test_check_firmware_names_a_changed_command_byte(paper_log, tmp_path):
    tampered = tmp_path / "tampered.mcap"
    copy_with_one_byte_changed(paper_log[0], tampered, frame_index=100)
    run = hil("replay", tampered, "--check-firmware")
    assert run.returncode == 1
    assert "WHEEL_CMD: voltage_1" in run.stdout and "t = 10.0" in run.stdout


def test_writer_process_says_why_it_cannot_write(tmp_path):
    recorder = RecorderProcess(tmp_path / "no" / "such" / "dir" / "run.mcap")
    with pytest.raises(RecorderError, match="cannot write .*run.mcap"):
        recorder.wait_ready()
    recorder.stop()


def test_a_writer_that_dies_is_an_error_not_a_short_file(tmp_path):
    recorder = RecorderProcess(tmp_path / "run.mcap")
    recorder.wait_ready()
    for k in range(100):
        recorder.on_message_received(can.Message(arbitration_id=0x010, data=bytes([k] * 8), is_extended_id=False))
    writer = next(p for p in children(os.getpid()) if "hil.log.writer_process" in command_line(p))
    os.kill(writer, signal.SIGKILL)  # the writer dies with frames still to come
    assert wait_until(lambda: not alive(writer), 10)
    with pytest.raises(RecorderError, match="wrote None of 100 frames"):
        recorder.stop()


def test_np_arrays_in_truth_records_are_plain_numbers(paper_log):
    state = json.loads(messages(paper_log[0], "/plant/state")[0][2].data)
    assert all(isinstance(v, float) for v in state["beta"]) and np.isclose(np.linalg.norm(state["beta"]), 1.0)


def test_the_foxglove_layout_shows_what_a_run_logs(paper_log):
    """The shipped layout is the one the code builds, and every path it plots is in a run's log."""
    import re

    from hil.log.layout import LAYOUT_PATH, as_text

    assert LAYOUT_PATH.read_text() == as_text()
    paths = re.findall(r'"(?:value|topicToRender)": "(/[^"]+)"', LAYOUT_PATH.read_text())
    assert len(paths) >= 12
    log = read_run(paper_log[0])
    topics = ("/plant/state", "/can/AP_STATUS", "/can/RIG_STATUS", "/can/AP_TIMING", "/bench/estimation_error")
    first = {topic: json.loads(messages(paper_log[0], topic)[0][2].data) for topic in topics}
    from hil.log.record import REQUIREMENT_WINDOWS
    from hil.log.writer import RECORD_SCHEMAS

    for path in paths:
        topic, _, field = path.partition(".")
        if topic == REQUIREMENT_WINDOWS:  # only in a run with requirements (tests/test_requirements.py)
            assert field in RECORD_SCHEMAS[topic]["properties"], path
            continue
        assert log.topic_counts[topic] > 0, path
        if field:
            name, _, index = field.partition("[")
            value = first[topic][name]
            assert not index or int(index.rstrip("]")) < len(value), path


def test_a_log_from_before_simulated_time_still_reads(tmp_path):
    """The frame record of earlier releases: hex bytes, the channel as a string, no direction or FD
    flags, wall-clock stamps and no time_base in the metadata."""
    path = tmp_path / "old.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        channel = writer.register_channel("/can/frames", "json", writer.register_schema("can.Frame", "jsonschema",
                                                                                        b"{}"))
        for k in range(20):
            record = {"timestamp": 1.7e9 + k * 0.01, "arbitration_id": 0x020, "is_extended_id": False, "is_fd": False,
                      "is_remote_frame": False, "is_error_frame": False, "dlc": 8, "data": bytes([k] * 8).hex(),
                      "channel": "None" if k % 2 else "hil-1a2b3c4d", "sender": "RIG"}
            writer.add_message(channel, int(record["timestamp"] * 1e9), json.dumps(record).encode(),
                               int(record["timestamp"] * 1e9))
        writer.add_metadata("run", {"scenario": "old"})
        writer.finish()
    log = read_run(path)
    assert [bytes(f.data) for f in log.frames] == [bytes([k] * 8) for k in range(20)]
    assert log.frames[1].channel is None and log.frames[0].channel == "hil-1a2b3c4d"
    run = hil("inspect", path, "--json")
    facts = json.loads(run.stdout)
    assert run.returncode == 0 and facts["time_base"] == "wall" and facts["simulated_duration_s"] is None
    assert facts["wall_duration_s"] == pytest.approx(0.19, abs=1e-6)
